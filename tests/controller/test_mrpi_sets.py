"""Worst-case sequences, vertices of Z, near-deadbeat loops and the residual orthogonal to B
(thesis 4.18-4.67) against independent references (``mrpi_reference``)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mrpi_reference import ROWS, brute_ratio, exact_ratio, gain_for, sample_loop, simulate

from controller import mrpi
from controller.models import CoMModel, Gains, closed_loop, input_key

RNG = np.random.default_rng(4243)


# -------------------------------------------------------------------- worst-case sequences


def _wcs_length(a_k):
    q = np.max(np.abs(np.linalg.eigvals(a_k)))
    return int(min(200_000, np.ceil(np.log(1e-9) / np.log(max(q, 1e-3))) + 50))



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
            reached = l @ simulate(a_k, b, seq)
            bound = mrpi.ratio(a_k, b, l) * u
            assert (1 - 1e-6) * bound <= reached <= bound * (1 + 1e-9)
        seq = mrpi.worst_case_sequence(a_k, b, k, u, n, current=True)
        u_tilde = k @ simulate(a_k, b, seq[:-1]) + seq[-1]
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
    """Every example checks a loop: each seed maps to a stable loop with spectral radius <= 0.995
    (resampled, so the vertex count ~ 30 / (1 - q) per chain stays small)."""
    rng = np.random.default_rng(seed)
    _, _, b, _, a_k = sample_loop(name, rng, q_cap=0.995)
    _check_vertices(a_k, b, 0.01, dirs=180)


# ------------------------------------------------------------- near-deadbeat (fast) loops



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
    assert l @ simulate(a_k, b, seq) >= (1 - 1e-9) * r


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
        k = gain_for(a, b, tr, det)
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
            assert tb.ratios[input_key(name)] == pytest.approx(1 + mrpi.ratio(a_k, b, rows[0]),
                                                            rel=1e-14)
    assert strict >= 400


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
        rows[input_key(name)] = list(k)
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
