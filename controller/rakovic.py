"""Numeric outer epsilon-approximation of the minimal RPI set (Rakovic et al., IEEE TAC 2005).

Reference: S. V. Rakovic, E. C. Kerrigan, K. I. Kouramas, D. Q. Mayne, "Invariant
approximations of the minimal robust positively invariant set", IEEE TAC 50(3), 2005.

For x+ = A x + w, w in W (compact convex polytope, 0 in W), the mRPI set is F_inf = sum_{i>=0}
A^i W. With F_s = sum_{i<s} A^i W, the paper chooses the smallest s with

    alpha(s) <= eps / (eps + M(s)),
    alpha(s) = max_i h_W((A^s)^T f_i) / g_i        (W = {w : f_i^T w <= g_i}, g_i > 0),
    M(s) = max_j max(sum_{i<s} h_W((A^i)^T e_j), sum_{i<s} h_W(-(A^i)^T e_j)),

so that F(alpha, s) = (1 - alpha)^{-1} F_s is RPI and F_inf <= F <= F_inf + B_inf(eps).

Degenerate W. Our disturbance W = B V is a segment (empty interior), so no g_i > 0 H-rep of W
exists and A^s W <= alpha W fails for every alpha (A^s B is not parallel to B). Two variants:

- ``"inflate"`` (default for a degenerate W): W_d = W + d [-n, n] with n a unit normal of B.
  mRPI(W_d) = mRPI(W) + mRPI(d [-n, n]) and the second term lies in B_inf(d M_n), with the
  rigorous M_n = max_j sum_i |e_j A^i n| <= (sum_{i<N} |A^i n|_inf) / (1 - |A^N|_inf) (block
  geometric series, |A^N|_inf < 1/2). With d = eps / (2 M_n) and the paper's method on W_d at
  eps/2, the result F is RPI for W_d hence for W (W <= W_d), contains mRPI(W), and lies in
  mRPI(W) + B_inf(eps/2) + B_inf(eps/2). All three properties of the paper hold.
- ``"fs"``: alpha_F(s) = max_j h_{F_s}((A^s)^T f_j) / g_j over the facets of F_s (full
  dimensional for s >= 2 if (A, B) is controllable). The paper's containment proof only needs
  A^s F_s <= alpha F_s: F_inf = sum_k A^{ks} F_s <= F_s / (1 - alpha), and F_s / (1 - alpha) =
  F_s + alpha/(1 - alpha) F_s <= F_inf + B_inf(eps). It is tighter (smaller s), but the RPI
  property of the paper needs A^s W <= alpha W and is NOT guaranteed by this variant.

Everything here is 2D (state dimension 2) with vertex representations; Minkowski sums of
polygons are computed by merging edge vectors sorted by angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.geometry import hull
from controller.models import ModelError


@dataclass(frozen=True)
class Polygon:
    """Convex polygon (or segment / point) by its CCW vertices ``verts`` (m, 2)."""

    verts: np.ndarray

    @staticmethod
    def of(points) -> Polygon:
        return Polygon(hull(np.atleast_2d(points)))

    @property
    def full_dim(self) -> bool:
        return len(self.verts) >= 3

    def support(self, d: np.ndarray) -> np.ndarray:
        """h(d) = max_v d.v for directions d (k, 2) or (2,)."""
        return np.max(np.atleast_2d(d) @ self.verts.T, axis=1)

    def hrep(self) -> tuple[np.ndarray, np.ndarray]:
        """(F (m, 2), g (m,)) with P = {x : F x <= g}; outward edge normals. Full-dim only."""
        if not self.full_dim:
            raise ModelError("hrep: polygon has empty interior (segment or point)")
        e = np.roll(self.verts, -1, axis=0) - self.verts
        f = np.column_stack((e[:, 1], -e[:, 0]))
        return f, np.einsum("ij,ij->i", f, self.verts)

    def contains(self, x: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Whether points x (k, 2) lie in P (relative tolerance ``tol`` on each facet)."""
        f, g = self.hrep()
        x = np.atleast_2d(x)
        scale = np.abs(g) + np.linalg.norm(f, axis=1) * np.abs(self.verts).max()
        return np.all(x @ f.T <= g + tol * scale, axis=1)

    def scaled(self, c: float) -> Polygon:
        return Polygon(self.verts * c)


