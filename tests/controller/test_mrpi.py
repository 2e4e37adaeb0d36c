"""Analytic mRPI bounds (thesis 4.21-4.68) against a brute-force sum with a rigorous tail."""

from collections import Counter
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller import mrpi
from controller.models import CoMModel, Gains, closed_loop, jury_violations

RNG = np.random.default_rng(4242)
Q_CAP = 0.9995  # brute force needs ~ 30 / (1 - q) steps; looser loops are resampled


# ----------------------------------------------------------------------------- sampling


def _gain_for(a, b, tr, det):
    """K with tr(A + B K) = tr, det(A + B K) = det: both are affine in K (matrix det lemma)."""
    m = np.vstack((b, np.linalg.det(a) * np.linalg.solve(a, b)))
    return np.linalg.solve(m, np.array([tr - np.trace(a), det - np.linalg.det(a)]))


def _triangle(rng, corner=False):
    """Uniform point of the Jury triangle (tr, det) (3.46-3.48); ``corner``: near (2, 1)."""
    u, v = rng.uniform(size=2)
    if u + v > 1:
        u, v = 1 - u, 1 - v
    p0, p1, p2 = np.array([2.0, 1.0]), np.array([-2.0, 1.0]), np.array([0.0, -1.0])
    if corner:
        p1, p2 = p0 + 0.02 * (p1 - p0), p0 + 0.02 * (p2 - p0)
    return p0 + u * (p1 - p0) + v * (p2 - p0)


def sample_loop(name, rng, corner=False):
    """(model, A, B, K, A_K) with K uniform in the stable set (affine image of the triangle)."""
    while True:
        gamma = rng.uniform(5.0, 100.0) if name == "pdxp" else None
        model = CoMModel(name, rng.uniform(2.5, 4.5), gamma)
        a, b = model.discretise(rng.uniform(1e-3, 0.3))
        if name == "px":
            lo, hi = sorted(((-1 - a[0, 0]) / b[0], (1 - a[0, 0]) / b[0]))
            k = np.array([rng.uniform(lo, hi)])
        else:
            k = _gain_for(a, b, *_triangle(rng, corner))
        a_k = closed_loop(a, b, Gains(k[0], k[-1] / k[0] if len(k) > 1 else 0.0).row(name))
        if jury_violations(a_k) or np.max(np.abs(np.linalg.eigvals(a_k))) > Q_CAP:
            continue
        return model, a, b, k, a_k


# --------------------------------------------------------------------------- brute force


def brute_ratio(a_k, b, l, rtol=1e-12):
    """sum_i |L A^i B| with the tail bound (|a1||q1|^N + |a2||q2|^N) / (1 - max|q|) < rtol sum.

    Requires a diagonalisable A_K (alpha from the eigen-decomposition, 4.22-4.24).
    """
    q, m = np.linalg.eig(a_k)
    alpha = (l @ m) * np.linalg.solve(m, b)
    qmax = np.max(np.abs(q))
    acc, x, i = 0.0, np.asarray(b, float), 0
    while True:
        for _ in range(256):
            acc += abs(l @ x)
            x = a_k @ x
            i += 1
        tail = np.sum(np.abs(alpha) * np.abs(q) ** i) / (1 - qmax)
        if tail <= rtol * acc or (acc == 0 and tail == 0):
            return acc, tail


def brute_jordan(a_k, b, l, n_terms=20000):
    """Plain long sum for a test matrix whose spectral radius <= 0.9 (tail < 1e-300)."""
    acc, x = 0.0, np.asarray(b, float)
    for _ in range(n_terms):
        acc += abs(l @ x)
        x = a_k @ x
    return acc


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


ROWS = {"pcc": lambda om: {"c": [1, 0], "cdot": [0, 1], "xi": [1, 1 / om]},
        "pdxp": lambda om: {"xi": [1, 0], "pc": [0, 1]}, "px": lambda om: {"xi": [1]}}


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
    k = _gain_for(a, b, 0.0, 0.0)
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
        pc_key = "pc_des" if name == "pdxp" else "pc"
        assert tb.bounds[pc_key] == pytest.approx(u * (1 + mrpi.ratio(a_k, b, k)), rel=1e-14)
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


# -------------------------------------------------------------------- worst-case sequences


def _wcs_length(a_k):
    q = np.max(np.abs(np.linalg.eigvals(a_k)))
    return int(min(200_000, np.ceil(np.log(1e-9) / np.log(max(q, 1e-3))) + 50))


def _simulate(a_k, b, u_seq):
    x = np.zeros(a_k.shape[0])
    for u in u_seq:
        x = a_k @ x + b * u
    return x


@pytest.mark.parametrize("name", ["pcc", "px", "pdxp"])
def test_worst_case_sequence_is_tight(name):
    """Driving x~+ = A_K x~ + B u with the WCS reaches L x~ >= (1 - 1e-6) r_l u_peak."""
    for _ in range(25):
        model, _, b, k, a_k = sample_loop(name, RNG)
        u, n = 0.02, _wcs_length(a_k)
        for l in [*ROWS[name](model.omega).values(), k]:
            l = np.asarray(l, float)
            seq = mrpi.worst_case_sequence(a_k, b, l, u, n)
            assert np.all(np.abs(seq) == u)
            reached = l @ _simulate(a_k, b, seq)
            bound = mrpi.ratio(a_k, b, l) * u
            assert (1 - 1e-6) * bound <= reached <= bound * (1 + 1e-9)
        seq = mrpi.worst_case_sequence(a_k, b, k, u, n, current=True)
        u_tilde = k @ _simulate(a_k, b, seq[:-1]) + seq[-1]
        assert u_tilde >= (1 - 1e-6) * (1 + mrpi.ratio(a_k, b, k)) * u


def test_wcs_signs_match_4_19():
    """The analytic sign patterns (4.38, 4.41, 4.60) equal sign(L A^i B) wherever it is clear."""
    for _ in range(200):
        _, _, b, _, a_k = sample_loop("pdxp" if RNG.uniform() < 0.5 else "pcc", RNG)
        l = RNG.normal(size=2)
        sg = mrpi.pattern(a_k, b, l).signs(300)
        s = np.array([l @ np.linalg.matrix_power(a_k, i) @ b for i in range(300)])
        clear = np.abs(s) > 1e-9 * np.abs(s).max()
        assert np.all(sg[clear] == np.sign(s[clear]))


# ---------------------------------------------------------------------------------- vertices


def _check_vertices(a_k, b, u, dirs=720):
    v = mrpi.vertices(a_k, b, u)
    ang = np.linspace(0, 2 * np.pi, dirs, endpoint=False)
    d = np.column_stack((np.cos(ang), np.sin(ang)))
    h = np.array([mrpi.ratio(a_k, b, di) for di in d]) * u
    hv = mrpi.support(v, d)
    assert np.all(hv <= h * (1 + 1e-9) + 1e-15)  # every vertex lies in Z
    assert np.all(hv >= h * (1 - 1e-9))  # enough vertices: the support matches r_l
    if len(v) > 2:  # strictly convex CCW polygon: every vertex is extreme
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        assert np.all(cross > 0)
        # each (sampled) vertex is where its own normal cone's bisector attains h_Z
        n_in, n_out = np.roll(e, 1, axis=0), e
        nrm = np.column_stack((n_in[:, 1], -n_in[:, 0])) / np.linalg.norm(n_in, axis=1)[:, None]
        nrm += np.column_stack((n_out[:, 1], -n_out[:, 0])) / np.linalg.norm(n_out, axis=1)[:, None]
        for i in RNG.choice(len(v), size=min(len(v), 40), replace=False):
            hz = mrpi.ratio(a_k, b, nrm[i]) * u
            assert nrm[i] @ v[i] >= hz * (1 - 1e-9)
    return v


@pytest.mark.parametrize("a_k", [
    np.array([[0.9, 0.2], [0.05, 0.6]]),  # both positive
    np.array([[0.2, 0.7], [0.6, -0.1]]),  # opposite signs
    np.array([[0.0, 1.0], [0.49, 0.0]]),  # equal modulus, opposite
    np.array([[0.8, 0.5], [-0.5, 0.8]]) * 0.9,  # complex
    np.array([[-0.7, 0.9], [-0.9, -0.7]]) * 0.75,  # complex, theta > pi/2
    np.array([[0.9, 1.0], [0.0, 0.9]]),  # defective double pole
    np.array([[0.0, 1.0], [0.0, 0.0]]),  # deadbeat
    np.array([[0.0, 1.0], [0.0, 0.7]]),  # zero pole
])
def test_vertices_of_z(a_k):
    b = np.array([0.3, -1.0])
    _check_vertices(a_k, b, 0.05)


def test_vertices_scalar_and_segment():
    v = mrpi.vertices(np.array([[0.5]]), np.array([2.0]), 0.1)
    np.testing.assert_allclose(v, [[-0.4], [0.4]])
    v = mrpi.vertices(0.5 * np.eye(2), np.array([1.0, 2.0]), 0.1)
    np.testing.assert_allclose(np.sort(v[:, 0]), [-0.2, 0.2])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1), st.sampled_from(["pcc", "pdxp"]))
