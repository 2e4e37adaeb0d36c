"""Exact solve of one walking-MPC axis: a dual active-set method (Goldfarb & Idnani 1983).

The QP is min 1/2 z^T H z + g^T z s.t. lo <= C z <= hi (rows with lo = hi are equalities), H
positive definite. The dual method starts from a point that minimises the objective subject to
some rows held at a bound with multipliers of the right sign, and adds the most violated row at a
time, stepping so that the multipliers keep their sign (a row whose multiplier reaches zero
leaves). Each step raises the objective, so no active set comes back: it ends in finitely many
steps at the QP's optimum, or proves it infeasible (no step can reduce the violation). A warm
start from last cycle's active rows usually leaves nothing to add.

The answer is then computed again from its active set alone (one solve of the equality-constrained
problem, one step of iterative refinement) and checked against the KKT conditions: every row within
``tol`` of its bounds, every multiplier of the right sign within ``tol``, zero multipliers off the
active set. Only a checked answer is accepted; anything else (infeasible, the iteration cap, a
rank-deficient active set, a failed check) is the caller's to solve with ProxQP.

Numerics: H = L L^T once per problem and Y = (L^-1 C^T)^T; in those coordinates the active rows'
Gram matrix Y_A Y_A^T is small (at most nz rows) and refactored at each step, which is cheaper at
this size (nz = 23) than updating a factorisation. Multipliers follow ProxQP's sign convention,
H z + g + C^T y = 0 with y >= 0 on an upper bound, y <= 0 on a lower one.
"""

from __future__ import annotations

import numpy as np

from controller.jitlinalg import backward as _backward
from controller.jitlinalg import cholesky as _cholesky
from controller.jitlinalg import forward as _forward
from controller.jitlinalg import jit as _jit

__all__ = ["CHECK_FAILED", "INFEASIBLE", "MAX_ITER", "OPTIMAL", "SINGULAR", "TOL", "solve"]

OPTIMAL = 0
INFEASIBLE = 1  # the dual step is unbounded: no point meets every row
MAX_ITER = 2
SINGULAR = 3  # H not positive definite, or the equality rows dependent
CHECK_FAILED = 4  # the recomputed point misses a KKT condition by more than tol

# [m] a row counts as violated, and a multiplier as of the wrong sign, beyond this; far below
# ProxQP's eps_abs (1e-7) and MPCConfig.solver_margin (1e-6), which absorbs it
TOL = 1e-10
_DEPENDENT = 1e-12  # a row is dependent on the active ones below this relative residual


@_jit
def _gram(Y, rows, nu, k, S, Ls) -> bool:
    """Ls <- Cholesky factor of the Gram matrix of the active rows nu_a Y[rows[a]], a < k."""
    nz = Y.shape[1]
    for a in range(k):
        for b in range(a + 1):
            s = 0.0
            for i in range(nz):
                s += Y[rows[a], i] * Y[rows[b], i]
            S[a, b] = s * nu[a] * nu[b]
    return _cholesky(S, k, Ls)


@_jit
def _dot_rows(Y, rows, nu, k, v, out) -> None:
    """out[a] <- nu_a Y[rows[a]] . v for the k active rows."""
    nz = Y.shape[1]
    for a in range(k):
        s = 0.0
        for i in range(nz):
            s += Y[rows[a], i] * v[i]
        out[a] = s * nu[a]


@_jit
def _add_rows(Y, rows, nu, k, c, sign, w) -> None:
    """w <- w + sign sum_a c_a nu_a Y[rows[a]] (sign +-1)."""
    nz = Y.shape[1]
    for a in range(k):
        ca = sign * c[a] * nu[a]
        for i in range(nz):
            w[i] += ca * Y[rows[a], i]


@_jit
def _project(Y, rows, nu, k, Ls, v, r, w) -> None:
    """r <- multipliers of v on the active rows (least squares), w <- v - sum_a r_a nu_a Y[rows[a]],
    its residual, orthogonal to them."""
    _dot_rows(Y, rows, nu, k, v, r)
    _forward(Ls, k, r)
    _backward(Ls, k, r)
    for i in range(Y.shape[1]):
        w[i] = v[i]
    _add_rows(Y, rows, nu, k, r, -1.0, w)


@_jit
def _equality_point(L, Y, q, C, lo, hi, rows, nu, k, S, Ls, x, u, xi, w) -> bool:
    """x <- the minimiser with the active rows at their bounds, u <- their multipliers (each
    constraint written nu c^T x >= nu b, u >= 0 for an inequality); False if they are dependent.

    In xi = L^T x the problem is min 1/2 |xi|^2 + q^T xi, q = L^-1 g, s.t. nu_a Y_a xi = nu_a b_a:
    xi = -q + sum_a u_a nu_a Y_a with (Gram) u = nu b + (nu Y) q.
    """
    nz = L.shape[0]
    if k and not _gram(Y, rows, nu, k, S, Ls):
        return False
    for a in range(k):
        i = rows[a]
        b = lo[i] if nu[a] > 0.0 else hi[i]
        s = 0.0
        for j in range(nz):
            s += Y[i, j] * q[j]
        u[a] = nu[a] * (b + s)
    _forward(Ls, k, u)
    _backward(Ls, k, u)
    for j in range(nz):
        xi[j] = -q[j]
    _add_rows(Y, rows, nu, k, u, 1.0, xi)
    for j in range(nz):
        x[j] = xi[j]
    _backward(L, nz, x)
    return True


