"""Exact fast path of the whole-body QP: the equality-constrained optimum, accepted when it is
feasible.

The QP (wbc.qp) is min 1/2 x^T H x + g^T x s.t. A x = b, l <= C x <= u, strictly convex. Its
equality-constrained optimum x_e (the solution of the KKT system [H A^T; A 0] [x; lam] = [-g; b])
minimises the objective over a set that contains the QP's feasible set, so if x_e also satisfies
every inequality row it is the QP's optimum: stationarity and primal feasibility hold with zero
multipliers on every inequality row, which are then all inactive (the KKT conditions, sufficient
for a convex QP). Nothing is approximated beyond the tolerance `tol` granted to the inequality
rows (far below ProxQP's own eps_abs).

Structure exploited: H is block-diagonal by construction, a vdot block (nv, nv) (regularisation,
trunk, posture: a diagonal; plus the swing-sole tasks J^T J) and a force block (nf, nf)
(regularisation + the centroidal task), so H = L L^T factors block by block; the Schur complement
S = A H^-1 A^T (n_eq, n_eq) is formed from Y = L^-1 A^T, skipping the force rows of the contact
equalities (zero: they constrain vdot only). One step of iterative refinement with the same
factors recovers the digits the Schur complement loses to H's conditioning (~1e7).

Every buffer is preallocated by the caller (`KKTBuffers`); the kernels allocate nothing.
"""

from __future__ import annotations

import numpy as np

from wbc.kernels import _jit

# kkt_solve's outcomes
ACCEPTED = 0  # x_e satisfies every inequality row: the QP's optimum
INFEASIBLE = 1  # some inequality row is violated by more than tol: solve the whole QP
SINGULAR = 2  # H not block-diagonal positive definite, or A rank-deficient: solve the QP

__all__ = ["ACCEPTED", "INFEASIBLE", "SINGULAR", "KKTBuffers", "kkt_solve"]


class KKTBuffers:
    """Scratch of kkt_solve for a QP with n variables (nv of them vdot) and n_eq equalities."""

    def __init__(self, n: int, nv: int, n_eq: int):
        self.L = np.zeros((n, n))  # the two Cholesky blocks (lower triangles)
        self.Y = np.zeros((n, n_eq))  # L^-1 A^T
        self.S = np.zeros((n_eq, n_eq))  # its Cholesky factor after kkt_solve
        self.w = np.zeros(n)
        self.r = np.zeros(n)
        self.r_eq = np.zeros(n_eq)
        self.dlam = np.zeros(n_eq)
        self.dx = np.zeros(n)
        self.lam = np.zeros(n_eq)  # equality multipliers of the last accepted solve
        self.nv = nv


@_jit
def _cholesky(H, L, i0, i1) -> bool:
    """L[i0:i1, i0:i1] <- lower Cholesky factor of H[i0:i1, i0:i1]; False if not SPD."""
    for j in range(i0, i1):
        d = H[j, j]
        for k in range(i0, j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:  # also catches NaN
            return False
        d = np.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, i1):
            s = H[i, j]
            for k in range(i0, j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True


@_jit
def _forward(L, y, i0, i1) -> None:
    """y[i0:i1] <- L[i0:i1, i0:i1]^-1 y[i0:i1] (in place)."""
    for i in range(i0, i1):
        s = y[i]
        for k in range(i0, i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]


@_jit
def _backward(L, y, i0, i1) -> None:
    """y[i0:i1] <- L[i0:i1, i0:i1]^-T y[i0:i1] (in place)."""
    for i in range(i1 - 1, i0 - 1, -1):
        s = y[i]
        for k in range(i + 1, i1):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]


@_jit
def _solve_blocks(L, y, nv, n) -> None:
    """y <- L^-1 y for the block-diagonal factor L (blocks [0, nv) and [nv, n))."""
    _forward(L, y, 0, nv)
    _forward(L, y, nv, n)


@_jit
def _solve_blocks_t(L, y, nv, n) -> None:
    """y <- L^-T y (blocks [0, nv) and [nv, n))."""
    _backward(L, y, 0, nv)
    _backward(L, y, nv, n)


