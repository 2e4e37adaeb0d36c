"""Seeded, bounded disturbance profiles for the injected uncertainty sources.

Every profile returns values in [-peak, peak]; the peak is the declared bound of the source.

- ``none``: zero;
- ``uniform``: independent uniform samples in [-peak, peak];
- ``extreme``: a constant +peak;
- ``square``: +-peak alternating every half ``period_s``;
- ``random-extreme``: independent +-peak samples (reaches every sign combination eventually);
- ``wcs``: the exact worst case of the loop for a chosen tracking error (the scenario runner
  computes it with controller.linear.worst_case_injection; with no delay it is the sequence
  (4.19) pushed through each source's sign in u^).
"""

from __future__ import annotations

import numpy as np

from controller.certificate import Certificate
from controller.linear import Injected, worst_case_injection
from controller.models import CoMModel
from scenarios.spec import AXES, PROFILES, Scenario, ScenarioError


def profile_values(
    profile: str,
    peak: float,
    n_ticks: int,
    tau: float,
    rng: np.random.Generator,
    period_s: float = 1.0,
) -> np.ndarray:
    """Per-tick values of one source, shape (n_ticks,), each in [-peak, peak].

    Args:
        profile: one of ``PROFILES`` but ``wcs`` (which needs the loop, see the module doc).
        peak: declared bound of the source (its unit).
        n_ticks: number of feedback periods.
        tau: feedback period [s] (sets the square wave's timing).
        rng: the run's seeded generator.
        period_s: square-wave period [s].
    """
    if profile not in PROFILES:
        raise ScenarioError(f"profile: unknown {profile!r}; valid choices: {', '.join(PROFILES)}")
    if profile == "wcs":
        raise ScenarioError("profile: wcs is computed from the loop by the scenario runner")
    if profile == "none" or peak == 0.0:
        return np.zeros(n_ticks)
    if profile == "uniform":
        return rng.uniform(-peak, peak, n_ticks)
    if profile == "extreme":
        return np.full(n_ticks, peak)
    if profile == "random-extreme":
        return peak * rng.choice([-1.0, 1.0], n_ticks)
    half = max(1, round(0.5 * period_s / tau))
    return peak * np.where((np.arange(n_ticks) // half) % 2 == 0, 1.0, -1.0)


def worst_case(scenario: Scenario, cert: Certificate, n_ticks: int) -> Injected:
    """The exact worst case (on the linear loop) of the sources whose profile is ``wcs``."""
    model = cert.model

    def peak(source, value: float) -> float:
        return value if source.profile == "wcs" else 0.0

    act, err, est = scenario.actuation, scenario.model_error, scenario.estimation
    n_peak = peak(err, err.peak)
    peaks = {"a": peak(act, act.peak), "n": n_peak, "n_sensed": n_peak,
             "ndot": peak(err, err.rate_peak),
             "est": [peak(est, est.peak(s)) for s in model.state_names]}
    target, rows = scenario.worst_case.target, cert.rows()
    if target == "pc" and model.model != "pdxp":
        row = None  # the cCoP tracking error is the input error u~ (4.10)
    elif target in rows:
        row = rows[target]
    else:
        raise ScenarioError(
            f"worst_case.target: {target!r} is not a variable of model {model.model}; valid: "
            f"{', '.join(sorted({*rows, 'pc'}))}")
    return worst_case_injection(model, cert.gains, scenario.tau, scenario.delay.seconds,
                                n_ticks, peaks, row)


def axis_sources(scenario: Scenario, model: CoMModel, n_ticks: int,
                 rng: np.random.Generator, worst: Injected | None) -> dict[str, np.ndarray]:
    """One axis's injected values; ``worst`` (or None for an axis the worst case does not
    target) supplies every source whose profile is ``wcs``."""

    def values(source, peak: float, worst_values) -> np.ndarray:
        prof = source.profile
        if prof == "wcs" and worst is not None:
            return worst_values
        if prof == "wcs":
            prof = "uniform"  # an axis the worst case does not target gets random sources
        return profile_values(prof, peak, n_ticks, scenario.tau, rng, source.period)

    w = worst if worst is not None else Injected.zeros(n_ticks, model.n_states)
    est_spec, err = scenario.estimation, scenario.model_error
    est = np.column_stack([values(est_spec, est_spec.peak(s), w.est[:, j])
                           for j, s in enumerate(model.state_names)])
    n_vals = values(err, err.peak, w.n)
    # with a delay the sensor saw the model error of an earlier period
    lag = int(np.ceil(scenario.delay.seconds / scenario.tau - 1e-9))
    n_sensed = np.concatenate([np.full(lag, n_vals[0]), n_vals[:len(n_vals) - lag]])
    if worst is not None and err.profile == "wcs":
        n_sensed = w.n_sensed
    return {"a": values(scenario.actuation, scenario.actuation.peak, w.a), "n": n_vals,
            "ndot": values(err, err.rate_peak, w.ndot), "est": est, "n_sensed": n_sensed}


def inject(scenario: Scenario, cert: Certificate, n_ticks: int) -> dict[str, dict]:
    """Per axis and source, the injected values of the whole run (each within its peak)."""
    rng = np.random.default_rng(scenario.seed)
    wcs_axes = scenario.worst_case.axis
    return {axis: axis_sources(scenario, cert.model, n_ticks, rng,
                               worst_case(scenario, cert, n_ticks) if wcs_axes in (axis, "both")
                               else None)
            for axis in AXES}
