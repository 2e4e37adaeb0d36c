"""Analytic mRPI ratios and bounds (thesis 4.21-4.55, 4.8-4.14) against a brute-force sum with a
rigorous tail (``mrpi_reference``)."""

from collections import Counter

import numpy as np
import pytest
from mrpi_reference import ROWS, brute_jordan, brute_ratio, gain_for, sample_loop

from controller import mrpi
from controller.models import CoMModel, Gains, closed_loop, input_key

RNG = np.random.default_rng(4242)


def kind_of(a_k, b, l):
    p = mrpi.pattern(a_k, b, l)
    q = np.asarray(p.poles)
    if p.kind == "complex":
        return "complex", p
    if len(q) == 2 and q[0] == q[1]:
        return "repeated", p
    if np.all(q > 0) or np.all(q < 0):
        return ("positive" if np.all(q > 0) else "negative"), p
    return "opposite", p



@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_random_stable_gains_against_brute_force(name):
    """1000 random stable loops per system (+200 with poles near 1): rel. error <= 1e-9."""
    counts = Counter()
    for j in range(1200):
        model, _, b, k, a_k = sample_loop(name, RNG, corner=j >= 1000)
        rows = dict(ROWS[name](model.omega))
        rows["K"] = list(k)
        for l in rows.values():
            l = np.asarray(l, float)
            r, err = mrpi.ratio_with_error(a_k, b, l)
            rb, tail = brute_ratio(a_k, b, l)
            assert abs(r - rb) <= 1e-9 * rb + 1e-300, (a_k, b, l, r, rb)
            if name != "px":
                kind, p = kind_of(a_k, b, l)
                counts[kind] += 1
                counts.update(f"case{c}" for c in p.cases)
                if kind == "complex":
                    assert r >= rb - 2 * tail - 1e-13 * rb  # (4.54) is an upper bound
                    assert r - rb <= err + 2 * tail
    if name != "px":
        print(name, dict(counts))
        for key in ("positive", "opposite", "complex", "case2", "case3", "case4"):
            assert counts[key] > 0, (key, counts)


def _loop_with_poles(q1, q2, rng):
    m = rng.normal(size=(2, 2)) + 2 * np.eye(2)
    return m @ np.diag([q1, q2]) @ np.linalg.inv(m), m


@pytest.mark.parametrize("q1,q2", [(0.3, 0.9), (-0.3, 0.9), (0.5, -0.95), (0.0, 0.8)])
def test_case1_and_alpha_m_zero(q1, q2):
    """alpha_M = 0 (case 1, 4.26-4.27) and alpha_m = 0 (edge of case 2) by choosing L."""
    a_k, m = _loop_with_poles(q1, q2, RNG)
    b = RNG.normal(size=2)
    beta = np.linalg.solve(m, b)
    for kill, keep in ((1, 0), (0, 1)):  # L orthogonal to eigenvector `kill`
        v = m[:, kill]
        l = np.array([-v[1], v[0]])
        alpha_keep = (l @ m[:, keep]) * beta[keep]
        r = mrpi.ratio(a_k, b, l)
        expected = abs(alpha_keep) / (1 - abs([q1, q2][keep]))
        assert abs(r - expected) <= 1e-9 * expected
        assert abs(r - brute_ratio(a_k, b, l)[0]) <= 1e-9 * expected
        cases = mrpi.pattern(a_k, b, l).cases
        if abs([q1, q2][kill]) > abs([q1, q2][keep]):
            assert 1 in cases
        else:
            assert 2 in cases


def test_equal_modulus_opposite_poles_rename():
    """q1 = -q2: renamed so |alpha_m| <= |alpha_M| (4.4.1), case 2 (n = 0), exact value."""
    for _ in range(50):
        q = RNG.uniform(0.1, 0.95)
        a_k = np.array([[0.0, 1.0], [q * q, 0.0]])  # trace exactly 0: poles +-q
        b, l = RNG.normal(size=2), RNG.normal(size=2)
        p = mrpi.pattern(a_k, b, l)
        assert abs(p.alphas[0]) <= abs(p.alphas[1])
        assert 2 in p.cases and p.n == 0
        rb = brute_ratio(a_k, b, l)[0]
        assert abs(mrpi.ratio(a_k, b, l) - rb) <= 1e-9 * rb


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_switch_exactly_at_integer(sign):
    """nu = 3 exactly (4.31): |alpha_M / alpha_m| = |q_m / q_M|^3 with dyadic numbers."""
    a_k = np.diag([0.5, 0.8])
    b = np.ones(2)
    l = np.array([1.0, sign * 125.0 / 512.0])  # alpha_m = 1, alpha_M = +-(5/8)^3
    p = mrpi.pattern(a_k, b, l)
    assert 3 in p.cases and p.n in (3, 4)
    s = np.array([l @ np.linalg.matrix_power(a_k, i) @ b for i in range(4000)])
    assert abs(mrpi.ratio(a_k, b, l) - np.abs(s).sum()) <= 1e-12 * np.abs(s).sum()
    assert sign > 0 or abs(s[3]) < 1e-15  # the tie term vanishes: either n is exact


