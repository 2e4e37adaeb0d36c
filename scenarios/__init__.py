"""The application layer: scenario files, runs on MuJoCo or the exact linear plant, logs, checks.

    import scenarios

    walk = scenarios.override(scenarios.load("walk"), {"duration": 3.0, "walk.speed": 0.1})
    summary = scenarios.run(walk, "logs/my-walk", quiet=True)
    result = scenarios.check("logs/my-walk")["my-walk"]
    print(summary["passed"], result.passed, result.variables["pc_x"]["utilisation"])

``load`` takes a catalogue name (``boundwalk list``) or the path of a TOML file; ``override``
returns a copy with fields changed under the schema's checks (dotted keys for sections); ``run``
writes ``<out>/{scenario.toml, data.mcap, recording.rrd, summary.json}`` and returns the summary;
``check`` recomputes the bounds from the log alone. The names below load on first use, so that
importing the CLI stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "BUDGET_MARGIN",
    "CheckResult",
    "FeedbackTick",
    "Scenario",
    "ScenarioError",
    "WBCBudget",
    "available",
    "budget_for",
    "check",
    "load",
    "override",
    "read_feedback",
    "run",
]

_HOME = {
    "BUDGET_MARGIN": "scenarios.budgets",
    "CheckResult": "scenarios.logcheck",
    "FeedbackTick": "scenarios.runlog.ticks",
    "Scenario": "scenarios.spec",
    "ScenarioError": "scenarios.spec",
    "WBCBudget": "scenarios.budgets",
    "available": "scenarios.catalog",
    "budget_for": "scenarios.budgets",
    "check": "scenarios.logcheck",
    "load": "scenarios.catalog",
    "override": "scenarios.schema",
    "read_feedback": "scenarios.runlog.ticks",
    "run": "scenarios.runner",
}


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'scenarios' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOME[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