def test_vertices_random_loops(seed, name):
    rng = np.random.default_rng(seed)
    _, _, b, _, a_k = sample_loop(name, rng)
    if np.max(np.abs(np.linalg.eigvals(a_k))) > 0.995:
        return  # keep the vertex count (~ 30 / (1 - q) per chain) small in this test
    _check_vertices(a_k, b, 0.01, dirs=180)


# ------------------------------------------------------------- near-deadbeat (fast) loops


def exact_ratio(a_k, b, l, rtol=1e-13):
    """Reference r_l: exact rational sum of the first N terms plus a rigorous tail bound.

    The float inputs are taken as exact (Fraction), so A_K^i B carries no rounding at all
    (the float product loses ~5 digits per step near deadbeat). Tail: with P = A_K^m
    (m = 2, 4, 8, ... until ||P||_inf <= 1/2), |s_(N + j m + r)| <= ||L||_1 ||P||^j
    ||A_K^(N+r) B||_inf, so sum_{i>=N} |s_i| <= ||L||_1 sum_{r<m} ||v_(N+r)||_inf / (1 - ||P||).
    Returns (head, tail bound), tail <= rtol * head.
    """
    a = [[Fraction(x) for x in row] for row in np.asarray(a_k, float).tolist()]
    v = [Fraction(x) for x in np.asarray(b, float).tolist()]
    lf = [Fraction(x) for x in np.asarray(l, float).tolist()]

    def mul(m, p):
        return [[sum(m[i][k] * p[k][j] for k in range(2)) for j in range(2)] for i in range(2)]

    def norm(m):
        return max(abs(m[0][0]) + abs(m[0][1]), abs(m[1][0]) + abs(m[1][1]))

    p, m = mul(a, a), 2
    while norm(p) > Fraction(1, 2):
        assert m < 64, "reference needs a small spectral radius"
        p, m = mul(p, p), 2 * m
    l1 = abs(lf[0]) + abs(lf[1])
    vs = [v]
    for _ in range(m):
        v = [a[0][0] * v[0] + a[0][1] * v[1], a[1][0] * v[0] + a[1][1] * v[1]]
        vs.append(v)
    head = Fraction(0)
    while True:
        tail = l1 * sum(max(abs(x) for x in w) for w in vs[:m]) / (1 - norm(p))
        if tail <= Fraction(rtol) * head or (head == 0 and tail == 0):
            return float(head), float(tail)
        head += abs(lf[0] * vs[0][0] + lf[1] * vs[0][1])
        w = vs[-1]
        vs = [*vs[1:], [a[0][0] * w[0] + a[0][1] * w[1], a[1][0] * w[0] + a[1][1] * w[1]]]


REPORTED_DEADBEAT = (  # optimal-gain search, Pd->XP, gamma = 300, tau = 0.25
    np.array([[0.019679198557383426, -0.0002170860222363187],
              [1.783944014445106, -0.019679198521902336]]),
    np.array([-1.282981850054682, 1.0]),
    np.array([1.783944014445106, -0.019679198521902336]),
)


def test_reported_near_deadbeat_loop():
    """Poles +-3.9e-5, ||A_K|| / |q| ~ 5e4, (4.31) gives n = 37: used to raise ArithmeticError."""
    a_k, b, l = REPORTED_DEADBEAT
    r, err = mrpi.ratio_with_error(a_k, b, l)
    ref, tail = exact_ratio(a_k, b, l)
    assert abs(r - ref) <= 1e-9 * ref
    assert abs(r - ref) <= err + tail + 1e-15 * ref and err <= 1e-14 * r
    p = mrpi.pattern(a_k, b, l)  # the sign verification settles too (negligible terms skipped)
    assert p.kind == "switch"
    s = [float(np.asarray(l) @ np.linalg.matrix_power(a_k, i) @ b) for i in range(3)]
    assert np.all(p.signs(3) == np.sign(s))
    seq = mrpi.worst_case_sequence(a_k, b, l, 1.0, 60)
    assert l @ _simulate(a_k, b, seq) >= (1 - 1e-9) * r


