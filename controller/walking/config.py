"""Inputs of the robust walking MPC (thesis ch. 6): its errors, tightening margins, the set Z as
facets, the parameters, and the footsteps it plans.

Margins and Z come from the analytic bounds of ch. 4 (``controller.certificate.tightening``) or a
numeric reference (``Tightening.numeric``); the MPC never computes the certificate itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

from controller.errors import BoundwalkError
from controller.models import (
    SERIES_TERMS,
    CoMModel,
    Gains,
    closed_loop,
    dcm_row,
    jury_violations,
)

__all__ = [
    "Footstep",
    "MPCConfig",
    "MPCError",
    "MPCWeights",
    "Tightening",
    "TighteningError",
    "z_facets",
]

WALKING_MODELS = ("pcc", "pdxp")


def check_walking_model(model: CoMModel) -> None:
    """The walking MPC plans with P->CCdot or Pd->XP only (P->X has no CoM or CoP state)."""
    if model.model not in WALKING_MODELS:
        raise MPCError(f"model: the walking MPC needs pcc or pdxp, got {model.model!r}")



class MPCError(BoundwalkError):
    """An invalid MPC configuration or call."""


class TighteningError(MPCError):
    """The declared uncertainty leaves an empty tightened set: the scenario must not start."""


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
        n_terms: int = SERIES_TERMS,
        n_dirs: int = 256,
    ) -> Tightening:
        """Numeric reference by brute-force summation of the series (4.17) (not the certificate).

        Bounds: sum_i |L A_K^i B| u_peak for L = [1 0], [1 1/omega] (pcc) / [0 1], [1 0] (pdxp),
        plus (1 + sum_i |K A_K^i B|) u_peak for the pcc cCoP and the pdxp input p_c_des. Vertices:
        the points sum_i A_K^i B sign(d^T A_K^i B) u_peak reached by the worst-case sequence of
        ``n_dirs`` directions d (points of Z, so their hull is an inner approximation).
        """
        check_walking_model(model)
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
                pc, bound(np.array([1.0, 0.0])), bound(np.array(dcm_row(model.omega))), verts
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


@dataclass(frozen=True)
class Margin:
    """One constraint the tightened MPC needs non-empty: ``bound`` < ``limit`` [m] on ``axis``."""

    what: str
    axis: str
    bound: float
    limit: float

    @property
    def slack(self) -> float:
        """limit - bound [m]; the constraint set is empty when it is <= 0."""
        return self.limit - self.bound


def tightening_margins(model: str, tight: tuple[Tightening, Tightening],
                       config: MPCConfig) -> list[Margin]:
    """Every margin the robust MPC (ch. 6) needs per axis: the cCoP and the terminal DCM inside
    the foot shrunk by their bounds (P - (KZ + V)), for Pd->XP the desired cCoP and the capture
    point too, and for P->CCdot the CoM inside its kinematic box shrunk by Z's CoM bound."""
    out = []
    for ax, (t, name) in enumerate(zip(tight, "xy", strict=True)):
        h = 0.5 * float(config.foot_size[ax])
        checks = [("cCoP", t.pc), ("DCM (terminal)", max(t.pc, t.xi))]
        if model == "pdxp":
            checks += [("desired cCoP", t.pc_des), ("capture point (terminal)", t.pc_des)]
        out += [Margin(what, name, float(bound), h) for what, bound in checks]
        if model == "pcc":
            out.append(Margin("CoM", name, float(t.c), float(config.com_max[ax])))
    return out
