"""ProxQP (dense) solve of one walking-MPC axis: built once, then warm-started with one cold retry.

The QP has fixed dimensions, so it is created on the first cycle and only updated afterwards.
"""

from __future__ import annotations

import numpy as np

from controller.qp_backend import proxqp
from controller.walking.config import MPCConfig

__all__ = ["accepted", "exact", "new_qp", "resolve"]


def new_qp(cfg: MPCConfig, nz: int, n_in: int, problem) -> proxqp.dense.QP:
    """A ProxQP problem for ``problem`` = (H, g, C, l, u), solved once from scratch."""
    H, g, C, lo, hi = problem
    qp = proxqp.dense.QP(nz, 0, n_in)
    qp.settings.eps_abs = cfg.eps_abs
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = cfg.max_iter
    qp.settings.max_iter_in = cfg.max_iter_in
    # ProxQP's default infeasibility threshold (1e-4) flags these mm-scale problems
    # as primal infeasible when they are not (checked against an LP phase)
    qp.settings.eps_primal_inf = cfg.eps_infeasible
    qp.settings.eps_dual_inf = cfg.eps_infeasible
    qp.settings.verbose = False
    qp.init(H, g, None, None, C, lo, hi)
    qp.solve()
    return qp


def resolve(qp: proxqp.dense.QP, cfg: MPCConfig, problem) -> None:
    """Update ``qp`` to this cycle's ``problem`` and solve it warm, then cold if that fails."""
    H, g, C, lo, hi = problem
    # warm start from the previous primal-dual solution; ProxQP's
    # WARM_START_WITH_PREVIOUS_RESULT also keeps the previous proximal state, which was
    # seen to report primal infeasibility after one iteration on feasible updates
    qp.settings.initial_guess = proxqp.InitialGuess.COLD_START_WITH_PREVIOUS_RESULT
    qp.update(H=H, g=g, C=C, l=lo, u=hi, update_preconditioner=False)
    qp.settings.max_iter = min(cfg.warm_max_iter, cfg.max_iter)
    qp.solve()
    if qp.results.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
        # a cold retry with the full budget before declaring a failure
        qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
        qp.settings.max_iter = cfg.max_iter
        qp.solve()


def accepted(status, worst: float, tol: float, z: np.ndarray) -> bool:
    """A solution is kept when solved, or stopped at max_iter with every constraint met: such a
    max-iterations result is a safe (if not quite optimal) plan, reported as such in the status."""
    ok = status in (
        proxqp.QPSolverOutput.PROXQP_SOLVED,
        proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED,
    )
    return ok and not worst > tol and bool(np.all(np.isfinite(z)))


def exact(statuses) -> bool:
    """Every axis solved to accuracy (not merely stopped feasible at max_iter)."""
    return all(st == proxqp.QPSolverOutput.PROXQP_SOLVED for st in statuses)
