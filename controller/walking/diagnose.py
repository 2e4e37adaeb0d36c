"""Why a walking-MPC cycle failed: violated constraint families, checked against an LP phase.

A QP returned by the solver is judged by the violation of each constraint family (``FAMILIES``) at
the returned point. When it fails, an elastic LP (minimal total slack making the constraints
feasible) tells a truly infeasible problem (the slack names the culprit families) from a solver
failure (the LP finds no slack needed).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from controller.qp_backend import proxqp
from controller.walking.assemble import BIG, FAMILIES

__all__ = ["VIOL_TOL", "elastic", "failure_cause", "failure_status", "violations"]

VIOL_TOL = 1e-6  # [m] violation accepted from the solver (absorbed by MPCConfig.solver_margin)


def _per_family(v: np.ndarray, slices: dict, rows: dict) -> dict[str, float]:
    return {name: float(v[slices[name]].max()) if rows[name] else 0.0 for name in FAMILIES}


def violations(problem, z: np.ndarray, slices: dict, rows: dict) -> dict[str, float]:
    """Largest violation of l <= C z <= u per family [m]."""
    _, _, C, lo, hi = problem
    cz = C @ z
    v = np.maximum(np.maximum(lo - cz, cz - hi), 0.0)
    return _per_family(v, slices, rows)


def elastic(problem, slices: dict, rows: dict) -> dict[str, float]:
    """LP phase check: minimal total slack making the constraints feasible, per family ({} if the
    LP itself fails)."""
    _, _, C, lo, hi = problem
    n_in, nz = C.shape
    ub_rows, ub_rhs = [], []
    for r in range(n_in):
        if hi[r] < BIG / 2:
            ub_rows.append((C[r], r))
            ub_rhs.append(hi[r])
        if lo[r] > -BIG / 2:
            ub_rows.append((-C[r], r))
            ub_rhs.append(-lo[r])
    A = np.zeros((len(ub_rows), nz + n_in))
    for k, (row, r) in enumerate(ub_rows):
        A[k, :nz] = row
        A[k, nz + r] = -1.0
    cost = np.concatenate([np.zeros(nz), np.ones(n_in)])
    bounds = [(None, None)] * nz + [(0.0, None)] * n_in
    res = linprog(cost, A_ub=A, b_ub=np.array(ub_rhs), bounds=bounds, method="highs")
    if not res.success:
        return {}
    return _per_family(res.x[nz:], slices, rows)


def _axis_cause(ax: int, status, viol: dict, slack: dict) -> str:
    name = str(status).split(".")[-1]
    culprit = {k: v for k, v in slack.items() if v > VIOL_TOL}
    if slack and not culprit:
        return (
            f"axis {'xy'[ax]}: {name}; solver failure: the LP phase "
            "finds the constraints feasible; violations of the returned point: "
            + ", ".join(f"{k} ({v:.3g} m)" for k, v in viol.items() if v > VIOL_TOL)
        )
    if not culprit:  # LP failed too: report the returned point's violations
        culprit = {k: v for k, v in viol.items() if v > VIOL_TOL}
    desc = ", ".join(f"{k} ({v:.3g} m)" for k, v in sorted(culprit.items(), key=lambda kv: -kv[1]))
    return f"axis {'xy'[ax]}: {name}; violated: {desc or 'none found'}"


def failure_cause(failures, problems, slices: dict, rows: dict) -> str:
    """One line per failed axis (``failures``: (axis, status, violations)): the families the LP
    phase needs slack in, or a solver failure with the returned point's violations."""
    parts = [
        _axis_cause(ax, status, viol, elastic(problems[ax], slices, rows))
        for ax, status, viol in failures
    ]
    return "; ".join(parts)


def failure_status(failures) -> str:
    """``"max_iter"`` when every failed axis only ran out of iterations, else ``"infeasible"``."""
    if any(s != proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED for _, s, _ in failures):
        return "infeasible"
    return "max_iter"
