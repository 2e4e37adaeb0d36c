"""Fixed-timing footstep / contact schedule of the robust walking MPC (thesis ch. 6).

Timing. Before ``t_start`` both feet are down (standing). Step k (k = 0, 1, ...) is a single
support of ``t_single`` seconds starting at ``t_start + k * t_step`` (t_step = t_single + t_double)
followed by a double support of ``t_double`` seconds. After an emergency stop the step in progress
is finished (its swing foot lands where planned) and the double support that follows lasts forever.

Footsteps. The contact sequence is G_{-1}, G_0, G_1, ...: G_{-1} and G_0 are the initial feet
(G_{-1} is the first swing foot), step k stands on G_k and lands its swing foot, which lifted off
G_{k-1}, on G_{k+1}. Feet alternate: G_m belongs to ``first_swing`` for odd m.

Support (the set in which the realised cCoP must lie, per axis an interval so that x and y stay
independent; every set below is certainly inside the true support polygon). The MPC holds its cCoP
reference constant over samples of ``t_sample`` seconds aligned with the phases, so each set is
constant over a sample:

- single support on G_k: the foot rectangle centred at G_k;
- double support k: the foot-sized rectangle centred at (1 - s) G_k + s G_{k+1}, s the weight
  transfer at the middle of the current sample (s = 0.5 when the double support is one sample).
  It is the set of points (1 - s) a + s b with a in foot k and b in foot k + 1 translated by the
  same offset, so it lies in the convex hull of the two feet, and it is linear in the footsteps;
- standing (before the first step, or ``standing`` mode): the largest of three axis-aligned boxes
  inside the hull of both feet: the midpoint rectangle, and, when the feet overlap along one axis,
  the box spanning both feet along the other axis restricted to the overlap. For feet side by side
  and aligned this is exactly the hull (the rectangle hull of both feet);
- stopped (after an emergency stop): the midpoint rectangle centred at (G_k + G_{k+1}) / 2, which
  is linear in the last planned footstep so the MPC can plan the landing and the stop together.

Instant supports (``ContactSchedule.instant_support``, for the Pd->XP model whose cCoP p_c is a
state that cannot jump). The sets above are constant over a sample, and consecutive ones need not
overlap (the double-support midpoint rectangle does not meet either foot for feet side by side), so
a continuous p_c could not pass from one to the next. The instant support at t is the foot-sized
rectangle centred at (1 - s(t)) G_k + s(t) G_{k+1}, with the weight transfer s(t) exact at t
(not at the middle of a sample): s goes from 0 at the start of the double support (the rectangle is
foot k) to 1 at its end (foot k + 1), so the left and right limits coincide at every phase change
except the start of walking (standing box -> foot G_0, which contains it for feet side by side and
aligned). After an emergency stop, s goes from 0 to 0.5 over the first t_double of the final double
support, then stays at 0.5 (the midpoint rectangle). Every instant support is a translate of the
foot along the segment between the two feet, so lies in their convex hull; the convex hull of two
instant supports of one phase (what a p_c moving on a straight line between them sweeps) lies in
the hull too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controller.errors import BoundwalkError

FEET = ("left", "right")
_EPS_T = 1e-9  # [s] tolerance on phase boundaries


class ScheduleError(BoundwalkError):
    """An invalid gait timing or foot name."""


def other_foot(foot: str) -> str:
    """The other foot's name."""
    if foot not in FEET:
        raise ScheduleError(f"foot: unknown {foot!r}; valid: left, right")
    return "right" if foot == "left" else "left"


@dataclass(frozen=True)
class Phase:
    """The gait phase at one instant.

    Attributes:
        kind: ``"stand"``, ``"single"``, ``"double"`` or ``"stopped"``.
        step: step index k (-1 while standing before the first step).
        s: progress in [0, 1]: swing phase (single), weight transfer (double); 0 otherwise.
        t_begin: start time of the phase [s].
        t_end: end time of the phase [s] (inf for stand / stopped).
    """

    kind: str
    step: int
    s: float
    t_begin: float
    t_end: float

    @property
    def base(self) -> int:
        """Index b of the last landed footstep: G_{b-1}, G_b are known, G_{b+1}... are planned."""
        return self.step if self.kind == "single" else self.step + 1


