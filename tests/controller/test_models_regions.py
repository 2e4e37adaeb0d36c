"""Discretisation (3.27, 3.29, 3.31) and stable-gain regions (3.46-3.60)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from controller.models import CoMModel, Gains, ModelError, closed_loop, jury_violations
from controller.regions import (
    pcc_caption_vertices,
    pdxp_caption_ranges,
    sample_stable_gains,
    stable_region,
)

RNG = np.random.default_rng(20261212)


def random_model(name: str, rng: np.random.Generator) -> CoMModel:
    gamma = rng.uniform(5.0, 100.0) if name == "pdxp" else None
    return CoMModel(name, omega=rng.uniform(2.5, 4.5), gamma=gamma)


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_discretisation_matches_matrix_exponential(name):
    """Closed forms equal the augmented matrix exponential to 1e-12 relative."""
    for _ in range(200):
        model = random_model(name, RNG)
        tau = RNG.uniform(1e-3, 0.3)
        g, h = model.continuous()
        n = model.n_states
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n], aug[:n, n] = g, h
        e = expm(aug * tau)
        a, b = model.discretise(tau)
        np.testing.assert_allclose(a, e[:n, :n], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b, e[:n, n], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_discretisation_matches_numerical_integration(name):
    """A ZOH step equals an RK45 integration of the ODE with the input held (1e-8)."""
    model = random_model(name, RNG)
    g, h = model.continuous()
    x0, u, tau = RNG.normal(size=model.n_states), 0.03, 0.15
    sol = solve_ivp(lambda t, x: g @ x + h * u, (0, tau), x0, rtol=1e-11, atol=1e-13)
    a, b = model.discretise(tau)
    np.testing.assert_allclose(a @ x0 + b * u, sol.y[:, -1], atol=1e-8)


def test_zero_period_is_identity():
    a, b = CoMModel("pdxp", 3.3, 10.0).discretise(0.0)
    np.testing.assert_array_equal(a, np.eye(2))
    np.testing.assert_array_equal(b, np.zeros(2))


def test_bad_inputs_name_the_field():
    with pytest.raises(ModelError, match="valid choices: pcc, px, pdxp"):
        CoMModel("lipm", 3.0)
    with pytest.raises(ModelError, match="gamma"):
        CoMModel("pdxp", 3.0)
    with pytest.raises(ModelError, match="omega"):
        CoMModel("pcc", -1.0)


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_jury_agrees_with_pole_moduli(name):
    """Jury's conditions (3.46-3.48) hold exactly when both poles are inside the unit circle."""
    n_stable = 0
    for _ in range(3000):
        model = random_model(name, RNG)
        tau = RNG.uniform(1e-3, 0.3)
        a, b = model.discretise(tau)
        k_row = RNG.uniform(-2, 60, size=model.n_states) * RNG.choice([0.05, 1.0, 10.0])
        a_k = closed_loop(a, b, k_row)
        moduli = np.abs(np.linalg.eigvals(a_k))
        if abs(moduli.max() - 1.0) < 1e-9:
            continue
        stable = not jury_violations(a_k)
        assert stable == (moduli.max() < 1.0)
        n_stable += stable
    assert n_stable > 100


def test_pcc_triangle_matches_caption_of_fig_3_2():
    for _ in range(100):
        omega, tau = RNG.uniform(2.5, 4.5), RNG.uniform(1e-3, 0.3)
        got = stable_region(CoMModel("pcc", omega), tau).vertices
        want = pcc_caption_vertices(omega, tau)
        for vertex in want:
            assert np.min(np.linalg.norm(got - vertex, axis=1)) < 1e-9 * np.linalg.norm(vertex)


def test_pdxp_triangle_matches_caption_of_fig_3_3():
    for _ in range(100):
        model = random_model("pdxp", RNG)
        tau = RNG.uniform(1e-3, 0.3)
        verts = stable_region(model, tau).vertices
        ranges = pdxp_caption_ranges(model.omega, float(model.gamma), tau)
        np.testing.assert_allclose(sorted(verts[:, 0])[::2], ranges["inv_k"], rtol=1e-9)
        lam = sorted(verts[:, 1])
        # the caption gives two of the three lam values; the third (lam_v) has no short form
        for want in ranges["lam"]:
            assert min(abs(v - want) for v in lam) < 1e-9 * max(1.0, abs(want))


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_region_sampling_is_stable_and_edges_are_marginal(name):
    for _ in range(300):
        model = random_model(name, RNG)
        tau = RNG.uniform(1e-3, 0.3)
        region = stable_region(model, tau)
        assert region.contains(sample_stable_gains(region, RNG))
    if name == "px":
        lo, hi = region.vertices
        a, b = model.discretise(tau)
        for k in (lo, hi):
            q = closed_loop(a, b, Gains(k).row("px"))[0, 0]
            assert abs(abs(q) - 1.0) < 1e-9
        return
    # every triangle vertex puts a pole on the unit circle
    a, b = model.discretise(tau)
    for inv_k, lam in region.vertices:
        a_k = closed_loop(a, b, Gains(1.0 / inv_k, lam).row(name))
        assert abs(np.abs(np.linalg.eigvals(a_k)).max() - 1.0) < 1e-7
