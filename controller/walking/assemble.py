"""Per-axis QP of the robust walking MPC (thesis ch. 6): layout, prediction, constraints and cost.

Decision vector z = (u_ref(0..N-1), footsteps G_{b+1..b+nf}, x_ref(0)), nz = N + nf + n. The
constraint rows are grouped in ``FAMILIES`` (cCoP support, kinematic box, terminal capturability,
stepping area, initial Mayne set); their count and order never change, so ProxQP's problem is
built once and only updated (see ``controller.walking.mpc`` for the constraint definitions).
"""

from __future__ import annotations

import math

import numpy as np

from controller.models import capture_point, dcm
from controller.walking.config import MPCError, z_facets
from controller.walking.schedule import SupportSet

__all__ = ["BIG", "FAMILIES", "QPAssembly"]

BIG = 1e20  # an absent bound for ProxQP
FAMILIES = ("cop", "kinematic", "terminal", "stepping", "initial")


def _difference_rows(nf: int, nz: int, col: int) -> np.ndarray:
    """Rows (nf, nz) mapping z to G_{b+i} - G_{b+i-1} (G_b itself for i = 1, a parameter)."""
    R = np.zeros((nf, nz))
    for i in range(nf):
        R[i, col + i] = 1.0
        if i:
            R[i, col + i - 1] = -1.0
    return R


