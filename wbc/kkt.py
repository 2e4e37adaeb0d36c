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
S = A H^-1 A^T (n_eq, n_eq) is formed from Y^T = L^-1 A^T, skipping the force rows of the contact
equalities (zero: they constrain vdot only); a diagonal block (the vdot block in double
support) is factored as one. One step of iterative refinement with the same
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

__all__ = ["ACCEPTED", "INFEASIBLE", "SINGULAR", "ActiveSet", "KKTBuffers", "active_set_solve",
           "kkt_solve"]


class KKTBuffers:
    """Scratch of kkt_solve for a QP with n variables (nv of them vdot) and n_eq equalities."""

    def __init__(self, n: int, nv: int, n_eq: int):
        self.L = np.zeros((n, n))  # the two Cholesky blocks (lower triangles)
        self.Y = np.zeros((n_eq, n))  # (L^-1 A^T)^T: rows contiguous for the inner loops
        self.S = np.zeros((n_eq, n_eq))  # its Cholesky factor after kkt_solve
        self.w = np.zeros(n)
        self.r = np.zeros(n)
        self.r_eq = np.zeros(n_eq)
        self.dlam = np.zeros(n_eq)
        self.dx = np.zeros(n)
        self.lam = np.zeros(n_eq)  # equality multipliers of the last accepted solve
        self.diag = np.zeros(2, dtype=np.bool_)
        self.has_f = np.zeros(n_eq, dtype=np.bool_)
        self.nv = nv


@_jit
def _is_diagonal(H, i0, i1) -> bool:
    """True if H[i0:i1, i0:i1] has no nonzero below its diagonal (H symmetric)."""
    for i in range(i0 + 1, i1):
        for j in range(i0, i):
            if H[i, j] != 0.0:
                return False
    return True


