"""The inverse design question: the largest error of one source a robot can afford.

With the robot's support, the feedback period, the model and every other source fixed (a scenario
of the catalogue, the robot's measured WBC budget included), :func:`solve` finds the largest bound
of one source (actuation a^, model error n^, an estimation error, the delay, or tau itself) for
which, with the gains optimal for that very bound (ch. 5), the certificate still fits:

- standing: the cCoP bound (4.10, 4.14) inside the double-support polygon around the standing
  reference, on both axes;
- walking: the robust MPC's tightened sets non-empty (ch. 6): the cCoP and the terminal DCM inside
  the foot shrunk by their bounds, the CoM inside its kinematic box, and the Smith-predicted
  estimation error box inside Z (the initial constraint).

The bounds grow with each source's bound, so the feasible values form an interval [0, answer]:
bisection finds its end to a relative ``rtol``; the delay and tau are whole milliseconds.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from controller.certificate import estimation_fit, tightening
from controller.models import Gains
from controller.walking import Margin, MPCConfig, TighteningError, tightening_margins
from scenarios import schema
from scenarios.spec import Scenario, ScenarioError

__all__ = ["SOURCES", "Answer", "Assessment", "Source", "Support", "assess", "solve",
           "support_of"]


@dataclass(frozen=True)
class Source:
    """A source that can be solved for: its scenario field, unit, printing scale, schema max."""

    key: str
    field: str
    unit: str
    scale: float  # printed value = scale * SI value
    printed_unit: str
    hi: float
    whole_ms: bool = False


SOURCES = {
    "a": Source("a", "actuation.peak", "m", 1e3, "mm", 0.2),
    "n": Source("n", "model_error.peak", "m", 1e3, "mm", 0.2),
    "c": Source("c", "estimation.c", "m", 1e3, "mm", 0.2),
    "cdot": Source("cdot", "estimation.cdot", "m/s", 1e3, "mm/s", 2.0),
    "xi": Source("xi", "estimation.xi", "m", 1e3, "mm", 0.2),
    "pc": Source("pc", "estimation.pc", "m", 1e3, "mm", 0.2),
    "delay": Source("delay", "delay.seconds", "s", 1e3, "ms", 0.3, whole_ms=True),
    "tau": Source("tau", "tau", "s", 1e3, "ms", 0.3, whole_ms=True),
}


def source(key: str) -> Source:
    """The source named ``key`` (a ScenarioError listing the valid ones otherwise)."""
    if key not in SOURCES:
        raise ScenarioError(f"solve: unknown source {key!r}; valid: {', '.join(SOURCES)}")
    return SOURCES[key]


@dataclass(frozen=True)
class Support:
    """Where the certified cCoP must stay [m]: the standing margins per axis from the standing
    reference to the double-support polygon's edges, and the foot size for walking."""

    robot: str
    standing: tuple[float, float]
    foot_size: tuple[float, float]


@functools.cache
def support_of(robot_name: str) -> Support:
    """The robot's support at its standing posture (MuJoCo, once per robot)."""
    import robots
    from scenarios.sim.gaits import support_box
    from wbc.measure import true_com

    robot = robots.load(robot_name)
    robot.reset()
    c, _ = true_com(robot)
    lo, hi = support_box(robot)
    margin = np.minimum(c[:2] - lo, hi - c[:2])
    hx, hy = robot.sole_rectangles["left"].half_size
    return Support(robot_name, (float(margin[0]), float(margin[1])), (2.0 * hx, 2.0 * hy))


@dataclass(frozen=True)
class Assessment:
    """Whether a scenario's certificate fits its support, and by how much per constraint."""

    scenario: Scenario
    gains: Gains
    bounds: dict[str, float]
    margins: list[Margin]

    @property
    def feasible(self) -> bool:
        return all(m.slack > 0.0 for m in self.margins)

    @property
    def binding(self) -> Margin:
        """The constraint with the least relative slack (the one that fails first)."""
        return min(self.margins, key=lambda m: m.slack / m.limit)


def assess(scenario: Scenario, support: Support | None = None) -> Assessment:
    """Certificate of ``scenario`` with its optimal (or fixed) gains against the support."""
    from scenarios.runner import certify  # loads the simulation stack: only when assessing

    support = support or support_of(scenario.robot)
    model, sources, cert = certify(scenario)
    if not scenario.walk.enabled:
        margins = [Margin("cCoP (standing support)", axis, cert.bounds["pc"], limit)
                   for axis, limit in zip("xy", support.standing, strict=True)]
        return Assessment(scenario, cert.gains, cert.bounds, margins)
    fit = Margin("estimation box inside Z (initial constraint)", "xy",
                 estimation_fit(cert, sources), 1.0)
    margins = [fit]
    if fit.slack > 0.0:
        try:
            tight = tightening(cert, sources)
        except TighteningError:  # Z ⊖ E empty at the polygon's resolution
            margins = [Margin(fit.what, fit.axis, 1.0, 1.0)]
        else:
            config = MPCConfig(foot_size=support.foot_size)
            margins += tightening_margins(model.model, (tight, tight), config)
    return Assessment(scenario, cert.gains, cert.bounds, margins)


def with_value(base: Scenario, src: Source, value: float) -> Scenario:
    """``base`` with the solved source at ``value`` (SI)."""
    if src.whole_ms:
        value = round(value * 1e3) / 1e3
    return schema.override(base, {src.field: value})