def _near_deadbeat_loop(rng, kind):
    """(A_K, B, rows) with both poles of modulus in [1e-8, 1e-2]."""
    mod = 10.0 ** rng.uniform(-8, -2, size=2)
    if kind == "complex":
        th = rng.uniform(1e-3, np.pi - 1e-3)
        tr, det = 2 * mod[0] * np.cos(th), mod[0] ** 2
    else:
        sg = {"same": rng.choice([-1, 1]) * np.ones(2), "opposite": np.array([1.0, -1.0]),
              "mirror": np.array([1.0, -1.0])}[kind]
        if kind == "mirror":  # q, -q (1 + eps): the switch index (4.31) is large
            mod[1] = mod[0] * (1 + 10.0 ** rng.uniform(-10, -3))
        q = sg * mod
        tr, det = q.sum(), q.prod()
    how = rng.integers(3)
    if how == 0:  # a real system: pdxp or pcc gain placing the poles (near-nilpotent A_K)
        name = rng.choice(["pcc", "pdxp"])
        gamma = rng.uniform(5, 1000) if name == "pdxp" else None
        model = CoMModel(name, rng.uniform(2.5, 4.5), gamma)
        a, b = model.discretise(rng.uniform(1e-3, 0.3))
        k = _gain_for(a, b, tr, det)
        return a + np.outer(b, k), b, [k, np.array([1.0, 0.0]), np.array([0.0, 1.0])]
    if how == 1:  # O(1) entries with tiny trace and determinant: ||A_K|| >> |q|
        a00, a01 = rng.uniform(-2, 2), rng.choice([-1, 1]) * 10.0 ** rng.uniform(-4, 0.5)
        a11 = tr - a00
        a_k = np.array([[a00, a01], [(a00 * a11 - det) / a01, a11]])
    else:  # well-conditioned similarity of the real / complex Jordan form
        m = rng.normal(size=(2, 2)) + 2 * np.eye(2)
        h = 0.5 * tr
        off = np.sqrt(abs(h * h - det))
        j = np.array([[h, off], [-off, h]]) if kind == "complex" else np.diag(q)
        a_k = m @ j @ np.linalg.inv(m)
    b = rng.normal(size=2)
    return a_k, b, [rng.normal(size=2) for _ in range(3)]


def _switch_row(a_k, b, rng):
    """Row L with |alpha_M / alpha_m| = |q_m / q_M|^nu, nu in [2, 80] (both signs of alpha_M).

    Mirrored poles q, -q (1 + eps) then have a moderate switch index n (4.31) whose terms
    s_n ~ q^n are tiny but not zero: the situation of the reported loop. L is designed through
    (s_0, s_1) = (L B, L A_K B) = (alpha_m + alpha_M, alpha_m q_m + alpha_M q_M), since the
    eigenvectors of a near-nilpotent A_K are nearly parallel.
    """
    tr, det = np.trace(a_k), np.linalg.det(a_k)
    q = np.roots([1.0, -tr, det]).real
    q_m, q_mm = q[np.argsort(np.abs(q))]
    a_m = rng.choice([-1.0, 1.0])
    a_mm = rng.choice([-1.0, 1.0]) * abs(q_m / q_mm) ** rng.uniform(2, 80)
    s = np.array([a_m + a_mm, a_m * q_m + a_mm * q_mm])
    return np.linalg.solve(np.vstack((b, a_k @ b)), s)


@pytest.mark.parametrize("kind", ["same", "opposite", "mirror", "complex"])
def test_random_near_deadbeat_loops(kind):
    """Poles of modulus 1e-8..1e-2 (real, opposite, mirrored, complex) vs exact reference."""
    rng = np.random.default_rng({"same": 11, "opposite": 12, "mirror": 13, "complex": 14}[kind])
    strict = 0
    for _ in range(150):
        a_k, b, rows = _near_deadbeat_loop(rng, kind)
        assert mrpi.Loop.of(a_k, b).fast
        if kind == "mirror":
            rows.append(_switch_row(a_k, b, rng))
        for l in rows:
            r, err = mrpi.ratio_with_error(a_k, b, l)
            ref, tail = exact_ratio(a_k, b, l)
            assert abs(r - ref) <= err + tail + 1e-15 * ref, (a_k, b, l, r, ref)  # honest error
            # s_0 = L B and s_1 = L A_K B are float dot products: when they cancel far below
            # |L| |B| (kappa large, e.g. alpha_M ~ -alpha_m) no float sum reaches 1e-9 of r.
            kappa = np.abs(l) @ (np.abs(b) + np.abs(a_k) @ np.abs(b)) / ref
            if kappa <= 1e6:
                strict += 1
                assert abs(r - ref) <= 1e-9 * ref, (a_k, b, l, r, ref)
            mrpi.pattern(a_k, b, l)  # must not raise either
        for name in ("pcc", "pdxp"):
            tb = mrpi.tube_bounds(name, a_k, b, rows[0], 1.0, omega=3.0)
            assert tb.ratios[_input(name)] == pytest.approx(1 + mrpi.ratio(a_k, b, rows[0]),
                                                            rel=1e-14)
    assert strict >= 400


