"""Compiled (numba) dense Cholesky kernels shared by the exact QP solvers: the walking MPC's dual
active-set method (``controller.walking.dual``) and the WBC's KKT fast path (``wbc.kkt``).

Small dense systems (tens of unknowns) solved many times: plain loops compiled once beat LAPACK's
call overhead at this size. Imported only by modules that need numba (it loads it).
"""

from __future__ import annotations

import functools

import numba
import numpy as np
from numba import njit

__all__ = ["backward", "bound", "cholesky", "forward", "jit"]


def jit(fn):
    """numba.njit with the on-disk cache; without a writable cache location (a read-only
    install), numba refuses cache=True at decoration, so compile per process instead."""
    try:
        return njit(cache=True)(fn)
    except RuntimeError:
        return njit(cache=False)(fn)


def bound(kernel, *args):
    """kernel(*args) as a call of no arguments through the machine code compiled for exactly
    the types of args (compiled, or loaded from the cache, now).

    It skips numba's type dispatch of every call (about 0.15 us an argument: 6 of fill_mode's
    12 us a tick with its 38). Only for args that are fixed buffers (the same objects every
    call, so the same types): the compiled entry point unboxes them without checking that an
    array's layout is the one it was compiled for. Without numba's JIT
    (NUMBA_DISABLE_JIT=1) the plain function."""
    if not isinstance(kernel, numba.core.registry.CPUDispatcher):
        return functools.partial(kernel, *args)
    sig = tuple(numba.typeof(a) for a in args)
    kernel.compile(sig)
    return functools.partial(kernel.overloads[sig].entry_point, *args)


@jit
def cholesky(A, n, L) -> bool:
    """L[:n, :n] <- lower Cholesky factor of A[:n, :n]; False unless positive definite.

    L may be A itself (in place): column j reads A[j:, j] before writing it."""
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True


@jit
def forward(L, n, y) -> None:
    """y <- L^-1 y (L lower, n x n)."""
    for i in range(n):
        s = y[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]


@jit
def backward(L, n, y) -> None:
    """y <- L^-T y (L lower, n x n)."""
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]
