"""summary.json: the verdict of a run and its figures, written when the run ends.

``status``: ``complete`` (the run reached its duration, or the robot fell: ``fell``),
``interrupted`` (SIGINT/SIGTERM, at a tick boundary), ``crashed`` (an exception in the loop:
``error``) or ``killed`` (rewritten by ``boundwalk recover`` from a killed run's MCAP); ``ticks``:
the feedback ticks logged.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from controller.certificate import axis_variables, check_axis

# m: a CoP on the polygon's edge (a sole rolling onto it) is inside, up to rounding
COP_MARGIN_TOL = 1e-9
EDGE_M = 1e-3  # a true CoP this close to the polygon's edge: the sole is rolling onto it


def true_cop_summary(margin: np.ndarray, gap: np.ndarray, required: float) -> dict[str, Any]:
    """The true CoP's figures over a run's 1 ms steps: its distance inside the support polygon
    (``margin`` (M,) m, -inf where no sole carried load) against the ``required`` one, the steps
    below it (``violations``; the edge itself counts as inside, a margin of -1e-17 is
    rounding), the steps within EDGE_M of the edge (``edge_steps``), and its gap to the
    realised cCoP (``gap`` (M,) m, max over the axes: the height and angular-momentum terms of
    eq. 3.9 that the WBC does not cancel)."""
    low = float(np.min(margin)) if margin.size else 0.0
    return {"margin_min_m": low if np.isfinite(low) else None,
            "margin_p01_m": float(np.percentile(margin, 1)) if np.all(np.isfinite(margin))
            else None,
            "required_m": required,
            "violations": int(np.sum(~(margin >= required - COP_MARGIN_TOL))),
            "edge_steps": int(np.sum(~(margin >= EDGE_M))),
            "gap_max_m": float(np.max(gap, initial=0.0)),
            "gap_p99_m": float(np.percentile(gap, 99)) if gap.size else 0.0}


def write_summary(out: Path, ctx, axis_logs: dict, extra: dict[str, Any],
                  checked: tuple[dict, int] | None = None) -> dict:
    """Check every axis, write summary.json, return it. ``checked``: the variables table and
    the assumption violations already computed (a recovered log's, checked run by run of
    consecutive ticks), instead of ``axis_logs``."""
    variables: dict[str, dict[str, float]] = {}
    assumption = 0
    for axis, log in axis_logs.items() if checked is None else ():
        if len(log["u"]) == 0:  # the run ended before its first period closed
            continue
        chk = check_axis(ctx.cert, log["x"], log["x_ref"], log["u"], log["u_ref"],
                         log.get("x_ref_next"))
        assumption += chk.assumption_violations
        variables.update(axis_variables(chk, axis))
    if checked is not None:
        variables, assumption = checked
    bound_violations = sum(v["violations"] for v in variables.values())
    summary = {
        # an interrupted or crashed run certifies nothing beyond its ticks: never "passed"
        "passed": bound_violations == 0 and assumption == 0 and not extra.get("fell", False)
        and not extra.get("error") and extra.get("status", "complete") == "complete"
        and not extra.get("true_cop", {}).get("violations", 0),
        "status": "complete",
        "ticks": 0,
        "variables": variables,
        "assumption_violations": assumption,
        "bound_violations": bound_violations,
        "u_peak": ctx.cert.u_peak,
        "gains": {"k": ctx.cert.gains.k, "lam": ctx.cert.gains.lam},
        "fell": False, "steps": 0, "distance_m": 0.0,
        "cop_realisation": {"max_m": 0.0, "p99_m": 0.0},
        "solver_failures": {"wbc": 0, "mpc": 0},
        "timing": {"real_time_factor": 0.0, "wbc_solve_us_median": 0.0,
                   "mpc_solve_us_median": 0.0, "tick_us_median": 0.0},
    }
    if getattr(ctx, "envelope", None) is not None:
        summary["envelope"] = ctx.envelope
    summary.update(extra)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary


def amend_summary(out: Path, summary: dict, **changes: Any) -> dict:
    """``summary`` with ``changes``, written again as ``out/summary.json`` (e.g. what became of
    the recording, known only once the summary is written: the recording is built from the
    closed log)."""
    summary = {**summary, **changes}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary
