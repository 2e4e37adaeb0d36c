"""The MuJoCo humanoid as a scenario's plant: truth at 1 ms, feedback every tau, WBC every step.

Per feedback tick i (every tau): the true CoM state from MuJoCo, delayed and corrupted by the
injected estimation error, goes through the Smith-predicted feedback (3.33, 3.44); the cCoP command
plus the actuation error a^ is handed to the WBC, held for the period (3.21); the model error n^ is
an unmodelled horizontal force m omega^2 n^ on the trunk (3.17). Every 1 ms the WBC makes the whole
body realise the command. Logged per tick: true state, reference, the realised input seen by the
discrete dynamics (u = B.(x+ - A x)/|B|^2, so the certificate's back-computation is exact), the
realised cCoP c - c''/omega^2 from the true CoM acceleration, and every injected value.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

import robots
from controller.feedback import SmithFeedback
from controller.models import dcm
from robots.urdf import urdf_text
from scenarios.progress import Progress
from scenarios.runlog.frames import DESCRIPTION_TOPIC, FrameTree, viewer_urdf
from scenarios.runlog.mcap import McapLog
from scenarios.runlog.summary import true_cop_summary, write_summary
from scenarios.runlog.ticks import FEEDBACK_TOPIC, AxisTick, FeedbackTick, Injection
from scenarios.sim.gaits import StandingGait, WalkingGait, sole_centre, support_box
from scenarios.sim.housekeeping import collect, collection_between_ticks
from scenarios.sim.records import StepStats, WbcLog
from scenarios.spec import AXES
from wbc import WBCCommand, WholeBodyController
from wbc.measure import FloorForces, soles_only, true_com

FALL_HEIGHT_RATIO = 0.7  # base below 70 % of its standing height: fallen
SETTLE_S = 0.5  # s: after a reset the soles are not yet pressed into the floor
FALL_CHECK_EVERY = 10  # ms between fall checks (base height, contacts other than the soles)


def axis_states(model_name: str, omega: float, c, cdot, pc) -> np.ndarray:
    """State of both axes in the model's coordinates (3.28, 3.30, 3.32), shape (2, n)."""
    c, cdot, pc = np.asarray(c[:2]), np.asarray(cdot[:2]), np.asarray(pc[:2])
    if model_name == "pcc":
        return np.column_stack([c, cdot])
    xi = dcm(c, cdot, omega)
    if model_name == "px":
        return xi[:, None]
    return np.column_stack([xi, pc])


