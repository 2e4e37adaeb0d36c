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
equalities (zero: they constrain vdot only); and within a block, only the indices coupled by
an off-diagonal entry enter the factorisation (none in double support; in single support the
floating base and the swing leg, which the swing sole's Jacobian couples). One step of
iterative refinement with the same factors recovers the digits the Schur complement loses to H's
conditioning (~1e7).

Every buffer is preallocated by the caller (`KKTBuffers`); the kernels allocate nothing.
"""

from __future__ import annotations

import numpy as np

from controller.jitlinalg import backward, bound, cholesky, forward
from controller.jitlinalg import jit as _jit

# kkt_solve's outcomes
ACCEPTED = 0  # x_e satisfies every inequality row: the QP's optimum
INFEASIBLE = 1  # some inequality row is violated by more than tol: solve the whole QP
SINGULAR = 2  # H not block-diagonal positive definite, or A rank-deficient: solve the QP

__all__ = ["ACCEPTED", "INFEASIBLE", "SINGULAR", "ActiveSet", "KKTBuffers", "active_set_iterate",
           "kkt_solve", "kkt_solver"]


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
        self.cpl = np.zeros(n, dtype=np.bool_)  # _coupling's outputs
        self.idx = np.zeros(n, dtype=np.int64)
        self.nc = np.zeros(3, dtype=np.int64)
        self.has_f = np.zeros(n_eq, dtype=np.bool_)
        self.nv = nv


@_jit
def _coupling(H, i0, i1, cpl, idx, c0) -> int:
    """Mark in cpl the indices of block [i0, i1) with a nonzero off-diagonal entry of H (H
    symmetric), list them in idx from position c0 in increasing order; returns the end position.

    The others are decoupled: their row and column of the block's Cholesky factor are zero but
    for the diagonal, so the factor and its solves touch only the listed indices; the sums they
    skip are of exact zeros, so the result is the dense algorithm's bit for bit.
    """
    for i in range(i0, i1):
        cpl[i] = False
    for i in range(i0 + 1, i1):
        for j in range(i0, i):
            if H[i, j] != 0.0:
                cpl[i] = cpl[j] = True
    c = c0
    for i in range(i0, i1):
        if cpl[i]:
            idx[c] = i
            c += 1
    return c


@_jit
def _cholesky(H, L, i0, i1, cpl, idx, c0, c1) -> bool:
    """L[i0:i1, i0:i1] <- lower Cholesky factor of H[i0:i1, i0:i1]; False if not SPD.

    Only L's diagonal and its entries between coupled indices (idx[c0:c1], _coupling) are
    written; the others are zero and never read.
    """
    for j in range(i0, i1):
        if not cpl[j]:
            if not H[j, j] > 0.0:  # also catches NaN
                return False
            L[j, j] = np.sqrt(H[j, j])
    for a in range(c0, c1):
        j = idx[a]
        d = H[j, j]
        for b in range(c0, a):
            d -= L[j, idx[b]] * L[j, idx[b]]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        L[j, j] = d
        for a2 in range(a + 1, c1):
            i = idx[a2]
            s = H[i, j]
            for b in range(c0, a):
                s -= L[i, idx[b]] * L[j, idx[b]]
            L[i, j] = s / d
    return True


@_jit
def _forward(L, y, i0, i1, cpl, idx, c0, c1) -> None:
    """y[i0:i1] <- L[i0:i1, i0:i1]^-1 y[i0:i1] (in place; L from _cholesky)."""
    a = c0
    for i in range(i0, i1):
        s = y[i]
        if cpl[i]:  # i = idx[a]: the coupled indices before it are idx[c0:a]
            for b in range(c0, a):
                s -= L[i, idx[b]] * y[idx[b]]
            a += 1
        y[i] = s / L[i, i]


@_jit
def _backward(L, y, i0, i1, cpl, idx, c0, c1) -> None:
    """y[i0:i1] <- L[i0:i1, i0:i1]^-T y[i0:i1] (in place; L from _cholesky)."""
    a = c1
    for i in range(i1 - 1, i0 - 1, -1):
        s = y[i]
        if cpl[i]:  # i = idx[a - 1]: the coupled indices after it are idx[a:c1]
            for b in range(a, c1):
                s -= L[idx[b], i] * y[idx[b]]
            a -= 1
        y[i] = s / L[i, i]


@_jit
def _factor_h(H, nv, L, cpl, idx, nc) -> bool:
    """L L^T = H (block-diagonal); False if H is not block-diagonal positive definite.

    Outputs besides: cpl, idx, nc (3,) the coupled indices of each H block (_coupling: block 0
    idx[nc[0]:nc[1]], block 1 idx[nc[1]:nc[2]]).
    """
    n = H.shape[0]
    for i in range(nv):
        for j in range(nv, n):
            if H[i, j] != 0.0 or H[j, i] != 0.0:
                return False
    nc[0] = 0
    nc[1] = _coupling(H, 0, nv, cpl, idx, 0)
    nc[2] = _coupling(H, nv, n, cpl, idx, nc[1])
    return (_cholesky(H, L, 0, nv, cpl, idx, nc[0], nc[1])
            and _cholesky(H, L, nv, n, cpl, idx, nc[1], nc[2]))


@_jit
def _factor_eq(A, nv, L, Y, S, cpl, idx, nc, has_f) -> bool:
    """With H's factor L (_factor_h): Y = (L^-1 A^T)^T, S <- Cholesky factor of Y Y^T; False if
    A is rank-deficient. has_f (n_eq,) whether A's row e has a nonzero force part (else Y's row
    e is zero in the force columns, skipped)."""
    n, m = L.shape[0], A.shape[0]
    for e in range(m):
        y = Y[e]
        for i in range(n):
            y[i] = A[e, i]
        _forward(L, y, 0, nv, cpl, idx, nc[0], nc[1])
        has_f[e] = False
        for i in range(nv, n):
            if y[i] != 0.0:
                has_f[e] = True
                break
        if has_f[e]:
            _forward(L, y, nv, n, cpl, idx, nc[1], nc[2])
    for a in range(m):
        for c in range(a + 1):
            top = n if has_f[a] and has_f[c] else nv
            s = 0.0
            for i in range(top):
                s += Y[a, i] * Y[c, i]
            S[a, c] = s
    return cholesky(S, m, S)


@_jit
def _step(L, Y, S, nv, cpl, idx, nc, has_f, rhs_x, rhs_eq, x, lam, w) -> None:
    """Solve [H A^T; A 0] [x; lam] = [rhs_x; rhs_eq] with the factors of `_factor_h` and
    `_factor_eq`.

    x = L^-T (w - Y^T lam) with w = L^-1 rhs_x and S S^T lam = Y w - rhs_eq.
    """
    n, m = x.shape[0], lam.shape[0]
    for i in range(n):
        w[i] = rhs_x[i]
    _forward(L, w, 0, nv, cpl, idx, nc[0], nc[1])
    _forward(L, w, nv, n, cpl, idx, nc[1], nc[2])
    for e in range(m):
        s = -rhs_eq[e]
        for i in range(n if has_f[e] else nv):
            s += Y[e, i] * w[i]
        lam[e] = s
    forward(S, m, lam)
    backward(S, m, lam)
    for i in range(n):
        x[i] = w[i]
    for e in range(m):
        for i in range(n if has_f[e] else nv):
            x[i] -= Y[e, i] * lam[e]
    _backward(L, x, 0, nv, cpl, idx, nc[0], nc[1])
    _backward(L, x, nv, n, cpl, idx, nc[1], nc[2])


@_jit
def _row_value(C, row, x, nv, n_vdot_free) -> float:
    """C[row] x, skipping the zero vdot part of the first n_vdot_free rows."""
    s = 0.0
    for j in range(nv if row < n_vdot_free else 0, x.shape[0]):
        s += C[row, j] * x[j]
    return s


@_jit
def _kkt(H, g, A, b, C, l, u, tol, n_vdot_free, L, Y, S, w, r, r_eq, dx, dlam, cpl, idx, nc,
         has_f, nv, x, lam) -> int:
    if not _factor_h(H, nv, L, cpl, idx, nc):
        return SINGULAR
    return _kkt_factored(H, g, A, b, C, l, u, tol, n_vdot_free, L, Y, S, w, r, r_eq, dx, dlam,
                         cpl, idx, nc, has_f, nv, x, lam)


@_jit
def _kkt_factored(H, g, A, b, C, l, u, tol, n_vdot_free, L, Y, S, w, r, r_eq, dx, dlam, cpl,
                  idx, nc, has_f, nv, x, lam) -> int:
    """_kkt with H's factor (L, cpl, idx, nc) already in place (_factor_h)."""
    n, m = H.shape[0], A.shape[0]
    if not _factor_eq(A, nv, L, Y, S, cpl, idx, nc, has_f):
        return SINGULAR
    for i in range(n):
        r[i] = -g[i]
    _step(L, Y, S, nv, cpl, idx, nc, has_f, r, b, x, lam, w)
    # one refinement: residuals of both KKT rows (H block-diagonal), solved with the same factors
    for i in range(n):
        j0, j1 = (0, nv) if i < nv else (nv, n)
        s = -g[i]
        if not cpl[i]:  # a decoupled index: its row of H is its diagonal entry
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
    _step(L, Y, S, nv, cpl, idx, nc, has_f, r, r_eq, dx, dlam, w)
    for i in range(n):
        x[i] += dx[i]
        if not np.isfinite(x[i]):
            return SINGULAR
    for e in range(m):
        lam[e] += dlam[e]
    for row in range(C.shape[0]):
        s = _row_value(C, row, x, nv, n_vdot_free)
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
                buf.r_eq, buf.dx, buf.dlam, buf.cpl, buf.idx, buf.nc, buf.has_f, buf.nv, x,
                buf.lam)


def kkt_solver(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, C: np.ndarray,
               l: np.ndarray, u: np.ndarray, tol: float, buf: KKTBuffers, x: np.ndarray,
               n_force_rows: int = 0):
    """kkt_solve on these very buffers as a call of no arguments, returning its outcome: the
    compiled code bound once (controller.jitlinalg.bound), for a tick that refills the same
    arrays in place every time."""
    return bound(_kkt, H, g, A, b, C, l, u, float(tol), int(n_force_rows), buf.L, buf.Y, buf.S,
                 buf.w, buf.r, buf.r_eq, buf.dx, buf.dlam, buf.cpl, buf.idx, buf.nc, buf.has_f,
                 int(buf.nv), x, buf.lam)


@_jit
def _most_violated(C, l, u, x, tol, nv, n_force_rows, held) -> tuple:
    """The inequality row (not held) furthest outside its bounds by more than tol, and whether
    its upper bound; (-1, False) if every row holds."""
    worst, worst_v, up = -1, tol, False
    for row in range(C.shape[0]):
        if held[row]:
            continue
        s = _row_value(C, row, x, nv, n_force_rows)
        if s - u[row] > worst_v:
            worst, worst_v, up = row, s - u[row], True
        elif l[row] - s > worst_v:
            worst, worst_v, up = row, l[row] - s, False
    return worst, up