@dataclass(frozen=True)
class SupportSet:
    """Per-axis support interval ``lo + sum_i w_i G_i <= p <= hi + sum_i w_i G_i``.

    Attributes:
        weights: footstep index -> weight (empty for an absolute box).
        lo, hi: offsets, shape (2,) [m] (x, y).
    """

    weights: dict[int, float]
    lo: np.ndarray
    hi: np.ndarray

    def evaluate(self, positions: dict[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Absolute (lo, hi) box, shape (2,) each, given every footstep the set uses."""
        c = np.zeros(2)
        for i, w in self.weights.items():
            c = c + w * positions[i]
        return c + self.lo, c + self.hi


@dataclass
class GaitTiming:
    """Fixed step timing.

    Attributes:
        t_single: single-support duration [s].
        t_double: double-support duration [s].
        t_start: start of the first single support [s]; inf means standing (no steps).
        first_swing: the foot that swings first.
        stop_step: index of the last step (set by an emergency stop); None walks forever.
        t_sample: the cCoP reference is held over samples of this length [s] (the MPC period);
            the double-support weight transfer s is evaluated at the middle of each sample.
            None makes s continuous in time.
    """

    t_single: float = 0.8
    t_double: float = 0.1
    t_start: float = 0.0
    first_swing: str = "right"
    stop_step: int | None = None
    t_sample: float | None = None

    def __post_init__(self) -> None:
        other_foot(self.first_swing)
        for name in ("t_single", "t_double"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0.0:
                raise ScheduleError(f"{name}: must be a finite duration > 0 s, got {v!r}")

    @property
    def t_step(self) -> float:
        return self.t_single + self.t_double

    def foot_of(self, m: int) -> str:
        """Name of the foot of footstep G_m."""
        return self.first_swing if m % 2 else other_foot(self.first_swing)

    def t_land(self, m: int) -> float:
        """Touch-down time of footstep G_m, m >= 1 [s]."""
        return self.t_start + (m - 1) * self.t_step + self.t_single

    def is_real(self, m: int) -> bool:
        """True when footstep G_m will actually be stepped on (not after a stop, not standing)."""
        if m <= 0:
            return True
        if not math.isfinite(self.t_start):
            return False
        return self.stop_step is None or m <= self.stop_step + 1

    def phase_at(self, t: float, left: bool = False) -> Phase:
        """The phase at ``t`` [s]; ``left=True`` gives the left limit (phase containing t in
        (begin, end]), used at the end of a held sample."""
        te = t - _EPS_T if left else t + _EPS_T
        inf = math.inf
        if te < self.t_start:
            return Phase("stand", -1, 0.0, -inf, self.t_start)
        k = math.floor((te - self.t_start) / self.t_step)
        t_k = self.t_start + k * self.t_step
        t_ds = t_k + self.t_single
        if self.stop_step is not None and (
            k > self.stop_step or (k == self.stop_step and te >= t_ds)
        ):
            k_stop = self.stop_step
            return Phase(
                "stopped", k_stop, 0.0, self.t_start + k_stop * self.t_step + self.t_single, inf
            )
        if te < t_ds:
            return Phase("single", k, _clip01((t - t_k) / self.t_single), t_k, t_ds)
        dt = t - t_ds
        if self.t_sample is not None:
            ts = self.t_sample
            dt = (math.floor((te - t_ds) / ts) + 0.5) * ts
        return Phase("double", k, _clip01(dt / self.t_double), t_ds, t_k + self.t_step)


def _clip01(v: float) -> float:
    return min(1.0, max(0.0, v))


def standing_box(
    g_a: np.ndarray, g_b: np.ndarray, half: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Largest of the candidate axis-aligned boxes inside the hull of two foot rectangles.

    Candidates: the midpoint rectangle; when the feet overlap in x, the x-overlap times the y-span
    of both feet (and symmetrically). Every candidate lies in the convex hull: a point of the
    overlap column is a convex combination of a point of each foot on that column. Returns
    (lo, hi), shape (2,) each [m].
    """
    mid = 0.5 * (g_a + g_b)
    cands = [(mid - half, mid + half)]
    for ax in (0, 1):
        o_lo = max(g_a[ax], g_b[ax]) - half[ax]
        o_hi = min(g_a[ax], g_b[ax]) + half[ax]
        if o_hi > o_lo:
            lo, hi = np.empty(2), np.empty(2)
            lo[ax], hi[ax] = o_lo, o_hi
            oth = 1 - ax
            lo[oth] = min(g_a[oth], g_b[oth]) - half[oth]
            hi[oth] = max(g_a[oth], g_b[oth]) + half[oth]
            cands.append((lo, hi))
    return max(cands, key=lambda c: float(np.prod(c[1] - c[0])))


@dataclass(frozen=True)
class ContactState:
    """What the whole-body controller needs at one instant.

    Attributes:
        stance: feet in contact, ``("left",)``, ``("right",)`` or ``("left", "right")``.
        swing: the swinging foot, or None.
        swing_start: lift-off position of the swing foot, shape (2,) [m] (None if no swing).
        swing_target: planned touch-down position, shape (2,) [m] (None if no swing).
        swing_phase: progress of the swing in [0, 1] (0 without swing).
        feet: position of every foot in contact, name -> shape (2,) [m].
        phase: the underlying gait phase.
    """

    stance: tuple[str, ...]
    swing: str | None
    swing_start: np.ndarray | None
    swing_target: np.ndarray | None
    swing_phase: float
    feet: dict[str, np.ndarray]
    phase: Phase


@dataclass
class ContactSchedule:
    """Footstep / contact schedule: fixed timing plus landed and planned footstep positions.

    Attributes:
        timing: the gait timing.
        half_size: foot half-sizes (x, y), shape (2,) [m].
        positions: footstep index m -> position of G_m, shape (2,) [m] (landed or planned).
    """

    timing: GaitTiming
    half_size: np.ndarray
    positions: dict[int, np.ndarray] = field(default_factory=dict)
    _stand_key: tuple | None = field(default=None, repr=False)
    _stand: SupportSet | None = field(default=None, repr=False)

    def support(self, t: float, left: bool = False) -> SupportSet:
        """The support set at ``t`` (right limit, or left limit with ``left=True``)."""
        ph = self.timing.phase_at(t, left)
        h = self.half_size
        if ph.kind == "stand":
            key = (*self.positions[-1], *self.positions[0])
            if self._stand_key != key:
                self._stand_key = key
                self._stand = SupportSet(
                    {}, *standing_box(self.positions[-1], self.positions[0], h)
                )
            return self._stand
        k = ph.step
        if ph.kind == "single":
            return SupportSet({k: 1.0}, -h, h.copy())
        if ph.kind == "double":
            if ph.s <= 0.0:
                return SupportSet({k: 1.0}, -h, h.copy())
            if ph.s >= 1.0:
                return SupportSet({k + 1: 1.0}, -h, h.copy())
            return SupportSet({k: 1.0 - ph.s, k + 1: ph.s}, -h, h.copy())
        return SupportSet({k: 0.5, k + 1: 0.5}, -h, h.copy())

    def instant_support(self, t: float, left: bool = False) -> SupportSet:
        """The instant support at ``t`` for a state cCoP (see the module docstring): as
        ``support`` but with the weight transfer exact at ``t`` (right limit, or left limit with
        ``left=True``)."""
        ph = self.timing.phase_at(t, left)
        if ph.kind in ("stand", "single"):
            return self.support(t, left)
        h = self.half_size
        k = ph.step
        s = _clip01((t - ph.t_begin) / self.timing.t_double)
        if ph.kind == "stopped":
            s = min(0.5, s)
        if s <= 0.0:
            return SupportSet({k: 1.0}, -h, h.copy())
        if s >= 1.0:
            return SupportSet({k + 1: 1.0}, -h, h.copy())
        return SupportSet({k: 1.0 - s, k + 1: s}, -h, h.copy())

    def instant_support_box(self, t: float, left: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Nominal instant support box (lo, hi) at ``t`` [m], shape (2,) each."""
        return self.instant_support(t, left).evaluate(self.positions)

    def support_box(self, t: float, left: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Nominal (not tightened) support box (lo, hi) at ``t`` [m], shape (2,) each."""
        return self.support(t, left).evaluate(self.positions)

    def contact_at(self, t: float) -> ContactState:
        """Stance set, swing foot, its start / target and swing phase at ``t`` [s]."""
        tm = self.timing
        ph = tm.phase_at(t)
        if ph.kind == "single":
            k = ph.step
            swing = tm.foot_of(k + 1)
            start = self.positions.get(k - 1)
            target = self.positions.get(k + 1, start)
            return ContactState(
                (tm.foot_of(k),), swing, start, target, ph.s, {tm.foot_of(k): self.positions[k]}, ph
            )
        b = ph.base
        feet = {tm.foot_of(b - 1): self.positions[b - 1], tm.foot_of(b): self.positions[b]}
        return ContactState(FEET, None, None, None, 0.0, feet, ph)