@dataclass
class AxisLog:
    """Per feedback tick of one axis (lists, converted at the end)."""

    x: list = field(default_factory=list)
    x_ref: list = field(default_factory=list)
    x_ref_next: list = field(default_factory=list)
    u_cmd: list = field(default_factory=list)
    u: list = field(default_factory=list)
    u_ref: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The closed ticks (N of them): x, x_ref (N + 1, n); x_ref_next (N, n); u* (N,)."""
        n = len(self.u)
        return {
            "x": np.array(self.x[: n + 1]),
            # after the last closed tick the reference is where (3.38) takes it
            "x_ref": np.array(self.x_ref[:n] + self.x_ref_next[n - 1:n]),
            "x_ref_next": np.array(self.x_ref_next[:n]),
            "u": np.array(self.u),
            "u_cmd": np.array(self.u_cmd[:n]),
            "u_ref": np.array(self.u_ref[:n]),
        }


class MujocoRun:
    """One MuJoCo run: robot, WBC, feedback per axis, gait; :func:`run_mujoco` drives it."""

    def __init__(self, ctx, mcap: McapLog, progress: Progress):
        sc = ctx.scenario
        self.ctx, self.mcap, self.progress = ctx, mcap, progress
        self.robot = robots.load(sc.robot, ground=sc.ground)
        self.robot.reset()
        self.wbc = WholeBodyController(self.robot)
        self.h = float(self.robot.mj_model.opt.timestep)
        self.tau_ticks = round(sc.tau / self.h)
        self.delay_ticks = round(ctx.sources.delay / self.h)
        self.model = ctx.model
        self.a_mat, self.b_vec = self.model.discretise(sc.tau)
        self.feedback = [SmithFeedback(self.model, ctx.cert.gains, sc.tau, ctx.sources.delay)
                         for _ in AXES]
        self.force_per_m = self.robot.mass * self.model.omega**2  # N per metre of n^ (3.17)
        self.base_body = self._base_body()
        self._settle()
        self.base_z0 = float(self.robot.mj_data.xpos[self.base_body][2])
        c, _ = true_com(self.robot)
        self.pc_last = c[:2].copy()
        self.c_start = c[:2].copy()
        for fb, pc in zip(self.feedback, self.pc_last, strict=True):
            fb.reset(float(pc))  # the settle held the cCoP there: the inputs before t = 0
        # a slow force loop (eq. 3.4): the WBC is handed p_c filtered at rate force_lag [1/s],
        # integrated exactly over each 1 ms step with the command held
        lag = sc.force_lag
        self.force_alpha = 1.0 - np.exp(-lag * self.h) if lag is not None else 0.0
        self.p_force = c[:2].copy()
        state = self.states()
        # true states sensed delay_ticks before each feedback tick, by the tick's step index
        self.sensed = {k: state for k in range(0, self.delay_ticks + 1, self.tau_ticks)}
        self.gait = self._gait(state)
        self.urdf = urdf_text(self.robot.config)
        m = self.robot.mj_model
        self.frames = FrameTree(self.urdf, {m.body(b).name: b for b in range(m.nbody)})
        self.logs = [AxisLog() for _ in AXES]
        self.stop = None  # a StopRequest, polled at each feedback tick
        # the floor's forces of the last forward pass (the settle's last step, here), measured
        # once per step for the gait's touch-downs, the realised cCoP and the true CoP
        self.floor = FloorForces(self.robot)
        self.floor.update()

    def _gait(self, state):
        walk = self.ctx.scenario.walk
        if walk.enabled:
            return WalkingGait(self.ctx.cert, self.ctx.sources, self.robot, walk)
        return StandingGait(self.ctx.cert, state)

    def _base_body(self) -> int:
        """The body of the free joint (the trunk the model-error force pushes)."""
        m = self.robot.mj_model
        free = int(np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_FREE)[0])
        return int(m.jnt_bodyid[free])

    def states(self, recompute: bool = True) -> np.ndarray:
        """Both axes' state (2, n); ``recompute=False`` reads the CoM the last forward pass left
        (right after mj_step: the state the step started from, at no kinematics cost)."""
        c, cdot = true_com(self.robot, recompute)
        return axis_states(self.model.model, self.model.omega, c, cdot, self.pc_last)

    def state_into(self, out: np.ndarray) -> None:
        """out (2, n) <- states(recompute=False), without its arrays for pcc (every step)."""
        m, d = self.robot.mj_model, self.robot.mj_data
        if self.model.model != "pcc":
            out[:] = self.states(recompute=False)
            return
        mujoco.mj_subtreeVel(m, d)
        b = self.base_body
        out[:, 0] = d.subtree_com[b, :2]
        out[:, 1] = d.subtree_linvel[b, :2]

    def _settle(self) -> None:
        """Let the soles press into the floor after the reset (not logged): SETTLE_S of standing
        under a plain DCM feedback toward the initial CoM."""
        c0, _ = true_com(self.robot)
        for _ in range(round(SETTLE_S / self.h)):
            c, cdot = true_com(self.robot)
            p = c0[:2] + 2.0 * (c[:2] - c0[:2] + cdot[:2] / self.model.omega)
            self.robot.mj_data.ctrl[:] = self.wbc.step(WBCCommand(p_c_cmd=p)).tau
            mujoco.mj_step(self.robot.mj_model, self.robot.mj_data)
        self.wbc.reset_counts()

    def fell(self) -> bool:
        z = float(self.robot.mj_data.xpos[self.base_body][2])
        return z < FALL_HEIGHT_RATIO * self.base_z0 or not soles_only(self.robot)


def _summary(stats: StepStats, sim: MujocoRun, error: str) -> dict:
    wall = time.perf_counter() - stats.wall
    cop = stats.column("cop_err")
    c, _ = true_com(sim.robot)
    gait = sim.gait
    walking = isinstance(gait, WalkingGait)
    return {
        "at_rest": _at_rest(sim),
        "fell": stats.fell,
        "error": error,
        "steps": max(0, gait.lifts - (1 if gait.lift_off else 0)) if walking else 0,
        "distance_m": float(np.linalg.norm(c[:2] - sim.c_start)),
        "cop_realisation": {"max_m": float(cop.max()), "p99_m": float(np.percentile(cop, 99))},
        "true_cop": true_cop_summary(stats.column("cop_margin"), stats.column("cop_gap"),
                                     sim.ctx.scenario.certificate.cop_margin),
        "solver_failures": {"wbc": int(sim.wbc.failures),
                            "mpc": int(gait.mpc.n_infeasible) if walking else 0},
        "timing": {"real_time_factor": stats.sim_time / max(wall, 1e-9),
                   "wbc_solve_us_median": float(np.median(stats.column("wbc_us"))),
                   "mpc_solve_us_median": float(np.median(stats.mpc_us or [0.0])),
                   "tick_us_median": float(np.median(stats.column("tick_us"))),
                   # how the WBC ticks were solved: wbc.kkt's fast path or ProxQP
                   "wbc_solves": sim.wbc.counts(),
                   # how the MPC's axis QPs were solved: controller.walking.dual or ProxQP
                   "mpc_solves": {"exact": int(gait.mpc.n_exact) if walking else 0,
                                  "fallback": int(gait.mpc.n_fallbacks) if walking else 0},
                   "mujoco_step_us_median": float(np.median(stats.column("mj_us"))),
                   "logging_us_mean": float(np.mean(stats.column("log_us"))),
                   "log_sync_us_mean": stats.sync_us / max(stats.syncs, 1),
                   "wall_s": wall,
                   "share": _shares(stats, wall)},
    }


def _at_rest(sim: MujocoRun) -> dict:
    """Final CoM speed and whether the DCM lies inside the soles' support (the rectangle hull of
    the stance soles, exact for feet side by side and aligned)."""
    c, cdot = true_com(sim.robot)
    xi = dcm(c[:2], cdot[:2], sim.model.omega)
    lo, hi = support_box(sim.robot)
    return {"com_speed_mps": float(np.linalg.norm(cdot[:2])), "dcm_m": xi.tolist(),
            "dcm_in_support": bool(np.all(xi >= lo) and np.all(xi <= hi))}


def _shares(stats: StepStats, wall: float) -> dict[str, float]:
    """Fraction of the loop's wall time spent in each part."""
    parts = {"wbc": stats.column("tick_us").sum(), "mujoco": stats.column("mj_us").sum(),
             "mpc": sum(stats.mpc_us),
             "logging": stats.column("log_us").sum() + stats.sync_us}
    total = max(wall * 1e6, 1e-9)
    out = {k: v / total for k, v in parts.items()}
    out["other"] = max(0.0, 1.0 - sum(out.values()))
    return out


