"""Cost of one mj_step with the robot standing, with and without mesh collisions.

Run: .venv/bin/python -m bench.bench_robots [--steps N] [--robot talos]  (prints us per step,
median over N steps)
Each step starts from the same standing state (restored before, not timed), held by joint PD.
Variants: soles only (the default model); URDF collision meshes vs floor; all mesh collisions
(meshes also against each other: the URDF meshes overlap at the posture, so only the cost is
meaningful there).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import robots
from robots.standing import pd_gains, pd_torque

N = 2000


def step_cost_us(robot: robots.Robot, n: int = N) -> tuple[float, int]:
    """Median wall time (us) of one mj_step at the standing state, and the contact count."""
    m, d = robot.mj_model, robot.mj_data
    kp, kd = pd_gains(robot)
    robot.reset()
    for _ in range(200):  # settle onto the floor
        d.ctrl[:] = pd_torque(robot, kp, kd)
        mujoco.mj_step(m, d)
    qpos, qvel, ctrl = d.qpos.copy(), d.qvel.copy(), pd_torque(robot, kp, kd)
    times = np.empty(n)
    for i in range(n):
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, ctrl
        t0 = time.perf_counter()
        mujoco.mj_step(m, d)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6), int(d.ncon)


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.bench_robots",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=N, help=f"timed steps per variant (default {N})")
    ap.add_argument("--robot", action="append", choices=("talos", "g1"),
                    help="robot to time (repeatable; default talos and g1)")
    args = ap.parse_args()
    head = ("robot", "ground", "collisions", "us/step", "ncon", "ngeom")
    print("{:6s} {:9s} {:10s} {:>8s} {:>5s} {:>5s}".format(*head))
    for name in args.robot or ("talos", "g1"):
        for ground, mesh in (("stiff", "none"), ("compliant", "none"), ("stiff", "floor"),
                             ("stiff", "all")):
            r = robots.load(name, ground, mesh_collisions=mesh)
            us, ncon = step_cost_us(r, args.steps)
            print(f"{name:6s} {ground:9s} {mesh:10s} {us:8.1f} {ncon:5d} {r.mj_model.ngeom:5d}")


if __name__ == "__main__":
    main()