class QPAssembly:
    """Builds the per-axis QP (H, g, C, l, u) of ``RobustWalkingMPC`` (a mixin: it uses the MPC's
    model, config, tightening, schedule, timing, v_cmd and previous input)."""

    # ---------------------------------------------------------------- fixed structure
    def _build_layout(self) -> None:
        """Dimensions and row families; then the prediction and the static parts."""
        config = self.config
        self.N = config.horizon
        self.nf = math.ceil(self.N * config.t_mpc / config.t_step) + 1
        self.nz = self.N + self.nf + self.n
        self._facets = [z_facets(t.z_vertices, config.max_facets) for t in self.tight]
        # cop rows per sample: pcc u_ref(j); pdxp u_ref(j), p_c(j), p_c(j + 1)
        self.n_cop_q = 1 if self.model.model == "pcc" else 3
        self.n_kin = self.N + 1 if self.model.model == "pcc" else 0
        n_z = max(f.shape[0] for f, _ in self._facets)
        self._rows = {
            "cop": self.n_cop_q * self.N,
            "kinematic": self.n_kin,
            "terminal": 1,
            "stepping": self.nf,
            "initial": n_z,
        }
        self.n_in = sum(self._rows.values())
        self._slices = {}
        i = 0
        for name in FAMILIES:
            self._slices[name] = slice(i, i + self._rows[name])
            i += self._rows[name]
        self._build_prediction()
        self._build_static()

    def _build_prediction(self) -> None:
        """Condensed prediction x_ref(j) = Phi_j x_ref(0) + Gam_j u, as maps X[j] (n, nz)."""
        a, b = self.model.discretise(self.config.t_mpc)
        N, nf, n = self.N, self.nf, self.n
        X = np.zeros((N + 1, n, self.nz))
        X[0, :, N + nf :] = np.eye(n)
        for j in range(N):
            X[j + 1] = a @ X[j]
            X[j + 1, :, j] += b
        self._X = X
        w = self.model.omega
        if self.model.model == "pcc":
            self._vel = X[1:, 1, :]  # cdot(j), j = 1..N
            self._com = X[:, 0, :]
            self._term = dcm(X[N, 0, :], X[N, 1, :], w)
        else:
            self._vel = (X[1:, 0, :] - X[:-1, 0, :]) / self.config.t_mpc
            self._com = np.zeros((0, self.nz))
            self._term = capture_point(X[N, 0, :], X[N, 1, :], w, float(self.model.gamma))

    def _initial_rows(self, ax: int) -> tuple[np.ndarray, np.ndarray]:
        """Z's facets (F, g) of axis ``ax`` padded with copies of the first to the fixed row count
        (the two axes may have different facet counts, the QP has one)."""
        F, g = self._facets[ax]
        pad = self._rows["initial"] - F.shape[0]
        F_full = np.vstack([F, np.repeat(F[:1], pad, axis=0)])
        g_full = np.concatenate([g, np.repeat(g[:1], pad)])
        return F_full, g_full

    def _build_static(self) -> None:
        """The parts of C and of the cost that never change (fixed dimensions, fixed structure).

        Per cycle only the footstep columns of the support-dependent rows, the bounds, the
        cCoP-centre cost term and the linear cost term change.
        """
        self._C_static = [self._static_constraints(ax) for ax in (0, 1)]
        self._build_support_rows()
        self._build_static_cost()

    def _static_constraints(self, ax: int) -> np.ndarray:
        N, nf, X = self.N, self.nf, self._X
        C = np.zeros((self.n_in, self.nz))
        r = self._slices["cop"].start
        for j in range(N):
            C[r, j] = 1.0
            r += 1
            if self.n_cop_q == 3:
                C[r] = X[j, 1]
                C[r + 1] = X[j + 1, 1]
                r += 2
        C[self._slices["kinematic"]] = self._com
        C[self._slices["terminal"].start] = self._term
        r = self._slices["stepping"].start
        C[r : r + nf] = _difference_rows(nf, self.nz, N)
        C[self._slices["initial"], N + nf :] = -self._initial_rows(ax)[0]
        return C

    def _build_support_rows(self) -> None:
        """Sample index of each cop / kinematic / terminal row, and which cop rows bound the input
        u_ref rather than the state p_c (pdxp)."""
        N = self.N
        rows_sample = []
        for j in range(N):
            rows_sample += [j] if self.n_cop_q == 1 else [j, N + j, j]
        if self.n_kin:
            rows_sample += [*range(N), N - 1]
        rows_sample.append(N - 1)
        self._sup_rows = np.arange(self._slices["terminal"].stop)
        self._sup_sample = np.array(rows_sample)
        self._cop_is_input = np.array([True] * N if self.n_cop_q == 1 else [True, False, False] * N)

    def _build_static_cost(self) -> None:
        """Velocity, smoothness (without the first row), steps and x_ref(0) terms."""
        N, nf, nz, n = self.N, self.nf, self.nz, self.n
        wts = self.config.weights
        rs = [self._vel]
        ws = [np.full(N, wts.velocity)]
        R = np.zeros((N - 1, nz))
        for j in range(1, N):
            R[j - 1, j], R[j - 1, j - 1] = 1.0, -1.0
        rs.append(R)
        ws.append(np.full(N - 1, wts.smooth))
        rs.append(_difference_rows(nf, nz, N))
        ws.append(np.full(nf, wts.step))
        R = np.zeros((n, nz))
        R[:, N + nf :] = np.eye(n)
        rs.append(R)
        # the pcc velocity is weighted as a position through 1/omega
        s2 = 1.0 / self.model.omega**2 if self.model.model == "pcc" else 1.0
        ws.append(wts.x0 * np.array([1.0, s2]))
        self._R_static = np.vstack(rs)
        self._w_static = np.concatenate(ws)
        self._H_static = self._R_static.T @ (self._w_static[:, None] * self._R_static)
        self._H_static += 1e-10 * np.eye(nz)
        self._e0 = np.zeros(nz)
        self._e0[0] = 1.0

    # ---------------------------------------------------------------- per cycle
    def _sample_supports(self, t: float) -> list[SupportSet]:
        """pcc: the support of each sample j (constant over it: samples are aligned with the
        phases), N sets. pdxp: the instant supports at the end (t_{j+1}-) of each sample, then at
        its start (t_j+), 2N sets."""
        T, N = self.config.t_mpc, self.N
        sch = self.schedule
        if self.model.model == "pcc":
            return [sch.support(t + (j + 0.5) * T) for j in range(N)]
        ends = [sch.instant_support(t + (j + 1) * T, left=True) for j in range(N)]
        return ends + [sch.instant_support(t + j * T) for j in range(N)]

    def _support_arrays(self, sups: list[SupportSet], b: int):
        """Per set: decision-footstep weights W (S, nf), parameter centre (S, 2) and box
        offsets lo, hi (S, 2) (S = N for pcc, 2N for pdxp; the first N are the cost centres)."""
        S, nf = len(sups), self.nf
        W = np.zeros((S, nf))
        par = np.zeros((S, 2))
        lo = np.empty((S, 2))
        hi = np.empty((S, 2))
        pos = self.schedule.positions
        for j, sup in enumerate(sups):
            for i, w in sup.weights.items():
                if i <= b:
                    par[j] += w * pos[i]
                else:
                    k = i - b
                    if k > nf:
                        raise MPCError(f"schedule: footstep G_{i} beyond the {nf} planned ones")
                    W[j, k - 1] += w
            lo[j], hi[j] = sup.lo, sup.hi
        return W, par, lo, hi

    def _assemble(self, ax: int, x_meas: np.ndarray, sa, b: int, frozen):
        """(H, g, C, l, u) of one axis for this cycle."""
        C = self._C_static[ax].copy()
        lo = np.full(self.n_in, -BIG)
        hi = np.full(self.n_in, BIG)
        self._support_bounds(ax, sa, C, lo, hi)
        self._stepping_bounds(ax, b, frozen, lo, hi)
        # initial (Mayne et al. 2005): F (x_meas - x_ref(0)) <= g
        F_full, g_full = self._initial_rows(ax)
        hi[self._slices["initial"]] = g_full - F_full @ x_meas - self.config.solver_margin
        H, g_vec = self._cost(ax, x_meas, sa, b)
        return H, g_vec, C, lo, hi

    def _support_bounds(self, ax: int, sa, C, lo, hi) -> None:
        """cop, kinematic and terminal rows: the support of their sample shrunk by the margin."""
        cfg, N, nf = self.config, self.N, self.nf
        tg = self.tight[ax]
        W, par, slo, shi = sa
        margin = cfg.solver_margin
        js = self._sup_sample
        rows = self._sup_rows
        C[rows, N : N + nf] = -W[js]
        base_lo = slo[js, ax] + par[js, ax]
        base_hi = shi[js, ax] + par[js, ax]
        m = np.empty(len(rows))
        sl_cop, sl_kin, sl_term = (self._slices[k] for k in ("cop", "kinematic", "terminal"))
        if self.model.model == "pcc":
            m[sl_cop] = tg.pc
            m[sl_term] = max(tg.pc, tg.xi)
        else:
            m[sl_cop] = np.where(self._cop_is_input, tg.pc_des, tg.pc)
            m[sl_term] = max(tg.pc, tg.pc_des, tg.xi)
        lo[rows] = base_lo + m + margin
        hi[rows] = base_hi - m - margin
        if self.n_kin:  # CoM within com_max (shrunk by its bound) of the support centre
            centre = 0.5 * (base_lo[sl_kin] + base_hi[sl_kin])
            kin_m = cfg.com_max[ax] - tg.c - margin
            lo[sl_kin], hi[sl_kin] = centre - kin_m, centre + kin_m

    def _stepping_bounds(self, ax: int, b: int, frozen, lo, hi) -> None:
        """Stepping area of G_{b+i} - G_{b+i-1} (G_b a parameter); a frozen landing is fixed."""
        r = self._slices["stepping"].start
        for i in range(1, self.nf + 1):
            slo_i, shi_i = self._step_box(b + i, ax)
            off = self.schedule.positions[b][ax] if i == 1 else 0.0
            lo[r + i - 1], hi[r + i - 1] = slo_i + off, shi_i + off
        if frozen is not None:
            lo[r] = hi[r] = frozen[ax]

    def _cost(self, ax: int, x_meas: np.ndarray, sa, b: int):
        """(H, g) of the cost: static terms, cCoP near the support centres, smoothness from the
        previous plan's current input."""
        N, nf = self.N, self.nf
        wts = self.config.weights
        W, par, slo, shi = sa
        r_static = np.concatenate(
            [
                np.full(N, self.v_cmd[ax]),
                np.zeros(N - 1),
                [self.schedule.positions[b][ax] + self._nominal_step(b + 1, ax)]
                + [self._nominal_step(b + i, ax) for i in range(2, nf + 1)],
                x_meas,
            ]
        )
        g_vec = -(self._R_static.T @ (self._w_static * r_static))
        R_cop = np.zeros((N, self.nz))
        R_cop[:, :N] = np.eye(N)
        R_cop[:, N : N + nf] = -W[:N]
        t_cop = par[:N, ax] + 0.5 * (slo[:N, ax] + shi[:N, ax])
        H = self._H_static + wts.cop * (R_cop.T @ R_cop)
        g_vec -= wts.cop * (R_cop.T @ t_cop)
        if self._u_prev is not None:
            H = H + wts.smooth * np.outer(self._e0, self._e0)
            g_vec -= wts.smooth * self._u_prev[ax] * self._e0
        return H, g_vec

    def _step_box(self, m: int, ax: int) -> tuple[float, float]:
        cfg = self.config
        if ax == 0:
            return cfg.step_x
        w0, w1 = cfg.step_width
        return (w0, w1) if self.timing.foot_of(m) == "left" else (-w1, -w0)

    def _nominal_step(self, m: int, ax: int) -> float:
        cfg = self.config
        real = self.timing.is_real(m)
        v = self.v_cmd[ax] if real else 0.0
        d = v * cfg.t_step
        if ax == 1:
            d += cfg.nominal_width if self.timing.foot_of(m) == "left" else -cfg.nominal_width
        lo, hi = self._step_box(m, ax)
        return min(hi, max(lo, d))