def run_mujoco(ctx, out: Path, mcap: McapLog, progress: Progress, stop=None) -> dict:
    """Run ``ctx`` on MuJoCo; stream /feedback, /wbc, /tf, /supports; return the summary.

    ``stop`` (a :class:`scenarios.interrupt.StopRequest`) ends the loop at the next feedback
    tick once requested: ``"status": "interrupted"``. An exception inside the loop ends it too,
    ``"status": "crashed"`` with the error; either way the ticks closed so far are logged.
    """
    sim = MujocoRun(ctx, mcap, progress)
    sim.stop = stop
    _log_poses(sim, 0.0)
    stats = StepStats(ctx.n_ticks * sim.tau_ticks, progress.start())
    error = ""
    try:
        _loop(sim, stats)
    except Exception as exc:  # recorded in the summary; the log is kept up to here
        error = f"{type(exc).__name__}: {exc}"
    axis_logs = {a: lg.arrays() for a, lg in zip(AXES, sim.logs, strict=True)}
    status = "crashed" if error else "interrupted" if stats.interrupted else "complete"
    extra = {**_summary(stats, sim, error), "status": status, "ticks": len(sim.logs[0].u)}
    return write_summary(out, ctx, axis_logs, extra)


def _loop(sim: MujocoRun, stats: StepStats) -> None:
    ctx = sim.ctx
    n_steps = ctx.n_ticks * sim.tau_ticks
    stop_at = ctx.scenario.walk.stop_at
    pose_every = ctx.scenario.record.pose_every
    wbc_log = WbcLog(sim.tau_ticks, sim.states(recompute=False).shape[1])
    try:
        with collection_between_ticks():
            _steps(sim, stats, wbc_log, n_steps, stop_at, pose_every)
    finally:  # whatever ends the run, the last period's WBC log is kept
        wbc_log.flush(sim.mcap)


