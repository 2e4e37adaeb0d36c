"""Analytic bounds of the minimal RPI set Z of the tracking error (thesis ch. 4).

Z = sum_{i>=0} A_K^i B V (4.4), A_K = A + B K, V = [-u_peak, u_peak] (4.16), scalar input. The
bound of any linear combination L x~ is r_l u_peak with the ratio r_l = sum_i |L A_K^i B| (4.21).

Conventions: ``a_k`` has shape (n, n), ``b``, ``l`` and ``k_row`` shape (n,), n = 1 or 2. The
ratio is dimensionless relative to the input ([unit of L x~] / [unit of u]); bounds carry the
unit of the tracked variable ([m], [m/s]). Pure numpy / math; no simulator import.

The ratio r_l itself is computed in ``controller.series`` (closed forms 4.22-4.55, direct sum near
deadbeat), the worst-case sequences and vertices of Z in ``controller.zset``; this module turns
ratios into the per-variable bounds (4.8)-(4.14), adds the part of a residual orthogonal to B, and
re-exports the names of both modules so ``controller.mrpi`` stays the one import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.models import ModelError, dcm_row, input_key
from controller.series import (
    DIRECT_RTOL,
    RHO_DIRECT,
    ROUND_RTOL,
    TAIL_RTOL,
    Loop,
    Pattern,
    as_row,
    loop_ratios,
    pattern,
    ratio,
    ratio_with_error,
)
from controller.zset import support, vertices, worst_case_sequence

__all__ = [
    "DIRECT_RTOL",
    "RHO_DIRECT",
    "ROUND_RTOL",
    "ROWS",
    "TAIL_RTOL",
    "Loop",
    "Pattern",
    "TubeBounds",
    "orthogonal_bounds",
    "orthogonal_direction",
    "orthogonal_peak",
    "orthogonal_ratio",
    "pattern",
    "ratio",
    "ratio_with_error",
    "ratios",
    "state_rows",
    "support",
    "tube_bounds",
    "variable_bounds",
    "vertices",
    "worst_case_sequence",
]

ROWS = {"pcc": ("c", "cdot", "xi", "pc"), "px": ("xi", "pc"), "pdxp": ("xi", "pc", "pc_des")}


@dataclass(frozen=True)
class TubeBounds:
    """Per-variable tracking-error bounds of eqs. (4.9)-(4.14).

    Attributes:
        model: ``"pcc"``, ``"px"`` or ``"pdxp"``.
        u_peak: disturbance bound u^_peak of V (4.16), in the unit of the input [m].
        ratios: r per key (dimensionless for positions; [1/s] for ``cdot``).
        errors: max abs error of each ratio (see ``ratio_with_error``).
    Keys: pcc ``c``, ``cdot`` (4.9), ``xi`` = c + cdot/omega, ``pc`` (cCoP, 4.10); px ``xi``
    (4.11), ``pc`` (4.12); pdxp ``xi``, ``pc`` (state p_c, 4.13), ``pc_des`` (input, 4.14).
    ``pc`` is always the cCoP tracking-error bound.
    """

    model: str
    u_peak: float
    ratios: dict
    errors: dict

    @property
    def bounds(self) -> dict:
        """Bound of |tracking error| per key = ratio * u_peak."""
        return {k: r * self.u_peak for k, r in self.ratios.items()}


def state_rows(model: str, omega: float | None = None) -> dict:
    """Row L (tuple of n floats) of each state variable whose bound (4.9), (4.11), (4.13) is
    reported: pcc ``c``, ``cdot``, ``xi`` = c + cdot/omega; px ``xi``; pdxp ``xi``, ``pc``."""
    if model == "pcc":
        if omega is None:
            raise ModelError("omega: required for model pcc (DCM row L = [1, 1/omega]) [1/s]")
        return {"c": (1.0, 0.0), "cdot": (0.0, 1.0), "xi": dcm_row(omega)}
    if model == "pdxp":
        return {"xi": (1.0, 0.0), "pc": (0.0, 1.0)}
    if model == "px":
        return {"xi": (1.0,)}
    raise ModelError(f"model: unknown {model!r}; valid choices: pcc, px, pdxp")


def tube_bounds(model: str, a_k, b, k_row, u_peak: float, omega: float | None = None) -> TubeBounds:
    """All bounds (4.9)-(4.14) for closed loop ``a_k`` (n,n), ``b`` (n,), gain ``k_row`` (n,).

    The input tracking error u~ = K x~ + u^ (4.8) is bounded by (1 + r_K) u_peak.
    """
    if not (math.isfinite(u_peak) and u_peak >= 0):
        raise ModelError(f"u_peak: must be finite and >= 0, got {u_peak!r}")
    rows = state_rows(model, omega)
    rows[input_key(model)] = as_row(k_row)
    if len(rows["xi"]) == 1:
        ev = {k: ratio_with_error(a_k, b, np.array(r)) for k, r in rows.items()}
    else:
        ev = loop_ratios(a_k, b, rows)
    ratios = {k: v[0] for k, v in ev.items()}
    ratios[input_key(model)] += 1.0
    return TubeBounds(model, float(u_peak), ratios, {k: v[1] for k, v in ev.items()})


def orthogonal_direction(b: np.ndarray) -> np.ndarray:
    """Unit vector (2,) orthogonal to b (2,)."""
    d = np.array([-float(b[1]), float(b[0])])
    return d / np.linalg.norm(d)


def orthogonal_peak(b: np.ndarray, w_peak: float) -> float:
    """Largest |s| of w = s d (d = orthogonal_direction(b)) with every |w_j| <= w_peak."""
    return float(w_peak) / float(np.abs(orthogonal_direction(b)).max())


def orthogonal_ratio(a_k, b, row, w_peak: float) -> float:
    """r_L(d) s_max = sum_i |L A_K^i d| s_max [m]: the largest part of L x~ a residual
    w = s d orthogonal to B, |w_j| <= w_peak, can drive (see orthogonal_bounds); 0 for a 1-state
    loop (no direction orthogonal to B) or w_peak = 0."""
    b = np.ravel(np.asarray(b, dtype=float))
    if b.size == 1 or w_peak == 0.0:
        return 0.0
    return ratio(a_k, orthogonal_direction(b), np.asarray(row, float)) * orthogonal_peak(b, w_peak)


def orthogonal_bounds(model: str, a_k, b, k_row, w_peak: float,
                      omega: float | None = None) -> dict:
    """Bound per key (as ``tube_bounds``) of the error part driven by a residual orthogonal to B.

    The testbed checks x~+ = A_K x~ + B u^ + w with w orthogonal to B and |w_j| <= w_peak (the
    within-period variation of a realised input, which the ZOH model (3.39) does not have). For
    n = 2, w = s d with d = ``orthogonal_direction(b)`` and |s| <= ``orthogonal_peak(b,
    w_peak)``, so its part sum_i A_K^i d s_i of the error is bounded on row L by
    r_L(d) s_max, r_L(d) = sum_i |L A_K^i d|: the series (4.21) with d in place of B (same
    closed forms, ``ratio``). The input error u~ = K x~ + u^ (4.8) gets no direct w term. A
    1-state loop has no direction orthogonal to B: all zero. Total bound: tube_bounds + this.
    """
    rows = state_rows(model, omega)
    rows[input_key(model)] = as_row(k_row)
    return {k: orthogonal_ratio(a_k, b, r, w_peak) for k, r in rows.items()}


def variable_bounds(model: str, a_k, b, k_row, u_peak: float, omega: float | None = None) -> dict:
    """Bounds per key (see ``TubeBounds``) of the tracking errors, eqs. (4.9)-(4.14)."""
    return tube_bounds(model, a_k, b, k_row, u_peak, omega).bounds


def ratios(model: str, a_k, b, k_row, omega: float | None = None) -> dict:
    """Ratios bound / u_peak per key (see ``TubeBounds``)."""
    return tube_bounds(model, a_k, b, k_row, 1.0, omega).ratios
