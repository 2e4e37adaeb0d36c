"""Independent references for the mRPI tests: sampled stable loops, brute-force sums with a
rigorous tail, an exact rational sum, and a plain simulation (none uses controller.mrpi)."""

from fractions import Fraction

import numpy as np

from controller.models import CoMModel, Gains, closed_loop, jury_violations

Q_CAP = 0.9995  # brute force needs ~ 30 / (1 - q) steps; looser loops are resampled

# ----------------------------------------------------------------------------- sampling


def gain_for(a, b, tr, det):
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


def sample_loop(name, rng, corner=False, q_cap=Q_CAP):
    """(model, A, B, K, A_K) with K uniform in the stable set (affine image of the triangle),
    resampled until the spectral radius is at most ``q_cap``."""
    while True:
        gamma = rng.uniform(5.0, 100.0) if name == "pdxp" else None
        model = CoMModel(name, rng.uniform(2.5, 4.5), gamma)
        a, b = model.discretise(rng.uniform(1e-3, 0.3))
        if name == "px":
            lo, hi = sorted(((-1 - a[0, 0]) / b[0], (1 - a[0, 0]) / b[0]))
            k = np.array([rng.uniform(lo, hi)])
        else:
            k = gain_for(a, b, *_triangle(rng, corner))
        a_k = closed_loop(a, b, Gains(k[0], k[-1] / k[0] if len(k) > 1 else 0.0).row(name))
        if jury_violations(a_k) or np.max(np.abs(np.linalg.eigvals(a_k))) > q_cap:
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

ROWS = {"pcc": lambda om: {"c": [1, 0], "cdot": [0, 1], "xi": [1, 1 / om]},
        "pdxp": lambda om: {"xi": [1, 0], "pc": [0, 1]}, "px": lambda om: {"xi": [1]}}


def simulate(a_k, b, u_seq):
    x = np.zeros(a_k.shape[0])
    for u in u_seq:
        x = a_k @ x + b * u
    return x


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
