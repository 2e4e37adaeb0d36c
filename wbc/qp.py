"""One ProxQP dense problem per contact mode, allocated once, updated and warm-started each tick.

Decision variables x = [vdot (nv), f (12 per stance sole)]: joint accelerations (Pinocchio
order) and the world-frame force (3,) N at each of the 4 corners of each stance sole (soles in
`types.SIDES` order). Torques are outputs, so the only dynamics rows are the 6 floating-base rows.

    equality   M_b vdot - (J_c^T f)_b = -nle_b                       (6)
               J_s vdot = -Jdot_s v - kd_contact J_s v               (6 per stance sole)
    inequality f_floor <= f_z <= f_cap, |f_x|, |f_y| <= mu f_z      (5 rows per corner)
               -tau_max <= (M vdot + nle - J_c^T f)_act + D (qdot + h vdot)_act <= tau_max

f_cap and f_floor are per sole and per tick: WBCConfig.f_max and f_min unless the command
caps (WBCCommand.fz_max) or floors (fz_min) the sole's load, f_min <= f_floor <= f_cap.

Most ticks no inequality binds, and then the optimum is the equality-constrained one: each tick
solves the KKT system directly and checks every inequality row (`solve_fast`, wbc.kkt). After a
tick whose solution held active rows, the next first tries those rows again (`solve_binding`,
at most BINDING_SOLVES solves, the same acceptance), since they mostly bind again.
If one is violated, `solve_active` guesses the active rows, starting from the last solution's:
it holds them as equalities, adds the most violated other row or drops the held row whose
multiplier has the wrong sign, and stops when the KKT conditions hold (exact: the other rows
hold and the multipliers have their signs) or after ACTIVE_SOLVES solves. Else ProxQP
solves the problem without the torque rows (`solve_free`), which are
rarely active and most of the inequality rows; only when the resulting torques leave their limits
does the controller solve the whole problem (`solve`). Each is the same strictly convex problem
whenever the rows it leaves out are inactive at its solution, so nothing is approximated.
"""

from __future__ import annotations

import numpy as np

from controller.qp_backend import proxqp
from wbc import kkt
from wbc.types import SIDES

KKT_TOL = 1e-9  # N (force rows) or N m (torque rows) granted to the inequality rows by solve_fast
MAX_ACTIVE = 24  # rows solve_active holds as equalities at most (11 seen in single support)
ACTIVE_SOLVES = 8  # KKT solves solve_active tries before ProxQP (each ~15 us, ProxQP ~500 us)
# KKT solves solve_binding tries, from the last tick's active rows, before the fast path: a row
# that bound last tick mostly binds again (then 1 solve instead of the refused fast path's + 1)
BINDING_SOLVES = 2
# ProxQP's primal / dual infeasibility thresholds: its defaults (1e-4) called a feasible
# double-support QP primal infeasible after 8 iterations (a load step onto a landed sole,
# tests/wbc/data/warm_rows_astray.npz; an LP solver finds it feasible): at 1e-8 it is solved in 12
INFEASIBLE_TOL = 1e-8


def friction_rows(mu: float) -> np.ndarray:
    """Rows (5, 3) on a corner force (fx, fy, fz): fz, fx - mu fz, -fx - mu fz, +-fy - mu fz."""
    return np.array([[0.0, 0.0, 1.0], [1.0, 0.0, -mu], [-1.0, 0.0, -mu],
                     [0.0, 1.0, -mu], [0.0, -1.0, -mu]])


