"""The certificate of a run: its bounds, and the check of every logged feedback tick against them.

Per axis and feedback tick, from the logged true state x, reference x_ref, realised input u and
reference input u_ref (DESIGN.md, "Tracking error and its certificate"):

- assumption: the effective disturbance back-computed from the states,
  x~+ - (A + B K) x~ = B u^_eff + w_perp (least squares along B), satisfies |u^_eff| <= u_peak and
  |w_perp| <= the declared w_perp box;
- conclusion: every tracking error L x~ stays within its bound (4.9)-(4.14), and the input error
  u~ = u - u_ref within (1 + r_K) u_peak (4.8).

This module recomputes the bounds from the scenario alone, so ``boundwalk check`` is independent of
the run's own verdict.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection

from controller.models import CoMModel, Gains, closed_loop, input_key
from controller.mrpi import (
    orthogonal_bounds,
    orthogonal_ratio,
    state_rows,
    tube_bounds,
    vertices,
)
from controller.uncertainty import (
    SourceBounds,
    delay_window,
    input_error_peak,
    orthogonal_miss,
    u_peak,
    within_period_miss,
)
from controller.walking import Tightening, TighteningError, z_facets

# relative slack for floating-point rounding in the comparisons (the exact plant reaches its
# bounds to ~1e-15; anything beyond this is a real violation)
RTOL = 1e-9


@dataclass(frozen=True)
class Certificate:
    """Bounds of one run (identical for both axes).

    Attributes:
        model: the CoM model of the feedback.
        tau: feedback period [s].
        gains: the gains in use.
        u_peak: disturbance bound [m].
        bounds: bound per variable key (``c``, ``cdot``, ``xi``, ``pc``, ``pc_des``).
        w_perp_peak: declared bound of the component of the residual orthogonal to B.
    """

    model: CoMModel
    tau: float
    gains: Gains
    u_peak: float
    bounds: dict[str, float]
    w_perp_peak: float

    @staticmethod
    def rows_for(model: str, omega: float) -> dict[str, list[float]]:
        """State row L of each state variable of ``model`` (the input error is separate)."""
        return {k: list(v) for k, v in state_rows(model, omega).items()}

    def rows(self) -> dict[str, np.ndarray]:
        """State rows as arrays, shape (n,) each."""
        rows = self.rows_for(self.model.model, self.model.omega)
        return {k: np.array(v) for k, v in rows.items()}

    @property
    def input_key(self) -> str:
        return input_key(self.model.model)


def make_certificate(
    model: CoMModel, tau: float, gains: Gains, sources: SourceBounds, w_perp_peak: float
) -> Certificate:
    """Compose u_peak (3.36) and every bound (4.9)-(4.14) for a run.

    Each bound is that of the mRPI set of B u^ (ch. 4) plus that of the declared residual
    orthogonal to B (``controller.mrpi.orthogonal_bounds``): the check accepts such a residual as
    an assumption, so the conclusion must cover it.
    """
    a, b = model.discretise(tau)
    k_row = gains.row(model.model)
    a_k = closed_loop(a, b, k_row)
    peak = u_peak(model, gains, tau, sources, w_perp_peak)
    tb = tube_bounds(model.model, a_k, b, k_row, peak, model.omega)
    wb = orthogonal_bounds(model.model, a_k, b, k_row, w_perp_peak, model.omega)
    bounds = {k: v + wb[k] for k, v in tb.bounds.items()}
    return Certificate(model, tau, gains, peak, bounds, w_perp_peak)


@dataclass
class AxisCheck:
    """Result of checking one axis: per variable max |error|, and violation counts."""

    max_error: dict[str, float]
    violations: dict[str, int]
    bounds: dict[str, float]
    u_hat_eff: np.ndarray
    w_perp: np.ndarray
    assumption_violations: int


def check_axis(cert: Certificate, x: np.ndarray, x_ref: np.ndarray, u: np.ndarray,
               u_ref: np.ndarray, x_ref_next: np.ndarray | None = None) -> AxisCheck:
    """Check one axis. x, x_ref: (N+1, n) at the feedback ticks; u, u_ref: (N,).

    ``x_ref_next`` (N, n) is the reference propagated over each period (3.38); it differs from
    x_ref[1:] only where the MPC replanned (a new x_ref(0) satisfying the initial constraint of
    ch. 6), and the disturbance is back-computed against it.

    Besides each row's bound, the whole error state must lie in Z itself (key ``Z``: its gauge,
    max over the facets of Z of f.x~ / g, must stay <= 1). Non-finite values count as violations.
    """
    a, b = cert.model.discretise(cert.tau)
    a_k = closed_loop(a, b, cert.gains.row(cert.model.model))
    err = x - x_ref
    if x_ref_next is None:
        x_ref_next = x_ref[1:]
    residual = (x[1:] - x_ref_next) - err[:-1] @ a_k.T
    u_hat = residual @ b / (b @ b)
    w_perp = residual - np.outer(u_hat, b)
    max_error, violations = {}, {}
    for key, row in cert.rows().items():
        values = np.abs(err @ row)
        max_error[key], violations[key] = _worst(values, cert.bounds[key])
    values = np.abs(u - u_ref)
    key = cert.input_key
    max_error[key], violations[key] = _worst(values, cert.bounds[key])
    if cert.model.n_states == 2 and cert.u_peak > 0.0:
        gauge = z_gauge(a_k, b, cert.u_peak, err, cert.w_perp_peak)
        max_error["Z"], violations["Z"] = _worst(gauge, 1.0)
    bad_u = ~(np.abs(u_hat) <= cert.u_peak * (1 + RTOL) + 1e-15)
    bad_w = ~(np.abs(w_perp).max(axis=1, initial=0.0) <= cert.w_perp_peak * (1 + RTOL) + 1e-15)
    bounds = {k: (1.0 if k == "Z" else cert.bounds[k]) for k in max_error}
    return AxisCheck(max_error, violations, bounds, u_hat, w_perp, int(np.sum(bad_u | bad_w)))


def axis_variables(chk: AxisCheck, axis: str) -> dict[str, dict[str, float]]:
    """Rows ``<key>_<axis>`` of the variables table (summary.json, ``boundwalk check``)."""
    return {f"{key}_{axis}": {"max_error": chk.max_error[key], "bound": bound,
                              "utilisation": chk.max_error[key] / bound if bound > 0 else 0.0,
                              "violations": chk.violations[key]}
            for key, bound in chk.bounds.items()}


def z_gauge(a_k: np.ndarray, b: np.ndarray, u_peak: float, err: np.ndarray,
            w_peak: float = 0.0) -> np.ndarray:
    """Gauge of each error state (N, 2) in Z: max_i f_i.x~ / g_i over Z's facets (<= 1 inside).

    Z's vertices come from the analytic chains (4.45-4.52, 4.62-4.67); Z is symmetric about 0.
    With a residual orthogonal to B (w_peak > 0, see orthogonal_bounds) the error lives in
    Z + W, W = sum_i A_K^i d [-s_max, s_max]; each facet offset g_i grows by W's support
    r_{f_i}(d) s_max, an outer approximation of Z + W (exact along Z's facet normals).
    """
    hull = ConvexHull(vertices(a_k, b, u_peak))
    f, g = hull.equations[:, :2], -hull.equations[:, 2]
    if w_peak > 0.0:
        g = g + np.array([orthogonal_ratio(a_k, b, row, w_peak) for row in f])
    return (err @ f.T / g).max(axis=1)


def _worst(values: np.ndarray, bound: float) -> tuple[float, int]:
    """Largest value and how many exceed the bound; NaN counts as a violation (and as max)."""
    if values.size == 0:
        return 0.0, 0
    bad = ~(values <= bound * (1 + RTOL) + 1e-15)
    top = float(np.nanmax(values)) if np.any(np.isfinite(values)) else float("nan")
    return (float("nan") if np.any(np.isnan(values)) else top), int(np.sum(bad))


def w_perp_bound(cert: Certificate, budget_m: float) -> float:
    """Bound of the residual orthogonal to B caused by a realised cCoP varying within a period.

    A realised input pc(s) = u + eps(s) with |eps| <= 2 budget adds int_0^tau e^{G s} H eps ds to
    x~+; its component orthogonal to B is bounded by sum_j |P_ij| 2 budget int |[e^{Gs} H]_j| ds.
    """
    _, h = cert.model.continuous()
    s = np.linspace(0.0, cert.tau, 401)
    vals = np.array([np.abs(cert.model.discretise(t)[0] @ h) for t in s])
    integral = np.trapezoid(vals, s, axis=0) * (1 + 1e-3)
    _, b = cert.model.discretise(cert.tau)
    proj = np.eye(len(b)) - np.outer(b, b) / (b @ b)
    return float(np.max(np.abs(proj) @ (2.0 * budget_m * integral)))


def estimation_box(cert: Certificate, sources: SourceBounds) -> np.ndarray:
    """Half-widths (n,) of the Smith-predicted estimation error x^ = x - x' (3.45).

    x^ = A_delta x^_{-delta} + sum_j piece_j d_{-1-j} - sum_j A(end_j) w_j + m, each source
    independent and bounded (w_j: the declared residual orthogonal to B that the predictor misses,
    ``controller.uncertainty.orthogonal_miss``; m: the realised input's variation within its
    period over the window, ``controller.uncertainty.within_period_miss``).
    """
    a_delta, pieces = delay_window(cert.model, cert.tau, sources.delay)
    est = sources.est_vector(cert.model)
    if cert.model.model == "pdxp":  # the sensed p_c misses the model error (3.20)
        est = est + np.array([0.0, sources.n_peak])
    box = np.abs(a_delta) @ est + orthogonal_miss(cert.model, cert.tau, sources.delay,
                                                  cert.w_perp_peak)
    d_peak = input_error_peak(cert.model, sources) + sources.extra_u_peak
    # the held inputs' errors (d_peak per period), and the realised input's variation within
    # its period, which the held value does not carry (a touch-down inside the window)
    within = within_period_miss(cert.model, cert.tau, sources.delay, sources.u_deviation,
                                sources.u_impulse)
    return box + within + sum((np.abs(p) * d_peak for p in pieces),
                              np.zeros(cert.model.n_states))


def shrink_polygon(verts: np.ndarray, half_widths: np.ndarray) -> np.ndarray:
    """Vertices of Z ⊖ E, E the box of ``half_widths`` (Pontryagin difference), shape (m, 2).

    The MPC sees the estimate x', not x: imposing x' - x_ref(0) in Z ⊖ E keeps the true
    x - x_ref(0) in Z (the initial constraint of Mayne et al. 2005) whatever the estimation error.
    """
    f, g = z_facets(verts, max_facets=64)
    g = g - np.abs(f) @ half_widths
    if np.any(g <= 0.0):
        raise TighteningError(
            f"estimation error box {np.round(half_widths, 6).tolist()} does not fit inside Z: the "
            "MPC's initial constraint x - x_ref(0) in Z cannot be guaranteed; reduce the "
            "estimation error or the delay")
    cut = HalfspaceIntersection(np.column_stack([f, -g]), np.zeros(2))
    pts = cut.intersections
    return pts[ConvexHull(pts).vertices]


def tightening(cert: Certificate, sources: SourceBounds) -> Tightening:
    """Margins of the MPC constraints from the certificate's bounds, and Z ⊖ E's vertices."""
    a, b = cert.model.discretise(cert.tau)
    a_k = closed_loop(a, b, cert.gains.row(cert.model.model))
    z = vertices(a_k, b, cert.u_peak)
    box = estimation_box(cert, sources)
    if np.any(box > 0.0):
        z = shrink_polygon(z, box)
    return Tightening(pc=cert.bounds["pc"], c=cert.bounds.get("c", 0.0),
                      xi=cert.bounds["xi"], z_vertices=z, pc_des=cert.bounds.get("pc_des"))


def estimation_fit(cert: Certificate, sources: SourceBounds) -> float:
    """How much of Z the Smith-predicted estimation error box E takes: max over Z's facets of
    |f|.E / g (dimensionless). Below 1, Z ⊖ E is non-empty and the MPC's initial constraint can be
    kept whatever the estimation error (``shrink_polygon``); at 1 or more it cannot."""
    box = estimation_box(cert, sources)
    if not np.any(box > 0.0):
        return 0.0
    a, b = cert.model.discretise(cert.tau)
    a_k = closed_loop(a, b, cert.gains.row(cert.model.model))
    f, g = z_facets(vertices(a_k, b, cert.u_peak), max_facets=64)
    return float(np.max(np.abs(f) @ box / g))
