"""Fit the CoP lag gamma (thesis eq. 3.4) to logged Pd->XP runs, in the certificate's terms.

``tools.identify_gamma`` fits gamma to one commanded step. A certificate needs more: over
a whole run, the realised input seen through the discrete dynamics (3.31) at that gamma,
u = B.(x+ - A x)/|B|^2, must stay near what was asked, u_cmd + a^ - n^ (the WBC budget of
``tools.calibrate`` is the largest such error). This module evaluates that error on logged
runs for a range of gamma, so one sees which gamma the runs support and what budget it costs.
The states (xi, p_c) of a Pd->XP log do not depend on gamma (the DCM and the realised cCoP), so
one log serves every gamma.

    python -m tools.gamma_fit RUN_DIR [RUN_DIR ...] [--gamma-min 20 --gamma-max 5000]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.errors import BoundwalkError
from controller.models import CoMModel
from scenarios import schema
from scenarios.runlog.ticks import read_feedback
from scenarios.spec import AXES


class GammaFitError(BoundwalkError):
    """A log that cannot be used for the fit (not Pd->XP, no feedback ticks)."""


@dataclass(frozen=True)
class LoggedRun:
    """The per-tick arrays of one Pd->XP run: x, x_next (N, 2, 2) per axis (xi, p_c) [m], the
    asked input u_cmd + a^ - n^ (N, 2) [m]; omega 1/s and tau s from its scenario.toml."""

    x: np.ndarray
    x_next: np.ndarray
    asked: np.ndarray
    omega: float
    tau: float


@dataclass(frozen=True)
class GammaFit:
    """Realisation error of the runs per gamma: gammas (G,) 1/s, max_error and p99_error (G,)
    [m]; best: the gamma of the smallest max_error."""

    gammas: np.ndarray
    max_error: np.ndarray
    p99_error: np.ndarray

    @property
    def best(self) -> float:
        return float(self.gammas[int(np.argmin(self.max_error))])


def load_run(run_dir: Path) -> LoggedRun:
    """The arrays of a logged run; GammaFitError if it is not a Pd->XP run with feedback ticks."""
    scenario = schema.load(run_dir / "scenario.toml")
    if scenario.model != "pdxp":
        raise GammaFitError(f"{run_dir}: model is {scenario.model!r}; the fit needs a \"pdxp\" "
                            "log (its state holds the realised cCoP)")
    ticks, _ = read_feedback(run_dir)
    if not ticks:
        raise GammaFitError(f"{run_dir / 'data.mcap'}: no /feedback messages")
    rows = [[t.axes[a] for a in AXES] for t in ticks]
    x = np.array([[r.x for r in row] for row in rows])
    x_next = np.array([[r.x_next for r in row] for row in rows])
    asked = np.array([[r.u_cmd + r.injected.a - r.injected.n for r in row] for row in rows])
    return LoggedRun(x, x_next, asked, float(scenario.omega), scenario.tau)


def realisation_error(run: LoggedRun, gamma: float) -> np.ndarray:
    """|u - (u_cmd + a^ - n^)| (N, 2) [m] with u the least-squares input of (3.31) at gamma."""
    a, b = CoMModel("pdxp", run.omega, float(gamma)).discretise(run.tau)
    step = run.x_next - run.x @ a.T  # (N, 2 axes, 2 states)
    return np.abs(step @ b / (b @ b) - run.asked)


def fit(runs: list[LoggedRun], gammas: np.ndarray) -> GammaFit:
    """The error of every run at each of ``gammas`` [1/s], pooled over runs, ticks and axes."""
    errors = [np.concatenate([realisation_error(r, g).ravel() for r in runs]) for g in gammas]
    return GammaFit(np.asarray(gammas, float), np.array([e.max() for e in errors]),
                    np.array([np.percentile(e, 99) for e in errors]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.gamma_fit",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories (pdxp logs)")
    parser.add_argument("--gamma-min", type=float, default=20.0, help="1/s (default 20)")
    parser.add_argument("--gamma-max", type=float, default=5000.0, help="1/s (default 5000)")
    parser.add_argument("--points", type=int, default=25, help="log-spaced gammas (default 25)")
    args = parser.parse_args(argv)
    if not 0.0 < args.gamma_min < args.gamma_max or args.points < 2:
        print("gamma_fit: need 0 < --gamma-min < --gamma-max and --points >= 2", file=sys.stderr)
        return 2
    try:
        runs = [load_run(r) for r in args.runs]
    except (GammaFitError, FileNotFoundError, schema.ScenarioError) as exc:
        print(f"gamma_fit: {exc}", file=sys.stderr)
        return 2
    result = fit(runs, np.geomspace(args.gamma_min, args.gamma_max, args.points))
    print("gamma [1/s]   max error [mm]   p99 error [mm]")
    for g, mx, p99 in zip(result.gammas, result.max_error, result.p99_error, strict=True):
        print(f"{g:10.1f}   {1e3 * mx:14.3f}   {1e3 * p99:14.3f}")
    i = int(np.argmin(result.max_error))
    print(f"best gamma {result.best:.1f} 1/s: max error {1e3 * result.max_error[i]:.3f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
