"""The robot's measured WBC realisation budgets (cCoP error, m), in wbc/budgets/<robot>.json.

One file holds two kinds of entries, each written by its own tool:

- the instantaneous budget, the 1 ms realisation error of the WBC itself (``double_support``,
  ``single_support``, ``standing`` and their ``conditions``): ``python -m tools.wbc_experiments
  <robot>``;
- the zero-order-hold equivalent budgets the certificate uses (``zoh_equivalent``,
  ``zoh_conditions``): ``python -m tools.calibrate --robot <robot>``.

Each tool writes through :func:`update_budget`, which replaces only its own top-level keys and
keeps the other tool's.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from wbc.errors import BudgetError

__all__ = ["BUDGET_DIR", "INSTANTANEOUS_KEYS", "budget", "budget_path", "measured_robots",
           "update_budget"]

BUDGET_DIR = Path(__file__).parent / "budgets"

# the keys of the instantaneous budget (tools.wbc_experiments); the zoh ones are tools.calibrate's
INSTANTANEOUS_KEYS = ("double_support", "single_support", "standing")


def budget_path(robot_name: str) -> Path:
    """Path of the budget file of `robot_name` (in BUDGET_DIR, read at each call)."""
    return BUDGET_DIR / f"{robot_name}.json"


def measured_robots() -> list[str]:
    """Names of the robots that have a budget file, sorted."""
    return sorted(p.stem for p in BUDGET_DIR.glob("*.json"))


def budget(robot_name: str) -> dict:
    """Budget dict of `robot_name` (see the module doc and tools.wbc_experiments for the keys).

    Raises BudgetError naming the command that measures it when the file, or its instantaneous
    budget, is absent.
    """
    path = budget_path(robot_name)
    if not path.exists():
        raise BudgetError(
            f"robot: no WBC budget for {robot_name!r} ({path} is missing; measured: "
            f"{', '.join(measured_robots()) or 'none'}); measure it with "
            f"`python -m tools.wbc_experiments {robot_name}`, then "
            f"`python -m tools.calibrate --robot {robot_name}`")
    data = _read(path)
    missing = [k for k in INSTANTANEOUS_KEYS if k not in data]
    if missing:
        raise BudgetError(
            f"robot: the WBC budget of {robot_name!r} ({path}) lacks {', '.join(missing)}; "
            f"measure it with `python -m tools.wbc_experiments {robot_name}`")
    return data


def update_budget(robot_name: str, entries: dict) -> Path:
    """Set the top-level `entries` of `robot_name`'s budget file, keeping every other key.

    Reads the file if it exists, replaces (or adds) exactly the keys of `entries`, and writes
    it atomically (a temporary file in the same directory, then os.replace). Returns the path.
    """
    path = budget_path(robot_name)
    data = _read(path) if path.exists() else {}
    data.update(entries)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(data, indent=2) + "\n")
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _read(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise BudgetError(f"robot: the WBC budget {path} is not valid JSON ({exc}); restore it "
                          "from git or re-measure it") from None
    if not isinstance(data, dict):
        raise BudgetError(f"robot: the WBC budget {path} is not a JSON object; restore it from "
                          "git or re-measure it")
    return data
