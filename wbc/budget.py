"""The robot's measured WBC realisation budget (cCoP error, m), from wbc/budgets/<robot>.json."""

from __future__ import annotations

import json
from pathlib import Path

BUDGET_DIR = Path(__file__).parent / "budgets"


def budget_path(robot_name: str) -> Path:
    """Path of the budget file of `robot_name`."""
    return BUDGET_DIR / f"{robot_name}.json"


def budget(robot_name: str) -> dict:
    """Budget dict of `robot_name` (see tools.wbc_experiments.write_budget for the keys).

    Raises FileNotFoundError naming the command that measures it when absent.
    """
    path = budget_path(robot_name)
    if not path.exists():
        raise FileNotFoundError(f"no WBC budget for {robot_name!r} at {path}; measure it with "
                                f"`python -m tools.wbc_experiments {robot_name}`")
    return json.loads(path.read_text())