@_jit
def _iterate(H, g, A, b, C, l, u, tol, n_force_rows, rows, upper, k, start_at_x, max_iter,
             A_ext, b_ext, L, Y, S_flat, w, r, r_eq, dx, dlam, cpl, idx, nc, has_f, nv, x, lam,
             held) -> tuple:
    """Guess-and-check active set: solve with rows[:k] held at their bounds, add the most
    violated other row, or drop the active row whose multiplier has the wrong sign the most,
    until the KKT conditions hold (ACCEPTED) or max_iter solves, max_rows rows or a singular
    system end it. Returns (outcome, k, solves). start_at_x: x is already the optimum with
    rows[:k] held (the fast path's, k = 0), so the first solve is skipped."""
    m0, max_rows = A.shape[0], rows.shape[0]
    n = x.shape[0]
    for e in range(m0):
        for j in range(n):
            A_ext[e, j] = A[e, j]
        b_ext[e] = b[e]
    solves = 0
    if start_at_x:
        for i in range(n):
            if not np.isfinite(x[i]):  # (non-finite data: no verdict either way)
                return SINGULAR, k, solves
    for it in range(max_iter + 1):
        m = m0 + k
        held[:] = False
        for i in range(k):
            held[rows[i]] = True
        if not (it == 0 and start_at_x):
            if solves == max_iter:
                return INFEASIBLE, k, solves
            for i in range(k):
                for j in range(n):
                    A_ext[m0 + i, j] = C[rows[i], j]
                b_ext[m0 + i] = u[rows[i]] if upper[i] else l[rows[i]]
            if solves == 0 and not _factor_h(H, nv, L, cpl, idx, nc):  # H: once a call
                return SINGULAR, k, solves
            solves += 1
            out = _kkt_factored(H, g, A_ext[:m], b_ext[:m], C, l, u, tol, n_force_rows, L,
                                Y[:m], S_flat[:m * m].reshape((m, m)), w, r, r_eq[:m], dx,
                                dlam[:m], cpl, idx, nc, has_f[:m], nv, x, lam[:m])
            if out == SINGULAR:
                return SINGULAR, k, solves
        row, up = _most_violated(C, l, u, x, tol, nv, n_force_rows, held)
        if row >= 0:
            if k == max_rows:
                return INFEASIBLE, k, solves
            rows[k], upper[k] = row, up
            k += 1
            continue
        drop, drop_v = -1, tol  # C x <= u held: lam >= 0; C x >= l held: lam <= 0
        for i in range(k):
            wrong = -lam[m0 + i] if upper[i] else lam[m0 + i]
            if wrong > drop_v:
                drop, drop_v = i, wrong
        if drop < 0:
            for i in range(n):  # NaN compares false: non-finite data would pass every check
                if not np.isfinite(x[i]):
                    return SINGULAR, k, solves
            return ACCEPTED, k, solves
        k -= 1
        rows[drop], upper[drop] = rows[k], upper[k]
    return INFEASIBLE, k, solves


