"""Rakovic et al. (TAC 2005) outer eps-approximation of the mRPI set, and the analytic Z."""

import numpy as np
import pytest

from controller import mrpi, rakovic
from controller.models import CoMModel, Gains, closed_loop

# Paper example (eq. 15 of RKKM05): A = [[1,1],[0,1]], B = [1,1]', u = -[1.17 1.03] x,
# W = unit inf-norm ball; closed loop A - B K.
A_PAPER = np.array([[1.0, 1.0], [0.0, 1.0]]) - np.outer([1.0, 1.0], [1.17, 1.03])
_ANG = np.linspace(0, 2 * np.pi, 361)
DIRS = np.column_stack((np.cos(_ANG), np.sin(_ANG)))


def _inner_mrpi_support(a, w, d, s_big=400):
    """h_{F_s}(d) for a large s: <= h_mRPI(d) <= it + tail (sum_{i>=s} h_{A^i W}(d))."""
    return rakovic.f_s(a, w, s_big).support(d)


def test_paper_example_box():
    w = rakovic.box([1.0, 1.0])
    np.testing.assert_allclose(A_PAPER, [[-0.17, -0.03], [-1.17, -0.03]])
    for eps in (1e-1, 1e-2, 5e-5):
        res = rakovic.outer_mrpi(A_PAPER, w, eps)
        assert res.method == "w"
        assert 1 <= res.s <= 30 and 0 <= res.alpha <= eps / (eps + res.m)
        assert not res.s > 1 or rakovic.alpha_w(A_PAPER, w, res.s - 1) > eps / (
            eps + rakovic.m_s(A_PAPER, w, res.s - 1))  # smallest s
        assert rakovic.is_rpi(A_PAPER, res.poly, w)
        h_in = _inner_mrpi_support(A_PAPER, w, DIRS)
        h = res.support(DIRS)
        assert np.all(h >= h_in - 1e-12)
        assert np.all(h <= h_in + eps * np.abs(DIRS).sum(axis=1) + 1e-12)
    print("paper example eps=5e-5: s =", res.s, "alpha =", res.alpha, "M =", res.m)


def test_alpha_transpose_and_m_accumulation():
    """alpha(s) = min{a : A^s W <= a W} from vertices; M(s) from F_s's vertices (transposes)."""
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = rng.normal(size=(2, 2))
        a *= 0.9 / np.max(np.abs(np.linalg.eigvals(a)))
        w = rakovic.Polygon.of(rng.normal(size=(7, 2)) + 0.0)
        if not w.contains(np.zeros((1, 2)), tol=-1e-6)[0]:
            continue
        f, g = w.hrep()
        for s in (1, 2, 5):
            a_s = np.linalg.matrix_power(a, s)
            ref = np.max((w.verts @ a_s.T) @ f.T / g)  # gauge of A^s v in W
            assert rakovic.alpha_w(a, w, s) == pytest.approx(ref, rel=1e-12)
            fs = rakovic.f_s(a, w, s)
            assert rakovic.m_s(a, w, s) == pytest.approx(np.abs(fs.verts).max(), rel=1e-12)
            pts = sum(w.verts[rng.integers(len(w.verts))] @ np.linalg.matrix_power(a, i).T
                      for i in range(s))
            assert fs.contains(pts[None, :])[0]


def _our_loop(tau=0.05, k=2.5, lam=0.4):
    model = CoMModel("pcc", 3.3)
    a, b = model.discretise(tau)
    kr = Gains(k, lam).row("pcc")
    return closed_loop(a, b, kr), b


@pytest.mark.parametrize("params", [(0.05, 2.5, 0.4), (0.1, 1.5, 0.1), (0.2, 1.3, 0.5)])
@pytest.mark.parametrize("method", ["inflate", "fs"])
def test_segment_disturbance_against_analytic_z(params, method):
    a_k, b = _our_loop(*params)
    u = 0.02
    w = rakovic.segment(b, u)
    assert not w.full_dim
    eps = 1e-4
    res = rakovic.outer_mrpi(a_k, w, eps, method=method)
    h_z = np.array([mrpi.ratio(a_k, b, d) for d in DIRS]) * u
    h = res.support(DIRS)
    assert np.all(h >= h_z * (1 - 1e-9))  # mRPI <= F
    assert np.all(h <= h_z + eps * np.abs(DIRS).sum(axis=1) + 1e-12)  # F <= mRPI + B(eps)
    assert np.all(res.contains(mrpi.vertices(a_k, b, u)))
    if method == "inflate":
        assert rakovic.is_rpi(a_k, res.poly, w)
    print(params, method, "s =", res.s, "alpha =", res.alpha,
          "rpi:", rakovic.is_rpi(a_k, res.poly, w))


def test_minkowski_sum_support_is_additive():
    rng = np.random.default_rng(3)
    polys = [rakovic.Polygon.of(rng.normal(size=(rng.integers(2, 8), 2))) for _ in range(6)]
    s = rakovic.minkowski_sum(polys)
    ref = sum(p.support(DIRS) for p in polys)
    np.testing.assert_allclose(s.support(DIRS), ref, rtol=1e-12, atol=1e-12)
