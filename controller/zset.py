"""The minimal RPI set Z itself (thesis ch. 4): worst-case sequences and vertices.

Z = sum_{i>=0} A_K^i B V (4.4). A worst-case sequence (4.18)-(4.19) drives one row L x~ to its
bound r_l u_peak; the vertices of Z are the end points of such sequences (4.45-4.52 real poles,
4.62-4.67 complex poles). The sign patterns and ratios come from ``controller.series``.
"""

from __future__ import annotations

import numpy as np

from controller.geometry import hull
from controller.series import Loop, pattern, ratio, sgn

__all__ = ["support", "vertices", "worst_case_sequence"]


def worst_case_sequence(a_k, b, l, u_peak: float, length: int, current: bool = False) -> np.ndarray:
    """WCS (4.18)-(4.19), (4.37)-(4.42), (4.59)-(4.60) for row ``l``, oldest first.

    Returns u of shape (length,) with u[j] = sign(L A_K^(length-1-j) B) u_peak (zero terms get
    +u_peak): applied as x~+ = A_K x~ + B u[j] from x~ = 0, the final L x~ is the maximum
    sum_{i<length} |L A_K^i B| u_peak. With ``current=True`` (input row l = K, u~ = K x~ + u^,
    4.8/4.10) one more element +u_peak is appended: it is the current u^, applied after the
    last state update, so that K x~ + u[-1] reaches (r_K + 1) u_peak as length -> inf.
    """
    sg = pattern(a_k, b, l).signs(length)[::-1]
    u = np.where(sg < 0, -u_peak, u_peak).astype(float)
    return np.append(u, u_peak) if current else u



def _generators(a_k: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    """g_i = A_K^i B for i < count, shape (count, 2), by doubling blocks."""
    g = np.asarray(b, dtype=float).reshape(1, 2)
    p = np.asarray(a_k, dtype=float)
    while g.shape[0] < count:
        g = np.vstack((g, g @ p.T))
        p = p @ p
    return g[:count]


def _n_terms(a_k: np.ndarray, b: np.ndarray, rtol: float, max_terms: int) -> int:
    """Terms N so that the generator tail sum_{i>=N} |g_i| is below rtol * sum_i |g_i|."""
    q = float(np.max(np.abs(np.linalg.eigvals(a_k))))
    n = 8
    while n < max_terms:
        nrm = np.linalg.norm(_generators(a_k, b, n), axis=1)
        tail = nrm[-1] * q / (1.0 - q) * (1.0 + (n / max(1.0, n - 1.0)))  # slack for i q^i
        if q == 0.0 or tail <= rtol * nrm.sum():
            return n
        n *= 2
    return max_terms


def _chain(lp: Loop, g: np.ndarray, u: float, p1: tuple, p2: tuple) -> np.ndarray:
    """Vertices z_n, n = 0..N, of (4.52): recent n disturbances follow p1, older ones p2.

    z_0 = sig2 (I - rho2 A_K)^{-1} B u (the stationary vertex (4.45)-(4.47)); z_{n+1} = z_n +
    (p1(n) - p2(n)) A_K^n B u (the one-step recursion of (4.52)); the chain ends at the exact
    limit z_inf = sig1 (I - rho1 A_K)^{-1} B u.
    """
    i = np.arange(g.shape[0]) % 2
    d = (p1[0] * p1[1] ** i - p2[0] * p2[1] ** i)[:, None] * g * u
    z0 = p2[0] * np.array(lp.w[p2[1]]) * u
    z_inf = p1[0] * np.array(lp.w[p1[1]]) * u
    return np.vstack((z0, z0 + np.cumsum(d, axis=0), z_inf))


def vertices(a_k, b, u_peak: float, rtol: float = 1e-12, max_terms: int = 200_000) -> np.ndarray:
    """Vertices of Z (4.4), ordered counter-clockwise; 1x1: the interval endpoints, shape (2, 1).

    Real or repeated poles: the chains of (4.45)-(4.52) for both relative signs of the two
    pole patterns and both overall signs (Z is symmetric), each from its stationary vertex z_0
    through z_1, z_2, ... to the exact limit point; the chains converge geometrically, and are
    truncated at N terms where the generator tail is below ``rtol`` (relative) so successive
    vertices change by less than that. Complex poles: the vertices of the truncated zonotope
    sum_{i<N} A_K^i B V, i.e. the end points of the WCS (4.60) over all angles phi, but without
    the tail term of (4.62): every point lies in Z (inner version of 4.62-4.67). In all cases
    h_Z(d) - rtol * sum_i |d.g_i| <= max_v d.v <= h_Z(d) (up to rounding) for every direction d.
    Non-extreme points (e.g. equal-modulus or zero poles, where some z_n coincide or fall
    inside) are removed by a convex hull. An uncontrollable pair (B eigenvector) gives a segment.
    """
    a_k = np.asarray(a_k, dtype=float)
    if a_k.shape == (1, 1):
        r = ratio(a_k, b, np.ones(1)) * u_peak
        return np.array([[-r], [r]])
    b = np.asarray(b, dtype=float)
    ab = a_k @ b
    if abs(b[0] * ab[1] - b[1] * ab[0]) <= 1e-14 * (b @ b) * max(1.0, np.linalg.norm(a_k)):
        q = float(np.linalg.norm(ab) / np.linalg.norm(b)) if b.any() else 0.0
        return np.array([-b, b]) * u_peak / (1.0 - q)
    g = _generators(a_k, b, _n_terms(a_k, b, rtol, max_terms))
    lp = Loop.of(a_k, b)
    if lp.disc < 0:
        return _zonotope(g * u_peak)
    if lp.disc == 0:
        r = sgn(lp.tr) or 1
        rm, rmm = r, r
    else:
        qs = np.roots([1.0, -lp.tr, lp.det])
        qs = qs[np.argsort(np.abs(qs))]
        rm, rmm = (sgn(float(qs[0].real)) or 1), (sgn(float(qs[1].real)) or 1)
    pts = [_chain(lp, g, u_peak, (1, rm), (s, rmm)) for s in (1, -1)]
    pts = np.vstack(pts)
    return hull(np.vstack((pts, -pts)))


def _zonotope(g: np.ndarray) -> np.ndarray:
    """Vertices (CCW) of sum_i [-1, 1] g_i in 2D: generators sorted by angle, cumulative sums."""
    g = np.where((g[:, 1] < 0) | ((g[:, 1] == 0) & (g[:, 0] < 0)), -1.0, 1.0)[:, None] * g
    g = g[np.argsort(np.arctan2(g[:, 1], g[:, 0]), kind="stable")]
    start = -g.sum(axis=0)
    half = start + 2.0 * np.cumsum(g, axis=0)
    return hull(np.vstack((start, half, -half)))


def support(verts: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Support function max_v d.v of a vertex set ``verts`` (m, n) for directions d (k, n)."""
    return np.max(np.atleast_2d(d) @ np.asarray(verts).T, axis=1)
