"""Per-tick timing of the whole-body QP controller on TALOS: `python -m bench.bench_wbc`.

Closed loop under CoM feedback (standing, then the single-support manoeuvre on the left foot):
median / p99 of the whole controller tick (state update, references, QP build, solve, torques,
output), wall clock and CPU time, in microseconds, with the fraction of ticks the fast path
(wbc.kkt) solved. Beside it, at the very same states, the floor: what any whole-body controller
on Pinocchio must pay each tick (computeAllTerms, frame placements, both sole Jacobians); the
ratio tick / floor is the figure of merit that does not depend on the machine's speed. The
floor's own p99 is the machine's tail at that work (interrupts, the host's other tenants: on the
shared 2-core development VM it is 4x the floor's median, as the tick's is), and p99_ratio the
tick's tail against it.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import mujoco
import numpy as np
import pinocchio as pin

import robots
from scenarios.sim.housekeeping import collect, collection_between_ticks
from tools import wbc_experiments as ex
from wbc import WBCCommand, WholeBodyController
from wbc.types import SIDES

SKIP = 200  # first ticks left out: the soles are still pressing into the floor


def floor_us(ctrl: WholeBodyController) -> float:
    """Wall time [us] of the Pinocchio floor at the controller's current state."""
    st = ctrl.st
    m, d = st.model, st.data
    t0 = time.perf_counter_ns()
    pin.computeAllTerms(m, d, st.q, st.v)
    pin.updateFramePlacements(m, d)
    for s in SIDES:
        pin.getFrameJacobian(m, d, st.fids[s], pin.LOCAL_WORLD_ALIGNED)
    return (time.perf_counter_ns() - t0) / 1e3


def timed_run(robot, plan, duration: float, period: float = 0.01) -> dict:
    """ex.simulate's loop (P->CCdot feedback, k 2, lam 1/omega), timing each tick and its floor."""
    m = robot.mj_model
    ctrl = WholeBodyController(robot)
    steps, every = round(duration / m.opt.timestep), round(period / m.opt.timestep)
    wall, cpu, floor = np.zeros(steps), np.zeros(steps), np.zeros(steps)
    with collection_between_ticks():  # as the scenarios' loop: no collection inside a tick
        _ticks(robot, ctrl, plan, steps, every, wall, cpu, floor)
    counts = ctrl.counts()
    wall, cpu, floor = wall[SKIP:], cpu[SKIP:], floor[SKIP:]
    return {"ticks": len(wall), "median_us": float(np.median(wall)),
            "p99_us": float(np.percentile(wall, 99)), "cpu_median_us": float(np.median(cpu)),
            "cpu_p99_us": float(np.percentile(cpu, 99)), "floor_us": float(np.median(floor)),
            "floor_p99_us": float(np.percentile(floor, 99)),
            "ratio": float(np.median(wall) / np.median(floor)),
            "p99_ratio": float(np.percentile(wall, 99) / np.percentile(floor, 99)),
            "fast_path_rate": counts["fast_path"] / max(counts["ticks"], 1), "counts": counts}


def _ticks(robot, ctrl, plan, steps, every, wall, cpu, floor) -> None:
    m, d = robot.mj_model, robot.mj_data
    c, cd = ex.measure.true_com(robot)
    p_cmd = np.zeros(2)
    for i in range(steps):
        ref = plan(i * m.opt.timestep)
        if i % every == 0:
            collect()
            p_cmd = ex.feedback(c, cd, ref, 2.0, 1.0 / robot.omega)
        cmd = WBCCommand(p_c_cmd=p_cmd, stance=ref.stance, swing=ref.swing, fz_max=ref.fz_max)
        t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        out = ctrl.step(cmd)
        wall[i], cpu[i] = (time.perf_counter_ns() - t0) / 1e3, (time.thread_time_ns() - c0) / 1e3
        floor[i] = floor_us(ctrl)  # after the tick: its own state, Pinocchio's data rewritten
        d.ctrl[:] = out.tau
        mujoco.mj_step(m, d)
        c, cd = ex.measure.true_com(robot)


def run(standing: float = 3.0, single: bool = True) -> dict:
    """The figures of both runs: {"standing": {...}, "single_support": {...}}."""
    robot = robots.load("talos")
    robot.reset()
    out = {"standing": timed_run(robot, ex.standing_plan(robot), ex.SETTLE + standing)}
    if single:
        robot.reset()
        plan, duration = ex.single_support_plan(robot, "left")
        out["single_support"] = timed_run(robot, plan, duration)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.bench_wbc",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--standing", type=float, default=3.0, help="standing duration, s")
    ap.add_argument("--no-single", action="store_true", help="skip the single-support run")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(json.dumps(run(args.standing, not args.no_single), indent=1))


if __name__ == "__main__":
    main()
