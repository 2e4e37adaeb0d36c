"""Scenario commands of the CLI: list, run, check, recover, view."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import robots
from scenarios import catalog, exits, schema

__all__ = ["add_commands", "has_display", "run_scenario", "web_url"]


def run_scenario(name_or_path: str, out: str | None, quiet: bool, overrides: dict,
                 force: bool = False, uncertified: bool = False) -> int:
    """Run a scenario, print its check table; the exit code (:mod:`scenarios.exits`).

    ``overrides``: field -> value (dotted for a section); None values are ignored.
    """
    from scenarios.logcheck import print_table  # the runner loads the simulation stack
    from scenarios.runner import run, sweep_dir

    changes = {k: v for k, v in overrides.items() if v is not None}
    scenario = schema.override(catalog.load(name_or_path), changes)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out_dir = Path(out) if out else Path("logs") / f"{scenario.name}-{stamp}"
    summary = run(scenario, out_dir, quiet=quiet, force=force, uncertified=uncertified)
    print_table(summary["variables"], summary["assumption_violations"])
    status = summary["status"]
    if summary.get("fell"):
        print("FELL")
    print(f"passed: {summary['passed']}  (real-time factor "
          f"{summary['timing']['real_time_factor']:.2f})")
    envelope = summary.get("envelope") or {}
    if envelope.get("name"):
        print(f"envelope {envelope['name']}: "
              + ("certified" if envelope["certified"] else "UNCERTIFIED (outside: "
                 + "; ".join(envelope["outside"]) + ")"))
    print(f"logs: {out_dir}")
    runs = [sweep_dir(out_dir, t) for t in scenario.sweep_tau] or [out_dir]
    for run_dir in runs:
        rrd = run_dir / "recording.rrd"
        if rrd.exists():  # never a path that is not there (no recording, or a sweep cut short)
            print(f"recording: {rrd}  (open: boundwalk view {run_dir})")
    failed_recordings = _failed_recordings(summary, runs)
    for run_dir, error in failed_recordings:
        print(f"boundwalk: the recording of {run_dir} failed ({error}); its data.mcap and "
              f"summary.json are complete (`boundwalk recover {run_dir}` builds it again)",
              file=sys.stderr)
    if status == "interrupted":
        print(f"boundwalk: interrupted after {_ticks(summary)} feedback ticks; the log up to "
              f"there is in {out_dir}", file=sys.stderr)
        return exits.INTERRUPTED
    if status == "crashed":
        print(f"boundwalk: the run crashed: {_error(summary)} (log kept in {out_dir})",
              file=sys.stderr)
        return exits.BAD_INPUT
    if not summary["passed"] and _controller_failed(summary):
        return exits.FAILED  # the verdict, which the log backs whole, comes first
    if failed_recordings:  # the run did not make every output it was asked for
        return exits.BAD_INPUT
    return exits.OK if summary["passed"] else exits.FAILED


def _failed_recordings(summary: dict, runs: list[Path]) -> list[tuple[Path, str]]:
    """(run directory, error) of each recording that failed to build."""
    rows = summary.get("sweep") or [summary]
    return [(run_dir, row["recording"].get("error", ""))
            for run_dir, row in zip(runs, rows, strict=False)
            if row.get("recording", {}).get("status") == "failed"]


def _controller_failed(summary: dict) -> bool:
    """A bound or assumption violated, or a fall, in the ticks logged."""
    rows = summary.get("sweep") or [summary]
    return any(r.get("fell") or r.get("assumption_violations") or any(
        v.get("violations") for v in r.get("variables", {}).values()) for r in rows)


def _print_between(run_dir: Path) -> bool:
    """The 1 ms check of a MuJoCo run (``scenarios.between``), one line; True on a violation.
    A run it does not apply to (the linear plant, Pd->XP, no 1 ms states) says why."""
    from scenarios import schema
    from scenarios.between import check_between, check_support, save_between
    from scenarios.between_bounds import has_between
    from scenarios.logcheck import IncompleteLogError

    sc = schema.load(run_dir / "scenario.toml")
    if not has_between(sc):
        return False  # the linear plant flows exactly under its held input; Pd->XP: refused
    try:
        result = check_between(run_dir)
    except IncompleteLogError as exc:
        print(f"between the instants: not checked ({exc})")
        return False
    support = check_support(run_dir)  # one read of the 1 ms log for the file and the line
    try:
        save_between(run_dir, result, support)
    except OSError as exc:  # a read-only log is still checked: only the file is not written
        print(f"between.json not written ({exc.filename}: {exc.strerror})")
    bound_violations = sum(v["violations"] for v in result.variables.values())
    utils = ", ".join(f"{k} {v['utilisation']:.3f}" for k, v in result.variables.items())
    allowed = (f"impulse {result.impulse_max * 1e3:.3g} of {result.impulse * 1e3:.3g} mm s"
               if result.impulse > 0.0 else
               f"departure {result.deviation_max * 1e3:.3g} of {result.deviation * 1e3:.3g} mm")
    print(f"between the instants (every 1 ms step, {result.steps} steps): bound violations "
          f"{bound_violations}, assumption violations {result.assumption_violations} ({allowed}); "
          f"utilisation of the bound over a period: {utils}")
    return bool(bound_violations or result.assumption_violations) | _print_support(support)


def _print_support(s) -> bool:
    """The true CoP's check of every 1 ms step (``scenarios.between.SupportResult`` or None:
    a log without it), one line; True on a violation."""
    if s is None:
        return False
    low = "none (a step with no sole loaded)" if s.margin_min is None \
        else f"{s.margin_min * 1e3:.1f} mm"
    print(f"true CoP (every 1 ms step, {s.steps} steps): smallest distance inside the support "
          f"polygon {low}, required {s.required * 1e3:.1f} mm, steps below {s.violations}; "
          f"largest gap to the realised cCoP {s.gap_max * 1e3:.1f} mm")
    return not s.passed


def _ticks(summary: dict) -> int:
    """Feedback ticks logged (a sweep's summary has them per run)."""
    if "sweep" in summary:
        return sum(r.get("ticks", 0) for r in summary["sweep"])
    return summary["ticks"]


def _error(summary: dict) -> str:
    return summary.get("error") or next(
        (r.get("error", "") for r in summary.get("sweep", []) if r.get("error")), "")


def check_log(run_dir: Path) -> int:
    """Recompute the bounds from scenario.toml and check data.mcap; 0 pass, 1 a violation or a
    fall, 2 a bad, incomplete or mismatched log.

    A sweep directory (sub-runs ``tau-*``) is checked run by run; it fails if any fails.
    """
    from scenarios.logcheck import check, print_table
    from scenarios.runlog.rundir import staging_dir

    run_dir = Path(run_dir)
    if not run_dir.exists() and staging_dir(run_dir).exists():
        print(f"boundwalk: incomplete log: {run_dir} was never finished; the killed run's log is "
              f"{staging_dir(run_dir)} (`boundwalk recover {run_dir}`)", file=sys.stderr)
        return exits.BAD_INPUT
    if not run_dir.is_dir():
        print(f"boundwalk: {run_dir}: no such run directory", file=sys.stderr)
        return exits.BAD_INPUT
    results = check(run_dir)
    sweep = len(results) > 1 or next(iter(results)) != run_dir.name
    failed = False
    for name, result in results.items():
        if sweep:
            print(f"== {name}")
        print_table(result.variables, result.assumption_violations)
        if result.fell:
            print("FELL")
        between_bad = _print_between(run_dir / name if sweep else run_dir)
        violated = result.violated or between_bad
        verdict = "passed" if result.passed and not between_bad else "FAILED" \
            if violated or result.fell else "INCOMPLETE"  # no violation so far, run cut short
        print(f"check: {verdict}")
        if result.index:
            print(f"note: data.mcap: {result.index}; every message was read from its data "
                  "section, but indexed readers (Foxglove, mcap tools) need the index "
                  f"(`boundwalk recover {run_dir / name if sweep else run_dir}` rebuilds it)")
        failed = failed or violated or result.fell
    if failed:
        return exits.FAILED
    for name, result in results.items():
        if result.incomplete:
            print(f"boundwalk: incomplete log: {name}: {result.incomplete}", file=sys.stderr)
            return exits.BAD_INPUT
    return exits.OK


def add_commands(sub) -> None:
    """Register list, run, check, recover and view on an argparse subparsers object."""
    p = sub.add_parser("list", help="the scenarios, one line each", epilog=exits.EPILOG)
    p.set_defaults(func=lambda a: _list())
    p = sub.add_parser("run", help="run a scenario (a name of `boundwalk list` or a TOML path)",
                       epilog=exits.EPILOG)
    p.add_argument("scenario")
    p.add_argument("--out", help="output directory (default logs/<name>-<timestamp>); must not "
                   "exist or be empty")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --out whole (when the run ends)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--robot", choices=robots.available(), help="override the scenario's robot")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--uncertified", action="store_true",
                   help="run a scenario outside its declared envelope (scenarios/envelopes), "
                   "marked uncertified in its summary, instead of refusing it")
    p.set_defaults(func=lambda a: run_scenario(a.scenario, a.out, a.quiet,
                                               {"robot": a.robot, "seed": a.seed}, a.force,
                                               a.uncertified))
    p = sub.add_parser("check", help="re-check a run's log against recomputed bounds",
                       epilog=exits.EPILOG)
    p.add_argument("run_dir", type=Path)
    p.set_defaults(func=_check)
    p = sub.add_parser("recover", help="finish a killed run's log: index, summary, recording",
                       epilog=exits.EPILOG)
    p.add_argument("run_dir", type=Path, help="the run's --out (or its .incomplete directory)")
    p.add_argument("--force", action="store_true", help="replace an existing run directory")
    p.set_defaults(func=_recover)
    p = sub.add_parser("view", help="open a run's recording in the Rerun viewer (native, or "
                       "the web viewer when there is no display)",
                       epilog=f"{exits.EPILOG}. Example: boundwalk view logs/stand-<stamp> "
                       "--web (then open the printed URL; Ctrl-C stops the server)")
    p.add_argument("run_dir", type=Path, help="a run directory (holding recording.rrd)")
    p.add_argument("--web", action="store_true", help="serve the web viewer and print its URL "
                   "(the default when no display is found)")
    p.add_argument("--web-port", type=int, default=9090, help="web viewer's HTTP port")
    p.add_argument("--grpc-port", type=int, default=9876,
                   help="port of the gRPC server the web viewer reads the recording from")
    p.set_defaults(func=_view)


