"""The numbers of the mRPI figures 4.1-4.2: vertices of Z and the worst-case sums reaching them.

Z is the minimal robust positively invariant set of the closed loop (ch. 4); its vertices are
sums of the disturbance sequences ``u_peak`` sign(...) pushed through (A + BK)^i B. The figures
draw those sums term by term, and compare Z with the outer epsilon-approximation of Rakovic et
al. 2005. Pure numpy via ``controller.*``; the drawing is in ``scenarios.figures.draw``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from controller.models import SERIES_TERMS, CoMModel, Gains, closed_loop
from controller.mrpi import ratio, vertices, worst_case_sequence
from controller.rakovic import outer_mrpi, segment

U_PEAK = 0.01  # m, disturbance bound of the mRPI figures 4.1-4.2


def _n_terms(a_k: np.ndarray, rtol: float = 1e-12) -> int:
    """Terms after which the geometric tail of the sums is below ``rtol`` relative."""
    q = float(np.abs(np.linalg.eigvals(a_k)).max())
    return int(min(SERIES_TERMS, max(20, math.ceil(math.log(rtol * (1 - q)) / math.log(q)) + 5)))


def _generators(a_k: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    """(A + BK)^i B for i = 0..count-1, shape (count, 2)."""
    g = [np.asarray(b, dtype=float)]
    for _ in range(count - 1):
        g.append(a_k @ g[-1])
    return np.array(g)


def real_vertex_chain(a_k: np.ndarray, b: np.ndarray, u_pk: float, count: int = 4) -> dict:
    """Vertices z0..z_{count-1} of Z for real distinct poles (4.45-4.52) and their worst-case
    sums.

    z0 is the stationary vertex of U0: sign pattern sign(q_M)^i of the dominant pole (4.45-4.47).
    z_n = (A + BK) z_{n-1} + B u_n adds one recent disturbance (4.52): the sequence reaching z_n
    has, by age i (0 = most recent), signs a sign(q_m)^(n-1-i) for i < n (the subsequence U_n of
    the smaller pole, 4.48-4.50) and the U0 pattern sign(q_M)^(i-n) for i >= n. a = -sign(q_M)
    makes z1 differ from z0. Each sum is drawn term by term; its end is the exact vertex.
    """
    q = np.linalg.eigvals(a_k).real
    q_m, q_big = sorted(q, key=abs)
    rho1, rho2 = (1.0 if q_m >= 0 else -1.0), (1.0 if q_big >= 0 else -1.0)
    sig = 1.0
    a_sign = -rho2 * sig
    n_terms = _n_terms(a_k)
    g = _generators(a_k, b, n_terms + count + 1)
    tail_op = np.linalg.inv(np.eye(2) - rho2 * a_k)
    chains = []
    for n in range(count):
        i = np.arange(n_terms)
        signs = np.where(i < n, a_sign * rho1 ** ((n - 1 - i) % 2),
                         sig * rho2 ** (np.maximum(i - n, 0) % 2))
        terms = signs[:, None] * g[:n_terms] * u_pk
        # a truncated sum misses the tail; the vertex adds it in closed form,
        # A^n (I - rho2 A)^-1 B of the U0 pattern, so the end point is exact
        exact = (signs[:n, None] * g[:n]).sum(axis=0) * u_pk
        exact = exact + sig * np.linalg.matrix_power(a_k, n) @ tail_op @ b * u_pk
        chains.append({"n": n, "wcs_by_age": signs * u_pk, "terms": terms,
                       "partial_sums": np.vstack((np.zeros(2), np.cumsum(terms, axis=0))),
                       "vertex": exact})
    _add_iterations(a_k, chains)
    return {"poles": [float(q_m), float(q_big)], "chains": chains}


def complex_vertex_chain(a_k: np.ndarray, b: np.ndarray, u_pk: float, l0: np.ndarray,
                         count: int = 4) -> dict:
    """Vertices z0..z_{count-1} of Z for complex poles (4.59-4.67) and their worst-case sums.

    z0 maximises L0 x over Z, reached by the WCS (4.60) of L0 (``worst_case_sequence``) summed
    over n terms (n such that the neglected tail of (4.62) is below 1e-12 relative). z_j =
    (A + BK) z_{j-1} + B u_j with u_j = sign(L0 A^-j B) u_peak (4.67): it maximises
    L_j = L0 (A + BK)^-j, whose own WCS is drawn too.
    """
    n_terms = _n_terms(a_k)
    a_inv = np.linalg.inv(a_k)
    chains = []
    l_j = np.asarray(l0, dtype=float)
    g = _generators(a_k, b, n_terms)
    for j in range(count):
        u = worst_case_sequence(a_k, b, l_j, u_pk, n_terms)[::-1]  # by age, most recent first
        terms = u[:, None] * g
        ps = np.vstack((np.zeros(2), np.cumsum(terms, axis=0)))
        chains.append({"n": j, "row": l_j.copy(), "wcs_by_age": u, "terms": terms,
                       "partial_sums": ps, "vertex": ps[-1],
                       "ratio_u_peak": ratio(a_k, b, l_j) * u_pk})
        l_j = l_j @ a_inv
    _add_iterations(a_k, chains)
    lam = np.linalg.eigvals(a_k)
    return {"poles": [[float(z.real), float(z.imag)] for z in lam], "chains": chains}


def _add_iterations(a_k: np.ndarray, chains: list[dict]) -> None:
    """z_n = (A + BK) z_{n-1} + B u_n (4.52, 4.67): store A z_{n-1} and the step B u_n."""
    for prev, c in itertools.pairwise(chains):
        c["a_z_prev"] = a_k @ prev["vertex"]
        c["b_u"] = c["vertex"] - c["a_z_prev"]


def mrpi_panel(model: CoMModel, tau: float, gains: Gains, kind: str) -> dict:
    """One panel of Figs. 4.1-4.2: the analytic Z, its vertex chains and Rakovic's outer set."""
    a, b = model.discretise(tau)
    k_row = gains.row(model.model)
    a_k = closed_loop(a, b, k_row)
    verts = vertices(a_k, b, U_PEAK)
    # epsilon relative to the size of Z, so the outer set stays visibly close at any scale
    eps = 0.03 * float(np.abs(verts).max(axis=0).max())
    outer = outer_mrpi(a_k, segment(b, U_PEAK), eps)
    rak = {"vertices": outer.vertices, "alpha": outer.alpha, "s": outer.s, "eps": eps,
           "method": outer.method}
    if kind == "complex":
        chain = complex_vertex_chain(a_k, b, U_PEAK, np.array([1.0, 0.0]))
    else:
        chain = real_vertex_chain(a_k, b, U_PEAK)
    q = np.linalg.eigvals(a_k)
    # "poles" overrides the chain's own entry (same key position): the complex form for all kinds
    return {**chain, "kind": kind, "k": gains.k, "lam": gains.lam,
            "poles": [[z.real, z.imag] for z in q], "a_k": a_k, "b": b, "u_peak": U_PEAK,
            "mrpi_vertices": verts, "rakovic": rak}