def _edges(p: Polygon) -> tuple[np.ndarray, np.ndarray]:
    """(bottom-left vertex, CCW edge vectors) of a polygon; a segment has 2 opposite edges."""
    v = p.verts
    k = np.lexsort((v[:, 0], v[:, 1]))[0]
    v = np.roll(v, -k, axis=0)
    return v[0], np.roll(v, -1, axis=0) - v


def minkowski_sum(polys: list[Polygon]) -> Polygon:
    """Vertices of P_1 + ... + P_k: start at the sum of bottom-left vertices, walk all edge
    vectors sorted by angle in [0, 2 pi)."""
    starts, edges = zip(*(_edges(p) for p in polys), strict=True)
    e = np.vstack(edges)
    e = e[np.any(e != 0, axis=1)]
    ang = np.mod(np.arctan2(e[:, 1], e[:, 0]), 2 * np.pi)
    e = e[np.argsort(ang, kind="stable")]
    pts = np.sum(starts, axis=0) + np.vstack((np.zeros(2), np.cumsum(e, axis=0)))
    return Polygon.of(pts)


def f_s(a: np.ndarray, w: Polygon, s: int) -> Polygon:
    """F_s = sum_{i<s} A^i W (paper eq. 2)."""
    polys, p = [], np.eye(2)
    for _ in range(s):
        polys.append(Polygon.of(w.verts @ p.T))  # hull: det(A^i) < 0 reverses orientation
        p = np.asarray(a) @ p
    return minkowski_sum(polys)


def alpha_w(a: np.ndarray, w: Polygon, s: int, hrep=None) -> float:
    """Paper's alpha(s) = max_i h_W((A^s)^T f_i) / g_i (needs 0 in int W, g_i > 0)."""
    f, g = w.hrep() if hrep is None else hrep
    a_s = np.linalg.matrix_power(np.asarray(a), s)
    return float(np.max(w.support(f @ a_s) / g))  # rows of f @ A^s are (A^s)^T f_i


def alpha_fs(a: np.ndarray, fs: Polygon, s: int) -> float:
    """alpha_F(s) = min{alpha : A^s F_s <= alpha F_s} = max_j h_{F_s}((A^s)^T f_j) / g_j."""
    f, g = fs.hrep()
    a_s = np.linalg.matrix_power(np.asarray(a), s)
    return float(np.max(fs.support(f @ a_s) / g))


def m_s(a: np.ndarray, w: Polygon, s: int) -> float:
    """M(s) = max_j max(sum_{i<s} h_W((A^i)^T e_j), sum_{i<s} h_W(-(A^i)^T e_j))."""
    tot, p = np.zeros(4), np.eye(2)
    dirs = np.vstack((np.eye(2), -np.eye(2)))
    for _ in range(s):
        tot += w.support(dirs @ p)  # row e_j^T A^i = ((A^i)^T e_j)^T
        p = np.asarray(a) @ p
    return float(np.max(tot))


