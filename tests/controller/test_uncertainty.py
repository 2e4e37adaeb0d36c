"""u_peak composition (3.36, 3.63, 3.65, 3.67) against the simulated Smith-predicted loop."""

import numpy as np
import pytest

from controller.linear import Injected, LinearCoMPlant, simulate, worst_case_injection
from controller.models import CoMModel, ModelError, closed_loop
from controller.mrpi import orthogonal_direction, orthogonal_peak, ratio
from controller.optimal import optimal_gains
from controller.regions import sample_stable_gains, stable_region
from controller.uncertainty import SourceBounds, delay_window, orthogonal_miss, u_peak

RNG = np.random.default_rng(7)
CASES = [(0.01, 0.0), (0.01, 0.004), (0.01, 0.01), (0.01, 0.027), (0.1, 0.05), (0.2, 0.0)]


def make_model(name: str) -> CoMModel:
    return CoMModel(name, omega=3.35, gamma=20.0 if name == "pdxp" else None)


def draw(rng, peak, size, extreme):
    if extreme:
        return peak * rng.choice([-1.0, 1.0], size=size)
    return peak * rng.uniform(-1.0, 1.0, size=size)


def injected_for(model, sources, n_ticks, rng, extreme):
    est_peak = sources.est_vector(model)
    est = np.column_stack([draw(rng, p, n_ticks, extreme) for p in est_peak])
    ndot = draw(rng, sources.ndot_peak, n_ticks, extreme)
    return Injected(
        a=draw(rng, sources.a_peak, n_ticks, extreme),
        n=draw(rng, sources.n_peak, n_ticks, extreme),
        ndot=ndot,
        est=est,
        n_sensed=draw(rng, sources.n_peak, n_ticks, extreme),
    )


def sources_for(model, delay):
    return SourceBounds(
        a_peak=0.003,
        n_peak=0.002,
        ndot_peak=0.01 if model.model == "pdxp" else 0.0,
        est_peak={name: 0.001 for name in model.state_names},
        delay=delay,
    )


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
@pytest.mark.parametrize(("tau", "delay"), CASES)
def test_effective_disturbance_stays_within_u_peak_and_extremes_reach_it(name, tau, delay):
    model = make_model(name)
    gains = sample_stable_gains(stable_region(model, tau), RNG)
    sources = sources_for(model, delay)
    n_pieces = len(delay_window(model, tau, delay)[1])
    if name == "pdxp" and n_pieces > 1:
        # full sign alignment has chance 2^-(independent signs); keep it reachable in the run
        sources = SourceBounds(a_peak=0.003, n_peak=0.002, est_peak={"xi": 0.001, "pc": 0.001},
                               delay=delay)
    peak = u_peak(model, gains, tau, sources)
    for extreme in (False, True):
        log = simulate(model, gains, tau, delay, injected_for(model, sources, 30000, RNG, extreme))
        worst = np.abs(log.u_hat).max()
        assert worst <= peak * (1 + 1e-9)
        if extreme:  # some tick aligns every source's sign with its coefficient
            assert worst >= peak * (1 - 1e-9)


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_u_hat_is_the_disturbance_of_the_error_dynamics(name):
    """x~+ = (A + B K) x~ + B u^ (3.39) holds along the simulated loop to rounding."""
    model, tau, delay = make_model(name), 0.02, 0.013
    gains = sample_stable_gains(stable_region(model, tau), RNG)
    sources = sources_for(model, delay)
    # a constant reference at an equilibrium keeps x_ref bounded (A itself is unstable)
    x0 = np.full(model.n_states, 0.02) if name != "pcc" else np.array([0.02, 0.0])
    injected = injected_for(model, sources, 500, RNG, False)
    log = simulate(model, gains, tau, delay, injected, u_ref=np.full(500, 0.02), x0=x0)
    a, b = model.discretise(tau)
    a_k = closed_loop(a, b, gains.row(name))
    err = log.x_err
    residual = err[1:] - err[:-1] @ a_k.T - np.outer(log.u_hat, b)
    assert np.abs(residual).max() < 1e-12


def test_no_uncertainty_no_error():
    model = make_model("pcc")
    gains = sample_stable_gains(stable_region(model, 0.01), RNG)
    x0 = np.array([0.02, 0.0])
    log = simulate(model, gains, 0.01, 0.0, Injected.zeros(300, 2), u_ref=np.full(300, 0.02), x0=x0)
    assert np.abs(log.x_err).max() < 1e-12