@_jit
def _most_violated(C, lo, hi, x, inA, tol):
    """(row, nu) of the row farthest beyond a bound (nu = -1 upper, +1 lower), (-1, 0) if every row
    is within tol."""
    m, nz = C.shape
    best, row, nu = tol, -1, 0.0
    for i in range(m):
        if inA[i]:
            continue
        s = 0.0
        for j in range(nz):
            s += C[i, j] * x[j]
        if s - hi[i] > best:
            best, row, nu = s - hi[i], i, -1.0
        elif lo[i] - s > best:
            best, row, nu = lo[i] - s, i, 1.0
    return row, nu


@_jit
def _kernel(H, g, C, lo, hi, guess, guess_nu, n_guess, tol, max_iter, rows, nu, x, y):
    """Solve the QP; rows[:k], nu[:k] the active set, x the optimum, y the multipliers per row.
    Returns (status, k, iterations)."""
    nz, m = H.shape[0], C.shape[0]
    L = np.zeros((nz, nz))
    if not _cholesky(H, nz, L):
        return SINGULAR, 0, 0
    Y = np.empty((m, nz))
    for i in range(m):
        for j in range(nz):
            Y[i, j] = C[i, j]
        _forward(L, nz, Y[i])
    q = g.copy()
    _forward(L, nz, q)
    S = np.zeros((nz, nz))
    Ls = np.zeros((nz, nz))
    u = np.zeros(nz + 1)
    r = np.zeros(nz + 1)
    xi = np.empty(nz)
    w = np.empty(nz)
    z = np.empty(nz)
    inA = np.zeros(m, dtype=np.bool_)
    is_eq = np.zeros(nz + 1, dtype=np.bool_)
    k = 0
    for i in range(m):  # equalities are active throughout, with free multipliers
        if lo[i] == hi[i]:
            if k == nz:
                return SINGULAR, 0, 0
            rows[k], nu[k], is_eq[k], inA[i] = i, 1.0, True, True
            k += 1
    n_eq = k
    for a in range(n_guess):  # last cycle's active rows, each kept only if independent
        i = guess[a]
        if inA[i] or k == nz:
            continue
        rows[k], nu[k], is_eq[k] = i, guess_nu[a], False
        if _gram(Y, rows, nu, k + 1, S, Ls):
            inA[i] = True
            k += 1
    it = 0
    while True:  # a start point: drop the guessed rows whose multiplier has the wrong sign
        it += 1
        if not _equality_point(L, Y, q, C, lo, hi, rows, nu, k, S, Ls, x, u, xi, w):
            if k == n_eq:
                return SINGULAR, 0, it
            k = n_eq  # the guess made the set dependent: start from the equalities alone
            for i in range(m):
                inA[i] = lo[i] == hi[i]
            continue
        worst, drop = 0.0, -1
        for a in range(n_eq, k):
            if u[a] < worst:
                worst, drop = u[a], a
        if drop < 0:
            break
        inA[rows[drop]] = False
        for a in range(drop, k - 1):
            rows[a], nu[a], u[a] = rows[a + 1], nu[a + 1], u[a + 1]
        k -= 1
    while True:
        p, nu_p = _most_violated(C, lo, hi, x, inA, tol)
        if p < 0:
            break
        u_p = 0.0
        while True:  # steps toward row p's bound until it is reached
            it += 1
            if it > max_iter:
                return MAX_ITER, k, it
            for j in range(nz):
                w[j] = nu_p * Y[p, j]
            if k:
                _gram(Y, rows, nu, k, S, Ls)
            _project(Y, rows, nu, k, Ls, w.copy(), r, w)
            ww = 0.0
            yy = 0.0
            for j in range(nz):
                ww += w[j] * w[j]
                yy += Y[p, j] * Y[p, j]
            t1, drop = np.inf, -1  # the partial step: an active inequality's multiplier to zero
            for a in range(n_eq, k):
                if r[a] > 0.0 and u[a] / r[a] < t1:
                    t1, drop = u[a] / r[a], a
            t2 = np.inf  # the full step: row p at its bound
            if ww > _DEPENDENT * yy:
                s = 0.0
                for j in range(nz):
                    s += C[p, j] * x[j]
                b = lo[p] if nu_p > 0.0 else hi[p]
                t2 = -nu_p * (s - b) / ww
            if t1 == np.inf and t2 == np.inf:
                return INFEASIBLE, k, it
            t = min(t1, t2)
            if t2 < np.inf:
                for j in range(nz):
                    z[j] = w[j]
                _backward(L, nz, z)
                for j in range(nz):
                    x[j] += t * z[j]
            for a in range(k):
                u[a] -= t * r[a]
            u_p += t
            if t2 <= t1:
                if k == nz:
                    return SINGULAR, k, it
                rows[k], nu[k], u[k], is_eq[k], inA[p] = p, nu_p, u_p, False, True
                k += 1
                break
            inA[rows[drop]] = False
            for a in range(drop, k - 1):
                rows[a], nu[a], u[a] = rows[a + 1], nu[a + 1], u[a + 1]
            k -= 1
    if not _equality_point(L, Y, q, C, lo, hi, rows, nu, k, S, Ls, x, u, xi, w):
        return SINGULAR, k, it
    _refine(H, g, C, lo, hi, L, Y, rows, nu, k, S, Ls, x, u, xi, w)
    for i in range(m):
        y[i] = 0.0
    for a in range(k):
        y[rows[a]] = -nu[a] * u[a]
    return _check(H, g, C, lo, hi, rows, nu, is_eq, k, x, y, tol), k, it


