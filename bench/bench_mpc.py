"""Robust walking MPC solve time: median / p99 of one cycle (both axes, build + solve) [us].

Closed loop on the exact linear LIP (P->CCdot), walking forward at 0.2 m/s with a bounded random
input disturbance, then an emergency stop. Run: ``.venv/bin/python -m bench.bench_mpc``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from controller.models import CoMModel, Gains
from controller.walking import MPCConfig, RobustWalkingMPC, Tightening, mpc_closed_loop


def run(t_walk: float = 12.0, tau: float = 0.01, u_peak: float = 0.004, seed: int = 0) -> dict:
    omega = 3.35
    model = CoMModel("pcc", omega)
    gains = Gains(k=2.5, lam=1.0 / omega)
    tight = Tightening.numeric(model, tau, gains, u_peak)
    cfg = MPCConfig(v_cmd=(0.2, 0.0), t_start=0.5)
    mpc = RobustWalkingMPC(model, tau, gains, cfg, tight, tight)
    # CPU time beside the wall clock: on a loaded machine one preempted cycle of the 120 sets
    # the wall-clock p99 (measured: 8.8 ms at load 5.7 against 0.5 ms at load 3.4)
    cpu, solve = [], mpc.solve

    def timed(*args):
        c0 = time.thread_time_ns()
        plan = solve(*args)
        cpu.append((time.thread_time_ns() - c0) / 1e3)
        return plan

    mpc.solve = timed
    times = [tick.plan.solve_us
             for tick in mpc_closed_loop(mpc, t_walk, u_peak, seed, stop_at=t_walk - 3.0)
             if tick.plan is not None]
    ts = np.array(times[1:])  # the first cycle includes the QP set-up
    return {
        "cycles": len(ts),
        "n_variables_per_axis": mpc.nz,
        "n_constraints_per_axis": mpc.n_in,
        "first_us": round(times[0], 1),
        "median_us": round(float(np.median(ts)), 1),
        "p99_us": round(float(np.percentile(ts, 99)), 1),
        "max_us": round(float(ts.max()), 1),
        "cpu_median_us": round(float(np.median(cpu[1:])), 1),
        "cpu_p99_us": round(float(np.percentile(cpu[1:], 99)), 1),
        "infeasible": mpc.n_infeasible,
        # axis solves answered exactly by controller.walking.dual, and those left to ProxQP
        "exact_solves": mpc.n_exact,
        "proxqp_fallbacks": mpc.n_fallbacks,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--tau", type=float, default=0.01)
    args = ap.parse_args()
    print(json.dumps(run(args.seconds, args.tau), indent=1))


if __name__ == "__main__":
    main()