@dataclass(frozen=True)
class OuterMRPI:
    """Result F(alpha, s) = F_s / (1 - alpha) with mRPI <= F <= mRPI + B_inf(eps)."""

    s: int
    alpha: float
    m: float
    eps: float
    method: str
    poly: Polygon

    @property
    def vertices(self) -> np.ndarray:
        return self.poly.verts

    def support(self, d: np.ndarray) -> np.ndarray:
        return self.poly.support(d)

    def contains(self, x: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        return self.poly.contains(x, tol)


def _criterion(a, w, s, method, hrep):
    if method == "w":
        al = alpha_w(a, w, s, hrep)
        fs = None
    else:
        fs = f_s(a, w, s)
        al = alpha_fs(a, fs, s) if fs.full_dim else np.inf
    return al, m_s(a, w, s), fs


def _scan_w(a, w: Polygon, eps: float, hrep, s_max: int) -> int:
    """Smallest s with alpha(s) <= eps / (eps + M(s)), A^s and M(s) accumulated incrementally."""
    f, g = w.hrep() if hrep is None else hrep
    dirs = np.vstack((np.eye(2), -np.eye(2)))
    tot, p = np.zeros(4), np.eye(2)
    for s in range(1, s_max + 1):
        tot += w.support(dirs @ p)  # M(s): sums of h_W((A^i)^T (+-e_j)), i < s
        p = a @ p  # A^s
        if np.max(w.support(f @ p) / g) <= eps / (eps + np.max(tot)):
            return s
    raise ArithmeticError("outer_mrpi: s_max reached")


def outer_mrpi(a: np.ndarray, w, eps: float, method: str = "auto", hrep=None,
               s_max: int = 100_000) -> OuterMRPI:
    """Outer eps-approximation of the mRPI set of x+ = A x + w, w in W (vertices (k, 2)).

    ``method``: ``"w"`` (paper, 0 in int W), ``"inflate"`` / ``"fs"`` (degenerate W, see the
    module docstring) or ``"auto"`` (``"w"`` if W is full-dimensional, else ``"inflate"``).
    ``eps`` is in the unit of the state (inf-norm ball). ``hrep`` optionally
    gives W's own (F, g). Method ``"w"`` scans s = 1, 2, ... as in the paper; method ``"fs"``
    doubles s and then bisects (smallest s if the test is monotone in s; any s passing the
    test gives a valid result).
    """
    w = w if isinstance(w, Polygon) else Polygon.of(w)
    a = np.asarray(a, dtype=float)
    if method == "auto":
        method = "w" if w.full_dim else "inflate"
    if method == "inflate":
        wd = inflate(a, w, eps)
        res = outer_mrpi(a, wd, 0.5 * eps, "w", None, s_max)
        return OuterMRPI(res.s, res.alpha, res.m, eps, "inflate", res.poly)

    def ok(al: float, m: float) -> bool:
        return al <= eps / (eps + m)

    if method == "w":
        s = _scan_w(a, w, eps, hrep, s_max)
    else:
        hi = 2
        while not ok(*_criterion(a, w, hi, "fs", None)[:2]):
            hi *= 2
            if hi > s_max:
                raise ArithmeticError("outer_mrpi: s_max reached")
        lo = max(1, hi // 2)  # ok(lo) false (or lo = 1)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ok(*_criterion(a, w, mid, "fs", None)[:2]):
                hi = mid
            else:
                lo = mid
        s = hi
    al, m, fs = _criterion(a, w, s, method, hrep)
    fs = f_s(a, w, s) if fs is None else fs
    return OuterMRPI(s, al, m, eps, method, fs.scaled(1.0 / (1.0 - al)))


def _inf_norm_series(a: np.ndarray, n: np.ndarray) -> float:
    """Rigorous bound of max_j sum_{i>=0} |e_j A^i n| (block geometric series)."""
    p, acc, k = np.eye(2), 0.0, 0
    while True:
        acc += np.max(np.abs(p @ n))
        p = a @ p
        k += 1
        nrm = np.max(np.sum(np.abs(p), axis=1))
        if nrm < 0.5:
            return acc / (1.0 - nrm)
        if k > 10_000_000:
            raise ArithmeticError("inflate: A is not (numerically) stable")


def inflate(a: np.ndarray, w: Polygon, eps: float) -> Polygon:
    """W + d [-n, n], n a unit normal of the segment W, d = eps / (2 M_n) (module docstring)."""
    e = w.verts[-1] - w.verts[0]
    n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
    d = 0.5 * eps / _inf_norm_series(np.asarray(a, dtype=float), n)
    return minkowski_sum([w, Polygon.of(np.array([-n, n]) * d)])


def segment(b: np.ndarray, u_peak: float) -> Polygon:
    """W = B V, V = [-u_peak, u_peak] (thesis 4.16): the segment between -B u_peak and B u_peak."""
    b = np.asarray(b, dtype=float)
    return Polygon.of(np.array([-b, b]) * u_peak)


def box(half_widths) -> Polygon:
    """W = {w : |w_j| <= half_widths_j}."""
    h = np.asarray(half_widths, dtype=float)
    return Polygon.of(np.array([[-h[0], -h[1]], [h[0], -h[1]], [h[0], h[1]], [-h[0], h[1]]]))


def is_rpi(a: np.ndarray, f: Polygon, w: Polygon, tol: float = 1e-9) -> bool:
    """A F + W <= F, checked on F's facets: h_{AF}(f_j) + h_W(f_j) <= g_j."""
    fj, g = f.hrep()
    lhs = f.support(fj @ np.asarray(a)) + w.support(fj)
    return bool(np.all(lhs <= g + tol * np.abs(g)))