def _steps(sim: MujocoRun, stats: StepStats, wbc_log: WbcLog, n_steps: int, stop_at: float,
           pose_every: int) -> None:
    ctx, robot = sim.ctx, sim.robot
    data, model = robot.mj_data, robot.mj_model
    # the gait's own MPC period (a standing gait never re-plans)
    mpc_ticks = round(sim.gait.config.t_mpc / sim.h) if sim.gait.walking else 0
    p_cmd, n_now = np.zeros(2), np.zeros(2)
    planned: dict = {}  # the WBC's corner forces of the last step, by stance side
    floor, perf_counter = sim.floor, time.perf_counter
    for k in range(n_steps + 1):
        t = k * sim.h
        if sim.gait.walking and k % mpc_ticks == 0 and k < n_steps:
            t0 = perf_counter()
            sim.gait.replan(t, _estimate(sim, k), robot)
            stats.mpc_us.append(1e6 * (perf_counter() - t0))
            plan = sim.gait.plan
            sim.mcap.write("/mpc", t, {"t": t, "status": plan.status,
                                       "feasible": bool(plan.feasible),
                                       "cause": plan.cause or "", "solve_us": plan.solve_us},
                           raw=True)
            _log_supports(sim, t)
        if stop_at is not None and abs(t - stop_at) < 0.5 * sim.h:
            sim.gait.stop(t)
        if k % sim.tau_ticks == 0:
            i = k // sim.tau_ticks
            _close_tick(sim, i)
            if i == ctx.n_ticks:
                break
            t_sync = perf_counter()
            sim.mcap.sync()  # every closed tick on disk before it is reported (a kill keeps it)
            stats.sync_us += 1e6 * (perf_counter() - t_sync)
            stats.syncs += 1
            sim.progress.update(t)
            if sim.stop is not None and sim.stop.requested:  # a tick boundary: all logged
                stats.interrupted = True
                break
            p_cmd, n_now = _command(sim, i, t, _sensed(sim, k))
            del sim.sensed[k]
            collect()  # housekeeping at the period's boundary, not inside a 1 ms step
            data.xfrc_applied[sim.base_body, :2] = sim.force_per_m * n_now
        contact = sim.gait.contact_at(t, robot, floor.sole_fn)
        p_wbc = _force_loop(sim, p_cmd)
        # the floor's forces of the last step, before this step's update
        shift = sim.gait.landing_shift(t, floor.sole_fn, floor.sole_fxy, planned)
        if shift is not None:  # a touch-down's unplanned horizontal force, for the stance to take
            p_wbc = p_wbc + shift
        t0 = perf_counter()
        out = sim.wbc.step(WBCCommand(p_c_cmd=p_wbc, stance=contact.stance, swing=contact.swing,
                                      fz_max=contact.fz_max, fz_min=contact.fz_min))
        data.ctrl[:] = out.tau
        planned = out.forces  # the WBC's corner forces of this step (landing_shift's plan)
        t1 = perf_counter()
        mujoco.mj_step(model, data)
        t2 = perf_counter()
        # the state at t for the 1 ms check: mj_step's own forward pass computed it (a second
        # kinematics pass before the step gave the same numbers bit for bit); p_c still of t
        sim.state_into(wbc_log.next_x())
        floor.update()  # the same forward pass: the forces of step k
        sim.pc_last = floor.pc.copy()  # kept past the next update (the feedback tick's log)
        if (k + 1 + sim.delay_ticks) % sim.tau_ticks == 0:
            sim.sensed[k + 1 + sim.delay_ticks] = sim.states()
        stats.sim_time = (k + 1) * sim.h
        t3 = perf_counter()
        if (k + 1) % pose_every == 0:
            _log_poses(sim, stats.sim_time)
        wbc_log.add(stats.sim_time, out, p_cmd, n_now, floor.pc, floor.cop, floor.margin,
                    contact.stance)
        if (k + 1) % sim.tau_ticks == 0:
            wbc_log.flush(sim.mcap)
            _log_contact(sim, stats.sim_time)
        stats.record(k, out.qp_solve_us, 1e6 * (t1 - t0), 1e6 * (t2 - t1),
                     1e6 * (perf_counter() - t3), floor.margin, floor.pc, p_wbc, n_now,
                     floor.cop)
        if (k + 1) % FALL_CHECK_EVERY == 0 and sim.fell():
            stats.fell = True
            break


