"""Closed-loop MuJoCo runs of the WBC under CoM feedback, and the instantaneous budget they measure.

The feedback (every `period` s, zero-order hold, eq. 3.21) is the P->CCdot law
    p_c_cmd = p_c_ref + k (c~ + lam cdot~),  c~ = c - c_ref, cdot~ = cdot - cdot_ref (xy),
from MuJoCo's true CoM. At every 1 ms step the WBC realises p_c_cmd and the testbed measures the
realised cCoP from the step's contact forces (wbc.measure).

    python -m tools.wbc_experiments talos   # about 25 s

measures the instantaneous realisation budget (standing, standing under a jumping command, and
the single-support manoeuvre on each foot: the keys of `measure_budget`) and writes those keys
into wbc/budgets/talos.json; the file's other keys (the zoh_equivalent and zoh_conditions tables
of `python -m tools.calibrate`) are kept (wbc.update_budget).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np

import robots
from wbc import measure
from wbc.budget import update_budget
from wbc.controller import WholeBodyController
from wbc.swing import SwingSample, _quintic, swing_trajectory
from wbc.types import SIDES, SwingTarget, WBCCommand, WBCConfig


@dataclass(frozen=True)
class PlanSample:
    """Reference at one time: c_ref, cd_ref, p_c_ref (2,) m, m/s, m; stance; swing targets;
    fz_max (side -> N, see WBCCommand)."""

    c_ref: np.ndarray
    cd_ref: np.ndarray
    p_c_ref: np.ndarray
    stance: tuple[str, ...] = SIDES
    swing: dict = field(default_factory=dict)
    fz_max: dict = field(default_factory=dict)


@dataclass
class RunLog:
    """Per-step log (N steps): t (N,) s, p_c_cmd / p_c_real (N, 2) m, com (N, 3) m, stance,
    status, qp_us / tick_us (N,), base_z (N,) m, soles_only (N,) bool, qp forces per step
    (side -> (4, 3) N), tau (N, nu) N m, tau_excess (N,) N m, failures."""

    t: list = field(default_factory=list)
    p_c_cmd: list = field(default_factory=list)
    p_c_real: list = field(default_factory=list)
    com: list = field(default_factory=list)
    stance: list = field(default_factory=list)
    status: list = field(default_factory=list)
    qp_us: list = field(default_factory=list)
    tick_us: list = field(default_factory=list)
    base_z: list = field(default_factory=list)
    soles_only: list = field(default_factory=list)
    forces: list = field(default_factory=list)
    tau: list = field(default_factory=list)
    tau_excess: list = field(default_factory=list)
    failures: int = 0

    def error(self) -> np.ndarray:
        """Realisation error |p_c_real - p_c_cmd| (N,) m (Euclidean, xy)."""
        return np.linalg.norm(np.asarray(self.p_c_real) - np.asarray(self.p_c_cmd), axis=1)

    def after(self, t0: float) -> np.ndarray:
        """Mask (N,) of the steps at t >= t0."""
        return np.asarray(self.t) >= t0 - 1e-9

    def error_stats(self, mask: np.ndarray | None = None) -> dict:
        """{"max", "p99", "p50"} m of error() over the steps in `mask` (default all)."""
        e = self.error() if mask is None else self.error()[mask]
        return {"max": float(e.max()), "p99": float(np.quantile(e, 0.99)),
                "p50": float(np.quantile(e, 0.5))}


def feedback(c: np.ndarray, cd: np.ndarray, ref: PlanSample, k: float, lam: float) -> np.ndarray:
    """P->CCdot feedback p_c_ref + k ((c - c_ref) + lam (cd - cd_ref)) (2,) m, xy only."""
    return ref.p_c_ref + k * ((c[:2] - ref.c_ref) + lam * (cd[:2] - ref.cd_ref))


def simulate(robot, plan: Callable[[float], PlanSample], duration: float, period: float = 0.01,
             k: float = 2.0, lam: float | None = None, config: WBCConfig | None = None,
             offset: Callable[[float], np.ndarray] | None = None) -> RunLog:
    """Run the WBC under CoM feedback for `duration` s from robot's current state; log each step.

    offset(t) (2,) m is added to the command (a commanded cCoP step, e.g.).
    """
    m, d = robot.mj_model, robot.mj_data
    ctrl = WholeBodyController(robot, config)
    lam = 1.0 / robot.omega if lam is None else lam
    steps, every = round(duration / m.opt.timestep), round(period / m.opt.timestep)
    log = RunLog()
    c, cd = measure.true_com(robot)
    p_cmd = np.zeros(2)
    for i in range(steps):
        t = i * m.opt.timestep
        ref = plan(t)
        if i % every == 0:
            p_cmd = feedback(c, cd, ref, k, lam)
        cmd_now = p_cmd + (offset(t) if offset is not None else 0.0)
        out = ctrl.step(WBCCommand(p_c_cmd=cmd_now, stance=ref.stance, swing=ref.swing,
                                   fz_max=ref.fz_max))
        d.ctrl[:] = out.tau
        mujoco.mj_step(m, d)
        _record(log, robot, t, cmd_now, c, ref, out)
        c, cd = measure.true_com(robot)
    log.failures = ctrl.failures
    return log


def _record(log: RunLog, robot, t, cmd_now, c, ref, out) -> None:
    log.t.append(t)
    log.p_c_cmd.append(cmd_now.copy())
    log.p_c_real.append(measure.realised_ccop(robot, c))
    log.com.append(c.copy())
    log.stance.append(ref.stance)
    log.status.append(out.status)
    log.qp_us.append(out.qp_solve_us)
    log.tick_us.append(out.tick_us)
    log.base_z.append(float(robot.mj_data.qpos[2]))
    log.soles_only.append(measure.soles_only(robot))
    log.forces.append(out.forces)
    log.tau.append(out.tau.copy())
    log.tau_excess.append(out.tau_excess)


# ---------------------------------------------------------------------- plans
def standing_plan(robot) -> Callable[[float], PlanSample]:
    """Constant reference at the current CoM (xy), zero velocity, p_c_ref = c_ref."""
    c0, _ = measure.true_com(robot)
    ref = PlanSample(c0[:2].copy(), np.zeros(2), c0[:2].copy())
    return lambda t: ref


def sole_centre(robot, side: str) -> np.ndarray:
    """World position (3,) m of the sole rectangle centre of `side` (MuJoCo site + centre)."""
    d = robot.mj_data
    mujoco.mj_kinematics(robot.mj_model, d)
    sid = robot.mj_sole_sites[side]
    cx, cy = robot.sole_rectangles[side].centre
    return d.site_xpos[sid] + d.site_xmat[sid].reshape(3, 3) @ np.array([cx, cy, 0.0])


def _shift(a: np.ndarray, b: np.ndarray, t: float, T: float, omega: float) -> PlanSample:
    """Quintic CoM shift a -> b (2,) over T s at time t; p_c_ref = c - c''/omega^2."""
    tau = min(max(t / T, 0.0), 1.0)
    s, ds, dds = _quintic(tau)
    c, cd, cdd = a + s * (b - a), ds * (b - a) / T, dds * (b - a) / T**2
    return PlanSample(c, cd, c - cdd / omega**2)


@dataclass(frozen=True)
class SingleSupportTimes:
    """Timeline, s: settle, shift (CoM onto the stance foot), lift, hold, lower (to `hover`
    above the floor), touch (slow descent through the floor contact), shift back, rest;
    transfer: load ramp duration at lift-off and after touchdown."""

    settle: float = 0.5
    shift: float = 1.0
    lift: float = 0.5
    hold: float = 2.0
    lower: float = 0.5
    touch: float = 0.5
    rest: float = 0.5
    transfer: float = 0.2

    def marks(self) -> np.ndarray:
        """Start times of each phase and the end (9,)."""
        return np.cumsum([0, self.settle, self.shift, self.lift, self.hold, self.lower,
                          self.touch, self.shift, self.rest])


def single_support_plan(robot, stance: str, times: SingleSupportTimes | None = None,
                        apex: float = 0.05, unload: float = 8.0, hover: float = 0.001,
                        sink: float = 0.0005) -> tuple[Callable[[float], PlanSample], float]:
    """Plan: shift the CoM over `stance`'s sole, lift the other `apex` m, hold, lower, shift back.

    The swing sole's normal force bound ramps down to `unload` N over the last `transfer` s of
    the first shift, and back up over the first `transfer` s after touchdown. Lowering ends
    `hover` m above the lift-off height; the touch phase then descends at constant speed to
    `sink` m below it (about 3 mm/s), so the sole meets the soft floor slowly, before the switch.
    Returns (plan, duration s).
    """
    T = times or SingleSupportTimes()
    mk = T.marks()
    swing = next(s for s in SIDES if s != stance)
    c0, _ = measure.true_com(robot)
    mid, foot = c0[:2].copy(), sole_centre(robot, stance)[:2]
    sw0 = measure_sole_pose(robot, swing)
    ez = np.array([0.0, 0.0, 1.0])
    up, above = sw0 + apex * ez, sw0 + hover * ez
    full, low = 1.5 * robot.mass * 9.81, unload
    om = robot.omega

    def load(t: float, t0: float, down: bool) -> dict:
        s = _quintic(min(max((t - t0) / T.transfer, 0.0), 1.0))[0]
        return {swing: full + (low - full) * (s if down else 1.0 - s)}

    def swing_sample(t: float):
        if t < mk[3]:
            return swing_trajectory(sw0, up, t - mk[2], T.lift, apex=0.0)
        if t < mk[4]:
            return swing_trajectory(up, up, 0.0, 1.0, apex=0.0)
        if t < mk[5]:
            return swing_trajectory(up, above, t - mk[4], T.lower, apex=0.0)
        rate = (hover + sink) / T.touch
        return SwingSample(above - rate * (t - mk[5]) * ez, -rate * ez, np.zeros(3))

    def plan(t: float) -> PlanSample:
        if t < mk[2]:
            ref = _shift(mid, foot, t - mk[1], T.shift, om)
            return replace(ref, fz_max=load(t, mk[2] - T.transfer, True))
        if t >= mk[6]:
            ref = _shift(foot, mid, t - mk[6], T.shift, om)
            return replace(ref, fz_max=load(t, mk[6], False))
        base = _shift(mid, foot, T.shift, T.shift, om)
        smp = swing_sample(t)
        tgt = SwingTarget(smp.position, smp.velocity, smp.acceleration)
        return PlanSample(base.c_ref, base.cd_ref, base.p_c_ref, (stance,), {swing: tgt})

    return plan, float(mk[-1])


def measure_sole_pose(robot, side: str) -> np.ndarray:
    """World position (3,) m of the sole frame origin of `side` (Pinocchio, current state)."""
    import pinocchio as pin

    q, _ = robot.state_pin()
    d = robot.pin_model.createData()
    pin.framesForwardKinematics(robot.pin_model, d, q)
    return d.oMf[robot.sole_frame_ids[side]].translation.copy()


# ---------------------------------------------------------------------- budget
SETTLE = 0.5  # s: after robot.reset() the soles are not yet pressed into the soft floor


def run_standing(robot, duration: float = 10.0, settle: float = SETTLE, **kw) -> RunLog:
    """Standing under CoM feedback (tau 10 ms, k 2, lam 1/omega) from the standing posture,
    for settle + duration s (use `log.after(settle)` to leave the initial contact transient)."""
    robot.reset()
    return simulate(robot, standing_plan(robot), settle + duration, **kw)


def run_standing_disturbed(robot, amplitude: float = 0.02, duration: float = 5.0,
                           period: float = 0.01, seed: int = 0, **kw) -> RunLog:
    """Standing while the command jumps by +-`amplitude` m (random sign per axis) every period:
    the harshest command a standing scenario hands the WBC (e.g. a worst-case actuation error)."""
    robot.reset()
    rng = np.random.default_rng(seed)
    n = round((SETTLE + duration) / period) + 1
    jumps = amplitude * rng.choice([-1.0, 1.0], size=(n, 2))

    def offset(t: float) -> np.ndarray:
        return jumps[int(t / period)] if t >= SETTLE else np.zeros(2)

    return simulate(robot, standing_plan(robot), SETTLE + duration, period=period,
                    offset=offset, **kw)


def run_step(robot, amplitude: float = 0.03, t_step: float = 0.5, hold: float = 0.1,
             duration: float = 0.8, **kw) -> RunLog:
    """Standing, then the command jumps `amplitude` m forward (x) at t_step for `hold` s."""
    robot.reset()

    def offset(t: float) -> np.ndarray:
        return np.array([amplitude if t_step <= t < t_step + hold else 0.0, 0.0])

    return simulate(robot, standing_plan(robot), duration, offset=offset, **kw)


def run_single_support(robot, stance: str, **kw) -> tuple[RunLog, np.ndarray]:
    """Single-support manoeuvre on `stance`; returns (log, phase marks (9,) s)."""
    robot.reset()
    plan, duration = single_support_plan(robot, stance)
    return simulate(robot, plan, duration, **kw), SingleSupportTimes().marks()


def single_mask(log: RunLog) -> np.ndarray:
    """Steps in single support (N,) bool."""
    return np.array([len(s) == 1 for s in log.stance])


def measure_budget(robot_name: str = "talos") -> dict:
    """Measure the instantaneous realisation budget (standing 10 s, the same under a jumping
    command, single support on each foot); returns the budget file's entries it owns.

    Keys: robot, units; double_support / single_support / standing -> {"max", "p99", "p50",
    "steps"} m; conditions, standing_conditions (what was run).
    """
    robot = robots.load(robot_name)
    robot_name = robot.name  # an example-robot-data alias measures the canonical robot
    stand = run_standing(robot)
    shaken = run_standing_disturbed(robot)
    ds = [stand.error()[stand.after(SETTLE)]]
    standing = np.concatenate([ds[0], shaken.error()[shaken.after(SETTLE)]])
    ss = []
    for side in SIDES:
        log, _ = run_single_support(robot, side)
        mask = single_mask(log)
        ss.append(log.error()[mask])
        ds.append(log.error()[~mask & log.after(SETTLE)])
    out = {"robot": robot_name, "units": "m",
           "double_support": _stats(np.concatenate(ds)),
           "single_support": _stats(np.concatenate(ss)),
           "conditions": "stiff ground, CoM feedback tau=0.01 s k=2 lam=1/omega, no disturbance; "
                         "standing 10 s + the single-support manoeuvre on each foot (1 s "
                         "shifts, 5 cm lift, 2 s hold); the first 0.5 s after reset excluded; "
                         "double_support includes the load transfers and touchdowns",
           "standing": _stats(standing),
           "standing_conditions": "10 s quiet standing plus 5 s with the command jumping by "
                                  "+-2 cm (random sign per axis) every 10 ms"}
    return out


def write_budget(robot_name: str, measured: dict) -> Path:
    """Write `measured` (measure_budget's entries) into robot_name's budget file, keeping its
    other keys (the zoh tables of tools.calibrate); returns the file's path."""
    return update_budget(robot_name, measured)


def _stats(e: np.ndarray) -> dict:
    return {"max": float(e.max()), "p99": float(np.quantile(e, 0.99)),
            "p50": float(np.quantile(e, 0.5)), "steps": int(e.size)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tools.wbc_experiments",
        description="Measure the WBC's instantaneous cCoP realisation budget of a robot in "
                    "MuJoCo (about 25 s) and write its keys into wbc/budgets/<robot>.json; "
                    "the zoh tables of python -m tools.calibrate are kept.")
    parser.add_argument("robot", nargs="?", default="talos", choices=robots.available(),
                        help="robot to measure (default talos)")
    parser.add_argument("--dry-run", action="store_true",
                        help="measure and print the budget, write nothing")
    args = parser.parse_args(argv)
    measured = measure_budget(args.robot)
    print(json.dumps(measured, indent=2))
    if not args.dry_run:
        print(f"updated {write_budget(measured['robot'], measured)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
