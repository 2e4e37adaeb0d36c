"""The ``boundwalk`` command line: bounds, gains, scenario runs, checks and views.

Exit codes (:mod:`scenarios.exits`, stated in each command's --help): 0 pass; 1 a violation or a
fall; 2 bad input, unstable gains, a crashed run, or a bad, incomplete or mismatched log; 130
interrupted. Errors are one line on stderr naming the field or path and what is valid.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback

import numpy as np

from controller.errors import BoundwalkError
from controller.models import MODELS, CoMModel, Gains, ModelError, closed_loop, jury_violations
from controller.mrpi import tube_bounds, vertices
from controller.uncertainty import SourceBounds, u_peak
from scenarios import exits
from scenarios.inputs import check_omega, check_period, flag


def _add_system_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", required=True, choices=MODELS, help="CoM system")
    p.add_argument("--omega", type=float, required=True, help="natural frequency [1/s]")
    p.add_argument("--tau", type=float, required=True, help="feedback period [s]")
    p.add_argument("--gamma", type=float, help="CoP lag of eq. 3.4 [1/s] (pdxp)")


def _add_source_args(p: argparse.ArgumentParser, allow_u_peak: bool) -> None:
    if allow_u_peak:
        p.add_argument("--u-peak", type=float,
                       help="disturbance bound u^_peak [m] (overrides sources)")
    for name, unit in (("a-peak", "m"), ("n-peak", "m"), ("ndot-peak", "m/s"),
                       ("c-est-peak", "m"), ("cdot-est-peak", "m/s"), ("xi-est-peak", "m"),
                       ("pc-est-peak", "m"), ("delay", "s")):
        p.add_argument(f"--{name}", type=float, default=0.0, help=f"[{unit}]")
    p.add_argument("--json", action="store_true", help="machine-readable output")


SOURCES = ("a_peak", "n_peak", "ndot_peak", "c_est_peak", "cdot_est_peak", "xi_est_peak",
           "pc_est_peak", "delay")


def _model(args: argparse.Namespace) -> CoMModel:
    check_period(args.tau)
    check_omega(args.omega)
    if args.gamma is not None and args.model != "pdxp":
        raise ModelError(f"--gamma: model {args.model} has no CoP lag (eq. 3.4 is pdxp's); "
                         "drop it or use --model pdxp")
    return CoMModel(args.model, args.omega, args.gamma)


def _given_sources(args: argparse.Namespace) -> list[str]:
    return [flag(k) for k in SOURCES if getattr(args, k)]


def _sources(args: argparse.Namespace, model: CoMModel) -> SourceBounds:
    given = {"c": args.c_est_peak, "cdot": args.cdot_est_peak, "xi": args.xi_est_peak,
             "pc": args.pc_est_peak}
    est = {k: v for k, v in given.items() if v}
    return SourceBounds(a_peak=args.a_peak, n_peak=args.n_peak, ndot_peak=args.ndot_peak,
                        est_peak=est, delay=args.delay)


def _bounds_report(model: CoMModel, tau: float, gains: Gains, peak: float) -> dict:
    a, b = model.discretise(tau)
    k_row = gains.row(model.model)
    a_k = closed_loop(a, b, k_row)
    q = np.linalg.eigvals(a_k)
    tb = tube_bounds(model.model, a_k, b, k_row, peak, model.omega)
    verts = vertices(a_k, b, peak)
    return {
        "stable": True,
        "poles": [[float(z.real), float(z.imag)] for z in q],
        "u_peak": peak,
        "k": gains.k,
        "lam": gains.lam,
        "bounds": tb.bounds,
        "ratios": tb.ratios,
        "vertices": np.asarray(verts).tolist(),
    }


def _print_report(rep: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(rep, indent=2))
        return
    print(f"k = {rep['k']:.6g}  lam = {rep['lam']:.6g}  u_peak = {rep['u_peak']:.6g} m")
    print("poles: " + ", ".join(f"{re:+.6f}{im:+.6f}j" for re, im in rep["poles"]))
    print(f"{'variable':<9}{'ratio':>12}{'bound':>14}")
    for key, bound in rep["bounds"].items():
        print(f"{key:<9}{rep['ratios'][key]:>12.6f}{bound:>14.6g}")
    print(f"vertices of Z: {len(rep['vertices'])}")
    print("ratio: bound / u_peak (r_l of eq. 4.21; the cCoP row's includes the 1 of eq. 4.8); "
          "bound in m (cdot in m/s)")


def cmd_bounds(args: argparse.Namespace) -> int:
    model = _model(args)
    if args.k is None:
        raise ModelError("k: required (--k), the proportional gain of eq. 3.34")
    if args.u_peak is not None and _given_sources(args):
        raise ModelError(f"--u-peak: replaces the source bounds, so {_given_sources(args)[0]} "
                         "would be ignored; give --u-peak or the sources, not both")
    gains = Gains(args.k, args.lam)
    a, b = model.discretise(args.tau)
    violated = jury_violations(closed_loop(a, b, gains.row(model.model)))
    if violated:
        print(f"boundwalk: unstable gains: {violated[0]}", file=sys.stderr)
        return 2
    peak = args.u_peak if args.u_peak is not None else u_peak(
        model, gains, args.tau, _sources(args, model))
    _print_report(_bounds_report(model, args.tau, gains, peak), args.json)
    return 0


def cmd_gains(args: argparse.Namespace) -> int:
    from controller.optimal import optimal_gains  # scipy.optimize: only for this command

    model = _model(args)
    if not _given_sources(args):
        raise ModelError("gains: no disturbance source given (every bound is 0, so any stable "
                         f"gain is optimal); give at least one of {', '.join(map(flag, SOURCES))}")
    sources = _sources(args, model)
    best = optimal_gains(model, args.tau, sources)
    rep = _bounds_report(model, args.tau, best.gains, best.u_peak)
    rep["region_vertices"] = np.asarray(best.region.vertices).tolist()
    _print_report(rep, args.json)
    return 0


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("boundwalk")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="boundwalk", description=__doc__.splitlines()[0],
                                     epilog=exits.EPILOG)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("bounds", help="certified tracking-error bounds for given gains",
                       epilog=exits.EPILOG)
    _add_system_args(p)
    p.add_argument("--k", type=float, help="gain k of eq. 3.34")
    p.add_argument("--lam", type=float, default=0.0, help="gain lam of eq. 3.34")
    _add_source_args(p, allow_u_peak=True)
    p.set_defaults(func=cmd_bounds)
    p = sub.add_parser("gains", help="optimal gains minimising the cCoP bound (ch. 5)",
                       epilog=exits.EPILOG)
    _add_system_args(p)
    _add_source_args(p, allow_u_peak=False)
    p.set_defaults(func=cmd_gains)
    _add_run_commands(sub)
    return parser


def _add_run_commands(sub) -> None:
    # imported here so that `boundwalk bounds` does not load MuJoCo and matplotlib
    from scenarios.campaign import add_commands as add_sweep
    from scenarios.commands import add_commands
    from scenarios.compare import add_commands as add_compare
    from scenarios.figures.report import add_commands as add_report
    from scenarios.figures.thesis import add_commands as add_figures
    from scenarios.requirements_cli import add_commands as add_requirements

    add_commands(sub)
    add_figures(sub)
    add_report(sub)
    add_requirements(sub)
    add_sweep(sub)
    add_compare(sub)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (BoundwalkError, OSError) as exc:
        print(f"boundwalk: {_one_line(exc)}", file=sys.stderr)
        return exits.BAD_INPUT
    except (ArithmeticError, np.linalg.LinAlgError) as exc:  # inputs checked, yet a value
        # the checks let through overflowed: say so in one line, as a bad input (not exit 1)
        print(f"boundwalk: numeric failure ({type(exc).__name__}: {_one_line(exc)}); the "
              "inputs are out of the range this computation handles", file=sys.stderr)
        return exits.BAD_INPUT
    except KeyboardInterrupt:  # outside a run's loop (which stops at a tick by itself)
        print("boundwalk: interrupted", file=sys.stderr)
        return exits.INTERRUPTED
    except Exception as exc:  # a bug: its traceback helps, but never exit 1 ("the controller
        # failed", Python's code for an uncaught exception), which CI would read as a verdict
        traceback.print_exc()
        print(f"boundwalk: internal error ({type(exc).__name__}: {_one_line(exc)}); this is a "
              "bug, the traceback above says where", file=sys.stderr)
        return exits.BAD_INPUT


def _one_line(exc: BaseException) -> str:
    """The error as one line: an OSError as 'path: reason' (Python's '[Errno 2] ...' form says
    less), anything else as its message."""
    if isinstance(exc, OSError) and exc.strerror:
        where = exc.filename if exc.filename2 is None else f"{exc.filename} -> {exc.filename2}"
        return f"{where}: {exc.strerror}" if where is not None else exc.strerror
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