@_jit
def _factor(H, A, nv, L, Y, S) -> bool:
    """L L^T = H (block-diagonal), Y = L^-1 A^T, S <- Cholesky factor of Y^T Y; False if
    impossible (H not block-diagonal positive definite, A rank-deficient)."""
    n, m = H.shape[0], A.shape[0]
    for i in range(nv):
        for j in range(nv, n):
            if H[i, j] != 0.0 or H[j, i] != 0.0:
                return False
    if not (_cholesky(H, L, 0, nv) and _cholesky(H, L, nv, n)):
        return False
    for e in range(m):
        for i in range(n):
            Y[i, e] = A[e, i]
        # forward substitution per block, column e of Y; a zero force block stays zero
        for i in range(nv):
            s = Y[i, e]
            for k in range(i):
                s -= L[i, k] * Y[k, e]
            Y[i, e] = s / L[i, i]
        nz = False
        for i in range(nv, n):
            if Y[i, e] != 0.0:
                nz = True
                break
        if nz:
            for i in range(nv, n):
                s = Y[i, e]
                for k in range(nv, i):
                    s -= L[i, k] * Y[k, e]
                Y[i, e] = s / L[i, i]
    for a in range(m):
        for c in range(a + 1):
            s = 0.0
            for i in range(n):
                s += Y[i, a] * Y[i, c]
            S[a, c] = s
    return _cholesky(S, S, 0, m)  # in place: column j reads S[j:, j] before overwriting it


@_jit
def _step(L, Y, S, nv, rhs_x, rhs_eq, x, lam, w) -> None:
    """Solve [H A^T; A 0] [x; lam] = [rhs_x; rhs_eq] with the factors of `_factor`.

    x = L^-T (w - Y lam) with w = L^-1 rhs_x and S S^T lam = Y^T w - rhs_eq.
    """
    n, m = x.shape[0], lam.shape[0]
    for i in range(n):
        w[i] = rhs_x[i]
    _solve_blocks(L, w, nv, n)
    for e in range(m):
        s = -rhs_eq[e]
        for i in range(n):
            s += Y[i, e] * w[i]
        lam[e] = s
    _forward(S, lam, 0, m)
    _backward(S, lam, 0, m)
    for i in range(n):
        s = w[i]
        for e in range(m):
            s -= Y[i, e] * lam[e]
        x[i] = s
    _solve_blocks_t(L, x, nv, n)


@_jit
def _kkt(H, g, A, b, C, l, u, tol, L, Y, S, w, r, r_eq, dx, dlam, nv, x, lam) -> int:
    n, m = H.shape[0], A.shape[0]
    if not _factor(H, A, nv, L, Y, S):
        return SINGULAR
    for i in range(n):
        r[i] = -g[i]
    _step(L, Y, S, nv, r, b, x, lam, w)
    # one refinement: residuals of both KKT rows, solved with the same factors
    for i in range(n):
        s = -g[i]
        for j in range(n):
            s -= H[i, j] * x[j]
        r[i] = s
    for e in range(m):
        s = b[e]
        for j in range(n):
            s -= A[e, j] * x[j]
        r_eq[e] = s
        for j in range(n):
            r[j] -= A[e, j] * lam[e]
    _step(L, Y, S, nv, r, r_eq, dx, dlam, w)
    for i in range(n):
        x[i] += dx[i]
        if not np.isfinite(x[i]):
            return SINGULAR
    for e in range(m):
        lam[e] += dlam[e]
    for row in range(C.shape[0]):
        s = 0.0
        for j in range(n):
            s += C[row, j] * x[j]
        if s < l[row] - tol or s > u[row] + tol:
            return INFEASIBLE
    return ACCEPTED


def kkt_solve(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, C: np.ndarray,
              l: np.ndarray, u: np.ndarray, tol: float, buf: KKTBuffers, x: np.ndarray) -> int:
    """x (n,) <- the equality-constrained optimum of the QP; ACCEPTED if every inequality row
    i holds l_i - tol <= C_i x <= u_i + tol (then x is the QP's optimum and buf.lam (n_eq,) its
    equality multipliers, sign convention H x + g + A^T lam = 0), else INFEASIBLE or SINGULAR
    (x then undefined). Shapes: H (n, n), g (n,), A (n_eq, n), b (n_eq,), C (n_in, n)."""
    return _kkt(H, g, A, b, C, l, u, tol, buf.L, buf.Y, buf.S, buf.w, buf.r, buf.r_eq, buf.dx,
                buf.dlam, buf.nv, x, buf.lam)