def test_delay_window_pieces_reassemble_the_discretisation():
    """Pieces of the delay window sum to B_delta when one input is held throughout (3.43)."""
    for name in ("pcc", "px", "pdxp"):
        model = make_model(name)
        for tau, delay in CASES:
            _, pieces = delay_window(model, tau, delay)
            _, b_delta = model.discretise(delay)
            np.testing.assert_allclose(sum(pieces, np.zeros(model.n_states)), b_delta, atol=1e-12)
            assert len(pieces) == int(np.ceil(delay / tau - 1e-9))


def test_unknown_estimation_component_is_refused():
    with pytest.raises(ModelError, match="valid components: c, cdot"):
        SourceBounds(est_peak={"xi": 0.01}).est_vector(make_model("pcc"))
    with pytest.raises(ModelError, match="a_peak"):
        SourceBounds(a_peak=-1.0)


@pytest.mark.parametrize("delay", [0.004, 0.01, 0.013, 0.03, 0.05])
def test_delay_over_bounds_the_ccop_by_twice_the_predictor_mismatch_and_not_the_com(delay):
    """Actuation a^ and a delay, optimal gains. The actuation errors of the last delta, not yet
    seen by the feedback, do not move the current cCoP error (exactly zero for the periods whose
    sensed state predates them), while (3.63) counts each once through the state and once
    through the predictor's mismatch: the exact worst case (impulse responses) of the cCoP
    error is the certified (1 + r_K) u_peak less 2 sum_j |K piece_j| a^ (less a further < 1e-4
    where the tail of the response changes sign). On the CoM row both paths push the same way:
    a steady a^ reaches the bound."""
    model, tau, a_peak = make_model("pcc"), 0.01, 0.008
    sources = SourceBounds(a_peak=a_peak, delay=delay)
    gains = optimal_gains(model, tau, sources).gains
    a, b = model.discretise(tau)
    k_row = gains.row("pcc")
    a_k = closed_loop(a, b, k_row)
    peak = u_peak(model, gains, tau, sources)
    pieces = delay_window(model, tau, delay)[1]
    mismatch = sum(abs(float(k_row @ p)) for p in pieces)
    pc_bound = (1.0 + ratio(a_k, b, k_row)) * peak
    c_bound = ratio(a_k, b, np.array([1.0, 0.0])) * peak
    for target, bound in ((None, pc_bound - 2.0 * mismatch * a_peak),
                          (np.array([1.0, 0.0]), c_bound)):
        log = simulate(model, gains, tau, delay, worst_case_injection(
            model, gains, tau, delay, 3000, {"a": a_peak}, target))
        reached = abs(log.u_err[-1] if target is None else log.x_err[-1] @ target)
        assert bound * (1 - 1e-3) <= reached <= bound * (1 + 1e-9)
    impulse = Injected.zeros(50, 2)
    impulse.a[0] = 1.0
    u_err = simulate(model, gains, tau, delay, impulse).u_err
    blind = int(np.floor(delay / tau + 1e-9))  # periods whose sensed state predates the impulse
    np.testing.assert_allclose(u_err[1:blind + 1], 0.0, atol=1e-12)
    assert abs(u_err[blind + 1]) > 1e-3  # then the feedback reacts


@pytest.mark.parametrize("name", ["pcc", "pdxp"])
@pytest.mark.parametrize("delay", [0.0, 0.004, 0.01, 0.027])
def test_predictor_miss_of_the_orthogonal_residual_is_in_u_peak_and_reached(name, delay):
    """A residual w_j = s_j d orthogonal to B (|w_j| <= w_peak) reaching the true state inside
    the delay window is invisible to the Smith predictor; K turns the miss into an input error.
    u_peak(..., w_peak) minus u_peak(...) must bound it, and sign-aligned residuals reach it
    (random +-s_max over 20000 ticks align the <= 3 samples of the window)."""
    tau, w_peak = 0.01, 0.002
    model = make_model(name)
    gains = sample_stable_gains(stable_region(model, tau), RNG)
    sources = SourceBounds(delay=delay)
    extra = u_peak(model, gains, tau, sources, w_peak) - u_peak(model, gains, tau, sources)
    b = model.discretise(tau)[1]
    inj = Injected.zeros(20000, 2)
    inj.w = orthogonal_peak(b, w_peak) * RNG.choice([-1.0, 1.0], size=20000)
    u_hat = simulate(model, gains, tau, delay, inj).u_hat  # = K (x' - x): only w is injected
    if delay == 0.0:
        assert extra == 0.0
        np.testing.assert_allclose(u_hat, 0.0, atol=1e-15)
        return
    assert extra > 0.0
    assert np.abs(u_hat).max() <= extra * (1 + 1e-9)
    assert np.abs(u_hat).max() >= extra * (1 - 1e-9)


