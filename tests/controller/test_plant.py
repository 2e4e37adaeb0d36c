"""The exact linear plant: the worst case reaches the certified bound, random sources never
exceed it (10^5 ticks)."""

import numpy as np
import pytest

from controller.linear import Injected, simulate
from controller.models import STATE_NAMES, CoMModel, closed_loop
from controller.mrpi import tube_bounds, worst_case_sequence
from controller.optimal import optimal_gains
from controller.uncertainty import SourceBounds, u_peak

ROWS = {"pcc": {"c": [1.0, 0.0], "cdot": [0.0, 1.0]}, "px": {"xi": [1.0]},
        "pdxp": {"xi": [1.0, 0.0], "pc": [0.0, 1.0]}}


def setup(name, tau, sources):
    model = CoMModel(name, 3.35, 20.0 if name == "pdxp" else None)
    gains = optimal_gains(model, tau, sources).gains
    a, b = model.discretise(tau)
    k_row = gains.row(name)
    a_k = closed_loop(a, b, k_row)
    peak = u_peak(model, gains, tau, sources)
    return model, gains, a_k, b, k_row, peak


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_worst_case_actuation_reaches_every_state_bound(name):
    tau, sources = 0.02, SourceBounds(a_peak=0.01)
    model, gains, a_k, b, k_row, peak = setup(name, tau, sources)
    bounds = tube_bounds(name, a_k, b, k_row, peak, model.omega).bounds
    for key, row in ROWS[name].items():
        seq = worst_case_sequence(a_k, b, np.array(row), peak, 3000)
        inj = Injected.zeros(len(seq), model.n_states)
        inj.a[:] = seq
        log = simulate(model, gains, tau, 0.0, inj)
        reached = (log.x_err[-1] @ row)
        assert reached <= bounds[key] * (1 + 1e-9)
        assert reached >= bounds[key] * (1 - 1e-6)


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_random_bounded_sources_never_exceed_bounds_over_1e5_ticks(name):
    tau = 0.001
    est_peak = {s: 0.001 for s in STATE_NAMES[name]}
    sources = SourceBounds(a_peak=0.004, n_peak=0.002, est_peak=est_peak)
    model, gains, a_k, b, k_row, peak = setup(name, tau, sources)
    bounds = tube_bounds(name, a_k, b, k_row, peak, model.omega).bounds
    rng = np.random.default_rng(11)
    n = 100_000
    est = np.column_stack([rng.uniform(-1, 1, n) * sources.est_peak.get(s, 0.0)
                           for s in model.state_names])
    n_vals = rng.uniform(-1, 1, n) * sources.n_peak
    inj = Injected(a=rng.uniform(-1, 1, n) * sources.a_peak, n=n_vals, ndot=np.zeros(n),
                   est=est, n_sensed=n_vals)
    log = simulate(model, gains, tau, 0.0, inj)
    for key, row in ROWS[name].items():
        assert np.abs(log.x_err @ row).max() <= bounds[key] * (1 + 1e-9)
    input_key = "pc_des" if name == "pdxp" else "pc"
    assert np.abs(log.u_err).max() <= bounds[input_key] * (1 + 1e-9)
    assert np.abs(log.u_hat).max() <= peak * (1 + 1e-9)


@pytest.mark.parametrize("delay", [0.0, 0.013, 0.03])
def test_exact_worst_case_injection_is_bounded_and_tight_without_delay(delay):
    """The impulse-response worst case never exceeds the certificate; with no delay it reaches
    it (the sequence 4.19); with a delay it shows how much the composition (3.63) over-bounds."""
    from controller.linear import worst_case_injection

    sources = SourceBounds(a_peak=0.006, n_peak=0.003, est_peak={"c": 0.001, "cdot": 0.004},
                           delay=delay)
    model, gains, a_k, b, k_row, peak = setup("pcc", 0.01, sources)
    bounds = tube_bounds("pcc", a_k, b, k_row, peak, model.omega).bounds
    peaks = {"a": 0.006, "n": 0.003, "n_sensed": 0.003, "est": [0.001, 0.004]}
    for target, key in ((None, "pc"), (np.array([1.0, 0.0]), "c")):
        log = simulate(model, gains, 0.01, delay, worst_case_injection(
            model, gains, 0.01, delay, 4000, peaks, target))
        reached = log.u_err[-1] if target is None else log.x_err[-1] @ target
        assert reached <= bounds[key] * (1 + 1e-9)
        if delay == 0.0:
            assert reached >= bounds[key] * (1 - 1e-6)
        else:
            assert reached >= 0.5 * bounds[key]
