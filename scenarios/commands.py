"""Scenario commands of the CLI: list, run, check, view."""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from controller.certificate import axis_variables, check_axis, make_certificate
from controller.errors import BoundwalkError
from controller.models import CoMModel, Gains
from scenarios import schema as scenario_config
from scenarios.runlog.mcap import read_mcap
from scenarios.runner import AXES, source_bounds

SCENARIO_DIR = Path(__file__).parent / "catalog"


def available() -> dict[str, Path]:
    """Scenario name -> its TOML file (the files beside the scenario scripts)."""
    found = {}
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        name = tomllib.loads(path.read_text()).get("name", path.stem)
        found[name] = path
    return found


def scenario_path(name_or_path: str) -> Path:
    """A scenario name of :func:`available`, or the path of a TOML file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        return path
    scenarios = available()
    if name_or_path not in scenarios:
        raise scenario_config.ScenarioError(
            f"scenario: unknown {name_or_path!r}; valid choices: {', '.join(scenarios)}")
    return scenarios[name_or_path]


def run_scenario(name_or_path: str, out: str | None, quiet: bool, overrides: dict) -> int:
    """Run a scenario, print its check table; exit 0 when it passed, 1 when not."""
    from scenarios.runner import run

    cfg = scenario_config.load(scenario_path(name_or_path))
    for key, value in overrides.items():
        if value is not None:
            cfg[key] = value
    cfg = scenario_config.resolve(cfg)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out_dir = Path(out) if out else Path("logs") / f"{cfg['name']}-{stamp}"
    summary = run(cfg, out_dir, quiet=quiet)
    print_table(summary["variables"], summary["assumption_violations"])
    print(f"passed: {summary['passed']}  (real-time factor "
          f"{summary['timing']['real_time_factor']:.2f})")
    print(f"logs: {out_dir}")
    runs = [Path(out_dir) / f"tau-{round(t * 1000):03d}ms" for t in cfg["sweep_tau"]] or [out_dir]
    for run_dir in runs:
        print(f"recording: {run_dir / 'recording.rrd'}  (open: boundwalk view {run_dir})")
    return 0 if summary["passed"] else 1


def print_table(variables: dict, assumption_violations: int) -> None:
    print(f"{'variable':<10}{'max error':>13}{'bound':>13}{'utilisation':>13}{'violations':>12}")
    for key, v in variables.items():
        print(f"{key:<10}{v['max_error']:>13.6g}{v['bound']:>13.6g}"
              f"{v['utilisation']:>13.3f}{v['violations']:>12d}")
    print(f"assumption violations: {assumption_violations}")


class IncompleteLogError(BoundwalkError):
    """A log directory that cannot be checked (missing file, truncated data)."""


def axis_arrays(fb: list[dict], axis: str, cert) -> tuple[np.ndarray, ...]:
    """x, x_ref (N + 1, n), u, u_ref (N,) from the log, and x_ref propagated over each period
    by (3.38) recomputed here, not read back."""
    a, b = cert.model.discretise(cert.tau)
    x = np.array([m[axis]["x"] for m in fb] + [fb[-1][axis]["x_next"]])
    u = np.array([m[axis]["u"] for m in fb])
    u_ref = np.array([m[axis]["u_ref"] for m in fb])
    x_ref_logged = np.array([m[axis]["x_ref"] for m in fb])
    x_ref_next = x_ref_logged @ a.T + np.outer(u_ref, b)
    x_ref = np.vstack([x_ref_logged, x_ref_next[-1:]])
    return x, x_ref, u, u_ref, x_ref_next


def certificate_of(run_dir: Path):
    """The bounds recomputed from a log's scenario.toml (and the robot's declared budgets that
    the log recorded), and its /feedback messages."""
    cfg = scenario_config.load(run_dir / "scenario.toml")
    msgs, note = read_mcap(run_dir / "data.mcap", ["/feedback"])
    fb = msgs.get("/feedback", [])
    if note or not fb:
        raise IncompleteLogError(f"{run_dir / 'data.mcap'}: {note or 'no /feedback messages'}")
    expected = round(cfg["duration"] / cfg["tau"])
    if len(fb) < expected:
        raise IncompleteLogError(
            f"{run_dir / 'data.mcap'}: {len(fb)} of {expected} feedback ticks (the run ended "
            "early: the robot fell or the run failed; see summary.json)")
    model = CoMModel(cfg["model"], cfg["omega"], cfg["gamma"] if cfg["model"] == "pdxp" else None)
    gains = Gains(cfg["gains"]["k"], cfg["gains"]["lam"])
    declared = cfg["certificate"]
    sources = dataclasses.replace(source_bounds(cfg, model), extra_u_peak=declared["wbc_budget"])
    return make_certificate(model, cfg["tau"], gains, sources, declared["w_perp"]), fb


def check_log(run_dir: Path) -> int:
    """Recompute the bounds from scenario.toml and check data.mcap; 0 pass, 1 fail, 2 bad log.

    A sweep directory (sub-runs ``tau-*``) is checked run by run; it fails if any fails.
    """
    subs = sorted(p for p in run_dir.glob("tau-*ms") if p.is_dir())
    if subs and not (run_dir / "data.mcap").exists():
        codes = []
        for sub in subs:
            print(f"== {sub.name}")
            codes.append(check_log(sub))
        return max(codes)
    for name in ("scenario.toml", "data.mcap"):
        if not (run_dir / name).exists():
            raise IncompleteLogError(f"{run_dir}: missing {name}")
    cert, fb = certificate_of(run_dir)
    variables, assumption = {}, 0
    for axis in AXES:
        chk = check_axis(cert, *axis_arrays(fb, axis, cert))
        assumption += chk.assumption_violations
        variables.update(axis_variables(chk, axis))
    print_table(variables, assumption)
    failed = assumption or any(v["violations"] for v in variables.values())
    print("check: FAILED" if failed else "check: passed")
    return 1 if failed else 0


def add_commands(sub) -> None:
    p = sub.add_parser("list", help="the scenarios, one line each")
    p.set_defaults(func=lambda a: _list())
    p = sub.add_parser("run", help="run a scenario (a name of `boundwalk list` or a TOML path)")
    p.add_argument("scenario")
    p.add_argument("--out", help="output directory (default logs/<name>-<timestamp>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--robot", choices=("talos", "g1"), help="override the scenario's robot")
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
    for name, path in available().items():
        desc = tomllib.loads(path.read_text()).get("description", "")
        print(f"{name:<24}{desc}")
    return 0


def _check(args: argparse.Namespace) -> int:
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