def _list() -> int:
    for name, path in catalog.available().items():
        desc = tomllib.loads(path.read_text()).get("description", "")
        print(f"{name:<24}{desc}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from scenarios.logcheck import DamagedLogError, IncompleteLogError

    try:
        return check_log(args.run_dir)
    except IncompleteLogError as exc:
        print(f"boundwalk: incomplete log: {exc}", file=sys.stderr)
        return exits.BAD_INPUT
    except DamagedLogError as exc:
        print(f"boundwalk: damaged log: {exc}", file=sys.stderr)
        return exits.BAD_INPUT


def _recover(args: argparse.Namespace) -> int:
    from scenarios.recover import recover

    summary, out = recover(args.run_dir, force=args.force)
    print(f"recovered: {out}  ({summary['ticks']} feedback ticks, status {summary['status']})")
    return exits.OK


def _why_no_recording(run_dir: Path) -> str:
    """``""``, or what the run's summary says of its recording that failed to build."""
    try:
        recording = json.loads((run_dir / "summary.json").read_text()).get("recording", {})
    except (OSError, ValueError, AttributeError):
        return ""
    if recording.get("status") != "failed":
        return ""
    return (f" (building it failed: {recording.get('error', '')}; `boundwalk recover {run_dir}` "
            "builds it again)")


def has_display() -> bool:
    """Whether a native window can open: on Linux an X11 or Wayland display must be named
    (without one Rerun fails with a raw windowing error); elsewhere assumed."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def web_url(web_port: int, grpc_port: int) -> str:
    """The web viewer's address with the recording's server in it (what Rerun itself logs)."""
    return (f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}"
            "%2Fproxy")


def _view(args: argparse.Namespace) -> int:
    rrd = args.run_dir / "recording.rrd"
    if not rrd.exists():
        print(f"boundwalk: no recording at {rrd}{_why_no_recording(args.run_dir)}",
              file=sys.stderr)
        return exits.BAD_INPUT
    rerun = str(Path(sys.executable).parent / "rerun")
    if not args.web and has_display():
        return _viewer_exit(subprocess.call([rerun, str(rrd)]))
    if not args.web:
        print("no display found (DISPLAY and WAYLAND_DISPLAY unset): serving the web viewer")
    print(f"web viewer: {web_url(args.web_port, args.grpc_port)}\n(from another machine: "
          f"ssh -L {args.web_port}:127.0.0.1:{args.web_port} -L {args.grpc_port}:127.0.0.1:"
          f"{args.grpc_port} <this host>, then open the same URL; Ctrl-C stops the server)",
          flush=True)
    try:
        return _viewer_exit(subprocess.call([rerun, "--web-viewer", "--web-viewer-port",
                                             str(args.web_port), "--port", str(args.grpc_port),
                                             str(rrd)]))
    except KeyboardInterrupt:  # how a server is stopped: not a failure
        return exits.OK


def _viewer_exit(code: int) -> int:
    """The viewer's failure (a port in use, no window) as a bad input, never exit 1 (which
    says the controller failed)."""
    if code:
        print(f"boundwalk: the Rerun viewer exited with code {code} (its message is above; "
              "--web serves it in a browser instead, --web-port/--grpc-port pick free ports)",
              file=sys.stderr)
        return exits.BAD_INPUT
    return exits.OK
