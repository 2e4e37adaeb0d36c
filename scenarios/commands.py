"""Scenario commands of the CLI: list, run, check, view."""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import robots
from scenarios import catalog, schema

__all__ = ["add_commands", "run_scenario"]


def run_scenario(name_or_path: str, out: str | None, quiet: bool, overrides: dict) -> int:
    """Run a scenario, print its check table; exit 0 when it passed, 1 when not.

    ``overrides``: field -> value (dotted for a section); None values are ignored.
    """
    from scenarios.logcheck import print_table  # the runner loads the simulation stack
    from scenarios.runner import run, sweep_dir

    changes = {k: v for k, v in overrides.items() if v is not None}
    scenario = schema.override(catalog.load(name_or_path), changes)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out_dir = Path(out) if out else Path("logs") / f"{scenario.name}-{stamp}"
    summary = run(scenario, out_dir, quiet=quiet)
    print_table(summary["variables"], summary["assumption_violations"])
    print(f"passed: {summary['passed']}  (real-time factor "
          f"{summary['timing']['real_time_factor']:.2f})")
    print(f"logs: {out_dir}")
    runs = [sweep_dir(out_dir, t) for t in scenario.sweep_tau] or [out_dir]
    for run_dir in runs:
        print(f"recording: {run_dir / 'recording.rrd'}  (open: boundwalk view {run_dir})")
    return 0 if summary["passed"] else 1


def check_log(run_dir: Path) -> int:
    """Recompute the bounds from scenario.toml and check data.mcap; 0 pass, 1 fail, 2 bad log.

    A sweep directory (sub-runs ``tau-*``) is checked run by run; it fails if any fails.
    """
    from scenarios.logcheck import check, print_table

    results = check(run_dir)
    sweep = len(results) > 1 or next(iter(results)) != Path(run_dir).name
    for name, result in results.items():
        if sweep:
            print(f"== {name}")
        print_table(result.variables, result.assumption_violations)
        print("check: passed" if result.passed else "check: FAILED")
    return 0 if all(r.passed for r in results.values()) else 1


def add_commands(sub) -> None:
    """Register list, run, check and view on an argparse subparsers object."""
    p = sub.add_parser("list", help="the scenarios, one line each")
    p.set_defaults(func=lambda a: _list())
    p = sub.add_parser("run", help="run a scenario (a name of `boundwalk list` or a TOML path)")
    p.add_argument("scenario")
    p.add_argument("--out", help="output directory (default logs/<name>-<timestamp>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--robot", choices=robots.available(), help="override the scenario's robot")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.set_defaults(func=lambda a: run_scenario(a.scenario, a.out, a.quiet,
                                               {"robot": a.robot, "seed": a.seed}))
    p = sub.add_parser("check", help="re-check a run's log against recomputed bounds")
    p.add_argument("run_dir", type=Path)
    p.set_defaults(func=_check)
    p = sub.add_parser("view", help="open a run's recording in the Rerun viewer")
    p.add_argument("run_dir", type=Path)
    p.set_defaults(func=_view)


def _list() -> int:
    for name, path in catalog.available().items():
        desc = tomllib.loads(path.read_text()).get("description", "")
        print(f"{name:<24}{desc}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from scenarios.logcheck import IncompleteLogError

    try:
        return check_log(args.run_dir)
    except IncompleteLogError as exc:
        print(f"boundwalk: incomplete log: {exc}", file=sys.stderr)
        return 2


def _view(args: argparse.Namespace) -> int:
    rrd = args.run_dir / "recording.rrd"
    if not rrd.exists():
        print(f"boundwalk: no recording at {rrd}", file=sys.stderr)
        return 2
    return subprocess.call([str(Path(sys.executable).parent / "rerun"), str(rrd)])