def _log_contact(sim: MujocoRun, t: float) -> None:
    """/contact: the gait's touch-downs (with their time error) and lift-offs since the last
    message, and the largest normal force N found on a sole the WBC modelled as swing."""
    gait = sim.gait
    if not gait.walking or not (gait.events or gait.swing_force_max):
        return
    sim.mcap.write("/contact", t, {
        "t": t, "touch_downs": [e for e in gait.events if e["event"] == "touch_down"],
        "lift_offs": [e for e in gait.events if e["event"] == "lift_off"],
        "swing_force_max": gait.swing_force_max}, raw=True)
    gait.events.clear()
    gait.swing_force_max = 0.0


def _force_loop(sim: MujocoRun, p_cmd: np.ndarray) -> np.ndarray:
    """What the WBC realises this step: the command itself, or its lagged value (3.4)."""
    if not sim.force_alpha:
        return p_cmd
    sim.p_force += sim.force_alpha * (p_cmd - sim.p_force)
    return sim.p_force


def _sensed(sim: MujocoRun, k: int) -> list[np.ndarray]:
    """What the sensors report at step k (a feedback tick), per axis: the true state delta
    before plus the injected estimation error (and, for Pd->XP, the p_c estimate's -n^, 3.20)."""
    i = k // sim.tau_ticks
    inj = sim.ctx.injected
    out = []
    for j, a in enumerate(AXES):
        sensed = sim.sensed[k][j] + inj[a]["est"][i]
        if sim.model.model == "pdxp":
            sensed[1] += inj[a]["n_sensed"][i] if sim.delay_ticks else inj[a]["n"][i]
        out.append(sensed)
    return out


def _estimate(sim: MujocoRun, k: int) -> np.ndarray:
    """The Smith-predicted estimate x' (2, n) of the current state that the MPC plans from,
    the same the feedback uses (3.44)."""
    return np.array([fb.predict(s) for fb, s in zip(sim.feedback, _sensed(sim, k), strict=True)])