def active_set_iterate(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray,
                       C: np.ndarray, l: np.ndarray, u: np.ndarray, tol: float,
                       active: ActiveSet, x: np.ndarray, n_force_rows: int = 0,
                       max_iter: int = 8, start_at_x: bool = False) -> int:
    """From the rows of `active` (the last solution's), a guess-and-check active set: each
    solve holds the current rows as equalities (C_i x = u_i, or l_i); the most violated other
    row joins, or the held row whose multiplier has the wrong sign the most leaves, until every
    other row holds to tol and every held row's multiplier has its sign (>= -tol at an upper
    bound, <= tol at a lower one): the KKT conditions of the QP, so x is its optimum
    (ACCEPTED). Else INFEASIBLE (max_iter solves or active.max_rows rows, no verdict) or
    SINGULAR (held rows dependent), and the caller solves the QP otherwise. active.k and rows
    are left as the last guess (the next tick starts there when accepted); active.solves counts
    the KKT solves of the call.

    start_at_x: x already holds the optimum with active's rows held (kkt_solve's, k = 0)."""
    buf = active.buf
    out, active.k, active.solves = _iterate(
        H, g, A, b, C, l, u, tol, n_force_rows, active.rows, active.upper, active.k,
        start_at_x, max_iter, active.A, active.b, buf.L, buf.Y, active.S, buf.w, buf.r,
        buf.r_eq, buf.dx, buf.dlam, buf.cpl, buf.idx, buf.nc, buf.has_f, buf.nv, x, buf.lam,
        active.held)
    return out


class ActiveSet:
    """Up to `max_rows` inequality rows held as equalities (rows (max_rows,) into C, upper
    (max_rows,) bool: the upper bound, else the lower; the first k are in use), with the
    scratch of active_set_iterate for a QP of n variables (nv vdot), n_eq equalities and
    n_rows inequality rows."""

    def __init__(self, n: int, nv: int, n_eq: int, max_rows: int, n_rows: int):
        self.max_rows, self.k = max_rows, 0
        self.rows = np.zeros(max_rows, dtype=np.int64)
        self.upper = np.zeros(max_rows, dtype=np.bool_)
        m = n_eq + max_rows
        self.buf = KKTBuffers(n, nv, m)
        self.A, self.b = np.zeros((m, n)), np.zeros(m)
        self.S = np.zeros(m * m)
        self.held = np.zeros(n_rows, dtype=np.bool_)  # per row of C: held (scratch)
        self.solves = 0  # KKT solves of the last active_set_iterate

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