class ModeQP:
    """Buffers (H, g, A, b, C, l, u) and the ProxQP solver of one contact mode.

    stance: tuple of sides in SIDES order; nv: velocity dimension; nu: actuated joints.
    Row layout of C: 20 friction/unilateral rows per stance sole, then nu torque rows.
    """

    def __init__(self, stance: tuple[str, ...], nv: int, nu: int, cfg):
        self.stance = tuple(s for s in SIDES if s in stance)
        self.nv, self.nu, self.nf = nv, nu, 12 * len(self.stance)
        self.n, self.n_eq = nv + self.nf, 6 + 6 * len(self.stance)
        self.n_fric = 20 * len(self.stance)
        self.n_in = self.n_fric + nu
        self.H, self.g = np.zeros((self.n, self.n)), np.zeros(self.n)
        self.A, self.b = np.zeros((self.n_eq, self.n)), np.zeros(self.n_eq)
        self.C = np.zeros((self.n_in, self.n))
        self.l, self.u = np.zeros(self.n_in), np.zeros(self.n_in)
        self._friction(cfg)
        # the whole problem is used on few ticks, so its previous result may be seconds old: it
        # starts from ProxQP's equality-constrained initial guess instead of warm-starting
        self.qp = _Workspace(self.n, self.n_eq, self.n_in, cfg, warm=False)
        self.qp_free = _Workspace(self.n, self.n_eq, self.n_fric, cfg, warm=True)
        self.x = np.zeros(self.n)
        self.kkt = kkt.KKTBuffers(self.n, nv, self.n_eq)
        self._fast_outcome = kkt.ACCEPTED
        self._fast = kkt.kkt_solver(self.H, self.g, self.A, self.b, self.C, self.l, self.u,
                                    KKT_TOL, self.kkt, self.x, self.n_fric)
        self.active = kkt.ActiveSet(self.n, nv, self.n_eq, MAX_ACTIVE, self.n_in)
        self.binding = False  # the last solution held active rows (not the fast path's)

    def _friction(self, cfg) -> None:
        """Constant rows of the friction pyramids and normal-force bounds (world, flat ground)."""
        rows = friction_rows(cfg.mu)
        lo = np.array([cfg.f_min, -np.inf, -np.inf, -np.inf, -np.inf])
        hi = np.array([cfg.f_max, 0.0, 0.0, 0.0, 0.0])
        for k in range(4 * len(self.stance)):
            r, col = 5 * k, self.nv + 3 * k
            self.C[r:r + 5, col:col + 3] = rows
            self.l[r:r + 5], self.u[r:r + 5] = lo, hi

    def set_fz_bounds(self, side: str, floor: float, cap: float) -> None:
        """Lower and upper bounds N of the 4 corner normal forces of stance sole `side`."""
        rows = slice(20 * self.stance.index(side), 20 * (self.stance.index(side) + 1), 5)
        self.l[rows], self.u[rows] = floor, cap

    def solve_binding(self) -> bool:
        """If the last solution held active rows: x <- the optimum by the active set started
        from them, at most BINDING_SOLVES KKT solves; True once the KKT conditions hold (the
        same acceptance as solve_active). False (nothing decided) otherwise: the caller goes
        on with solve_fast."""
        if not (self.binding and self.active.k > 0):
            return False
        return self._active_set(BINDING_SOLVES)

    def solve_fast(self) -> bool:
        """x <- the equality-constrained optimum; True if it satisfies every inequality row
        (torque rows included) to KKT_TOL, i.e. it is the whole problem's optimum (wbc.kkt)."""
        self._fast_outcome = self._fast()  # kkt.kkt_solve on this mode's buffers
        self.binding = False
        return self._fast_outcome == kkt.ACCEPTED

    def solve_active(self) -> bool:
        """After a refused solve_fast (x its equality-constrained optimum): x <- the optimum by
        a guess-and-check active set started from the last solution's active rows (or, with
        none, from solve_fast's x), at most ACTIVE_SOLVES KKT solves; if the last rows fail,
        once more from solve_fast's x; True once the whole problem's KKT conditions hold to
        KKT_TOL (wbc.kkt.active_set_iterate)."""
        if self._fast_outcome == kkt.SINGULAR:  # H, A or the data unusable: ProxQP decides
            return False
        warm = self.active.k > 0
        if self._active_set(ACTIVE_SOLVES, start_at_x=not warm):
            return True
        if not warm:
            return False
        # the last tick's rows led astray (a load the command moved between soles): once more
        # from the equality-constrained optimum, before ProxQP
        self.active.k = 0
        self._fast_outcome = self._fast()
        return self._fast_outcome != kkt.SINGULAR and self._active_set(ACTIVE_SOLVES,
                                                                       start_at_x=True)

    def _active_set(self, solves: int, start_at_x: bool = False) -> bool:
        """wbc.kkt.active_set_iterate on this mode's buffers from its active rows, at most
        `solves` KKT solves; True (and `binding`) when it met the KKT conditions."""
        self.binding = kkt.active_set_iterate(
            self.H, self.g, self.A, self.b, self.C, self.l, self.u, KKT_TOL, self.active,
            self.x, self.n_fric, solves, start_at_x=start_at_x) == kkt.ACCEPTED
        return self.binding

    def solve(self) -> tuple[bool, str, int]:
        """Solve the whole problem; x <- solution. Returns (ok, ProxQP status name,
        iterations); ok requires PROXQP_SOLVED and finite x."""
        return self._result(self.qp.solve(self.H, self.g, self.A, self.b, self.C, self.l,
                                          self.u))

    def solve_free(self) -> tuple[bool, str, int]:
        """solve() without the torque rows (the first n_fric rows of C are a contiguous view)."""
        k = self.n_fric
        return self._result(self.qp_free.solve(self.H, self.g, self.A, self.b, self.C[:k],
                                               self.l[:k], self.u[:k]))

    def _result(self, results) -> tuple[bool, str, int]:
        info = results.info
        self.x[:] = results.x
        ok = info.status == proxqp.QPSolverOutput.PROXQP_SOLVED and bool(np.isfinite(self.x).all())
        if ok:  # the next tick's solve_binding and solve_active try these rows
            self.active.take(self.C, self.l, self.u, self.x, results.z)
        self.binding = ok
        return ok, info.status.name, int(info.iter)


class _Workspace:
    """One ProxQP dense workspace with WBCConfig cfg's tolerances: init on the first solve,
    update afterwards; warm-started from its previous result if `warm`."""

    def __init__(self, n: int, n_eq: int, n_in: int, cfg, warm: bool):
        self.qp = proxqp.dense.QP(n, n_eq, n_in)
        st = self.qp.settings
        st.eps_abs, st.eps_rel, st.max_iter = cfg.eps_abs, cfg.eps_rel, cfg.max_iter
        st.eps_primal_inf = st.eps_dual_inf = INFEASIBLE_TOL
        st.verbose = False
        self.warm, self.started = warm, False

    def solve(self, *args):
        """ProxQP results of the problem (H, g, A, b, C, l, u)."""
        if self.started:
            self.qp.update(*args, update_preconditioner=False)
        else:
            self.qp.init(*args)
        self.qp.solve()
        if self.warm and not self.started:
            # Warm start from the previous result only once there is one: set before the first
            # solve, every later solve is about twice as slow (and reportedly may crash).
            self.qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self.started = True
        return self.qp.results
