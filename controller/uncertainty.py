"""Composition of the disturbance bound u_peak from declared source bounds (thesis sec. 3.5).

The disturbance of the tracking-error dynamics x~+ = (A + B K) x~ + B u^ (3.39) gathers:

- actuation a^ (3.7), added to the commanded input;
- model error n^ (3.17 / 3.19): the realised cCoP is the commanded one minus n^ (and minus
  n'^ / gamma for Pd->XP, whose p_c state is also mis-estimated by -n^, eq. 3.20);
- estimation x^ per state component, entering through -K x^;
- a delay delta between sensing and actuation, bridged by a Smith predictor (3.43)-(3.45), which
  turns the sensing error into A_delta x^_{-delta} plus the effect of the past input errors.

u_peak is the maximum of |u^| over all admissible sources: eqs. (3.63) P->CCdot, (3.65) P->X and
(3.67) Pd->XP. The delay may span several sampling periods; each past input held over part of the
delay window contributes its own term (for delta <= tau this is exactly the B_delta term of 3.43).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from controller.models import CoMModel, Gains, ModelError
from controller.mrpi import orthogonal_direction, orthogonal_peak


@dataclass(frozen=True)
class SourceBounds:
    """Declared peaks of every uncertainty source, one horizontal axis.

    Attributes:
        a_peak: actuation error on the commanded (desired) cCoP [m].
        n_peak: model error n^ [m] (an unmodelled horizontal force F gives n = F / (m omega^2)).
        ndot_peak: rate of the model error [m/s]; only Pd->XP uses it (3.19).
        est_peak: estimation error per state component [m or m/s], keyed by the model's state
            names (``c``, ``cdot`` for pcc; ``xi`` for px; ``xi``, ``pc`` for pdxp).
        delay: sensing-to-actuation delay [s], bridged by the Smith predictor.
        extra_u_peak: any further input error bound, e.g. a measured WBC realisation budget [m].
        u_deviation: how far the realised input may depart, within a period, from its value
            held over that period [m] (a WBC's touch-down spikes; 0: it is held exactly).
        u_impulse: the integral of that departure over a period [m s] (0: not declared; then
            ``u_deviation`` bounds it pointwise). Only the Smith predictor's miss over the delay
            window depends on these two (:func:`within_period_miss`).
    """

    a_peak: float = 0.0
    n_peak: float = 0.0
    ndot_peak: float = 0.0
    est_peak: dict[str, float] = field(default_factory=dict)
    delay: float = 0.0
    extra_u_peak: float = 0.0
    u_deviation: float = 0.0
    u_impulse: float = 0.0

    def __post_init__(self) -> None:
        for name in ("a_peak", "n_peak", "ndot_peak", "delay", "extra_u_peak", "u_deviation",
                     "u_impulse"):
            _check_nonneg(name, getattr(self, name))
        for name, value in self.est_peak.items():
            _check_nonneg(f"est_peak.{name}", value)

    def est_vector(self, model: CoMModel) -> np.ndarray:
        """Estimation peaks as a vector ordered like the model's state, shape (n,)."""
        unknown = set(self.est_peak) - set(model.state_names)
        if unknown:
            raise ModelError(
                f"est_peak: {sorted(unknown)} not a state of model {model.model}; "
                f"valid components: {', '.join(model.state_names)}"
            )
        return np.array([self.est_peak.get(name, 0.0) for name in model.state_names])


def _check_nonneg(name: str, value: float) -> None:
    if not np.isfinite(value) or value < 0.0:
        raise ModelError(f"{name}: must be a finite number >= 0, got {value!r}")


def delay_window(model: CoMModel, tau: float, delay: float) -> tuple[np.ndarray, list[np.ndarray]]:
    """Propagation over the delay window [t - delta, t] of a ZOH loop with period ``tau``.

    Returns ``(A_delta, pieces)``: x(t) = A_delta x(t - delta) + sum_j pieces[j] u_{-1-j}, where
    u_{-1} is the input held during the last period, u_{-2} the one before, and so on. For
    delta <= tau there is one piece, B_delta (3.43).
    """
    a_delta, _ = model.discretise(delay)
    pieces = []
    end = 0.0  # time before t at which the current piece ends
    while end < delay - 1e-12:
        start = min(delay, end + tau)
        a_end, _ = model.discretise(end)
        _, b_len = model.discretise(start - end)
        pieces.append(a_end @ b_len)
        end = start
    return a_delta, pieces


WINDOW_GRID = 1000  # intervals of the delay window for within_period_miss


def within_period_miss(model: CoMModel, tau: float, delay: float, deviation: float,
                       impulse: float, row: np.ndarray | None = None) -> np.ndarray:
    """Half-widths (n,) of the Smith predictor's miss of the realised input's variation within
    its period, over the delay window [t - delta, t].

    The predictor propagates the held inputs; a departure e(s) from them (bounded pointwise by
    ``deviation``, its integral over each period by ``impulse``) reaches x(t) as
    int_0^delta Phi(r) H e(t - r) dr. Impulse form: per component, max_{r <= delta} |Phi(r) H|
    times ``impulse`` per period the window touches (ceil(delta / tau)); sup form:
    ``deviation`` int_0^delta |Phi(r) H| dr; the smaller when both are declared. Phi(r) H is
    dB(r)/dr, evaluated exactly on a grid of WINDOW_GRID intervals; the max over the grid and
    the integral of |.| from the exact increments of B are raised by the most that can hide
    inside one interval (a Lipschitz bound, |G| max|Phi H|), so the result is an upper bound.
    ``row`` (n,): the bound of row . miss instead (shape (1,)), e.g. K's, for what the feedback
    makes of the miss: tighter than |row| times the half-widths.
    """
    n = model.n_states
    if delay <= 0.0 or (deviation <= 0.0 and impulse <= 0.0):
        return np.zeros(n)
    phi_h, b, abs_g = _window_grid(model.model, model.omega, model.gamma, delay)
    step = delay / WINDOW_GRID
    # |d/dr Phi H| = |G Phi H| <= |G| peak: what can hide between two grid points
    lipschitz = abs_g @ np.abs(phi_h).max(axis=0)
    if row is not None:
        row = np.atleast_1d(np.asarray(row, float))
        lipschitz = np.atleast_1d(np.abs(row) @ lipschitz)
        phi_h, b = (phi_h @ row)[:, None], (b @ row)[:, None]
    peak = np.abs(phi_h).max(axis=0)
    out = []
    if impulse > 0.0:
        out.append((peak + lipschitz * step / 2) * impulse * math.ceil(delay / tau - 1e-9))
    if deviation > 0.0:
        # |B(r+) - B(r)| is the exact integral of |Phi H| where Phi H keeps its sign; an interval
        # where it changes sign hides at most lipschitz * step^2 more
        turns = np.sum(np.sign(phi_h[1:]) != np.sign(phi_h[:-1]), axis=0)
        out.append(deviation * (np.abs(np.diff(b, axis=0)).sum(axis=0)
                                + turns * lipschitz * step**2))
    return np.minimum.reduce(out) if len(out) > 1 else out[0]


@functools.lru_cache(maxsize=256)
def _window_grid(kind: str, omega: float, gamma: float | None,
                 delay: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phi(r) H and B(r) on the window's grid (WINDOW_GRID + 1, n), and |G| (n, n): the same
    for every gain the optimiser tries (cached; read-only arrays)."""
    model = CoMModel(kind, omega, gamma)
    n = model.n_states
    g, h = model.continuous()
    mats = [model.discretise(float(x)) for x in np.linspace(0.0, delay, WINDOW_GRID + 1)]
    b = np.array([m[1] for m in mats]).reshape(-1, n)
    phi_h = np.array([m[0] @ np.atleast_1d(h) for m in mats]).reshape(-1, n)
    out = (phi_h, b, np.abs(np.atleast_2d(g)).reshape(n, n))
    for arr in out:
        arr.flags.writeable = False
    return out


def residual_offsets(model: CoMModel, tau: float, delay: float) -> list[np.ndarray]:
    """A(end_j) (n, n) for each period ending inside the delay window, latest first.

    The loop's per-period residual w_j (the part of x+ - A x - B u a certificate accepts apart
    from B u^) reaches the true state at the end of its period; a period ending a time end_j
    before now, after the sensing instant, is missed by the Smith predictor, which therefore
    misses sum_j A(end_j) w_j. The ends are those of ``delay_window``'s pieces (0, tau, ...).
    """
    ends = np.arange(len(delay_window(model, tau, delay)[1])) * tau
    return [model.discretise(float(e))[0] for e in ends]


def orthogonal_miss(model: CoMModel, tau: float, delay: float, w_peak: float) -> np.ndarray:
    """Half-widths (n,) of the predictor's miss of a residual orthogonal to B: w_j = s_j d,
    |s_j| <= orthogonal_peak(b, w_peak) (``controller.mrpi.orthogonal_bounds``), per component
    sum_j |A(end_j) d| s_max. Zero without a delay (the sensed state already holds every w_j), for
    a zero w_peak, and for the 1-state P->X (no direction orthogonal to B)."""
    return sum((np.abs(v) for v in _miss_vectors(model, tau, delay, w_peak)),
               np.zeros(model.n_states))


def _miss_vectors(model: CoMModel, tau: float, delay: float, w_peak: float) -> list[np.ndarray]:
    """A(end_j) d s_max (n,) per period of the delay window (none if there is nothing to miss)."""
    b = model.discretise(tau)[1]
    if w_peak == 0.0 or b.size == 1:
        return []
    d, s_max = orthogonal_direction(b), orthogonal_peak(b, w_peak)
    return [a_end @ d * s_max for a_end in residual_offsets(model, tau, delay)]


def input_error_peak(model: CoMModel, sources: SourceBounds) -> float:
    """Peak of the direct input error d = a^ - n^ (- n'^/gamma for Pd->XP), eqs. (3.17), (3.19)."""
    d = sources.a_peak + sources.n_peak
    if model.model == "pdxp":
        d += sources.ndot_peak / float(model.gamma)
    return d


def u_peak(model: CoMModel, gains: Gains, tau: float, sources: SourceBounds,
           w_peak: float = 0.0) -> float:
    """The bound u^_peak of the disturbance u^ in (3.39), eqs. (3.63), (3.65), (3.67) [m].

    u^ = a^ - n^ [- n'^/gamma + k lam n^ for Pd->XP] - K (A_delta x^_{-delta}
         + sum_j piece_j d_{-1-j} - sum_j A(end_j) w_j + m) + extra, every source independent and
    bounded (m: the realised input's variation within its period over the delay window,
    :func:`within_period_miss`, which the thesis's held inputs do not have). For Pd->XP with
    a delay the p_c estimation error -n^ is taken at the sensing instant and goes through
    A_delta (the thesis writes it at the current instant, the delta = 0 case).
    w_peak [m]: a declared per-period residual orthogonal to B (|w_j| <= w_peak per component);
    with a delay the predictor misses the w_j of the window, and K turns that into an input error
    (sum_j |K A(end_j) d| s_max, ``residual_offsets``). The thesis has no such residual.
    """
    k_row = gains.row(model.model)
    a_delta, pieces = delay_window(model, tau, sources.delay)
    d_peak = input_error_peak(model, sources)
    direct = sources.a_peak + sources.extra_u_peak + sources.n_peak
    est_vec = sources.est_vector(model)
    if model.model == "pdxp":
        direct += sources.ndot_peak / float(model.gamma)
        if sources.delay == 0.0:
            # one n^ enters the input (-n^) and the p_c estimate (-K x^ = +k lam n^): (3.67)
            direct += (abs(gains.k * gains.lam - 1.0) - 1.0) * sources.n_peak
        else:
            # the sensed p_c carries the model error of the sensing instant (3.20), an
            # independent sample that the predictor propagates like any estimation error
            est_vec = est_vec + np.array([0.0, sources.n_peak])
    est = float(np.abs(k_row @ a_delta) @ est_vec)
    # the predictor rolls the commanded inputs forward; the plant felt them plus every input
    # error, the WBC's realisation error (extra_u_peak) included
    delayed_inputs = sum(abs(float(k_row @ p)) for p in pieces) * (d_peak + sources.extra_u_peak)
    # K acting on the predictor's miss of the orthogonal residual
    missed = sum(abs(float(k_row @ v)) for v in _miss_vectors(model, tau, sources.delay, w_peak))
    # K acting on its miss of the realised input's variation within its period (a touch-down's
    # spike inside the delay window, which the held value of the period does not carry)
    within = float(within_period_miss(model, tau, sources.delay, sources.u_deviation,
                                      sources.u_impulse, row=k_row)[0])
    return direct + est + delayed_inputs + missed + within
