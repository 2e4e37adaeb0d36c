"""Per-tick timing of the whole-body QP controller on TALOS: `python -m bench.bench_wbc`.

Runs the controller in closed loop (standing under CoM feedback, then the single-support
manoeuvre on the left foot) and reports median / p99 of: ProxQP update + solve, state update +
QP build, and the whole controller tick (state, build, solve, torques), in microseconds.
Targets on the reference machine: QP median <= 150 us, whole tick median <= 300 us.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import robots
from tools import wbc_experiments as ex


def _row(name: str, log: ex.RunLog, skip: int) -> str:
    qp, tick = np.asarray(log.qp_us)[skip:], np.asarray(log.tick_us)[skip:]
    build = tick - qp
    cells = [f"{np.median(a):7.1f} {np.quantile(a, 0.99):7.1f}" for a in (qp, build, tick)]
    return f"{name:16s} {len(qp):6d}  " + "   ".join(cells)


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.bench_wbc",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--standing", type=float, default=3.0, help="standing duration, s")
    ap.add_argument("--no-single", action="store_true", help="skip the single-support run")
    args = ap.parse_args()
    robot = robots.load("talos")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"{'run':16s} {'ticks':>6s}  {'qp med':>7s} {'qp p99':>7s}   {'bld med':>7s} "
          f"{'bld p99':>7s}   {'tick med':>7s} {'tick p99':>7s}   (us)")
    log = ex.run_standing(robot, duration=args.standing)
    print(_row("standing", log, 200))
    if not args.no_single:
        log, _ = ex.run_single_support(robot, "left")
        print(_row("single support", log, 200))


if __name__ == "__main__":
    main()
