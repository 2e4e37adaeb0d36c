"""Robust (tube) walking MPC of thesis ch. 6 (Villa & Wieber, Humanoids 2017; Mayne et al. 2005).

Per horizontal axis (x and y are independent and identical) the MPC plans, every ``t_mpc`` seconds,
the reference the CoM feedback u = u_ref + K (x - x_ref) (3.33) tracks:

- decision variables: the cCoP references u_ref(0..N-1), piecewise constant per MPC sample, the next
  footstep positions (fixed step timing) and the initial reference state x_ref(0);
- prediction x_ref(j+1) = A_T x_ref(j) + B_T u_ref(j), exact ZOH at T = t_mpc (3.27), condensed so
  the QP has only those variables;
- constraints: u_ref in the support of its sample (see controller.walking.schedule; samples are
  aligned with the contact phases) shrunk by the cCoP bound (P - (KZ + V)); footsteps in the
  stepping area relative to the previous foot; the CoM in its kinematic box around the support
  centre shrunk by the CoM bound; terminal capturability: the final DCM in the last support shrunk
  by max(cCoP bound, DCM bound), so the reference can stop there with u_ref = xi forever (the
  tightened cCoP constraint then still holds) and the true DCM stays inside the nominal support;
  initial: x_measured - x_ref(0) in Z (H-representation of the polygon of the given vertices),
  which with Z robustly invariant keeps x - x_ref in Z until the next replan;
- cost: CoM velocity near v_cmd, cCoP near the support centre, small u_ref differences, steps near
  the nominal step (v_cmd * t_step, nominal width) and a small pull of x_ref(0) toward the measure.

Solved per axis by an exact dual active-set method (``controller.walking.dual``: the QP's optimum
from its active rows, checked against the KKT conditions to 1e-10), warm-started from the previous
cycle's active rows; a problem it does not answer with a checked optimum (infeasible, iteration
cap, dependent rows) goes to ProxSuite ProxQP (dense, one QP per axis built once with fixed
dimensions, warm-started), counted in ``n_fallbacks``, whose failure analysis is unchanged.

Model P->CCdot (``pcc``, state (c, cdot), input p_c) uses the sets above. Model Pd->XP (``pdxp``,
state (xi, p_c), input p_c_des, p_c' = gamma (p_c_des - p_c), eq. 3.13) walks too, with constraints
on the state p_c, which is continuous across contact phases:

- over a held sample j (p_c_des constant) the reference p_c(t) = u + (p_c(j) - u) e^{-gamma t}
  moves, in the plane, on the straight segment from p_c(j) to p_c(j + 1): both axes share the
  factor e^{-gamma t}. The realised p_c at a tick is that point plus an error e in the box
  E = [0 1] Z (``Tightening.pc``) per axis, hence a convex combination of p_c(j) + e and
  p_c(j + 1) + e. So it suffices that the two END POINTS, each shrunk by pc, are in boxes whose
  convex hull is inside the true support polygon of the sample: p_c(j) in the instant support at
  t_j+ and p_c(j + 1) in the instant support at t_{j+1}- (``ContactSchedule.instant_support``:
  foot-sized rectangles translated along the segment between the feet, from foot k at the start of
  the double support to foot k + 1 at its end). Between ticks the realised p_c moves on a straight
  segment between consecutive realised ticks (exact ZOH, same gamma per axis), so it stays inside
  too. For a single-sample double support this means: p_c leaves foot k and reaches foot k + 1 in
  the sample, and its realised path lies in the convex hull of the two feet (not in the per-axis
  bounding box, which contains points outside the hull when the feet are offset in x and y; that
  box is never used). The left and right instant supports coincide at every phase change, so the
  constraints connect; the only jump is the start of walking (standing box -> foot G_0, which
  contains it for feet side by side and aligned).
- the input p_c_des(j) = u_ref(j) is kept in the end-point support of its sample (where p_c is
  heading), shrunk by its own bound ``Tightening.pc_des`` (default pc), so the realised command
  u_ref + K e + u_hat is a point of the support as well.
- terminal: the capture point zeta = xi + omega/gamma (xi - p_c) of the horizon's end in the last
  end-point support shrunk by max(pc, pc_des, xi). With p_c_des = zeta held, zeta is constant, p_c
  moves straight to zeta and xi is a convex combination of p_c and zeta, so the reference stops in
  that support with the realised p_c, p_c_des and DCM inside the nominal one.
- there is no kinematic constraint (the CoM is not a state) and the velocity cost uses the DCM
  increments.

Margins and Z are inputs (``Tightening``), from the analytic bounds of ch. 4 or a numeric reference
(``Tightening.numeric``); this module never computes the certificate itself.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from controller.models import CoMModel, Gains, closed_loop, dcm, jury_violations
from controller.qp_backend import proxqp
from controller.walking import diagnose, solve
from controller.walking.assemble import QPAssembly
from controller.walking.config import (
    Footstep,
    MPCConfig,
    MPCError,
    MPCWeights,
    Tightening,
    TighteningError,
    check_walking_model,
    tightening_margins,
    z_facets,
)
from controller.walking.plan import Plan
from controller.walking.schedule import FEET, ContactSchedule, GaitTiming, other_foot

__all__ = [
    "FEET",
    "Footstep",
    "MPCConfig",
    "MPCError",
    "MPCWeights",
    "Plan",
    "RobustWalkingMPC",
    "Tightening",
    "TighteningError",
    "z_facets",
]


# a stop whose plan (the next t_mpc grid instant) finds the single support past this progress
# (or a stop in double support) steps once more
STOP_LATE = 0.3
# a stop before the first step takes it once the reference DCM is past this fraction of the way
# from the feet's midpoint to the first stance foot (RobustWalkingMPC.stop gives the figures)
WEIGHT_SHIFT_STEP = 0.45


class RobustWalkingMPC(QPAssembly):
    """The robust walking MPC of thesis ch. 6, both horizontal axes.

    Args:
        model: ``CoMModel("pcc", omega)`` (primary) or ``CoMModel("pdxp", omega, gamma)``.
        tau: feedback period [s]; must divide ``config.t_mpc``.
        gains: the feedback gains (checked stable at tau; used by ``Plan``-consumers).
        config: MPC parameters.
        tightening_x, tightening_y: margins and Z per axis.
        initial_feet: ``{"left": (2,), "right": (2,)}`` [m]; default +-nominal_width/2 at x = 0.

    Raises:
        TighteningError: a margin empties its tightened set (cCoP bound >= foot half-size, CoM
            bound >= com_max), so the scenario refuses to start.
    """

    def __init__(
        self,
        model: CoMModel,
        tau: float,
        gains: Gains,
        config: MPCConfig,
        tightening_x: Tightening,
        tightening_y: Tightening,
        initial_feet: dict[str, np.ndarray] | None = None,
    ):
        check_walking_model(model)
        config.validate()
        m = config.t_mpc / tau
        if not math.isfinite(m) or tau <= 0.0 or abs(m - round(m)) > 1e-9 or round(m) < 1:
            raise MPCError(f"tau: {tau!r} s must divide t_mpc = {config.t_mpc} s")
        self.model, self.tau, self.gains, self.config = model, float(tau), gains, config
        self.n = model.n_states
        a_tau, b_tau = model.discretise(tau)
        bad = jury_violations(closed_loop(a_tau, b_tau, gains.row(model.model)))
        if bad:
            raise MPCError("gains: unstable closed loop at tau, " + "; ".join(bad))
        self._a_tau, self._b_tau = a_tau, b_tau
        self.tight = (tightening_x, tightening_y)
        self.half = 0.5 * np.asarray(config.foot_size, dtype=float)
        self._check_tightening()
        self.v_cmd = np.asarray(config.v_cmd, dtype=float)
        self.stopped = False
        self._freeze_step: int | None = None  # a step whose landing a late stop keeps
        self._init_schedule(initial_feet)
        self._build_layout()
        self._tol = max(config.solver_margin, diagnose.VIOL_TOL * 1e-3)
        self._qps: list[proxqp.dense.QP | None] = [None, None]
        self.plan: Plan | None = None
        self.n_solves = 0
        self.n_infeasible = 0
        self.n_exact = 0  # axis solves answered by controller.walking.dual
        self.n_fallbacks = 0  # axis solves it handed to ProxQP
        empty = (np.zeros(0, dtype=np.int64), np.zeros(0))
        self._active = [empty, empty]  # each axis's active rows and sides at the last optimum
        self.last_failure: str | None = None
        self._u_prev: np.ndarray | None = None
        self._planned: dict[int, np.ndarray] = {}

    # ---------------------------------------------------------------- checks and setup
    def _init_schedule(self, initial_feet: dict[str, np.ndarray] | None) -> None:
        config = self.config
        t_start = math.inf if config.standing else config.t_start
        self.timing = GaitTiming(
            config.t_single, config.t_double, t_start, config.first_swing, t_sample=config.t_mpc
        )
        if initial_feet is None:
            w = 0.5 * config.nominal_width
            initial_feet = {"left": np.array([0.0, w]), "right": np.array([0.0, -w])}
        self.schedule = ContactSchedule(self.timing, self.half)
        self.schedule.positions[-1] = np.asarray(initial_feet[config.first_swing], dtype=float)
        self.schedule.positions[0] = np.asarray(
            initial_feet[other_foot(config.first_swing)], dtype=float
        )

    def _check_tightening(self) -> None:
        cfg = self.config
        for m in tightening_margins(self.model.model, self.tight, cfg):
            if m.slack > 0.0:
                continue
            if m.what == "CoM":
                raise TighteningError(
                    f"CoM tracking-error bound {m.bound:.4g} m (axis {m.axis}) >= kinematic limit "
                    f"com_max {m.limit:.4g} m: the tightened CoM set is empty"
                )
            raise TighteningError(
                f"{m.what} tracking-error bound {m.bound:.4g} m (axis {m.axis}) >= foot half-size"
                f" {m.limit:.4g} m (foot {cfg.foot_size[0]:.3g} x {cfg.foot_size[1]:.3g} m): the "
                "tightened support P - (KZ + V) is empty; reduce the declared uncertainty"
            )
        for t, name in zip(self.tight, "xy", strict=True):
            nv = np.asarray(t.z_vertices).shape[1]
            if nv != self.n:
                raise MPCError(
                    f"Tightening.z_vertices (axis {name}): {nv} states, model has {self.n}"
                )

    # ---------------------------------------------------------------- commands
    def set_velocity(self, vx: float, vy: float = 0.0) -> None:
        """Commanded CoM velocity [m/s] (ignored once stopped)."""
        if not self.stopped:
            self.v_cmd = np.array([vx, vy], dtype=float)

    def stop(self, t: float) -> None:
        """Emergency stop at ``t`` [s]: v_cmd = 0, the step in progress (if any) is finished, then
        no more steps; the terminal constraint keeps every plan capturable, so the MPC brings the
        robot to rest in the final double support.

        A stop late in a step (single-support progress >= STOP_LATE at the plan the stop acts
        at, the next t_mpc grid instant; or in double support) takes one more step: the DCM,
        carried forward by the walk, can no longer come to rest between feet a whole step apart
        (measured on TALOS at 0.2 m/s: the MPC is infeasible and the robot falls from 0.6 of the
        single support on), but the next step can land beside the other foot (v_cmd = 0), where
        it can. The foot in the air then lands where planned: moving its target mid-swing jumps
        the swing reference and slams the sole into the floor. Decided at the acting plan, not
        at the ask: a stop asked at progress 0.25-0.35 used to end the walk at a plan already at
        0.375 (TALOS, -0.05 m/s, tau 20 ms: 2.42 mm realised-input error, 1.39x its cell's
        budget in validation 7042; the same stops now take the step, 0.44 mm).

        A stop before the first step takes that step as its last when, at the plan the stop acts
        at (the first t_mpc grid instant after it), the current plan's reference DCM has gone
        more than WEIGHT_SHIFT_STEP of the way from the feet's midpoint to the first stance foot:
        cancelling a shift that far along makes the plan's cCoP jump back across the feet
        (measured, tau 25 ms / 20 ms, t_mpc 0.1 s, the reference DCM 0.36-0.38 of the way at the
        0.2 s plan, 0.53-0.55 at 0.3 s, 0.69-0.73 at 0.4 s: TALOS cancelling at 0.4 s gave a
        realised-input error of 2.53 mm, G1 cancelling at 0.3 s 4.07 mm and an 88 mm cCoP jump,
        against 0.08-0.13 mm for either cancelling at 0.2 s or earlier; taking the step from
        0.3 s gives 0.31 mm on TALOS, 1.78 mm on G1, its own first step's figure).

        A second stop changes nothing: the first one's last step stands. (The walk's own end is
        a stop at its last lift-off; an emergency stop later in that step used to add a step the
        walk never takes, and the MPC went infeasible: 5 of 540 envelope runs.)"""
        if self.stopped:
            return
        self.stopped = True
        self.v_cmd = np.zeros(2)
        ph = self.timing.phase_at(t)
        if ph.kind == "stand" and self._weight_shift_under_way(t):
            self.timing.stop_step = 0  # the first step is the last
        elif ph.kind == "stand":
            self.timing.t_start = math.inf
        elif ph.kind == "single" and self._progress_at_plan(t, ph) < STOP_LATE:
            self.timing.stop_step = ph.step
        elif ph.kind in ("single", "double"):
            self.timing.stop_step = ph.step + 1
            if ph.kind == "single":  # the foot in the air lands where planned (no target jump)
                self._freeze_step = ph.step

    def _next_plan_time(self, t: float) -> float:
        """The first MPC grid instant after ``t`` [s] (t itself if no plan was made yet): where
        a stop asked at t acts (at a grid instant the plan there has solved already)."""
        plan = self.plan
        if plan is None:
            return t
        t_mpc = self.config.t_mpc
        return plan.t0 + (math.floor((t - plan.t0) / t_mpc + 1e-9) + 1) * t_mpc

    def _progress_at_plan(self, t: float, ph) -> float:
        """The single support ph's progress in [0, inf) at the plan a stop at t acts at."""
        return (self._next_plan_time(t) - ph.t_begin) / self.config.t_single

    def _weight_shift_under_way(self, t: float) -> bool:
        """True when the current plan's reference DCM at the plan a stop at ``t`` [s] acts at
        (the first grid instant after t: a stop asked at a grid instant acts at the next plan on
        MuJoCo, which solves first) is past WEIGHT_SHIFT_STEP of the way from the midpoint of
        the feet to the first stance foot G_0 (projected on the segment between them)."""
        plan = self.plan
        if plan is None:
            return False
        x_ref, _ = plan.reference_at(self._next_plan_time(t))
        xi = x_ref[:, 0] if self.model.model == "pdxp" else dcm(x_ref[:, 0], x_ref[:, 1],
                                                                 self.model.omega)
        g0, g_swing = self.schedule.positions[0], self.schedule.positions[-1]
        mid, half_way = 0.5 * (g0 + g_swing), 0.5 * (g0 - g_swing)
        progress = float((xi - mid) @ half_way / (half_way @ half_way))
        return progress > WEIGHT_SHIFT_STEP

    # ---------------------------------------------------------------- solve
    def solve(
        self, t: float, x_measured: np.ndarray, feet: dict[str, np.ndarray] | None = None
    ) -> Plan:
        """Plan from the measured state at ``t`` [s].

        Args:
            t: current time [s] (call every t_mpc, on the grid t_start + k t_mpc).
            x_measured: measured state, shape (2, n), rows x, y (pcc: (c, cdot); pdxp: (xi, p_c)).
            feet: optional measured positions (2,) of feet in contact, by name; they replace the
                landed footsteps of the schedule.

        Returns:
            The new plan, or after a failure the previous plan (status and cause of this cycle,
            ``feasible=False``); ``n_infeasible`` counts failures.
        """
        t0 = time.perf_counter()
        x_meas = np.asarray(x_measured, dtype=float).reshape(2, self.n)
        self._check_grid(t)
        ph = self.timing.phase_at(t)
        b = ph.base
        self._update_footsteps(ph, feet)
        frozen = self._frozen_landing(t, ph)
        self._u_prev = self._previous_input(t)

        sa = self._support_arrays(self._sample_supports(t), b)
        sols, problems, statuses = [], [], []
        for ax in (0, 1):
            problem = self._assemble(ax, x_meas[ax], sa, b, frozen)
            problems.append(problem)
            z, status = self._solve_axis(ax, problem)
            statuses.append(status)
            sols.append(z)
        self.n_solves += 1

        failures = []
        for ax in (0, 1):
            viol = diagnose.violations(problems[ax], sols[ax], self._slices, self._rows)
            if not solve.accepted(statuses[ax], max(viol.values()), self._tol, sols[ax]):
                failures.append((ax, statuses[ax], viol))
        us = (time.perf_counter() - t0) * 1e6
        if failures:
            return self._fail(t, x_meas, failures, problems, us)
        return self._accept(t, b, sols, statuses, us)

    def _solve_axis(self, ax: int, problem) -> tuple[np.ndarray, object]:
        """The exact dual active-set solve, warm-started from last cycle's active rows; ProxQP
        (counted in ``n_fallbacks``) when it does not return a checked optimum."""
        # imported here: dual loads numba, which building the CLI must not (tests/layout)
        from controller.walking import dual

        st, z, _, rows, nu, _ = dual.solve(problem, *self._active[ax], tol=dual.TOL)
        if st == dual.OPTIMAL:
            self.n_exact += 1
            ineq = problem[3][rows] != problem[4][rows]
            self._active[ax] = (rows[ineq], nu[ineq])
            return z, proxqp.QPSolverOutput.PROXQP_SOLVED
        self.n_fallbacks += 1
        self._active[ax] = (np.zeros(0, dtype=np.int64), np.zeros(0))
        qp = self._qps[ax]
        if qp is None:
            self._qps[ax] = qp = solve.new_qp(self.config, self.nz, self.n_in, problem)
        else:
            solve.resolve(qp, self.config, problem)
        return np.array(qp.results.x), qp.results.info.status

    def _check_grid(self, t: float) -> None:
        cfg = self.config
        if math.isfinite(self.timing.t_start):
            r = (t - self.timing.t_start) / cfg.t_mpc
            if abs(r - round(r)) > 1e-6:
                raise MPCError(
                    f"solve: t = {t!r} s is off the MPC grid t_start + k t_mpc "
                    f"(t_start = {self.timing.t_start} s, t_mpc = {cfg.t_mpc} s)"
                )

    def _update_footsteps(self, ph, feet: dict[str, np.ndarray] | None) -> None:
        """Measured feet replace the landed footsteps; unplanned ones get nominal guesses."""
        b = ph.base
        pos = self.schedule.positions
        if feet:
            landed = (b - 1, b) if ph.kind != "single" else (b,)
            for i in landed:
                name = self.timing.foot_of(i)
                if name in feet:
                    pos[i] = np.asarray(feet[name], dtype=float)
        for i in range(b + 1, b + self.nf + 1):  # initial guesses for unplanned footsteps
            if i not in pos:
                pos[i] = pos[i - 1] + np.array([self._nominal_step(i, 0), self._nominal_step(i, 1)])

    def _frozen_landing(self, t: float, ph) -> np.ndarray | None:
        """The planned landing of the swing foot once it is too close to touch-down to move."""
        b = ph.base
        if (
            ph.kind == "single"
            and (ph.t_end - t <= self.config.freeze_before_landing + 1e-9
                 or ph.step == self._freeze_step)
            and self.plan is not None
            and (b + 1) in self._planned
        ):
            return self._planned[b + 1]
        return None

    def _previous_input(self, t: float) -> np.ndarray | None:
        """The previous plan's u_ref at t (smoothness cost), None off its grid or without one."""
        if self.plan is None:
            return None
        try:
            return self.plan.reference_at(t)[1] if self.plan.tau else None
        except MPCError:
            return None

    def _accept(self, t: float, b: int, sols, statuses, us: float) -> Plan:
        """The new plan from both axes' solutions; its footsteps become the schedule's."""
        cfg, pos = self.config, self.schedule.positions
        u_ref = np.stack([s[: self.N] for s in sols])
        x0 = np.stack([s[self.N + self.nf :] for s in sols])
        steps = []
        self._planned = {}
        for i in range(1, self.nf + 1):
            m = b + i
            p = np.array([sols[0][self.N + i - 1], sols[1][self.N + i - 1]])
            pos[m] = p
            self._planned[m] = p
            if self.timing.is_real(m) and self.timing.t_land(m) < t + self.N * cfg.t_mpc:
                steps.append(Footstep(m, self.timing.foot_of(m), p.copy(), self.timing.t_land(m)))
        status = "solved" if solve.exact(statuses) else "solved (max_iter, feasible)"
        self.plan = self._make_plan(t, status, True, None, us, u_ref, x0, tuple(steps))
        return self.plan

    def _make_plan(self, t, status, feasible, cause, us, u_ref, x0, steps) -> Plan:
        return Plan(
            t0=t,
            status=status,
            feasible=feasible,
            cause=cause,
            solve_us=us,
            u_ref=u_ref,
            x_ref0=x0,
            footsteps=steps,
            t_mpc=self.config.t_mpc,
            tau=self.tau,
            a_tau=self._a_tau,
            b_tau=self._b_tau,
            hold="dcm" if self.model.model == "pcc" else "capture",
            omega=self.model.omega,
            gamma=self.model.gamma,
        )

    def _fail(self, t, x_meas, failures, problems, us) -> Plan:
        """Count the failure, record its cause, and keep the previous plan (or, on the first
        cycle, hold the measured state's capture point clipped into the current support)."""
        self.n_infeasible += 1
        cause = diagnose.failure_cause(failures, problems, self._slices, self._rows)
        self.last_failure = f"t = {t:.3f} s: {cause}"
        status = diagnose.failure_status(failures)
        if self.plan is not None:
            return replace(self.plan, status=status, feasible=False, cause=cause, solve_us=us)
        if self.model.model == "pcc":
            lo, hi = self.schedule.support_box(t)
            cap = dcm(x_meas[:, 0], x_meas[:, 1], self.model.omega)
        else:
            lo, hi = self.schedule.instant_support_box(t)
            cap = x_meas[:, 0]
        u = np.clip(cap, lo, hi)
        u_ref = np.repeat(u[:, None], self.N, axis=1)
        self.plan = self._make_plan(t, status, False, cause, us, u_ref, x0=x_meas.copy(), steps=())
        return self.plan
