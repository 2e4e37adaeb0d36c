"""Bounds of the tracking error between feedback instants, from the exact continuous flow.

The certificate's bounds (4.9)-(4.14) hold at the feedback instants t_i, where the error obeys the
discrete dynamics x~+ = A_K x~ + B u^ (3.39). Between them the plant flows continuously under the
held input: with x' = G x + H u (``CoMModel.continuous``) and the input error u~_i = K x~_i + u^_i
held over [t_i, t_i + tau), the error at t_i + s is

    x~(s) = M(s) x~_i + Gamma(s) u^_i,   M(s) = Phi(s) + Gamma(s) K,

Phi(s) = e^{G s}, Gamma(s) = int_0^s e^{G r} dr H (``CoMModel.discretise(s)``). With x~_i in
Z + W (the mRPI set of B u^, and the part W of the declared residual orthogonal to B, see
``controller.mrpi.orthogonal_bounds``) and u^_i in [-u_peak, u_peak] independent of x~_i, the
bound of a row L at s is its support

    h(s) = u_peak |L Gamma(s)| + u_peak r_B(L M(s)) + s_w r_d(L M(s)),

r_v(q) = sum_j |q A_K^j v| the closed-form ratio (4.21) of ``controller.series``. h(0) and h(tau)
are the sampled bound; the inter-sample bound is sup over s in [0, tau] of h, reached by the
worst-case sequence (4.19) of the row L M(s*) followed by u^_i = sign(L Gamma(s*)) u_peak.

The supremum is certified by branch and bound on [0, tau]: on [a, a + h] each term |c(s)| of h
(c smooth in s) is at most |c(a) + c'(a) d| + d^2/2 sup|c''|; a sum of |affine| is convex in d,
so h <= max(h(a), h_lin(a, h)) + h^2/2 C2 with h_lin the same supports of the linearised rows
(closed forms again) and C2 a bound of sum |c''| from the logarithmic norm of G. Intervals are
split until that bound is within ``rtol`` of the largest h evaluated, so the supremum lies in
[reached, bound] with bound - reached <= rtol * reached. The input error u~ is held over the
period, so its bound (4.8) is the same between the instants. The declared residual orthogonal to
B of the current period (a realised input varying within it, not a held one) is not part of this
flow: it is added at the end of the period, where the sampled bound covers it.

A plant whose realised input p(r) varies within the period around the input u seen by the
discrete dynamics (MuJoCo's WBC) adds int_0^s Phi(s - r) H (p(r) - u) dr; with |p - u| <= delta
(``deviation``) its part along L is at most delta int_0^s |L Phi(r) H| dr, computed exactly:
L Phi(r) H is a sum of two exponentials (pcc: e^{+-omega r}; pdxp: e^{omega r}, e^{-gamma r};
px: one), so it changes sign at most once, at r0, and the integral is |L Gamma(r0)| +
|L Gamma(s) - L Gamma(r0)|. The realised input error itself is then within its bound + delta.

A variation made of short spikes (a touch-down's impact, a few ms of tens of mm) is better
bounded by its integral: with int_0^tau |p(r) - u| dr <= D (``impulse``, m s) over every period,
the same term is at most D max_{0 <= r <= s} |L Phi(r) H|; L Phi(r) H is a sum of two
exponentials, so is its derivative L Phi(r) G H, and the maximum is at 0, s or the one zero of the
derivative. Both terms may be declared; their sum bounds a variation split between them.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from controller.models import ModelError, closed_loop
from controller.mrpi import orthogonal_direction, orthogonal_peak
from controller.series import ratio_with_error
from controller.zset import worst_case_sequence

__all__ = ["InterSampleBound", "intersample_bounds", "support_at", "worst_case_at"]

MAX_INTERVALS = 200_000


@dataclass(frozen=True)
class InterSampleBound:
    """The bound of one variable over a whole period [m or m/s].

    Attributes:
        sampled: the bound at the feedback instants (h(0) = h(tau)).
        bound: certified upper bound of sup_{s in [0, tau]} h(s).
        reached: the largest h(s) evaluated (at s = ``at``): the worst-case sequence reaches it.
        at: that instant s in [0, tau] [s].
        error: bound - reached, the stated error of the supremum (<= rtol * reached).
    """

    sampled: float
    bound: float
    reached: float
    at: float
    error: float

    @property
    def ratio(self) -> float:
        """Inter-sample over sampled bound (>= 1)."""
        return self.bound / self.sampled if self.sampled > 0 else 1.0


class _Flow:
    """The loop's matrices, and the support h of one row at any s and its linearisation."""

    def __init__(self, cert, row: np.ndarray, deviation: float = 0.0, impulse: float = 0.0):
        model = cert.model
        self.deviation = float(deviation)
        self.impulse = float(impulse)
        self.tau = cert.tau
        self.model = model
        g, hvec = model.continuous()
        a, b = model.discretise(cert.tau)
        self.k = cert.gains.row(model.model)
        self.a_k = closed_loop(a, b, self.k)
        self.b = b
        self.g, self.h = g, hvec
        self.p = g + np.outer(hvec, self.k)  # d/ds M(s) = Phi(s) P
        self.row = np.asarray(row, dtype=float)
        self.u_peak = cert.u_peak
        two = model.n_states == 2 and cert.w_perp_peak > 0.0
        self.d = orthogonal_direction(b) if two else None
        self.s_w = orthogonal_peak(b, cert.w_perp_peak) if two else 0.0
        self.mu = float(np.max(np.linalg.eigvalsh((g + g.T) / 2.0)))  # |Phi(d)| <= e^{mu d}
        gp, gh = g @ self.p, g @ hvec
        basis = np.eye(model.n_states)
        self.c2 = self.u_peak * (float(np.linalg.norm(gh)) + float(np.linalg.norm(
            [self._r(self.b, e @ gp, upper=True) for e in basis])))
        if self.d is not None:
            self.c2 += self.s_w * float(np.linalg.norm(
                [self._r(self.d, e @ gp, upper=True) for e in basis]))

    def _r(self, v, q, upper: bool) -> float:
        r, err = ratio_with_error(self.a_k, v, q)
        return r + err if upper else max(r - err, 0.0)

    def _value(self, lg: float, lm: np.ndarray, upper: bool) -> float:
        val = self.u_peak * (abs(lg) + self._r(self.b, lm, upper))
        if self.d is not None:
            val += self.s_w * self._r(self.d, lm, upper)
        return val

    def rows(self, s: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        """L Phi(s), L Gamma(s), L M(s), and d/ds of (L Gamma, L M) = (L Phi H, L Phi P)."""
        phi, gam = self.model.discretise(s)
        lphi = self.row @ phi
        return lphi, float(self.row @ gam), lphi + float(self.row @ gam) * self.k, lphi

    def drift(self, s: float) -> float:
        """deviation int_0^s |L Phi(r) H| dr + impulse max_{r <= s} |L Phi(r) H| (0 without
        either); nondecreasing in s."""
        return self._sup_drift(s) + self._impulse_drift(s)

    def _impulse_drift(self, s: float) -> float:
        if self.impulse == 0.0:
            return 0.0

        def rate(r: float) -> float:
            return float(self.row @ self.model.discretise(r)[0] @ self.h)

        def slope(r: float) -> float:
            return float(self.row @ self.model.discretise(r)[0] @ self.g @ self.h)

        candidates = [abs(rate(0.0)), abs(rate(s))]
        if s > 0.0 and slope(0.0) * slope(s) < 0.0:  # the one interior extremum
            candidates.append(abs(rate(brentq(slope, 0.0, s, xtol=1e-15, rtol=1e-15))))
        return self.impulse * max(candidates) * (1 + 1e-12)

    def _sup_drift(self, s: float) -> float:
        if self.deviation == 0.0 or s == 0.0:
            return 0.0

        def rate(r: float) -> float:
            return float(self.row @ self.model.discretise(r)[0] @ self.h)

        def lgam(r: float) -> float:
            return float(self.row @ self.model.discretise(r)[1])

        if rate(0.0) * rate(s) < 0.0:  # the one sign change
            r0 = brentq(rate, 0.0, s, xtol=1e-15, rtol=1e-15)
            return self.deviation * (abs(lgam(r0)) + abs(lgam(s) - lgam(r0))) * (1 + 1e-12)
        return self.deviation * abs(lgam(s)) * (1 + 1e-12)

    def support(self, s: float, upper: bool = False) -> float:
        _, lg, lm, _ = self.rows(s)
        return self._value(lg, lm, upper) + self.drift(s)

    def interval_upper(self, a: float, width: float) -> tuple[float, float]:
        """(h(a) lower, an upper bound of h over [a, a + width]); the drift term grows with s,
        so its value at a + width bounds it on the interval."""
        lphi, lg, lm, _ = self.rows(a)
        low = self._value(lg, lm, upper=False) + self.drift(a)
        here = self._value(lg, lm, upper=True)
        lin = self._value(lg + width * float(lphi @ self.h), lm + width * (lphi @ self.p), True)
        scale = float(np.linalg.norm(lphi)) * np.exp(max(self.mu, 0.0) * width)
        return low, max(here, lin) + 0.5 * width * width * self.c2 * scale + self.drift(
            min(a + width, self.tau))


def support_at(cert, row, s: float, deviation: float = 0.0, impulse: float = 0.0) -> float:
    """h(s): the bound of L x~(t_i + s) for a row L (n,), s in [0, tau] [s]; ``deviation``:
    the bound of the realised input's variation within the period [m], ``impulse``: of its
    integral over the period [m s] (module docstring)."""
    if not 0.0 <= s <= cert.tau:
        raise ModelError(f"s: {s!r} outside the period [0, {cert.tau!r}] s")
    return _Flow(cert, np.asarray(row, dtype=float), _deviation(deviation),
                 _deviation(impulse, "impulse", "m s")).support(s)


def _deviation(value: float, name: str = "deviation", unit: str = "m") -> float:
    if not (np.isfinite(value) and value >= 0.0):
        raise ModelError(f"{name}: {value!r}; valid: a finite input variation >= 0 {unit}")
    return float(value)


def _supremum(flow: _Flow, rtol: float, start: int) -> tuple[float, float, float]:
    """(reached, at, bound) of sup h over [0, tau] by branch and bound."""
    width = flow.tau / start
    best, at = flow.support(flow.tau), flow.tau
    heap = []
    for i in range(start):
        low, up = flow.interval_upper(i * width, width)
        if low > best:
            best, at = low, i * width
        heapq.heappush(heap, (-up, i * width, width))
    count = start
    while heap:
        up = -heap[0][0]
        if up <= best * (1.0 + rtol):
            return best, at, max(up, best)
        _, a, w = heapq.heappop(heap)
        for lo_a in (a, a + w / 2.0):
            low, u = flow.interval_upper(lo_a, w / 2.0)
            if low > best:
                best, at = low, lo_a
            heapq.heappush(heap, (-u, lo_a, w / 2.0))
        count += 1
        if count > MAX_INTERVALS:
            raise ModelError(f"rtol: {rtol!r} not reached in {MAX_INTERVALS} intervals; "
                             "valid: a larger tolerance (e.g. 1e-6)")
    return best, at, best


def intersample_bounds(cert, rtol: float = 1e-7, start: int = 32, deviation: float = 0.0,
                       impulse: float = 0.0) -> dict[str, InterSampleBound]:
    """The bound over a whole period of each state variable of ``cert`` (keys as its bounds:
    ``c``, ``cdot``, ``xi``, ``pc`` (pdxp)), and of the held input error (same as sampled).

    ``deviation`` [m]: the bound of the realised input's variation around the held one within
    the period; ``impulse`` [m s]: the bound of its integral over the period (0 and 0: a held
    input, the exact linear plant). The held input error's bound adds ``deviation`` only."""
    if not 0.0 < rtol < 1.0:
        raise ModelError(f"rtol: {rtol!r}; valid: (0, 1)")
    deviation = _deviation(deviation)
    impulse = _deviation(impulse, "impulse", "m s")
    out = {}
    for key, row in cert.rows().items():
        flow = _Flow(cert, row, deviation, impulse)
        reached, at, bound = _supremum(flow, rtol, start)
        out[key] = InterSampleBound(cert.bounds[key], bound, reached, at, bound - reached)
    key = cert.input_key
    held = cert.bounds[key] + deviation
    out[key] = InterSampleBound(cert.bounds[key], held, held, 0.0, 0.0)
    return out


def worst_case_at(cert, row, s: float, length: int) -> tuple[np.ndarray, float]:
    """The disturbance that drives L x~(t_N + s) to h(s) (up to the series tail beyond
    ``length``): u^_0..u^_{N-1} (oldest first, N = length), the worst-case sequence (4.19) of
    the row L M(s), then u^_N = sign(L Gamma(s)) u_peak held from t_N. Needs w_perp = 0."""
    flow = _Flow(cert, np.asarray(row, dtype=float))
    _, lg, lm, _ = flow.rows(s)
    seq = worst_case_sequence(flow.a_k, flow.b, lm, cert.u_peak, length)
    return seq, (cert.u_peak if lg >= 0.0 else -cert.u_peak)