def _input(name):
    return "pc_des" if name == "pdxp" else "pc"


@pytest.mark.parametrize("rho", [0.05, 0.099, 0.101, 0.2, 0.5])
def test_near_nilpotent_around_direct_threshold(rho):
    """||A_K|| >> |q| just below and above RHO_DIRECT: direct sum and closed forms agree."""
    rng = np.random.default_rng(int(rho * 1000))
    for _ in range(60):
        q = rho * np.array([1.0, -(1 - 10.0 ** rng.uniform(-12, -2))])
        if rng.uniform() < 0.5:
            q[1] = -q[1] * rng.uniform(0.1, 1.0)
        a00, a01 = rng.uniform(-3, 3), rng.choice([-1, 1]) * 10.0 ** rng.uniform(-3, 0.5)
        a11 = q.sum() - a00
        a_k = np.array([[a00, a01], [(a00 * a11 - q.prod()) / a01, a11]])
        b, l = rng.normal(size=2), rng.normal(size=2)
        ref, _ = exact_ratio(a_k, b, l)
        assert abs(mrpi.ratio(a_k, b, l) - ref) <= 1e-9 * ref
        mrpi.pattern(a_k, b, l)


# ------------------------------------------------------------ residual orthogonal to B


@pytest.mark.parametrize("name", ["pcc", "pdxp"])
def test_orthogonal_bounds_against_brute_force(name):
    """sum_i |L A_K^i d| s_max on random stable loops (200 per system): rel. error <= 1e-9
    against the eigen-decomposition brute force with its rigorous tail; the direction d is
    orthogonal to B and the largest component of s_max d equals w_peak."""
    rng = np.random.default_rng(77)
    for _ in range(200):
        model, _, b, k, a_k = sample_loop(name, rng)
        w_peak = rng.uniform(1e-4, 1e-2)
        got = mrpi.orthogonal_bounds(name, a_k, b, k, w_peak, model.omega)
        d = mrpi.orthogonal_direction(b)
        s_max = mrpi.orthogonal_peak(b, w_peak)
        assert abs(d @ b) <= 1e-12 * np.linalg.norm(b)
        assert np.abs(s_max * d).max() == pytest.approx(w_peak, rel=1e-12)
        rows = dict(ROWS[name](model.omega))
        rows[{"pcc": "pc", "pdxp": "pc_des"}[name]] = list(k)
        for key, l in rows.items():
            ref, tail = brute_ratio(a_k, d, np.asarray(l, float))
            assert got[key] == pytest.approx(ref * s_max, rel=1e-9, abs=tail * s_max + 1e-18)


def test_orthogonal_residual_is_covered_by_the_bounds():
    """Exact linear loop x~+ = A_K x~ + w, w orthogonal to B at its declared peak, signed for
    the worst case of each row: the certificate reports no violation and the row reaches its
    w-part bound (>= 0.999), while the mRPI bound of B u^ alone would be exceeded."""
    from controller.certificate import check_axis, make_certificate
    from controller.uncertainty import SourceBounds

    model, tau, gains = CoMModel("pcc", 3.35), 0.01, Gains(2.0, 0.3)
    w_peak = 2e-4
    cert = make_certificate(model, tau, gains, SourceBounds(a_peak=1e-4), w_peak)
    bare = make_certificate(model, tau, gains, SourceBounds(a_peak=1e-4), 0.0)
    a, b = model.discretise(tau)
    k = gains.row("pcc")
    a_k = closed_loop(a, b, k)
    d, s_max = mrpi.orthogonal_direction(b), mrpi.orthogonal_peak(b, w_peak)
    n = 4000
    for key, row in {"c": np.array([1.0, 0.0]), "xi": np.array([1.0, 1 / model.omega])}.items():
        # worst case at the last tick: w_j = s_max d sign(L A_K^(n-1-j) d)
        signs, x = [], d.copy()
        for _ in range(n):
            signs.append(np.sign(row @ x))
            x = a_k @ x
        err = np.zeros((n + 1, 2))
        for j in range(n):
            err[j + 1] = a_k @ err[j] + s_max * signs[n - 1 - j] * d
        u = err[:-1] @ k
        chk = check_axis(cert, err, np.zeros_like(err), u, np.zeros(n))
        assert chk.assumption_violations == 0 and sum(chk.violations.values()) == 0
        w_part = cert.bounds[key] - bare.bounds[key]
        assert abs(err[-1] @ row) >= 0.999 * w_part
        assert abs(err[-1] @ row) > bare.bounds[key]
