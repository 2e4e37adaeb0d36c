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

Solved with ProxSuite ProxQP (dense), one QP per axis built once with fixed dimensions and
updated every cycle (only entries change when the step phase moves the sample/foot assignment),
warm-started from the previous primal-dual solution.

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
from dataclasses import dataclass, field, replace

import numpy as np
from proxsuite import proxqp
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from controller.errors import BoundwalkError
from controller.models import CoMModel, Gains, closed_loop, jury_violations
from controller.walking.schedule import (
    FEET,
    ContactSchedule,
    GaitTiming,
    SupportSet,
    other_foot,
)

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

_BIG = 1e20  # an absent bound for ProxQP
_VIOL_TOL = 1e-6  # [m] violation accepted from the solver (absorbed by MPCConfig.solver_margin)
FAMILIES = ("cop", "kinematic", "terminal", "stepping", "initial")


class MPCError(BoundwalkError):
    """An invalid MPC configuration or call."""


class TighteningError(MPCError):
    """The declared uncertainty leaves an empty tightened set: the scenario must not start."""


# --------------------------------------------------------------------------------------------
# inputs: tightening margins and the set Z
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tightening:
    """Constraint-tightening margins of one axis, from the minimal RPI set Z (eqs. 4.9-4.14).

    Attributes:
        pc: bound of the realised cCoP error [m]: KZ + V for pcc (4.10), [0 1] Z for pdxp (4.13).
        c: bound of the CoM error [1 0] Z [m] (pcc; unused for pdxp).
        xi: bound of the DCM error [m]: [1 1/omega] Z for pcc, [1 0] Z for pdxp.
        z_vertices: vertices of Z in state coordinates, shape (m, n). A subset (inner
            approximation) is acceptable for the initial constraint: it is only more restrictive.
        pc_des: pdxp only: bound of the realised input error K Z + V on p_c_des [m]; None (the
            default) takes ``pc``.
    """

    pc: float
    c: float
    xi: float
    z_vertices: np.ndarray
    pc_des: float | None = None

    def __post_init__(self) -> None:
        if self.pc_des is None:
            object.__setattr__(self, "pc_des", self.pc)
        for name in ("pc", "c", "xi", "pc_des"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0.0:
                raise MPCError(f"Tightening.{name}: must be a finite bound >= 0 m, got {v!r}")
        z = np.asarray(self.z_vertices, dtype=float)
        if z.ndim != 2 or z.shape[0] < 1 or not np.all(np.isfinite(z)):
            raise MPCError(
                f"Tightening.z_vertices: need a finite (m, n) array, got shape {z.shape}"
            )
        object.__setattr__(self, "z_vertices", z)

    @classmethod
    def numeric(
        cls,
        model: CoMModel,
        tau: float,
        gains: Gains,
        u_peak: float,
        n_terms: int = 5000,
        n_dirs: int = 256,
    ) -> Tightening:
        """Numeric reference by brute-force summation of the series (4.17) (not the certificate).

        Bounds: sum_i |L A_K^i B| u_peak for L = [1 0], [1 1/omega] (pcc) / [0 1], [1 0] (pdxp),
        plus (1 + sum_i |K A_K^i B|) u_peak for the pcc cCoP and the pdxp input p_c_des. Vertices:
        the points sum_i A_K^i B sign(d^T A_K^i B) u_peak reached by the worst-case sequence of
        ``n_dirs`` directions d (points of Z, so their hull is an inner approximation).
        """
        if model.model not in ("pcc", "pdxp"):
            raise MPCError(f"model: the walking MPC needs pcc or pdxp, got {model.model!r}")
        a, b = model.discretise(tau)
        k_row = gains.row(model.model)
        a_k = closed_loop(a, b, k_row)
        bad = jury_violations(a_k)
        if bad:
            raise MPCError("gains: unstable closed loop, " + "; ".join(bad))
        terms = np.empty((n_terms, 2))
        v = b.copy()
        for i in range(n_terms):
            terms[i] = v
            v = a_k @ v

        def bound(row: np.ndarray) -> float:
            return float(np.abs(terms @ row).sum() * u_peak)

        ang = np.linspace(0.0, 2.0 * np.pi, n_dirs, endpoint=False)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        verts = np.sign(dirs @ terms.T) @ terms * u_peak
        if model.model == "pcc":
            pc = bound(k_row) + u_peak
            return cls(
                pc, bound(np.array([1.0, 0.0])), bound(np.array([1.0, 1.0 / model.omega])), verts
            )
        return cls(
            bound(np.array([0.0, 1.0])),
            0.0,
            bound(np.array([1.0, 0.0])),
            verts,
            pc_des=bound(k_row) + u_peak,
        )


def z_facets(vertices: np.ndarray, max_facets: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """H-representation F z <= g of the convex polygon with the given vertices (m, 2).

    With more than ``max_facets`` hull vertices, an evenly spread subset is kept (an inner
    approximation, which is safe for the initial constraint). A degenerate Z (a point or a
    segment) gives the matching equalities as pairs of inequalities.
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2:
        raise MPCError(f"z_vertices: the MPC needs 2-state vertices (m, 2), got shape {v.shape}")
    centre = v.mean(axis=0)
    _, sv, vt = np.linalg.svd(v - centre, full_matrices=False)
    scale = max(1.0, float(np.abs(v).max()))
    rank = int(np.sum(sv > 1e-12 * scale)) if v.shape[0] > 1 else 0
    if rank == 0:
        eye = np.eye(2)
        return np.vstack([eye, -eye]), np.concatenate([centre, -centre])
    if rank == 1:
        d, nrm = vt[0], vt[1]
        s = (v - centre) @ d
        f = np.array([nrm, -nrm, d, -d])
        g = np.array([nrm @ centre, -nrm @ centre, d @ centre + s.max(), -(d @ centre) - s.min()])
        return f, g
    hull = ConvexHull(v)
    idx = hull.vertices  # counter-clockwise in 2D
    if len(idx) > max_facets:
        keep = np.unique(np.round(np.linspace(0, len(idx), max_facets, endpoint=False)).astype(int))
        idx = idx[keep]
    p = v[idx]
    q = np.roll(p, -1, axis=0)
    e = q - p
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n, np.einsum("ij,ij->i", n, p)


# --------------------------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MPCWeights:
    """Cost weights (each multiplies a sum of squares over the horizon).

    Attributes:
        velocity: (cdot - v_cmd)^2 [1/(m/s)^2].
        cop: (u_ref - support centre)^2 [1/m^2].
        smooth: (u_ref(j) - u_ref(j-1))^2, including the previous plan's current u_ref [1/m^2].
        step: (step - nominal step)^2 [1/m^2].
        x0: (x_ref(0) - x_measured)^2, velocity scaled by 1/omega [1/m^2].
    """

    velocity: float = 1.0
    cop: float = 3.0
    smooth: float = 10.0
    step: float = 30.0
    x0: float = 1e-3


@dataclass(frozen=True)
class MPCConfig:
    """Robust walking MPC parameters (SI units).

    Attributes:
        t_mpc: MPC period T, also the sample of the piecewise-constant u_ref [s].
        horizon_steps: the horizon covers at least this many steps (t_single + t_double each).
        n_samples: horizon length N in samples; None derives it from ``horizon_steps``.
        t_single, t_double: single- and double-support durations [s], multiples of t_mpc, so
            each held cCoP sample lies in one contact phase (``solve`` is called on the grid
            t_start + k t_mpc).
        t_start: start of the first single support [s]; before it both feet are down.
        first_swing: ``"left"`` or ``"right"``.
        standing: no steps at all (both feet down forever).
        foot_size: foot rectangle (length along x, width along y) [m].
        step_x: forward distance of a footstep from the previous one (min, max) [m].
        step_width: lateral distance between feet (min, max) [m], > 0; the sign follows the foot
            (left foot at +y of the right one).
        nominal_width: nominal lateral distance between feet [m].
        com_max: kinematic box |c - support centre| <= com_max per axis (x, y) [m].
        v_cmd: commanded CoM velocity (x, y) [m/s].
        freeze_before_landing: the swing target is frozen this long before touch-down [s].
        weights: cost weights.
        max_facets: at most this many facets of Z in the initial constraint.
        eps_abs: ProxQP absolute accuracy.
        eps_infeasible: ProxQP primal / dual infeasibility thresholds.
        max_iter: ProxQP iteration limit.
        max_iter_in: ProxQP inner (semi-smooth Newton) iteration limit per outer iteration.
            ProxQP's default 1500 let one ill-conditioned cold retry after a stop take 555k
            inner iterations (10 s); with 100 the worst case is 1e5 (~2 s), and the slowest
            replan seen in the walks is 33 ms.
        warm_max_iter: iteration limit of the warm-started attempt; past it, one cold retry.
        solver_margin: every tightened bound is shrunk by this much more [m], so a solution
            accepted with a violation up to the same amount still meets the tightened set.
    """

    t_mpc: float = 0.1
    horizon_steps: float = 2.0
    n_samples: int | None = None
    t_single: float = 0.8
    t_double: float = 0.1
    t_start: float = 0.0
    first_swing: str = "right"
    standing: bool = False
    foot_size: tuple[float, float] = (0.20, 0.10)
    step_x: tuple[float, float] = (-0.25, 0.35)
    step_width: tuple[float, float] = (0.15, 0.35)
    nominal_width: float = 0.20
    com_max: tuple[float, float] = (0.30, 0.20)
    v_cmd: tuple[float, float] = (0.0, 0.0)
    freeze_before_landing: float = 0.1
    weights: MPCWeights = field(default_factory=MPCWeights)
    max_facets: int = 32
    eps_abs: float = 1e-7
    eps_infeasible: float = 1e-9
    max_iter: int = 1000
    max_iter_in: int = 100
    warm_max_iter: int = 100
    solver_margin: float = 1e-6

    @property
    def t_step(self) -> float:
        return self.t_single + self.t_double

    @property
    def horizon(self) -> int:
        """N, the number of MPC samples in the horizon."""
        if self.n_samples is not None:
            return int(self.n_samples)
        return math.ceil(self.horizon_steps * self.t_step / self.t_mpc - 1e-9)

    def validate(self) -> None:
        for name in ("t_mpc", "t_single", "t_double"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0.0:
                raise MPCError(f"{name}: must be a finite duration > 0 s, got {v!r}")
        for name in ("t_single", "t_double"):
            r = getattr(self, name) / self.t_mpc
            if abs(r - round(r)) > 1e-9 or round(r) < 1:
                raise MPCError(
                    f"{name}: {getattr(self, name)} s must be a multiple of t_mpc = {self.t_mpc} s "
                    "(a held cCoP sample must lie in one contact phase)"
                )
        if self.horizon < 2:
            raise MPCError(f"n_samples: the horizon needs >= 2 samples, got {self.horizon}")
        if not (0.0 < self.step_width[0] <= self.step_width[1]):
            raise MPCError(f"step_width: need 0 < min <= max, got {self.step_width}")
        if not self.step_x[0] <= self.step_x[1]:
            raise MPCError(f"step_x: need min <= max, got {self.step_x}")
        if not self.step_width[0] <= self.nominal_width <= self.step_width[1]:
            raise MPCError(
                f"nominal_width: {self.nominal_width} m outside step_width {self.step_width}"
            )
        if min(self.foot_size) <= 0.0 or min(self.com_max) <= 0.0:
            raise MPCError("foot_size, com_max: must be > 0 m")


@dataclass(frozen=True)
class Footstep:
    """A planned footstep: ``foot`` lands at ``position`` (2,) [m] at time ``t_land`` [s]."""

    index: int
    foot: str
    position: np.ndarray
    t_land: float


# --------------------------------------------------------------------------------------------
# the plan: reference between MPC samples
# --------------------------------------------------------------------------------------------


@dataclass
class Plan:
    """One MPC solution (or the previous one kept after a failure).

    Attributes:
        t0: time of x_ref(0) [s].
        status: ``"solved"``, ``"solved (max_iter, feasible)"`` (ProxQP's iteration limit, every
            constraint met), or ``"infeasible"`` / ``"max_iter"`` for a failure, which returns
            the previous plan's trajectory (shifted by the absolute time) with its own status.
        feasible: True when this cycle's QP was solved with every constraint satisfied.
        cause: for a failure, the violated constraint families and their violations.
        solve_us: wall time of the cycle (build + both QPs) [us].
        u_ref: cCoP references, shape (2, N) [m] (rows x, y).
        x_ref0: initial reference states, shape (2, n).
        footsteps: planned footsteps landing within the horizon.
        t_mpc, tau: MPC and feedback periods [s].
        a_tau, b_tau: exact ZOH matrices at tau (3.27), shapes (n, n), (n,).
        hold: after the horizon u_ref holds the capture point: ``"dcm"`` c + cdot/omega (pcc),
            ``"capture"`` xi + omega/gamma (xi - p_c) (pdxp).
        omega, gamma: model parameters [1/s].
    """

    t0: float
    status: str
    feasible: bool
    cause: str | None
    solve_us: float
    u_ref: np.ndarray
    x_ref0: np.ndarray
    footsteps: tuple[Footstep, ...]
    t_mpc: float
    tau: float
    a_tau: np.ndarray
    b_tau: np.ndarray
    hold: str  # how the reference continues after the horizon: "dcm" (pcc) or "capture" (pdxp)
    omega: float
    gamma: float | None
    _xs: list[np.ndarray] = field(default_factory=list, repr=False)
    _us: list[np.ndarray] = field(default_factory=list, repr=False)
    _hold_u: np.ndarray | None = field(default=None, repr=False)

    @property
    def ticks_per_sample(self) -> int:
        return round(self.t_mpc / self.tau)

    @property
    def t_end(self) -> float:
        """End of the planned horizon [s]; after it u_ref holds the capture point."""
        return self.t0 + self.u_ref.shape[1] * self.t_mpc

    def _tick(self, t: float) -> int:
        k = (t - self.t0) / self.tau
        kr = round(k)
        if kr < 0 or abs(k - kr) > 1e-6:
            raise MPCError(
                f"reference_at: t = {t!r} s is not on the feedback grid t0 + k tau "
                f"(t0 = {self.t0} s, tau = {self.tau} s, k >= 0)"
            )
        return kr

    def _u_at_tick(self, k: int, x: np.ndarray) -> np.ndarray:
        j = k // self.ticks_per_sample
        if j < self.u_ref.shape[1]:
            return self.u_ref[:, j]
        if self._hold_u is None:  # first tick after the horizon: x is x_ref at its end
            if self.hold == "dcm":
                self._hold_u = x[:, 0] + x[:, 1] / self.omega
            else:
                w, g = self.omega, float(self.gamma)
                self._hold_u = x[:, 0] + w / g * (x[:, 0] - x[:, 1])
        return self._hold_u

    def reference_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference at a feedback tick t = t0 + k tau: (x_ref (2, n), u_ref (2,)) [SI], rows x, y.

        x_ref is propagated tick by tick with the exact ZOH of period tau, x_ref(k+1) =
        A_tau x_ref(k) + B_tau u_ref(k) (eq. 3.38), u_ref being constant over each MPC sample; after
        the horizon u_ref holds the capture point of the horizon's end (terminal constraint).
        """
        k = self._tick(t)
        if not self._xs:
            self._xs.append(self.x_ref0.copy())
        while len(self._xs) <= k:
            i = len(self._xs) - 1
            x = self._xs[i]
            if len(self._us) <= i:
                self._us.append(self._u_at_tick(i, x).copy())
            u = self._us[i]
            self._xs.append(x @ self.a_tau.T + u[:, None] * self.b_tau[None, :])
        x = self._xs[k]
        if len(self._us) <= k:
            self._us.append(self._u_at_tick(k, x).copy())
        return x.copy(), self._us[k].copy()


# --------------------------------------------------------------------------------------------
# the MPC
# --------------------------------------------------------------------------------------------


class RobustWalkingMPC:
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
        if model.model not in ("pcc", "pdxp"):
            raise MPCError(f"model: the walking MPC needs pcc or pdxp, got {model.model!r}")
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

        self.N = config.horizon
        self.nf = math.ceil(self.N * config.t_mpc / config.t_step) + 1
        self.nz = self.N + self.nf + self.n
        self._facets = [z_facets(t.z_vertices, config.max_facets) for t in self.tight]
        # cop rows per sample: pcc u_ref(j); pdxp u_ref(j), p_c(j), p_c(j + 1)
        self.n_cop_q = 1 if model.model == "pcc" else 3
        self.n_kin = self.N + 1 if model.model == "pcc" else 0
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
        self._tol = max(config.solver_margin, _VIOL_TOL * 1e-3)
        self._qps: list[proxqp.dense.QP | None] = [None, None]
        self.plan: Plan | None = None
        self.n_solves = 0
        self.n_infeasible = 0
        self.last_failure: str | None = None
        self._u_prev: np.ndarray | None = None
        self._planned: dict[int, np.ndarray] = {}

    # ---------------------------------------------------------------- checks and setup
    def _check_tightening(self) -> None:
        cfg = self.config
        for ax, (t, name) in enumerate(zip(self.tight, "xy", strict=True)):
            h = self.half[ax]
            checks = [("cCoP", t.pc), ("DCM (terminal)", max(t.pc, t.xi))]
            if self.model.model == "pdxp":
                checks += [("desired cCoP", t.pc_des), ("capture point (terminal)", t.pc_des)]
            for what, bound in checks:
                if bound >= h:
                    raise TighteningError(
                        f"{what} tracking-error bound {bound:.4g} m (axis {name}) >= foot half-size"
                        f" {h:.4g} m (foot {cfg.foot_size[0]:.3g} x {cfg.foot_size[1]:.3g} m): the "
                        "tightened support P - (KZ + V) is empty; reduce the declared uncertainty"
                    )
            if self.model.model == "pcc" and t.c >= cfg.com_max[ax]:
                raise TighteningError(
                    f"CoM tracking-error bound {t.c:.4g} m (axis {name}) >= kinematic limit "
                    f"com_max {cfg.com_max[ax]:.4g} m: the tightened CoM set is empty"
                )
            nv = np.asarray(t.z_vertices).shape[1]
            if nv != self.n:
                raise MPCError(
                    f"Tightening.z_vertices (axis {name}): {nv} states, model has {self.n}"
                )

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
            self._term = X[N, 0, :] + X[N, 1, :] / w
        else:
            self._vel = (X[1:, 0, :] - X[:-1, 0, :]) / self.config.t_mpc
            self._com = np.zeros((0, self.nz))
            g = float(self.model.gamma)
            self._term = X[N, 0, :] + w / g * (X[N, 0, :] - X[N, 1, :])

    # ---------------------------------------------------------------- commands
    def set_velocity(self, vx: float, vy: float = 0.0) -> None:
        """Commanded CoM velocity [m/s] (ignored once stopped)."""
        if not self.stopped:
            self.v_cmd = np.array([vx, vy], dtype=float)

    def stop(self, t: float) -> None:
        """Emergency stop at ``t`` [s]: v_cmd = 0, the step in progress (if any) is finished, then
        no more steps; the terminal constraint keeps every plan capturable, so the MPC brings the
        robot to rest in the final double support."""
        self.stopped = True
        self.v_cmd = np.zeros(2)
        ph = self.timing.phase_at(t)
        if ph.kind == "stand":
            self.timing.t_start = math.inf
        elif ph.kind in ("single", "double"):
            self.timing.stop_step = ph.step

    # ---------------------------------------------------------------- problem assembly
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

    def _build_static(self) -> None:
        """The parts of C and of the cost that never change (fixed dimensions, fixed structure).

        Per cycle only the footstep columns of the support-dependent rows, the bounds, the
        cCoP-centre cost term and the linear cost term change.
        """
        N, nf, nz, n = self.N, self.nf, self.nz, self.n
        X = self._X
        wts = self.config.weights
        cs = []
        for ax in (0, 1):
            C = np.zeros((self.n_in, nz))
            r = self._slices["cop"].start
            for j in range(N):
                C[r, j] = 1.0
                r += 1
                if self.n_cop_q == 3:
                    C[r] = X[j, 1]
                    C[r + 1] = X[j + 1, 1]
                    r += 2
            sl = self._slices["kinematic"]
            C[sl] = self._com
            C[self._slices["terminal"].start] = self._term
            r = self._slices["stepping"].start
            for i in range(nf):
                C[r + i, N + i] = 1.0
                if i:
                    C[r + i, N + i - 1] = -1.0
            F, _ = self._facets[ax]
            nr = self._rows["initial"]
            F_full = np.vstack([F, np.repeat(F[:1], nr - F.shape[0], axis=0)])
            C[self._slices["initial"], N + nf :] = -F_full
            cs.append(C)
        self._C_static = cs
        # support-dependent rows: sample index of each cop / kinematic / terminal row
        rows_sample = []
        for j in range(N):
            rows_sample += [j] if self.n_cop_q == 1 else [j, N + j, j]
        if self.n_kin:
            rows_sample += [*range(N), N - 1]
        rows_sample.append(N - 1)
        self._sup_rows = np.arange(self._slices["terminal"].stop)
        self._sup_sample = np.array(rows_sample)
        # which cop rows bound the input (u_ref) rather than the state p_c (pdxp)
        self._cop_is_input = np.array([True] * N if self.n_cop_q == 1 else [True, False, False] * N)
        # static cost: velocity, smoothness (without the first row), steps, x_ref(0)
        rs, ws = [], []
        rs.append(self._vel)
        ws.append(np.full(N, wts.velocity))
        R = np.zeros((N - 1, nz))
        for j in range(1, N):
            R[j - 1, j], R[j - 1, j - 1] = 1.0, -1.0
        rs.append(R)
        ws.append(np.full(N - 1, wts.smooth))
        R = np.zeros((nf, nz))
        for i in range(nf):
            R[i, N + i] = 1.0
            if i:
                R[i, N + i - 1] = -1.0
        rs.append(R)
        ws.append(np.full(nf, wts.step))
        R = np.zeros((n, nz))
        R[:, N + nf :] = np.eye(n)
        rs.append(R)
        s2 = 1.0 / self.model.omega**2 if self.model.model == "pcc" else 1.0
        ws.append(wts.x0 * np.array([1.0, s2]))
        self._R_static = np.vstack(rs)
        self._w_static = np.concatenate(ws)
        self._H_static = self._R_static.T @ (self._w_static[:, None] * self._R_static)
        self._H_static += 1e-10 * np.eye(nz)
        self._e0 = np.zeros(nz)
        self._e0[0] = 1.0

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
        cfg, N, nf = self.config, self.N, self.nf
        tg = self.tight[ax]
        W, par, slo, shi = sa
        C = self._C_static[ax].copy()
        lo = np.full(self.n_in, -_BIG)
        hi = np.full(self.n_in, _BIG)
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

        # stepping area: G_{b+i} - G_{b+i-1} (G_b a parameter)
        r = self._slices["stepping"].start
        for i in range(1, nf + 1):
            slo_i, shi_i = self._step_box(b + i, ax)
            off = self.schedule.positions[b][ax] if i == 1 else 0.0
            lo[r + i - 1], hi[r + i - 1] = slo_i + off, shi_i + off
        if frozen is not None:
            lo[r] = hi[r] = frozen[ax]

        # initial (Mayne et al. 2005): F (x_meas - x_ref(0)) <= g
        F, g = self._facets[ax]
        nr = self._rows["initial"]
        F_full = np.vstack([F, np.repeat(F[:1], nr - F.shape[0], axis=0)])
        g_full = np.concatenate([g, np.repeat(g[:1], nr - F.shape[0])])
        hi[self._slices["initial"]] = g_full - F_full @ x_meas - margin

        # cost
        wts = cfg.weights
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
        return H, g_vec, C, lo, hi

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
        cfg = self.config
        x_meas = np.asarray(x_measured, dtype=float).reshape(2, self.n)
        if math.isfinite(self.timing.t_start):
            r = (t - self.timing.t_start) / cfg.t_mpc
            if abs(r - round(r)) > 1e-6:
                raise MPCError(
                    f"solve: t = {t!r} s is off the MPC grid t_start + k t_mpc "
                    f"(t_start = {self.timing.t_start} s, t_mpc = {cfg.t_mpc} s)"
                )
        ph = self.timing.phase_at(t)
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
        frozen = None
        if (
            ph.kind == "single"
            and ph.t_end - t <= cfg.freeze_before_landing + 1e-9
            and self.plan is not None
            and (b + 1) in self._planned
        ):
            frozen = self._planned[b + 1]
        self._u_prev = None
        if self.plan is not None:
            try:
                self._u_prev = self.plan.reference_at(t)[1] if self.plan.tau else None
            except MPCError:
                self._u_prev = None

        sa = self._support_arrays(self._sample_supports(t), b)
        sols, problems, statuses = [], [], []
        for ax in (0, 1):
            H, g, C, lo, hi = self._assemble(ax, x_meas[ax], sa, b, frozen)
            problems.append((H, g, C, lo, hi))
            qp = self._qps[ax]
            if qp is None:
                qp = proxqp.dense.QP(self.nz, 0, self.n_in)
                qp.settings.eps_abs = cfg.eps_abs
                qp.settings.eps_rel = 0.0
                qp.settings.max_iter = cfg.max_iter
                qp.settings.max_iter_in = cfg.max_iter_in
                # ProxQP's default infeasibility threshold (1e-4) flags these mm-scale problems
                # as primal infeasible when they are not (checked against an LP phase)
                qp.settings.eps_primal_inf = cfg.eps_infeasible
                qp.settings.eps_dual_inf = cfg.eps_infeasible
                qp.settings.verbose = False
                qp.init(H, g, None, None, C, lo, hi)
                qp.solve()
                self._qps[ax] = qp
            else:
                # warm start from the previous primal-dual solution; ProxQP's
                # WARM_START_WITH_PREVIOUS_RESULT also keeps the previous proximal state, which was
                # seen to report primal infeasibility after one iteration on feasible updates
                qp.settings.initial_guess = proxqp.InitialGuess.COLD_START_WITH_PREVIOUS_RESULT
                qp.update(H=H, g=g, C=C, l=lo, u=hi, update_preconditioner=False)
                qp.settings.max_iter = min(cfg.warm_max_iter, cfg.max_iter)
                qp.solve()
                if qp.results.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
                    # a cold retry with the full budget before declaring a failure
                    qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
                    qp.settings.max_iter = cfg.max_iter
                    qp.solve()
            statuses.append(qp.results.info.status)
            sols.append(np.array(qp.results.x))
        self.n_solves += 1

        failures = []
        for ax in (0, 1):
            # a max-iterations result that meets every constraint is a safe (if not quite
            # optimal) plan: accepted, and reported as such in the status
            ok = statuses[ax] in (
                proxqp.QPSolverOutput.PROXQP_SOLVED,
                proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED,
            )
            viol = self._violations(problems[ax], sols[ax])
            worst = max(viol.values())
            if not ok or worst > self._tol or not np.all(np.isfinite(sols[ax])):
                failures.append((ax, statuses[ax], viol))
        us = (time.perf_counter() - t0) * 1e6
        if failures:
            return self._fail(t, x_meas, failures, problems, us)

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
        exact = all(st == proxqp.QPSolverOutput.PROXQP_SOLVED for st in statuses)
        status = "solved" if exact else "solved (max_iter, feasible)"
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

    def _violations(self, problem, z: np.ndarray) -> dict[str, float]:
        _, _, C, lo, hi = problem
        cz = C @ z
        v = np.maximum(np.maximum(lo - cz, cz - hi), 0.0)
        return {
            name: float(v[self._slices[name]].max()) if self._rows[name] else 0.0
            for name in FAMILIES
        }

    def _elastic(self, problem) -> dict[str, float]:
        """LP phase check: minimal total slack making the constraints feasible, per family."""
        _, _, C, lo, hi = problem
        n_in, nz = C.shape
        ub_rows, ub_rhs, owners = [], [], []
        for r in range(n_in):
            if hi[r] < _BIG / 2:
                ub_rows.append((C[r], r, 1.0))
                ub_rhs.append(hi[r])
                owners.append(r)
            if lo[r] > -_BIG / 2:
                ub_rows.append((-C[r], r, 1.0))
                ub_rhs.append(-lo[r])
                owners.append(r)
        m = len(ub_rows)
        A = np.zeros((m, nz + n_in))
        for k, (row, r, _) in enumerate(ub_rows):
            A[k, :nz] = row
            A[k, nz + r] = -1.0
        cost = np.concatenate([np.zeros(nz), np.ones(n_in)])
        bounds = [(None, None)] * nz + [(0.0, None)] * n_in
        res = linprog(cost, A_ub=A, b_ub=np.array(ub_rhs), bounds=bounds, method="highs")
        if not res.success:
            return {}
        s = res.x[nz:]
        return {
            name: float(s[self._slices[name]].max()) if self._rows[name] else 0.0
            for name in FAMILIES
        }

    def _fail(self, t, x_meas, failures, problems, us) -> Plan:
        self.n_infeasible += 1
        parts = []
        for ax, status, viol in failures:
            slack = self._elastic(problems[ax])
            culprit = {k: v for k, v in slack.items() if v > _VIOL_TOL}
            if slack and not culprit:
                parts.append(
                    f"axis {'xy'[ax]}: {str(status).split('.')[-1]}; solver failure: the LP phase "
                    "finds the constraints feasible; violations of the returned point: "
                    + ", ".join(f"{k} ({v:.3g} m)" for k, v in viol.items() if v > _VIOL_TOL)
                )
                continue
            if not culprit:  # LP failed too: report the returned point's violations
                culprit = {k: v for k, v in viol.items() if v > _VIOL_TOL}
            desc = ", ".join(
                f"{k} ({v:.3g} m)" for k, v in sorted(culprit.items(), key=lambda kv: -kv[1])
            )
            parts.append(
                f"axis {'xy'[ax]}: {str(status).split('.')[-1]}; violated: {desc or 'none found'}"
            )
        cause = "; ".join(parts)
        self.last_failure = f"t = {t:.3f} s: {cause}"
        status = (
            "infeasible"
            if any(s != proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED for _, s, _ in failures)
            else "max_iter"
        )
        if self.plan is not None:
            return replace(self.plan, status=status, feasible=False, cause=cause, solve_us=us)
        # no previous plan: hold the measured state's DCM clipped into the current support
        if self.model.model == "pcc":
            lo, hi = self.schedule.support_box(t)
            cap = x_meas[:, 0] + x_meas[:, 1] / self.model.omega
        else:
            lo, hi = self.schedule.instant_support_box(t)
            cap = x_meas[:, 0]
        u = np.clip(cap, lo, hi)
        u_ref = np.repeat(u[:, None], self.N, axis=1)
        self.plan = self._make_plan(t, status, False, cause, us, u_ref, x_meas.copy(), ())
        return self.plan
