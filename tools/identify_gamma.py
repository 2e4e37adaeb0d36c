"""Identification of a ground's cCoP lag gamma (thesis eq. 3.4, p' = gamma (p_d - p)) with the WBC.

Experiment: the robot stands under the WBC and CoM feedback (tools.wbc_experiments.run_step); at
`t_step` the commanded cCoP jumps by `amplitude` m forward for `hold` s. The realised cCoP (from
the true CoM acceleration, wbc.measure) is fitted, over `window` s from just before the jump, as
the exact zero-order-hold response of the first-order lag to the logged command. On the stiff
ground the WBC realises the command within the 1 ms step (gamma at the fit's upper end); on the
compliant ground (robots.config: sprung pads) the response is a lag whose rate this measures.

    python -m tools.identify_gamma [--robot talos] [--ground compliant]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

import robots
from robots.config import GROUNDS
from tools.wbc_experiments import run_step

GAMMA_MAX = 5000.0  # 1/s, upper end of the fit (5 time constants in one 1 ms step)


@dataclass(frozen=True)
class LagFit:
    """gamma 1/s; rel_rms: fit residual rms / step amplitude; the fitted signals (n,) m, time s."""

    gamma: float
    rel_rms: float
    t: np.ndarray
    p_cmd: np.ndarray
    p_real: np.ndarray
    p_fit: np.ndarray


def lag_response(p_cmd: np.ndarray, p0: float, gamma: float, h: float) -> np.ndarray:
    """p (n,) of p' = gamma (p_cmd - p), p_cmd[k] held over step k of h s (exact), where p[k] is
    the value at the END of step k (p0 before step 0): p[k] = a p[k-1] + (1 - a) p_cmd[k].

    That is how the realised cCoP is logged (wbc.measure: from the contact forces of step k,
    which the command of step k produced), and how the feedback reads it (the last step's value
    at each feedback tick, scenarios.sim.plant).
    """
    a = np.exp(-gamma * h)
    p = np.empty_like(p_cmd)
    prev = p0
    for k in range(len(p_cmd)):
        prev = p[k] = a * prev + (1.0 - a) * p_cmd[k]
    return p


def fit_lag(t: np.ndarray, p_cmd: np.ndarray, p_real: np.ndarray, amplitude: float) -> LagFit:
    """Least-squares gamma of the lag from p_cmd to p_real (n,) sampled at t (n,) s."""
    h = float(t[1] - t[0])

    def cost(log_gamma: float) -> float:
        fit = lag_response(p_cmd[1:], p_real[0], np.exp(log_gamma), h)
        return float(np.sum((fit - p_real[1:])**2))

    res = minimize_scalar(cost, bounds=(0.0, np.log(GAMMA_MAX)), method="bounded")
    gamma = float(np.exp(res.x))
    fit = np.concatenate([p_real[:1], lag_response(p_cmd[1:], p_real[0], gamma, h)])
    rel = float(np.sqrt(np.mean((fit - p_real)**2)) / abs(amplitude))
    return LagFit(gamma, rel, t, p_cmd, p_real, fit)


def identify_gamma(robot, amplitude: float = 0.02, t_step: float = 0.8, hold: float = 0.15,
                   window: float = 0.25) -> LagFit:
    """Measure gamma of `robot`'s ground (see module doc); x axis, the robot's current ground."""
    log = run_step(robot, amplitude=amplitude, t_step=t_step, hold=hold,
                   duration=t_step + hold + 0.2)
    t = np.asarray(log.t)
    i0 = int(np.searchsorted(t, t_step - 1e-9))
    w = slice(i0 - 5, i0 + round(window / (t[1] - t[0])))
    return fit_lag(t[w], np.asarray(log.p_c_cmd)[w, 0], np.asarray(log.p_c_real)[w, 0],
                   amplitude)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tools.identify_gamma",
        description="Measure a ground's cCoP lag gamma (eq. 3.4) with the WBC in MuJoCo: a "
                    "commanded cCoP step while standing, fitted as a first-order lag (a few "
                    "seconds). Prints the fitted gamma beside the one robots.config declares.")
    parser.add_argument("--robot", default="talos", choices=robots.available(),
                        help="robot (default talos)")
    parser.add_argument("--ground", default="compliant", choices=list(GROUNDS),
                        help="ground (default compliant; stiff shows no lag, gamma near "
                             f"{GAMMA_MAX:g})")
    parser.add_argument("--amplitude", type=float, default=0.02, metavar="M",
                        help="cCoP step, m (default 0.02)")
    args = parser.parse_args(argv)
    robot = robots.load(args.robot, args.ground)
    fit = identify_gamma(robot, amplitude=args.amplitude)
    declared = "none" if robot.ground_gamma is None else f"{robot.ground_gamma:.1f} 1/s"
    print(f"{robot.name} on {args.ground}: gamma {fit.gamma:.1f} 1/s (fit residual "
          f"{fit.rel_rms:.3f} of the step; declared {declared})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