@pytest.mark.parametrize("name", ["pcc", "pdxp"])
@pytest.mark.parametrize("delay", [0.004, 0.01, 0.027, 0.05])
def test_orthogonal_miss_box_against_the_exact_delayed_plant(name, delay):
    """orthogonal_miss per component against the exact plant: from rest with no input, the
    prediction from the delayed sensor is A_delta x(t - delta); over trials of random-extreme
    orthogonal residuals its miss stays inside the box and reaches each half-width (1e-9
    relative; the window holds <= 5 samples, so 3000 trials align every sign)."""
    tau, w_peak = 0.01, 0.003
    model = make_model(name)
    box = orthogonal_miss(model, tau, delay, w_peak)
    a_delta = model.discretise(delay)[0]
    b = model.discretise(tau)[1]
    d, s_max = orthogonal_direction(b), orthogonal_peak(b, w_peak)
    periods = len(delay_window(model, tau, delay)[1]) + 2
    worst = np.zeros(2)
    for _ in range(3000):
        plant = LinearCoMPlant(model, tau, delay, np.zeros(2))
        for s in s_max * RNG.choice([-1.0, 1.0], size=periods):
            plant.step(0.0)
            plant.add_residual(s * d)
        worst = np.maximum(worst, np.abs(plant.x - a_delta @ plant.sensed_state()))
    assert np.all(worst <= box * (1 + 1e-9) + 1e-15)
    np.testing.assert_allclose(worst, box, rtol=1e-9)


# --- the Smith predictor's miss of the input's variation within its period -----------------

def _phi_h(model, r):
    """Phi(r) H from scipy's matrix exponential (independent of CoMModel.discretise)."""
    from scipy.linalg import expm

    g, h = model.continuous()
    return expm(np.atleast_2d(g) * r) @ np.atleast_1d(h)


@pytest.mark.parametrize("kind", ["pcc", "px", "pdxp"])
@pytest.mark.parametrize("seed", range(4))
def test_within_period_miss_bounds_and_reaches_the_worst_variation(kind, seed):
    """On random models, delays and bounds: a narrow pulse of integral D placed where |Phi H|
    peaks, and the sign-matched departure of height delta over the whole window, reach the
    bound from below to 1e-3 (relative), and nothing exceeds it."""
    from controller.uncertainty import within_period_miss

    rng = np.random.default_rng(seed)
    model = CoMModel(kind, rng.uniform(2.0, 5.0), rng.uniform(10.0, 60.0) if kind == "pdxp"
                     else None)
    tau, delay = 0.02, rng.uniform(0.002, 0.02)
    deviation, impulse = rng.uniform(0.001, 0.05), rng.uniform(1e-5, 5e-4)
    r = np.linspace(0.0, delay, 20001)
    ph = np.array([_phi_h(model, x) for x in r]).reshape(len(r), -1)
    # impulse form alone: the pulse at the peak of each component
    got = within_period_miss(model, tau, delay, 0.0, impulse)
    reached = impulse * np.abs(ph).max(axis=0)
    assert np.all(got >= reached * (1 - 1e-12)) and np.all(got <= reached * (1 + 1e-3) + 1e-15)
    # sup form alone: e = delta sign(Phi H) over the window (trapezoid on 20000 intervals)
    got = within_period_miss(model, tau, delay, deviation, 0.0)
    reached = deviation * np.trapezoid(np.abs(ph), r, axis=0)
    assert np.all(got >= reached * (1 - 1e-6)) and np.all(got <= reached * (1 + 1e-3) + 1e-15)
    # both: the smaller; none: nothing; no delay: nothing
    both = within_period_miss(model, tau, delay, deviation, impulse)
    assert np.allclose(both, np.minimum(within_period_miss(model, tau, delay, deviation, 0.0),
                                        within_period_miss(model, tau, delay, 0.0, impulse)))
    assert not within_period_miss(model, tau, delay, 0.0, 0.0).any()
    assert not within_period_miss(model, tau, 0.0, deviation, impulse).any()


def test_a_window_over_two_periods_counts_two_impulses():
    from controller.uncertainty import within_period_miss

    model = CoMModel("pcc", 3.3)
    one = within_period_miss(model, 0.02, 0.02, 0.0, 1e-4)
    two = within_period_miss(model, 0.01, 0.02, 0.0, 1e-4)
    np.testing.assert_allclose(two, 2 * one)