def _close_tick(sim: MujocoRun, i: int) -> None:
    """Record the state at tick i; close tick i-1 (its successor is known now) and log it."""
    state = sim.states()
    for j, lg in enumerate(sim.logs):
        if i > 0:
            u_seen = float(sim.b_vec @ (state[j] - sim.a_mat @ lg.x[-1]) / (sim.b_vec @ sim.b_vec))
            lg.u.append(u_seen)
            lg.x_ref_next.append(sim.a_mat @ lg.x_ref[-1] + sim.b_vec * lg.u_ref[-1])
        lg.x.append(state[j])
    if i > 0:
        _write_feedback(sim, i - 1)


def _command(sim: MujocoRun, i: int, t: float, sensed_all: list[np.ndarray]
             ) -> tuple[np.ndarray, np.ndarray]:
    """The cCoP command of tick i (held for tau) and the model error n^ applied over it;
    ``sensed_all`` is each axis's sensor reading (:func:`_sensed`)."""
    inj = sim.ctx.injected
    x_ref, u_ref = sim.gait.reference(t)
    p_cmd, n_now = np.zeros(2), np.zeros(2)
    for j, a in enumerate(AXES):
        lg = sim.logs[j]
        lg.x_ref.append(x_ref[j])
        u_cmd = sim.feedback[j].command(sensed_all[j], x_ref[j], float(u_ref[j]))
        lg.u_cmd.append(u_cmd)
        lg.u_ref.append(float(u_ref[j]))
        p_cmd[j] = u_cmd + inj[a]["a"][i]
        n_now[j] = inj[a]["n"][i]
    return p_cmd, n_now


def _write_feedback(sim: MujocoRun, i: int) -> None:
    axes = {}
    for j, a in enumerate(AXES):
        inj, lg = sim.ctx.injected[a], sim.logs[j]
        axes[a] = AxisTick(lg.x[i], lg.x_ref[i], lg.x[i + 1], lg.x_ref_next[i], lg.u_cmd[i],
                           lg.u[i], lg.u_ref[i], Injection(inj["a"][i], inj["n"][i],
                                                           inj["est"][i]),
                           pc_realised=sim.pc_last[j])
    tick = FeedbackTick(i, i * sim.ctx.tau, axes)
    sim.mcap.write(FEEDBACK_TOPIC, tick.t, tick.to_message(), raw=True)


def _log_poses(sim: MujocoRun, t: float) -> None:
    """/tf: the URDF tree's moving transforms (world to root, each moving joint), and at t = 0
    the URDF itself and its fixed joints (scenarios.runlog.frames)."""
    data = sim.robot.mj_data
    if t == 0.0:
        sim.mcap.write(DESCRIPTION_TOPIC, 0.0, {"data": viewer_urdf(sim.urdf)}, raw=True)
        for parent, child, p, q in sim.frames.static():
            sim.mcap.frame_transform(0.0, parent, child, p, q)
    for parent, child, p, q in sim.frames.moving_transforms(data.xpos, data.xquat):
        sim.mcap.frame_transform(t, parent, child, p, q)


def _log_supports(sim: MujocoRun, t: float) -> None:
    """Nominal and tightened support rectangles of the stance feet, and planned footsteps."""
    gait = sim.gait
    state = gait.mpc.schedule.contact_at(t)
    hx, hy = sim.robot.sole_rectangles["left"].half_size
    m = sim.ctx.cert.bounds["pc"]

    def rect(centre, ax, ay):
        cx, cy = centre
        return [[cx - ax, cy - ay], [cx + ax, cy - ay], [cx + ax, cy + ay], [cx - ax, cy + ay]]

    feet = [sole_centre(sim.robot, s)[:2] for s in state.stance]
    sim.mcap.write("/supports", t, {
        "t": t, "nominal": [rect(f, hx, hy) for f in feet],
        "tightened": [rect(f, max(hx - m, 0.0), max(hy - m, 0.0)) for f in feet]})
    if gait.plan is not None:
        sim.mcap.write("/footsteps", t, {"t": t, "positions": [
            [float(v) for v in s.position] for s in gait.plan.footsteps]})