@dataclass(frozen=True)
class Answer:
    """The largest affordable bound of a source and what limits it.

    Attributes:
        source: what was solved for.
        value: the largest value found to fit [SI unit of the source]; None if even 0 does not.
        above: the smallest value found not to fit (None when the schema's maximum still fits).
        fits: the assessment at ``value``; fails: the one at ``above``.
    """

    source: Source
    value: float | None
    above: float | None
    fits: Assessment | None
    fails: Assessment | None

    @property
    def binding(self) -> Margin:
        """The constraint that stops the source from growing."""
        return (self.fails or self.fits).binding

    def to_json(self) -> dict:
        out = {"source": self.source.key, "field": self.source.field, "unit": self.source.unit,
               "value": self.value, "first_value_that_fails": self.above,
               "binding": None, "gains": None, "bounds_m": None}
        if self.fails is not None:
            b = self.fails.binding
            out["binding"] = {"constraint": b.what, "axis": b.axis, "bound": b.bound,
                              "limit": b.limit}
        if self.fits is not None:
            out["gains"] = {"k": self.fits.gains.k, "lam": self.fits.gains.lam}
            out["bounds_m"] = dict(self.fits.bounds)
        return out


def solve(base: Scenario, key: str, rtol: float = 1e-6) -> Answer:
    """The largest bound of source ``key`` for which ``base``'s certificate still fits."""
    src = source(key)
    support = support_of(base.robot)
    if src.key == "tau":
        return _solve_tau(base, src, support)

    def at(value: float) -> Assessment:
        return assess(with_value(base, src, value), support)

    lo = at(0.0)
    if not lo.feasible:
        return Answer(src, None, 0.0, None, lo)
    a, lo, b, hi = _bracket(at, src, lo)
    if hi is None:  # the schema's maximum still fits
        return Answer(src, src.hi, None, lo, None)
    while (round(1e3 * (b - a)) > 1) if src.whole_ms else (b - a > rtol * b):
        # whole milliseconds are bisected as integers: a float gap of 1 ms never closes
        mid = round(500.0 * (a + b)) / 1e3 if src.whole_ms else 0.5 * (a + b)
        m = at(mid)
        if m.feasible:
            a, lo = mid, m
        else:
            b, hi = mid, m
    return Answer(src, a, b, lo, hi)


def _bracket(at, src: Source, lo: Assessment) -> tuple:
    """(a, its assessment, b, its assessment): a fits, b does not, found by doubling from a
    small value (small values are cheap to assess, the delay's especially); the second
    assessment is None when the schema's maximum still fits."""
    a, b = 0.0, 1e-3 if src.whole_ms else src.hi / 1024.0
    while b < src.hi:
        m = at(b)
        if not m.feasible:
            return a, lo, b, m
        a, lo, b = b, m, 2.0 * b
    m = at(src.hi)
    return (src.hi, m, src.hi, None) if m.feasible else (a, lo, src.hi, m)


def tau_candidates(base: Scenario) -> list[float]:
    """Feedback periods [s] to try: whole ms up to the schema's 300 ms, dividing the MPC period
    when walking."""
    taus = [ms / 1e3 for ms in range(1, 301)]
    if base.walk.enabled:
        taus = [t for t in taus if abs(base.walk.t_mpc / t - round(base.walk.t_mpc / t)) < 1e-9]
    return taus


def _solve_tau(base: Scenario, src: Source, support: Support) -> Answer:
    """The longest tau all of whose shorter candidates fit too (the bound is not monotone in tau
    in general, so every candidate up to the answer is checked)."""
    last = None
    for tau in tau_candidates(base):
        try:
            m = assess(schema.override(base, {"tau": tau}), support)
        except ScenarioError as exc:
            raise ScenarioError(f"solve tau: {exc}") from None
        if not m.feasible:
            return Answer(src, None if last is None else last.scenario.tau, tau, last, m)
        last = m
    return Answer(src, last.scenario.tau, None, last, None)


def printed(src: Source, value: float | None) -> str:
    """A value of ``src`` in its printed unit."""
    if value is None:
        return "none"
    digits = 0 if src.whole_ms else 4
    return f"{src.scale * value:.{digits}f} {src.printed_unit}"


def describe(answer: Answer) -> list[str]:
    """The answer as lines of text."""
    src = answer.source
    sc = (answer.fits or answer.fails).scenario
    what = f"walking at {sc.walk.speed:.2f} m/s" if sc.walk.enabled else "standing"
    lines = [f"{sc.robot}, {what}, model {sc.model}, tau = {1e3 * sc.tau:g} ms: the largest "
             f"{src.field} is {printed(src, answer.value)}"]
    if answer.above is None:
        lines.append(f"  (the schema's maximum, {printed(src, src.hi)}, still fits)")
    else:
        b = answer.binding
        if "inside Z" in b.what:  # a fraction of Z, no unit
            sizes = f"{b.bound:.6f} of Z >= {b.limit:g}"
        else:
            sizes = f"{1e3 * b.bound:.4f} mm >= limit {1e3 * b.limit:.4f} mm"
        lines.append(f"  binding at {printed(src, answer.above)}: {b.what}, axis {b.axis}: "
                     f"bound {sizes}")
    if answer.fits is not None:
        g, pc = answer.fits.gains, answer.fits.bounds["pc"]
        lines.append(f"  optimal gains at the answer: k = {g.k:.6g}, lam = {g.lam:.6g}; "
                     f"cCoP bound {1e3 * pc:.4f} mm")
    return lines