@_jit
def _cholesky(H, L, i0, i1, diag) -> bool:
    """L[i0:i1, i0:i1] <- lower Cholesky factor of H[i0:i1, i0:i1]; False if not SPD.

    diag: the block is diagonal (_is_diagonal), so only L's diagonal is written (and read).
    """
    if diag:
        for j in range(i0, i1):
            if not H[j, j] > 0.0:  # also catches NaN
                return False
            L[j, j] = np.sqrt(H[j, j])
        return True
    for j in range(i0, i1):
        d = H[j, j]
        for k in range(i0, j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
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
def _forward(L, y, i0, i1, diag) -> None:
    """y[i0:i1] <- L[i0:i1, i0:i1]^-1 y[i0:i1] (in place)."""
    for i in range(i0, i1):
        s = y[i]
        if not diag:
            for k in range(i0, i):
                s -= L[i, k] * y[k]
        y[i] = s / L[i, i]


@_jit
def _backward(L, y, i0, i1, diag) -> None:
    """y[i0:i1] <- L[i0:i1, i0:i1]^-T y[i0:i1] (in place)."""
    for i in range(i1 - 1, i0 - 1, -1):
        s = y[i]
        if not diag:
            for k in range(i + 1, i1):
                s -= L[k, i] * y[k]
        y[i] = s / L[i, i]


@_jit
def _factor(H, A, nv, L, Y, S, diag, has_f) -> bool:
    """L L^T = H (block-diagonal), Y = (L^-1 A^T)^T, S <- Cholesky factor of Y Y^T; False if
    impossible (H not block-diagonal positive definite, A rank-deficient).

    Outputs besides: diag (2,) whether each H block is diagonal; has_f (n_eq,) whether A's
    row e has a nonzero force part (else Y's row e is zero in the force columns, skipped).
    """
    n, m = H.shape[0], A.shape[0]
    for i in range(nv):
        for j in range(nv, n):
            if H[i, j] != 0.0 or H[j, i] != 0.0:
                return False
    diag[0], diag[1] = _is_diagonal(H, 0, nv), _is_diagonal(H, nv, n)
    if not (_cholesky(H, L, 0, nv, diag[0]) and _cholesky(H, L, nv, n, diag[1])):
        return False
    for e in range(m):
        y = Y[e]
        for i in range(n):
            y[i] = A[e, i]
        _forward(L, y, 0, nv, diag[0])
        has_f[e] = False
        for i in range(nv, n):
            if y[i] != 0.0:
                has_f[e] = True
                break
        if has_f[e]:
            _forward(L, y, nv, n, diag[1])
    for a in range(m):
        for c in range(a + 1):
            top = n if has_f[a] and has_f[c] else nv
            s = 0.0
            for i in range(top):
                s += Y[a, i] * Y[c, i]
            S[a, c] = s
    return _cholesky(S, S, 0, m, False)  # in place: column j reads S[j:, j] before overwriting it


@_jit
def _step(L, Y, S, nv, diag, has_f, rhs_x, rhs_eq, x, lam, w) -> None:
    """Solve [H A^T; A 0] [x; lam] = [rhs_x; rhs_eq] with the factors of `_factor`.

    x = L^-T (w - Y^T lam) with w = L^-1 rhs_x and S S^T lam = Y w - rhs_eq.
    """
    n, m = x.shape[0], lam.shape[0]
    for i in range(n):
        w[i] = rhs_x[i]
    _forward(L, w, 0, nv, diag[0])
    _forward(L, w, nv, n, diag[1])
    for e in range(m):
        s = -rhs_eq[e]
        for i in range(n if has_f[e] else nv):
            s += Y[e, i] * w[i]
        lam[e] = s
    _forward(S, lam, 0, m, False)
    _backward(S, lam, 0, m, False)
    for i in range(n):
        x[i] = w[i]
    for e in range(m):
        for i in range(n if has_f[e] else nv):
            x[i] -= Y[e, i] * lam[e]
    _backward(L, x, 0, nv, diag[0])
    _backward(L, x, nv, n, diag[1])


@_jit
def _kkt(H, g, A, b, C, l, u, tol, n_vdot_free, L, Y, S, w, r, r_eq, dx, dlam, diag, has_f, nv,
         x, lam) -> int:
    n, m = H.shape[0], A.shape[0]
    if not _factor(H, A, nv, L, Y, S, diag, has_f):
        return SINGULAR
    for i in range(n):
        r[i] = -g[i]
    _step(L, Y, S, nv, diag, has_f, r, b, x, lam, w)
    # one refinement: residuals of both KKT rows (H block-diagonal), solved with the same factors
    for i in range(n):
        j0, j1 = (0, nv) if i < nv else (nv, n)
        s = -g[i]
        if (diag[0] and i < nv) or (diag[1] and i >= nv):
            s -= H[i, i] * x[i]
        else:
            for j in range(j0, j1):
                s -= H[i, j] * x[j]
        r[i] = s
    for e in range(m):
        s = b[e]
        for j in range(n if has_f[e] else nv):
            s -= A[e, j] * x[j]
        r_eq[e] = s
        for j in range(n if has_f[e] else nv):
            r[j] -= A[e, j] * lam[e]
    _step(L, Y, S, nv, diag, has_f, r, r_eq, dx, dlam, w)
    for i in range(n):
        x[i] += dx[i]
        if not np.isfinite(x[i]):
            return SINGULAR
    for e in range(m):
        lam[e] += dlam[e]
    for row in range(C.shape[0]):
        s = 0.0
        for j in range(nv if row < n_vdot_free else 0, n):
            s += C[row, j] * x[j]
        if s < l[row] - tol or s > u[row] + tol:
            return INFEASIBLE
    return ACCEPTED


def kkt_solve(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, C: np.ndarray,
              l: np.ndarray, u: np.ndarray, tol: float, buf: KKTBuffers, x: np.ndarray,
              n_force_rows: int = 0) -> int:
    """x (n,) <- the equality-constrained optimum of the QP; ACCEPTED if every inequality row
    i holds l_i - tol <= C_i x <= u_i + tol (then x is the QP's optimum and buf.lam (n_eq,) its
    equality multipliers, sign convention H x + g + A^T lam = 0), else INFEASIBLE or SINGULAR
    (x then undefined). Shapes: H (n, n), g (n,), A (n_eq, n), b (n_eq,), C (n_in, n).

    n_force_rows: the first rows of C have a zero vdot part (C[:n_force_rows, :nv] == 0, the
    friction rows of wbc.qp), so their check skips it."""
    return _kkt(H, g, A, b, C, l, u, tol, n_force_rows, buf.L, buf.Y, buf.S, buf.w, buf.r,
                buf.r_eq, buf.dx, buf.dlam, buf.diag, buf.has_f, buf.nv, x, buf.lam)


@_jit
def _active(H, g, A, b, C, l, u, tol, n_force_rows, rows, upper, k, A_ext, b_ext, L, Y, S, w, r,
            r_eq, dx, dlam, diag, has_f, nv, x, lam) -> int:
    m0 = A.shape[0]
    for e in range(m0):
        for j in range(A.shape[1]):
            A_ext[e, j] = A[e, j]
        b_ext[e] = b[e]
    for i in range(k):
        for j in range(A.shape[1]):
            A_ext[m0 + i, j] = C[rows[i], j]
        b_ext[m0 + i] = u[rows[i]] if upper[i] else l[rows[i]]
    out = _kkt(H, g, A_ext, b_ext, C, l, u, tol, n_force_rows, L, Y, S, w, r, r_eq, dx, dlam,
               diag, has_f, nv, x, lam)
    if out != ACCEPTED:
        return out
    for i in range(k):  # C x <= u active: lam >= 0; C x >= l active: lam <= 0
        if (lam[m0 + i] < -tol) if upper[i] else (lam[m0 + i] > tol):
            return INFEASIBLE
    return ACCEPTED


def active_set_solve(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, C: np.ndarray,
                     l: np.ndarray, u: np.ndarray, tol: float, active: ActiveSet, x: np.ndarray,
                     n_force_rows: int = 0) -> int:
    """kkt_solve with the rows of `active` as equalities (C_i x = u_i, or l_i): ACCEPTED if
    every other row holds to tol and every active row's multiplier has its sign (>= -tol at an
    upper bound, <= tol at a lower one): the KKT conditions of the QP, so x is its optimum.
    """
    k = active.k
    m = A.shape[0] + k
    buf = active.buf
    return _active(H, g, A, b, C, l, u, tol, n_force_rows, active.rows, active.upper, k,
                   active.A[:m], active.b[:m], buf.L, buf.Y[:m], active.S[:m * m].reshape(m, m),
                   buf.w, buf.r, buf.r_eq[:m], buf.dx, buf.dlam[:m], buf.diag, buf.has_f[:m],
                   buf.nv, x, buf.lam[:m])


class ActiveSet:
    """Up to `max_rows` inequality rows held as equalities (rows (max_rows,) into C, upper
    (max_rows,) bool: the upper bound, else the lower; the first k are in use), with the
    scratch of active_set_solve for a QP of n variables (nv vdot) and n_eq equalities."""

    def __init__(self, n: int, nv: int, n_eq: int, max_rows: int):
        self.max_rows, self.k = max_rows, 0
        self.rows = np.zeros(max_rows, dtype=np.int64)
        self.upper = np.zeros(max_rows, dtype=np.bool_)
        m = n_eq + max_rows
        self.buf = KKTBuffers(n, nv, m)
        self.A, self.b = np.zeros((m, n)), np.zeros(m)
        self.S = np.zeros(m * m)

    def take(self, C: np.ndarray, l: np.ndarray, u: np.ndarray, x: np.ndarray, z: np.ndarray,
             z_min: float = 1e-8, gap: float = 1e-5) -> None:
        """The rows a solver's solution x (n,) holds at a bound: multiplier |z_i| > z_min
        (ProxQP's z (rows,), of C's first rows; > 0 at the upper bound) and C_i x within gap
        of that bound (N or N m). k = 0 if there are more than max_rows."""
        cx = C[:len(z)] @ x
        hit = np.flatnonzero(((z > z_min) & (cx >= u[:len(z)] - gap))
                             | ((z < -z_min) & (cx <= l[:len(z)] + gap)))
        if len(hit) > self.max_rows:
            self.k = 0
            return
        self.k = len(hit)
        self.rows[:self.k] = hit
        self.upper[:self.k] = z[hit] > 0
