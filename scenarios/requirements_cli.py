"""``boundwalk requirements``: the largest error of one source a robot can afford, its map against
another source, and its proof in MuJoCo (scenarios.requirements does the computing)."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import robots
from scenarios import catalog, schema
from scenarios.exits import EPILOG as EXIT_CODES
from scenarios.requirements import SOURCES, describe, solve, source
from scenarios.spec import Scenario, ScenarioError

__all__ = ["add_commands", "base_scenario", "parse_fix"]

UNITS = {"mm": 1e-3, "mm/s": 1e-3, "ms": 1e-3, "m": 1.0, "m/s": 1.0, "s": 1.0}
EPILOG = f"""\
sources: a (actuation a^), n (model error n^), c, cdot, xi, pc (estimation of each state
component), delay, tau. Values take a unit: 4mm, 20ms, 2mm/s, 0.004 (SI).

{EXIT_CODES}; here 0 means answered (and verified with --verify), 1 a verification run failed,
2 also no feasible value.

example: boundwalk requirements --robot talos --solve c --fix a=4mm --walk 0.2
"""


def parse_fix(text: str) -> tuple[str, float]:
    """``SOURCE=VALUE[unit]`` -> (source key, SI value)."""
    m = re.fullmatch(r"(\w+)=([-+0-9.eE]+)\s*(mm/s|mm|ms|m/s|m|s)?", text.strip())
    if not m:
        raise ScenarioError(f"--fix: {text!r} is not SOURCE=VALUE[unit]; units: "
                            f"{', '.join(UNITS)}")
    key, value, unit = m.group(1), float(m.group(2)), m.group(3)
    source(key)
    return key, value * UNITS.get(unit or "m", 1.0)


def base_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario the question is asked in: the named one, the robot, walking or standing,
    tau, model and the fixed sources applied."""
    changes: dict = {"robot": args.robot}
    if args.walk is not None:
        changes.update({"walk.enabled": True, "walk.speed": args.walk})
    elif args.standing:
        changes["walk.enabled"] = False
    if args.tau is not None:
        changes["tau"] = args.tau
    if args.model is not None:
        changes["model"] = args.model
    if args.gamma is not None:
        changes["gamma"] = args.gamma
    for text in args.fix or []:
        key, value = parse_fix(text)
        changes[SOURCES[key].field] = value
    return schema.override(catalog.load(args.scenario), changes)


def add_commands(sub) -> None:
    """Register ``requirements`` on an argparse subparsers object."""
    p = sub.add_parser("requirements", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       help="the largest error of one source the robot can afford")
    p.add_argument("--robot", default="talos", choices=robots.available(), help="robot")
    p.add_argument("--scenario", default="stand",
                   help="catalogue scenario or TOML file giving the other sources (default stand)")
    p.add_argument("--solve", required=True, choices=list(SOURCES), help="the source to solve")
    p.add_argument("--fix", action="append", metavar="SOURCE=VALUE",
                   help="set another source's bound (repeatable), e.g. a=4mm")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--walk", type=float, metavar="SPEED", help="walk at SPEED [m/s]")
    group.add_argument("--standing", action="store_true", help="stand (the default for stand)")
    p.add_argument("--tau", type=float, help="feedback period [s] (default: the scenario's)")
    p.add_argument("--model", choices=("pcc", "pdxp"), help="CoM model (default: the scenario's)")
    p.add_argument("--gamma", type=float, help="CoP lag of eq. 3.4 [1/s] (pdxp)")
    p.add_argument("--map", nargs=2, metavar=("SOURCE_A", "SOURCE_B"),
                   help="also map the feasible region of two sources")
    p.add_argument("--grid", type=int, default=12, help="map points per axis (default 12)")
    p.add_argument("--out", type=Path, default=Path("logs/requirements"),
                   help="directory of the map and verification runs (default logs/requirements)")
    p.add_argument("--verify", action="store_true",
                   help="run MuJoCo at 0.98x the answer (worst case) and check 1.02x is refused")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    base = base_scenario(args)
    answer = solve(base, args.solve)
    out = {"answer": answer.to_json()}
    if not args.json:
        print("\n".join(describe(answer)))
    if args.map:
        from scenarios.requirements_map import feasible_map, write_map

        data = feasible_map(base, *args.map, grid=args.grid)
        out["map"] = {"data": str(write_map(data, args.out)), "points": len(data["feasible"])}
        if not args.json:
            print(f"map: {out['map']['data']} and its figure beside it")
    code = 0 if answer.value is not None else 2
    if args.verify and answer.value is not None:
        from scenarios.requirements_map import verify

        report = verify(answer, base, args.out)
        out["verify"] = report
        code = max(code, 0 if report["passed"] else 1)
        if not args.json:
            for line in report["lines"]:
                print(line)
    if args.json:
        print(json.dumps(out, indent=2, default=float))
    return code
