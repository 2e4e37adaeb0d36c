"""The bound between feedback instants (controller.intersample) on the exact linear plant."""

import numpy as np
import pytest

from controller.certificate import make_certificate
from controller.intersample import intersample_bounds, support_at, worst_case_at
from controller.linear import Injected, LinearCoMPlant, simulate
from controller.models import CoMModel, Gains
from controller.optimal import optimal_gains
from controller.uncertainty import SourceBounds

OMEGA = 3.346  # TALOS
A_PEAK = 1e-3
SOURCES = SourceBounds(a_peak=A_PEAK)
# gains whose error peaks inside the period (the sampled bound misses it)
INTERIOR = [(CoMModel("pcc", OMEGA), 0.2, Gains(3.0, 0.3), "c"),
            (CoMModel("pdxp", OMEGA, 50.0), 0.2, Gains(3.0, 0.05), "xi")]


def cert_of(model, tau, gains, w_perp=0.0):
    return make_certificate(model, tau, gains, SOURCES, w_perp)


@pytest.mark.parametrize(("model", "tau", "gains", "key"), INTERIOR)
def test_the_worst_case_sequence_reaches_the_intersample_bound_on_the_exact_plant(
        model, tau, gains, key):
    cert = cert_of(model, tau, gains)
    bound = intersample_bounds(cert)[key]
    assert 0.0 < bound.at < tau and bound.bound > 1.01 * bound.sampled
    assert bound.error <= 1e-7 * bound.reached
    row = cert.rows()[key]
    seq, last = worst_case_at(cert, row, bound.at, length=600)
    assert np.all(np.abs(seq) <= cert.u_peak) and abs(last) == cert.u_peak == A_PEAK
    n = len(seq)
    zeros = np.zeros(n)
    log = simulate(model, gains, tau, 0.0,
                   Injected(seq, zeros, zeros, np.zeros((n, model.n_states)), zeros))
    x_n = log.x[-1]  # the error at t_N (zero reference)
    k_row = gains.row(model.model)
    x_s = LinearCoMPlant(model, bound.at, 0.0, x_n).step(float(k_row @ x_n) + last)
    reached = abs(float(row @ x_s))
    assert reached == pytest.approx(bound.bound, rel=1e-6)
    assert reached <= bound.bound * (1 + 1e-12)
    # at the feedback instants the same run stays within the sampled bound
    assert np.max(np.abs(log.x @ row)) <= cert.bounds[key] * (1 + 1e-9)


@pytest.mark.parametrize(("model", "tau", "gains", "key"), INTERIOR)
def test_the_bound_is_above_the_support_at_every_instant_of_the_period(model, tau, gains, key):
    cert = cert_of(model, tau, gains, w_perp=2e-5)  # with a declared residual orthogonal to B
    bounds = intersample_bounds(cert)
    for name, row in cert.rows().items():
        b = bounds[name]
        values = [support_at(cert, row, s) for s in np.linspace(0.0, tau, 1001)]
        assert max(values) <= b.bound
        assert b.reached <= b.bound <= b.reached * (1 + 1e-7)
        # at the instant the support is the certificate's sampled bound (with the residual)
        assert support_at(cert, row, 0.0) == pytest.approx(cert.bounds[name], rel=1e-9)
        # ... and at the end of the period too, without it: the held-input flow does not
        # have the period's own residual, which the next instant's bound covers
        plain = cert_of(model, tau, gains)
        assert support_at(plain, row, tau) == pytest.approx(plain.bounds[name], rel=1e-9)
    held = cert.input_key  # the input error is held over the period
    assert bounds[held].bound == cert.bounds[held]


@pytest.mark.parametrize("tau", [0.01, 0.05, 0.1, 0.2])
def test_with_optimal_gains_the_sampled_bounds_hold_between_the_samples(tau):
    model = CoMModel("pcc", OMEGA)
    cert = cert_of(model, tau, optimal_gains(model, tau, SOURCES).gains)
    for key, b in intersample_bounds(cert).items():
        assert b.bound <= cert.bounds[key] * (1 + 1e-7), key


def test_a_bad_instant_or_tolerance_is_refused():
    cert = cert_of(CoMModel("pcc", OMEGA), 0.2, Gains(3.0, 0.3))
    with pytest.raises(ValueError, match=r"s: 0.3 outside the period \[0, 0.2\] s"):
        support_at(cert, cert.rows()["c"], 0.3)
    with pytest.raises(ValueError, match=r"rtol: 0.0; valid: \(0, 1\)"):
        intersample_bounds(cert, rtol=0.0)


@pytest.mark.parametrize(("model", "tau", "gains", "key"), INTERIOR)
def test_a_varying_realised_input_adds_its_exact_integral(model, tau, gains, key):
    """The drift term delta int_0^s |L Phi(r) H| dr against a fine quadrature of the integrand,
    and its effect on the bound: at least the held-input bound, at most that plus the drift at
    the period's end."""
    cert = cert_of(model, tau, gains)
    delta = 5e-4
    _, h = model.continuous()
    for name, row in cert.rows().items():
        r = np.linspace(0.0, tau, 200_001)
        rate = np.array([abs(row @ model.discretise(t)[0] @ h) for t in r[::1000]])
        dense = np.abs(np.interp(r, r[::1000], rate))
        quad = np.trapezoid(dense, r) * delta
        drift = support_at(cert, row, tau, deviation=delta) - support_at(cert, row, tau)
        assert drift == pytest.approx(quad, rel=1e-3)
        held = intersample_bounds(cert)[name].bound
        varying = intersample_bounds(cert, deviation=delta)[name].bound
        assert held < varying <= held + drift * (1 + 1e-9)
    with pytest.raises(ValueError, match=r"deviation: -1\.0; valid"):
        intersample_bounds(cert, deviation=-1.0)


@pytest.mark.parametrize(("model", "tau", "gains", "key"), INTERIOR)
def test_an_impulse_bound_adds_the_peak_of_the_input_response(model, tau, gains, key):
    """The impulse term D max_{r <= s} |L Phi(r) H| against a dense grid of |L Phi(r) H|, and
    reached: a narrow pulse of integral D at the worst r moves L x by D |L Phi(r) H| within
    1e-3 (relative), integrated exactly with the model's own flow."""
    cert = cert_of(model, tau, gains)
    impulse = 2e-5  # [m s]: e.g. 20 mm for 1 ms
    _, h = model.continuous()
    grid = np.linspace(0.0, tau, 4001)
    for name, row in cert.rows().items():
        rate = np.array([row @ model.discretise(t)[0] @ h for t in grid])
        drift = (support_at(cert, row, tau, impulse=impulse) - support_at(cert, row, tau))
        peak = float(np.max(np.abs(rate)))
        assert peak * impulse <= drift * (1 + 1e-9)
        assert drift == pytest.approx(peak * impulse, rel=1e-6), name
        # the pulse p - u = D / w on [s - r* - w, s - r*): its response at s
        r_star = grid[int(np.argmax(np.abs(rate)))]
        width = tau * 1e-4
        start = max(tau - r_star - width, 0.0)
        phi_rest = model.discretise(max(tau - start - width, 0.0))[0]
        pulse = phi_rest @ model.discretise(width)[1] * (impulse / width)
        assert abs(row @ pulse) == pytest.approx(peak * impulse, rel=1e-3), name
        held = intersample_bounds(cert)[name].bound
        spiky = intersample_bounds(cert, impulse=impulse)[name].bound
        assert held < spiky <= held + drift * (1 + 1e-9)
    with pytest.raises(ValueError, match=r"impulse: -1\.0; valid"):
        intersample_bounds(cert, impulse=-1.0)
