"""Standing reference stays exact over long runs; Z shrunk by the estimation box (Pontryagin)."""

import numpy as np
import pytest

from controller.certificate import make_certificate, shrink_polygon
from controller.models import CoMModel, closed_loop
from controller.mrpi import support, vertices
from controller.regions import sample_stable_gains, stable_region
from controller.uncertainty import SourceBounds
from scenarios.sim.gaits import StandingGait

RNG = np.random.default_rng(3)


def cert_for(name, tau=0.01):
    model = CoMModel(name, 3.35, 40.0 if name == "pdxp" else None)
    gains = sample_stable_gains(stable_region(model, tau), RNG, 0.2)
    return make_certificate(model, tau, gains, SourceBounds(a_peak=0.01), 0.0)


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_standing_reference_is_bounded_and_follows_the_dynamics_for_100s(name):
    cert = cert_for(name)
    x0 = RNG.normal(scale=0.01, size=(2, cert.model.n_states))
    gait = StandingGait(cert, x0)
    a, b = cert.model.discretise(cert.tau)
    prev, u_prev = None, None
    for k in range(10_000):
        x, u = gait.reference(k * cert.tau)
        if prev is not None:  # eq. 3.38 to rounding
            np.testing.assert_allclose(x, prev @ a.T + np.outer(u_prev, b), atol=1e-12)
        prev, u_prev = x, u
    assert np.abs(prev).max() < 0.1  # unprojected, rounding grows as e^{omega t}: metres by 12 s


def test_shrunk_set_plus_the_box_stays_inside_z():
    cert = cert_for("pcc")
    a, b = cert.model.discretise(cert.tau)
    z = vertices(closed_loop(a, b, cert.gains.row("pcc")), b, cert.u_peak)
    box = 0.2 * np.abs(z).max(axis=0)
    inner = shrink_polygon(z, box)
    corners = np.array([[sx * box[0], sy * box[1]] for sx in (-1, 1) for sy in (-1, 1)])
    dirs = np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 360)),
                            np.sin(np.linspace(0, 2 * np.pi, 360))])
    for d in dirs:
        h_inner = max(v @ d for v in inner) + max(c @ d for c in corners)
        assert h_inner <= support(z, d) * (1 + 1e-9) + 1e-15
