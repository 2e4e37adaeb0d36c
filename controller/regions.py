"""Stable feedback-gain regions (Jury's criterion, thesis eqs. 3.46-3.60, Figs. 3.2-3.3).

For the 2-state systems the closed-loop matrix A + B K is affine in the gain row K = (k, k lam),
so its determinant and trace are affine in K (det(A + B K) = det A (1 + K A^-1 B)). Each of Jury's
three conditions (3.46)-(3.48) is then a half-plane in K, and dividing by k > 0 keeps it a
half-plane in the plotting coordinates (1/k, lam) of Figs. 3.2-3.3: the stable set is a triangle
whose vertices this module computes from the three boundary lines. The closed forms of the figure
captions are given too, for P->CCdot (3.51)-(3.53) and Pd->XP, and tests compare the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.models import CoMModel, Gains, closed_loop, jury_coefficients, jury_violations


@dataclass(frozen=True)
class GainRegion:
    """The stable set of gains of one system at one sampling period.

    Attributes:
        model: the CoM system.
        tau: sampling period [s].
        vertices: for 2-state systems the triangle in (1/k, lam) coordinates, shape (3, 2);
            for ``px`` the open interval of k, shape (2,).
    """

    model: CoMModel
    tau: float
    vertices: np.ndarray

    def contains(self, gains: Gains) -> bool:
        """True when the gains give a strictly stable closed loop (Jury)."""
        return not self.violations(gains)

    def violations(self, gains: Gains) -> list[str]:
        """Jury conditions violated by ``gains`` (empty when stable)."""
        a, b = self.model.discretise(self.tau)
        return jury_violations(closed_loop(a, b, gains.row(self.model.model)))


def _jury_lines(model: CoMModel, tau: float) -> np.ndarray:
    """The three Jury conditions as rows (c0, c1, c2): c0 + c1 K1 + c2 K2 > 0.

    In order: 1 - det > 0 (3.46), 1 - tr + det > 0 (3.47), 1 + tr + det > 0 (3.48).
    """
    a, b = model.discretise(tau)

    def det_tr(k_row: np.ndarray) -> tuple[float, float]:
        a_k = closed_loop(a, b, k_row)
        return float(np.linalg.det(a_k)), float(np.trace(a_k))

    # det and tr are affine in K: recover their coefficients from three evaluations.
    d0, t0 = det_tr(np.zeros(2))
    d1, t1 = det_tr(np.array([1.0, 0.0]))
    d2, t2 = det_tr(np.array([0.0, 1.0]))
    det = np.array([d0, d1 - d0, d2 - d0])
    tr = np.array([t0, t1 - t0, t2 - t0])
    return np.array(jury_coefficients(det, tr, one=np.array([1.0, 0.0, 0.0])))


def stable_region(model: CoMModel, tau: float) -> GainRegion:
    """The stable-gain region of ``model`` at period ``tau`` [s].

    2-state systems: the triangle of Figs. 3.2 / 3.3 in (1/k, lam). Each vertex is where two of the
    Jury lines meet. ``px``: k in (1, (e^{w tau} + 1) / (e^{w tau} - 1)) (3.55).
    """
    if model.model == "px":
        e = np.exp(model.omega * tau)
        return GainRegion(model, tau, np.array([1.0, (e + 1.0) / (e - 1.0)]))
    lines = _jury_lines(model, tau)
    verts = []
    for i, j in ((0, 1), (1, 2), (2, 0)):
        mat = np.array([lines[i][1:], lines[j][1:]])
        k1, k2 = np.linalg.solve(mat, -np.array([lines[i][0], lines[j][0]]))
        verts.append((1.0 / k1, k2 / k1))
    return GainRegion(model, tau, np.array(verts))


def pcc_caption_vertices(omega: float, tau: float) -> np.ndarray:
    """Closed-form triangle of Fig. 3.2 in (1/k, lam), from (3.51)-(3.53).

    lam spans [(ch - 1)/(w sh), (ch + 1)/(w sh)]; 1/k spans [(ch - 1)/(ch + 1), 1].
    """
    ch, sh = np.cosh(omega * tau), np.sinh(omega * tau)
    lam_lo, lam_hi = (ch - 1.0) / (omega * sh), (ch + 1.0) / (omega * sh)
    return np.array([[(ch - 1.0) / (ch + 1.0), lam_lo], [1.0, lam_lo], [1.0, lam_hi]])


def pdxp_caption_ranges(omega: float, gamma: float, tau: float) -> dict[str, tuple[float, float]]:
    """Closed-form ranges of 1/k and lam of the Pd->XP triangle (caption of Fig. 3.3).

    The third vertex's lam (the caption's lam_v) has no short form; it comes from the Jury lines.
    """
    ew, eg = np.exp(omega * tau), np.exp(-gamma * tau)
    s = gamma + omega
    lam_lo = -(omega * (ew + 1.0) + gamma * (eg + 1.0)) / (s * (1.0 + ew))
    lam_hi = (omega * (ew - 1.0) + gamma * (eg - 1.0)) / (s * (1.0 - ew))
    inv_k_lo = gamma * (1.0 - ew) * (eg - ew) / (s * (1.0 + ew) ** 2)
    inv_k_hi = gamma * (eg - ew) / (s * (1.0 - ew))
    return {"inv_k": (inv_k_lo, inv_k_hi), "lam": (lam_lo, lam_hi)}


def sample_stable_gains(
    region: GainRegion, rng: np.random.Generator, margin: float = 0.02
) -> Gains:
    """A random gain strictly inside ``region`` (uniform in its coordinates, away from the edge).

    ``margin`` in [0, 0.5) shrinks the set towards its centroid so the poles stay below 1 in modulus
    by a finite amount.
    """
    v = region.vertices
    if region.model.model == "px":
        lo, hi = v
        mid = 0.5 * (lo + hi)
        t = rng.uniform(-0.5, 0.5) * (1.0 - 2.0 * margin)
        return Gains(k=mid + t * (hi - lo))
    w = rng.dirichlet(np.ones(3))
    w = (1.0 - 3.0 * margin) * w + margin
    inv_k, lam = w @ v
    return Gains(k=1.0 / inv_k, lam=lam)
