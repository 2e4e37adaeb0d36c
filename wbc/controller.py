"""`WholeBodyController`: a commanded cCoP -> joint torques, one QP per MuJoCo step.

The cCoP task is written on the contact forces: by the floating-base rows (Newton-Euler), the
total contact force is m (c'' - g) exactly, so asking sum f_xy / m = omega^2 (c_xy - p_c_cmd)
is asking the whole robot to realise p_c_cmd (thesis eqs. 2.15, 3.9). Height and centroidal
angular momentum are tasks on the same forces; trunk, swing sole and posture on vdot.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from controller.jitlinalg import bound
from robots.standing import pd_gains
from wbc import kernels, tasks
from wbc.errors import WBCError
from wbc.qp import ModeQP
from wbc.state import WholeBodyState
from wbc.types import SIDES, SWING_GAINS, SwingTarget, WBCCommand, WBCConfig, WBCOutput

FAST_PATH = "FAST_PATH"  # WBCOutput.qp_status of a tick solved by wbc.kkt (no ProxQP call)
ACTIVE_SET = "ACTIVE_SET"  # solved by wbc.kkt's guess-and-check active set (qp_iter: its solves)


def _solve_exact(mode) -> str | None:
    """Solve mode's QP by wbc.kkt where it can: FAST_PATH or ACTIVE_SET (mode.x the optimum),
    or None (ProxQP decides)."""
    if mode.solve_binding():  # the rows that bound last tick bind again
        return ACTIVE_SET
    if mode.solve_fast():  # no inequality binds: the KKT solution is the optimum
        return FAST_PATH
    if mode.solve_active():  # a guessed active set met the KKT conditions
        return ACTIVE_SET
    return None


def _mode_key(stance) -> tuple[str, ...]:
    key = _MODE_KEYS.get(stance) if isinstance(stance, tuple) else None
    if key is not None:
        return key
    key = tuple(s for s in SIDES if s in stance)
    if not key or len(key) != len(set(stance)):
        raise WBCError(f"stance: {stance!r} is not valid; valid: a non-empty subset of {SIDES}")
    return key


# the valid stance tuples (every order) -> their key, so that a tick does not rebuild it
_MODE_KEYS = {**{k: k for k in (SIDES, SIDES[:1], SIDES[1:])}, SIDES[::-1]: SIDES}


class WholeBodyController:
    """Whole-body QP controller of `robot` (a robots.Robot), run at every MuJoCo step (config
    None: WBCConfig(); its unset swing gains are the robot's, robots.RobotConfig.swing_gains).

    Usage: out = controller.step(WBCCommand(p_c_cmd=...)); robot.mj_data.ctrl[:] = out.tau.
    `fast_path` counts the ticks whose equality-constrained optimum held every inequality (the
    exact optimum, no ProxQP call: wbc.kkt), `active_set` those solved exactly by a guessed
    active set (started from the last solution's rows, wbc.kkt.active_set_iterate),
    `proxqp_solves` the others (ProxQP, the fallback);
    `failures` counts the ticks whose QP did not return PROXQP_SOLVED with a finite result;
    `limited_solves` the ticks solved with the torque-limit rows (a limit bound, or the problem
    without them had no solution; wbc.qp);
    those ticks use the fallback: the last solved torques (or, before any solve, a joint PD to
    the posture reference with robots.standing.pd_gains), and report status "fallback".
    """

    def __init__(self, robot, config: WBCConfig | None = None):
        self.robot, self.cfg = robot, _resolved(config or WBCConfig(), robot)
        self.st = WholeBodyState(robot)
        pm = robot.pin_model
        self.nv, self.nu = pm.nv, robot.mj_model.nu
        self.act = np.asarray(robot.act_to_pin_v)
        self._act_rows = self.act - 6  # torque row of each actuator (Pinocchio joint order)
        self.h = float(robot.mj_model.opt.timestep)
        self.tau_max = self.cfg.torque_limit_scale * np.asarray(robot.torque_limits, float)
        # the same in Pinocchio joint order (v indices 6..nv-1), for the torque rows
        self.damping_pin, self.tau_max_pin = np.zeros(self.nu), np.zeros(self.nu)
        self.damping_pin[self.act - 6] = robot.joint_damping
        self.tau_max_pin[self.act - 6] = self.tau_max
        self.gravity = np.asarray(pm.gravity.linear, float)
        self.R_base_stand = _base_rotation(robot.q_stand_pin)
        self.modes = {k: ModeQP(k, self.nv, self.nu, self.cfg)
                      for k in (SIDES, SIDES[:1], SIDES[1:])}
        self.kp_fb, self.kd_fb = pd_gains(robot)
        self.failures, self.ticks = 0, 0
        self.fast_path = 0  # ticks solved by the equality-constrained KKT system (wbc.kkt)
        self.active_set = 0  # ticks solved by it with the last ProxQP active rows added
        self.proxqp_solves = 0  # ticks where an inequality bound: ProxQP (the fallback)
        self.limited_solves = 0  # of those, ticks solved with the torque rows (see wbc.qp)
        self._tau_prev: np.ndarray | None = None
        self._stance_prev: tuple[str, ...] = SIDES
        self._hold: dict[str, SwingTarget] = {}
        self._Jc = np.zeros((24, self.nv))
        self._bias = np.zeros(self.nu)
        self._excess = 0.0
        self._cen = {k: np.zeros((6, m.nf)) for k, m in self.modes.items()}
        self._cen_idx = {k: tasks.skew_index(m.nf // 3, 3, m.nf, 3) for k, m in self.modes.items()}
        for A in self._cen.values():
            A[:3] = np.tile(np.eye(3) / self.st.mass, A.shape[1] // 3)
        # stance sides -> rows of the stacked sole buffers of WholeBodyState (6 and 4 per side)
        self._rows = {k: (slice(6 * SIDES.index(k[0]), 6 * SIDES.index(k[-1]) + 6),
                          slice(4 * SIDES.index(k[0]), 4 * SIDES.index(k[-1]) + 4))
                      for k in self.modes}
        self._K = {k: tasks.corner_selector(len(k)) for k in self.modes}
        self._K_idx = {k: tasks.corner_index(len(k)) for k in self.modes}
        self._diag = {k: self._diagonal(m) for k, m in self.modes.items()}
        self._swing_rows = {
            k: np.array([i for i, s in enumerate(SIDES) if s not in k], dtype=np.int64)
            for k in self.modes}
        self._caps = {k: np.zeros(len(k)) for k in self.modes}
        self._floors = {k: np.zeros(len(k)) for k in self.modes}
        # stance sides -> (first, last + 1) sole index, the stacked buffers' rows of fill_mode
        self._span = {k: (SIDES.index(k[0]), SIDES.index(k[-1]) + 1) for k in self.modes}
        self._a_swing = np.zeros((len(SIDES), 6))
        c = self.cfg
        self._par = np.zeros(kernels.N_PAR)
        self._par[[kernels.P_MASS, kernels.P_W_BASE, kernels.P_W_POSTURE, kernels.P_KP_POSTURE,
                   kernels.P_KD_POSTURE, kernels.P_W_SWING, kernels.P_K_ANGMOM,
                   kernels.P_KD_CONTACT, kernels.P_H]] = [
            self.st.mass, c.w_base, c.w_posture, c.kp_posture, c.kd_posture, c.w_swing,
            c.k_angmom, c.kd_contact, self.h]
        self._act_rows_i = np.ascontiguousarray(self._act_rows, dtype=np.int64)
        self._cen_scratch, self._cen_b = np.zeros((6, 24)), np.zeros(6)
        self._gains = np.zeros(kernels.N_GAINS)
        self._gains[[kernels.G_KP_BASE, kernels.G_KD_BASE, kernels.G_OMEGA, kernels.G_KP_COM_Z,
                     kernels.G_KD_COM_Z]] = [c.kp_base, c.kd_base, robot.omega, c.kp_com_z,
                                             c.kd_com_z]
        # a swing target without rotation passes the identity (unread); the 3x3 scratch of both
        self._a_base, self._no_rotation = np.zeros(3), np.eye(3)
        self._rot_scratch = np.zeros((3, 3))
        self._w_force = np.array([self.cfg.w_com_xy, self.cfg.w_com_xy, self.cfg.w_com_z,
                                  *(3 * [self.cfg.w_angmom])])
        self._q_ref, self._a_com = np.zeros(pm.nq), np.zeros(3)
        if self.cfg.compiled:
            self._fill = {k: self._bind_fill(m) for k, m in self.modes.items()}
            self._warm_up()

    def reset_counts(self) -> None:
        """Zero the tick counters (ticks, fast_path, active_set, proxqp_solves, limited_solves,
        failures)."""
        self.ticks = self.fast_path = self.active_set = self.proxqp_solves = 0
        self.limited_solves = 0
        self.failures = 0

    def counts(self) -> dict[str, int]:
        """The tick counters since the last reset_counts: how each tick was solved."""
        return {"ticks": self.ticks, "fast_path": self.fast_path, "active_set": self.active_set,
                "fallback": self.proxqp_solves, "torque_limited": self.limited_solves,
                "failures": self.failures}

    def _warm_up(self) -> None:
        """Compile (or load from numba's cache) the kernels for these exact array types now, so
        that the first control tick does not pay for it (~3 s the first time on a machine)."""
        self.st.update(self.robot.q_stand_pin, np.zeros(self.nv))
        hold = {s: SwingTarget(self.st.pos[s].copy()) for s in SIDES}
        for key, mode in self.modes.items():
            self._build(mode, WBCCommand(p_c_cmd=self.st.com[:2].copy(), stance=key, swing=hold))
            self._torques(mode)

    # ------------------------------------------------------------------ tick
    def step(self, cmd: WBCCommand, q: np.ndarray | None = None,
             v: np.ndarray | None = None) -> WBCOutput:
        """One tick at Pinocchio state (q, v) (default: read from robot.mj_data)."""
        t0 = time.perf_counter()
        if q is None:
            self.st.update_from_mujoco(self.robot.mj_data)
        else:
            self.st.update(q, v)
        key = _mode_key(cmd.stance)
        self._update_holds(key)
        mode = self.modes[key]
        a_com = self._build(mode, cmd)
        t1 = time.perf_counter()
        exact = _solve_exact(mode)
        if exact == FAST_PATH:
            self.fast_path += 1
            ok, qp_status, iters = True, FAST_PATH, 0
            tau = self._torques(mode)
        elif exact == ACTIVE_SET:
            self.active_set += 1
            ok, qp_status, iters = True, ACTIVE_SET, mode.active.solves
            tau = self._torques(mode)
        else:
            self.proxqp_solves += 1
            ok, qp_status, iters = mode.solve_free()
            tau = self._torques(mode) if ok else None
            if not ok or self._excess > 0.0:  # a torque row is active, or no solution: whole QP
                self.limited_solves += 1
                ok, qp_status, iters = mode.solve()
                tau = self._torques(mode) if ok else tau
        t2 = time.perf_counter()
        self.ticks += 1
        if ok:
            self._tau_prev = tau
        else:
            self.failures += 1
            tau = self._fallback(cmd)
        return self._output(mode, ok, qp_status, iters, tau, a_com, t0, t1, t2)

    def _output(self, mode, ok, qp_status, iters, tau, a_com, t0, t1, t2) -> WBCOutput:
        x = mode.x.copy()  # the output's own: vdot and forces are views of it
        com_acc = np.empty(3)  # numpy's sum over the corners, bit for bit (tests/wbc)
        kernels.com_acceleration(x, self.nv, self.st.mass, self.gravity, com_acc)
        f = x[self.nv:].reshape(-1, 4, 3)
        return WBCOutput(
            tau=tau, status="solved" if ok else "fallback", qp_status=qp_status, qp_iter=iters,
            qp_solve_us=(t2 - t1) * 1e6, tick_us=(time.perf_counter() - t0) * 1e6,
            com_acc_cmd=a_com, com_acc_qp=com_acc,
            forces={s: f[i] for i, s in enumerate(mode.stance)},
            vdot=x[:self.nv], tau_excess=self._excess if ok else 0.0, build_us=(t1 - t0) * 1e6,
        )

    # ------------------------------------------------------------------ problem
    def _build(self, mode: ModeQP, cmd: WBCCommand) -> np.ndarray:
        """Fill mode's H, g, A, b, C, l, u at the current state; returns the CoM acc asked (3,).

        WBCConfig.compiled selects wbc.kernels.fill_mode, else the numpy build below (the
        reference the tests hold the kernel to).
        """
        if self.cfg.compiled:
            return self._build_compiled(mode, cmd)
        mode.H.fill(0.0)
        mode.g.fill(0.0)
        self._regularise(mode)
        self._joint_tasks(mode, cmd)
        a_com = self._force_tasks(mode, cmd)
        self._constraints(mode)
        for side in mode.stance:
            cap = self._fz_cap(side, cmd)
            mode.set_fz_bounds(side, self._fz_floor(side, cmd, cap), cap)
        return a_com

    def _references(self, cmd: WBCCommand) -> tuple[np.ndarray, np.ndarray, float]:
        """(trunk rotation (3, 3), posture (nq,), CoM height m) of cmd, or the standing ones."""
        return (self.R_base_stand if cmd.base_rotation is None else cmd.base_rotation,
                self.robot.q_stand_pin if cmd.posture_ref is None else cmd.posture_ref,
                self.robot.com_height if cmd.com_height_ref is None else cmd.com_height_ref)

    def _fz_cap(self, side: str, cmd: WBCCommand) -> float:
        """Per-corner normal-force cap N of stance sole `side` (WBCCommand.fz_max / 4)."""
        fz = min(self.cfg.f_max, cmd.fz_max.get(side, np.inf) / 4.0)
        return max(fz, self.cfg.f_min)

    def _fz_floor(self, side: str, cmd: WBCCommand, cap: float) -> float:
        """Per-corner normal-force floor N of stance sole `side` (WBCCommand.fz_min / 4), in
        [WBCConfig.f_min, cap]: a landing sole's floor follows its load ramp."""
        return max(min(cmd.fz_min.get(side, 0.0) / 4.0, cap), self.cfg.f_min)

    def _build_compiled(self, mode: ModeQP, cmd: WBCCommand) -> np.ndarray:
        st, key = self.st, mode.stance
        R_ref, q_ref, z_ref = self._references(cmd)
        self._q_ref[:] = q_ref  # the bound fill reads this buffer (a wrong shape raises here)
        a_com = self._a_com
        kernels.trunk_and_com_refs(st.R_base, _f64(R_ref), st.v, st.com, st.vcom,
                                   _f64(cmd.p_c_cmd), float(z_ref), self._gains, self._rot_scratch,
                                   self._a_base, a_com)
        for i in self._swing_rows[key]:
            self._swing_ref(i, cmd.swing.get(SIDES[i], self._hold.get(SIDES[i])))
        caps, floors = self._caps[key], self._floors[key]
        for i, side in enumerate(key):
            caps[i] = self._fz_cap(side, cmd)
            floors[i] = self._fz_floor(side, cmd, caps[i])
        self._fill[key]()
        return a_com.copy()  # the output's own (com_acc_cmd)

    def _bind_fill(self, mode: ModeQP):
        """kernels.fill_mode on mode's buffers and the state's, bound once (every argument is
        a buffer refilled in place each tick: controller.jitlinalg.bound)."""
        st, key = self.st, mode.stance
        s0, s1 = self._span[key]
        return bound(
            kernels.fill_mode, mode.H, mode.g, mode.A, mode.b, mode.C, mode.l, mode.u,
            self._diag[key], mode.n_fric, s0, s1, self._caps[key], self._floors[key], self._par,
            st.M, st.nle,
            st.J_all, st.drift_all, st.vel_all, st.pos_all, st.corners_all, st.com, st.L, st.q,
            st.v, self._q_ref, self._a_base, self._swing_rows[key], self._a_swing, self._a_com,
            self.gravity, self._w_force, self.damping_pin, self.tau_max_pin, self._Jc[:mode.nf],
            self._bias, self._cen_scratch, self._cen_b)

    def _swing_ref(self, i: int, target: SwingTarget) -> None:
        """self._a_swing[i] <- wbc.tasks.swing_acc_ref of sole index i, compiled."""
        st, cfg = self.st, self.cfg
        rot = target.rotation
        t_rot = self._no_rotation if rot is None else _f64(rot)
        kernels.swing_ref(st.pos_all[i], st.vel_all[6 * i:6 * i + 6], st.rot_all[i],
                          _f64(target.position), _f64(target.velocity),
                          _f64(target.acceleration), t_rot, rot is not None, cfg.kp_swing,
                          cfg.kd_swing, cfg.kp_swing * target.stiffness_xy, self._rot_scratch,
                          self._a_swing[i])

    def _diagonal(self, mode: ModeQP) -> np.ndarray:
        """Constant diagonal (n,) of H: regularisation, trunk (3:6) and posture (6:nv) weights."""
        cfg, nv = self.cfg, self.nv
        diag = np.full(mode.n, cfg.w_reg_f / self.st.mass**2)
        diag[:nv] = cfg.w_reg_vdot
        diag[3:6] += cfg.w_base
        diag[6:nv] += cfg.w_posture
        return diag

    def _regularise(self, mode: ModeQP) -> None:
        mode.H.flat[::mode.n + 1] = self._diag[mode.stance]

    def _joint_tasks(self, mode: ModeQP, cmd: WBCCommand) -> None:
        st, cfg, nv, H, g = self.st, self.cfg, self.nv, mode.H, mode.g
        R_ref, q_ref, _ = self._references(cmd)
        g[3:6] -= cfg.w_base * tasks.base_acc_ref(st, R_ref, cfg)  # H diagonal: _diagonal
        g[6:nv] -= cfg.w_posture * tasks.posture_acc_ref(st, q_ref, cfg)
        for s in SIDES:
            if s in mode.stance:
                continue
            target = cmd.swing.get(s, self._hold.get(s))
            a = tasks.swing_acc_ref(st, s, target, cfg) - st.drift[s]
            tasks.add_task(H, g, st.J[s], a, cfg.w_swing, slice(0, nv))

    def _force_tasks(self, mode: ModeQP, cmd: WBCCommand) -> np.ndarray:
        st, cfg = self.st, self.cfg
        z_ref = self._references(cmd)[2]
        a_com = tasks.com_acc_ref(st, np.asarray(cmd.p_c_cmd, float), self.robot.omega, z_ref, cfg)
        A = self._cen[mode.stance]
        tasks.centroidal_rows(st, mode.stance, A, self._cen_idx[mode.stance])
        b = np.concatenate([a_com - self.gravity, -cfg.k_angmom * st.L / st.mass])
        tasks.add_task(mode.H, mode.g, A, b, self._w_force, slice(self.nv, mode.n))
        return a_com

    def _constraints(self, mode: ModeQP) -> None:
        st, nv, nf0 = self.st, self.nv, mode.n_fric
        mode.A[:6, :nv] = st.M[:6]
        np.negative(st.nle[:6], out=mode.b[:6])
        tau_rows = mode.C[nf0:]
        tau_rows[:, :nv] = st.M[6:]
        tau_rows[:, 6:nv].flat[::nv - 5] += self.h * self.damping_pin  # diagonal
        # both stance soles at once: rows of st.J_all / corners_all of the stance sides
        rows6, rows3 = self._rows[mode.stance]
        Jc = self._Jc[:mode.nf]
        tasks.corner_jacobians_stacked(st, rows6, rows3, Jc, self._K[mode.stance],
                                       self._K_idx[mode.stance])
        mode.A[:6, nv:] = Jc[:, :6].T
        mode.A[:6, nv:] *= -1.0
        np.negative(Jc[:, 6:].T, out=tau_rows[:, nv:])
        mode.A[6:, :nv] = st.J_all[rows6]
        np.multiply(st.vel_all[rows6], -self.cfg.kd_contact, out=mode.b[6:])
        mode.b[6:] -= st.drift_all[rows6]
        np.multiply(self.damping_pin, st.v[6:], out=self._bias)
        self._bias += st.nle[6:]
        np.subtract(-self.tau_max_pin, self._bias, out=mode.l[nf0:])
        np.subtract(self.tau_max_pin, self._bias, out=mode.u[nf0:])

    # ------------------------------------------------------------------ torques
    def _torques(self, mode: ModeQP) -> np.ndarray:
        """tau (nu,) = (M vdot + nle - J_c^T f)_act + D (qdot + h vdot)_act, clipped to limits.

        Rows in Pinocchio joint order, returned in MuJoCo actuator order. The damping term
        cancels MuJoCo's joint damping (integrated implicitly by implicitfast, hence h vdot).
        """
        if self.cfg.compiled:
            tau = np.empty(self.nu)  # handed out (WBCOutput.tau, the fallback's last torques)
            self._excess = max(kernels.torques(mode.C, mode.x, self._bias, mode.n_fric,
                                               self._act_rows_i, self.tau_max, tau), 0.0)
            return tau
        tau = (mode.C[mode.n_fric:] @ mode.x + self._bias)[self._act_rows]
        self._excess = max(float((np.abs(tau) - self.tau_max).max()), 0.0)
        return np.clip(tau, -self.tau_max, self.tau_max, out=tau)

    def _fallback(self, cmd: WBCCommand) -> np.ndarray:
        """Safe torques when the QP failed: last solved torques, else posture PD (nu,)."""
        if self._tau_prev is not None:
            return self._tau_prev.copy()
        st = self.st
        q_ref = self._references(cmd)[1]
        tau = (self.kp_fb * (q_ref[7:] - st.q[7:])[self.act - 6]
               - self.kd_fb * st.v[self.act])
        return np.clip(tau, -self.tau_max, self.tau_max)

    def _update_holds(self, key: tuple[str, ...]) -> None:
        """Remember the pose of a sole at the tick it leaves the stance (default swing target)."""
        for s in self._stance_prev:
            if s not in key:
                self._hold[s] = SwingTarget(self.st.pos[s].copy(), rotation=self.st.rot[s].copy())
        self._stance_prev = key


def _resolved(cfg: WBCConfig, robot) -> WBCConfig:
    """cfg with its unset swing gains taken from the robot (robots.RobotConfig.swing_gains),
    else from wbc.types.SWING_GAINS."""
    if cfg.kp_swing is not None and cfg.kd_swing is not None:
        return cfg
    own = getattr(getattr(robot, "config", None), "swing_gains", None) or SWING_GAINS
    return dataclasses.replace(
        cfg, kp_swing=float(own[0]) if cfg.kp_swing is None else cfg.kp_swing,
        kd_swing=float(own[1]) if cfg.kd_swing is None else cfg.kd_swing)


def _f64(a) -> np.ndarray:
    """a as a C-contiguous float64 array (no copy when it is one): one numba signature."""
    return np.ascontiguousarray(a, dtype=np.float64)


def _base_rotation(q_pin: np.ndarray) -> np.ndarray:
    """Base rotation (3, 3) of a Pinocchio configuration (quaternion x, y, z, w)."""
    import pinocchio as pin

    x, y, z, w = q_pin[3:7]
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
