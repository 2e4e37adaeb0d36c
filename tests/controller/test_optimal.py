"""Optimal gains (ch. 5): the search stays in the stable region, beats a brute-force grid, and
reproduces the published sampling-period independence."""

import numpy as np
import pytest

from controller.models import CoMModel, closed_loop
from controller.optimal import bound_versus_period, optimal_gains, pc_bound
from controller.regions import sample_stable_gains
from controller.uncertainty import SourceBounds

RNG = np.random.default_rng(5)
TAUS_TO_200MS = np.array([0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2])


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_optimum_is_stable_and_no_random_gain_does_better(name):
    model = CoMModel(name, 3.35, 20.0 if name == "pdxp" else None)
    sources = SourceBounds(a_peak=0.004, n_peak=0.002,
                           est_peak={s: 0.003 for s in model.state_names}, delay=0.005)
    for tau in (0.01, 0.1):
        best = optimal_gains(model, tau, sources)
        assert best.region.contains(best.gains)
        assert np.isfinite(best.pc_bound)
        others = [pc_bound(model, sample_stable_gains(best.region, RNG, 0.001), tau, sources)
                  for _ in range(2000)]
        assert best.pc_bound <= min(others) * (1 + 1e-6)


@pytest.mark.parametrize("name,component", [("pcc", "c"), ("px", "xi")])
def test_estimation_bound_does_not_depend_on_period_up_to_200ms(name, component):
    """RA-L 2019 headline: with optimal gains and CoM (DCM) estimation error as the uncertainty,
    the minimal cCoP bound is the same for every period up to 200 ms (here within 1e-6)."""
    model = CoMModel(name, 3.35)
    sources = SourceBounds(est_peak={component: 0.005})
    bounds = bound_versus_period(model, TAUS_TO_200MS, sources)
    np.testing.assert_allclose(bounds, bounds[0], rtol=1e-6)
    # the flat value is (1 + sqrt 2)^2 times the estimation peak
    assert bounds[0] == pytest.approx((1 + np.sqrt(2)) ** 2 * 0.005, rel=1e-6)


def test_actuation_bound_grows_with_period():
    """Actuation-only uncertainty: the minimal bound tends to 2 a_peak as tau -> 0 (deadbeat)
    and grows with the period (about 2.95 a_peak at 200 ms for omega = 3.35 1/s)."""
    model = CoMModel("pcc", 3.35)
    bounds = bound_versus_period(model, TAUS_TO_200MS, SourceBounds(a_peak=0.005))
    assert np.all(np.diff(bounds) > 0)
    assert bounds[0] == pytest.approx(2 * 0.005, rel=5e-3)
    assert bounds[-1] / 0.005 == pytest.approx(2.954, abs=0.01)


def test_optimal_gains_account_for_the_orthogonal_residual():
    """With a declared residual orthogonal to B the search minimises the total cCoP bound: its
    optimum is no worse (in that total) than the u-only optimum, and pc_bound adds exactly
    mrpi.orthogonal_bounds' cCoP part."""
    from controller import mrpi

    model, tau = CoMModel("pcc", 3.35), 0.01
    sources = SourceBounds(est_peak={"c": 0.004}, extra_u_peak=0.001)
    w_peak = 3e-6
    plain = optimal_gains(model, tau, sources)
    with_w = optimal_gains(model, tau, sources, w_peak=w_peak)
    assert with_w.pc_bound <= pc_bound(model, plain.gains, tau, sources, w_peak) * (1 + 1e-9)
    a, b = model.discretise(tau)
    row = plain.gains.row("pcc")
    extra = mrpi.orthogonal_bounds("pcc", closed_loop(a, b, row), b, row, w_peak, 3.35)["pc"]
    assert pc_bound(model, plain.gains, tau, sources, w_peak) == pytest.approx(
        pc_bound(model, plain.gains, tau, sources) + extra, rel=1e-12)