JORDAN = [np.array([[q, 1.0], [0.0, q]]) for q in (0.9, -0.9, 0.3, -0.5)]
JORDAN += [np.array([[0.0, 1.0], [0.0, 0.0]]), 0.7 * np.eye(2), -0.6 * np.eye(2)]


@pytest.mark.parametrize("a_k", JORDAN, ids=lambda a: f"{a[0, 0]}_{a[0, 1]}")
def test_repeated_and_defective_poles(a_k):
    """Non-diagonalisable A_K (double pole, deadbeat): exact fallback of the module docstring."""
    for _ in range(40):
        b, l = RNG.normal(size=2), RNG.normal(size=2)
        rb = brute_jordan(a_k, b, l)
        assert abs(mrpi.ratio(a_k, b, l) - rb) <= 1e-12 * rb


@pytest.mark.parametrize("d", [1e-3, 1e-6, 1e-9, 1e-12])
@pytest.mark.parametrize("q", [0.9, -0.9, 0.4])
def test_nearly_repeated_poles(d, q):
    """Poles q +- d (ill-conditioned alpha) and q +- j d (tiny theta) stay exact."""
    b, l = np.array([0.2, 1.0]), np.array([1.0, -0.3])
    for a_k in (np.array([[q + d, 1.0], [0.0, q - d]]), np.array([[q, 1.0], [-d * d, q]])):
        rb = brute_jordan(a_k, b, l)
        assert abs(mrpi.ratio(a_k, b, l) - rb) <= 1e-9 * rb


def test_deadbeat_gain_of_pcc():
    """K placing both poles at 0 (nilpotent A_K): r = |L B| + |L A_K B|."""
    model = CoMModel("pcc", 3.3)
    a, b = model.discretise(0.05)
    k = gain_for(a, b, 0.0, 0.0)
    a_k = closed_loop(a, b, k)
    assert np.allclose(a_k @ a_k, 0, atol=1e-9)
    for l in (np.array([1.0, 0.0]), np.array([0.0, 1.0]), k):
        r = mrpi.ratio(a_k, b, l)
        assert abs(r - brute_jordan(a_k, b, l, 50)) <= 1e-9 * r


def test_alphas_equal_eq_4_24():
    """alpha from (s_0, s_1) equals L M_c M^-1_r B of (4.24) (real poles)."""
    for _ in range(200):
        _, _, b, _, a_k = sample_loop("pcc", RNG)
        l = RNG.normal(size=2)
        p = mrpi.pattern(a_k, b, l)
        q, m = np.linalg.eig(a_k)
        alpha = (l @ m) * np.linalg.solve(m, b)
        if p.kind == "complex":
            got = sorted(p.alphas, key=lambda z: z.imag)
            ref = sorted(alpha, key=lambda z: z.imag)
            np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-12 * np.abs(alpha).max())
        elif p.kind == "switch" and len(set(np.round(q.real, 14))) == 2:
            order = np.argsort(np.abs(q.real))
            ref = alpha.real[order]
            if np.isclose(abs(q[0]), abs(q[1])):
                continue
            np.testing.assert_allclose(p.alphas, ref, rtol=1e-6, atol=1e-12 * np.abs(ref).max())


def test_scalar_system():
    a_k, b = np.array([[0.6]]), np.array([-0.4])
    assert mrpi.ratio(a_k, b, np.array([2.0])) == pytest.approx(0.8 / 0.4, rel=1e-15)
    assert mrpi.ratio(np.array([[-0.6]]), b, np.array([2.0])) == pytest.approx(2.0)


# ------------------------------------------------------------------------------ bounds dict


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_bounds_dict(name):
    for _ in range(30):
        model, _, b, k, a_k = sample_loop(name, RNG)
        u = RNG.uniform(1e-3, 0.05)
        tb = mrpi.tube_bounds(name, a_k, b, k, u, omega=model.omega)
        assert set(tb.bounds) == set(mrpi.ROWS[name])
        pc_bound = u * (1 + mrpi.ratio(a_k, b, k))
        assert tb.bounds[input_key(name)] == pytest.approx(pc_bound, rel=1e-14)
        for key, l in ROWS[name](model.omega).items():
            assert tb.bounds[key] == pytest.approx(u * mrpi.ratio(a_k, b, np.array(l)), rel=1e-12)
        vb = mrpi.variable_bounds(name, a_k, b, k, u, omega=model.omega)
        r = mrpi.ratios(name, a_k, b, k, omega=model.omega)
        for key in vb:
            assert vb[key] == pytest.approx(r[key] * u, rel=1e-12)
            assert tb.errors[key] <= 1e-9 * tb.ratios[key] + 1e-300


def test_bounds_need_omega_for_pcc_dcm():
    model = CoMModel("pcc", 3.0)
    a, b = model.discretise(0.01)
    k = Gains(2.0, 0.3).row("pcc")
    with pytest.raises(ValueError, match="omega"):
        mrpi.variable_bounds("pcc", closed_loop(a, b, k), b, k, 0.01)
    with pytest.raises(ValueError, match="u_peak"):
        mrpi.variable_bounds("pcc", closed_loop(a, b, k), b, k, -1.0, omega=3.0)
