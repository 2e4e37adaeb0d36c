"""tools.identify_gamma: the lag fit, and the compliant ground's gamma measured with the WBC."""

import numpy as np
import pytest

import robots
from tools.identify_gamma import fit_lag, identify_gamma, lag_response


def test_lag_fit_recovers_a_known_gamma():
    """fit_lag on the exact lag response of a noisy command recovers gamma (to 1e-6 relative)."""
    rng = np.random.default_rng(2)
    t = np.arange(300) * 1e-3
    cmd = np.where(t > 0.01, 0.02, 0.0) + rng.normal(size=t.size) * 1e-3
    for gamma in (20.0, 127.0, 900.0):
        real = np.concatenate([[0.0], lag_response(cmd[1:], 0.0, gamma, 1e-3)])
        fit = fit_lag(t, cmd, real, 0.02)
        assert fit.gamma == pytest.approx(gamma, rel=1e-6) and fit.rel_rms < 1e-6


@pytest.mark.slow
def test_compliant_ground_is_the_first_order_lag_of_its_gamma():
    """On the pads the realised cCoP follows eq. 3.4 at the configured gamma (re-measured to 5 %),
    without the wrong-way jump of a leaky soft contact; the stiff ground shows no lag."""
    comp = robots.load("talos", "compliant")
    fit = identify_gamma(comp)
    print(f"compliant: gamma {fit.gamma:.1f} 1/s, residual {fit.rel_rms:.3f}")
    assert fit.gamma == pytest.approx(comp.ground_gamma, rel=0.05) and fit.rel_rms < 0.1
    jump = fit.p_real[5:35] - fit.p_real[4]
    assert jump.min() > -1e-3  # m: no wrong-way response to the +2 cm step
    assert identify_gamma(robots.load("talos", "stiff")).gamma > 1000.0
