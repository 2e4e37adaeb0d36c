"""The scenario catalogue: the TOML files beside this module, by name.

    scenarios.catalog.available()        # {"stand": Path(...), "walk": Path(...), ...}
    scenarios.catalog.load("walk")       # a Scenario; a path to a TOML file works too
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from scenarios import schema
from scenarios.spec import Scenario, ScenarioError

__all__ = ["CATALOG_DIR", "available", "load", "scenario_path"]

CATALOG_DIR = Path(__file__).parent


def available() -> dict[str, Path]:
    """Scenario name -> its TOML file."""
    found = {}
    for path in sorted(CATALOG_DIR.glob("*.toml")):
        name = tomllib.loads(path.read_text()).get("name", path.stem)
        found[name] = path
    return found


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario name of :func:`available`, or the path of a TOML file."""
    path = Path(name_or_path)
    if path.suffix == ".toml":
        if not path.exists():
            raise ScenarioError(f"scenario: no such file {path}")
        return path
    scenarios = available()
    if str(name_or_path) not in scenarios:
        raise ScenarioError(
            f"scenario: unknown {str(name_or_path)!r}; valid choices: {', '.join(scenarios)} "
            "(or the path of a .toml file)")
    return scenarios[str(name_or_path)]


def load(name_or_path: str | Path) -> Scenario:
    """The scenario of a catalogue name or a TOML file, resolved and checked."""
    return schema.load(scenario_path(name_or_path))