@_jit
def _refine(H, g, C, lo, hi, L, Y, rows, nu, k, S, Ls, x, u, xi, w) -> None:
    """One step of iterative refinement of (x, u) on the active set's KKT system, with the same
    factors (H's conditioning, ~1e6 here, costs the first solve some digits)."""
    nz = H.shape[0]
    rx = np.empty(nz)  # stationarity residual -(H x + g - sum_a u_a nu_a c_a)
    for i in range(nz):
        s = g[i]
        for j in range(nz):
            s += H[i, j] * x[j]
        for a in range(k):
            s -= u[a] * nu[a] * C[rows[a], i]
        rx[i] = -s
    rb = np.empty(k)  # the rows' residuals nu_a (b_a - c_a x)
    for a in range(k):
        i = rows[a]
        b = lo[i] if nu[a] > 0.0 else hi[i]
        s = 0.0
        for j in range(nz):
            s += C[i, j] * x[j]
        rb[a] = nu[a] * (b - s)
    # the correction (dx, du) solves H dx - sum du_a nu_a c_a = rx, nu_a c_a dx = rb_a:
    # _equality_point's system with g = -rx, so the same formula in L's coordinates
    qq = rx.copy()
    _forward(L, nz, qq)
    du = np.empty(k)
    _dot_rows(Y, rows, nu, k, qq, du)
    for a in range(k):
        du[a] = rb[a] - du[a]
    _forward(Ls, k, du)
    _backward(Ls, k, du)
    for j in range(nz):
        xi[j] = qq[j]
    _add_rows(Y, rows, nu, k, du, 1.0, xi)
    _backward(L, nz, xi)
    for j in range(nz):
        x[j] += xi[j]
    for a in range(k):
        u[a] += du[a]


@_jit
def _check(H, g, C, lo, hi, rows, nu, is_eq, k, x, y, tol) -> int:
    """OPTIMAL if (x, y) meet the KKT conditions within tol, else CHECK_FAILED."""
    m, nz = C.shape
    for i in range(m):
        s = 0.0
        for j in range(nz):
            s += C[i, j] * x[j]
        if s > hi[i] + tol or s < lo[i] - tol:
            return CHECK_FAILED
    for a in range(k):
        if not is_eq[a] and nu[a] * y[rows[a]] > tol:  # y >= 0 on an upper bound (nu = -1)
            return CHECK_FAILED
    scale = 1.0
    for i in range(nz):
        scale = max(scale, abs(g[i]))
    for i in range(nz):
        s = g[i]
        for j in range(nz):
            s += H[i, j] * x[j]
        for j in range(m):
            s += C[j, i] * y[j]
        if abs(s) > tol * scale:
            return CHECK_FAILED
    return OPTIMAL


def solve(problem, guess: np.ndarray, guess_nu: np.ndarray, tol: float = TOL,
          max_iter: int = 200):
    """Solve ``problem`` = (H, g, C, lo, hi) from the active rows ``guess`` (their sides
    ``guess_nu``: -1 upper, +1 lower).

    Returns (status, x, y, rows, nu, iterations): x the optimum, y the multipliers per row
    (ProxQP's sign), rows / nu the active inequality and equality rows; x and y are only
    meaningful with status OPTIMAL.
    """
    H, g, C, lo, hi = problem
    nz, m = H.shape[0], C.shape[0]
    rows = np.zeros(nz + 1, dtype=np.int64)
    nu = np.zeros(nz + 1)
    x = np.zeros(nz)
    y = np.zeros(m)
    guess = np.asarray(guess, dtype=np.int64)
    status, k, it = _kernel(H, g, C, lo, hi, guess, np.asarray(guess_nu, dtype=float),
                            len(guess), tol, max_iter, rows, nu, x, y)
    return status, x, y, rows[:k].copy(), nu[:k].copy(), it
