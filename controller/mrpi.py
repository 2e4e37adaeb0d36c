"""Analytic bounds of the minimal RPI set Z of the tracking error (thesis ch. 4).

Z = sum_{i>=0} A_K^i B V (4.4), A_K = A + B K, V = [-u_peak, u_peak] (4.16), scalar input. The
bound of any linear combination L x~ is r_l u_peak with the ratio r_l = sum_i |L A_K^i B| (4.21).

Conventions: ``a_k`` has shape (n, n), ``b``, ``l`` and ``k_row`` shape (n,), n = 1 or 2. The
ratio is dimensionless relative to the input ([unit of L x~] / [unit of u]); bounds carry the
unit of the tracked variable ([m], [m/s]). Pure numpy / math; no simulator import.

Method (2x2). The sequence s_i = L A_K^i B obeys s_i = alpha_1 q_1^i + alpha_2 q_2^i (4.23) with
alpha from (4.24); we obtain alpha from s_0 = L B and s_1 = L A_K B (the same numbers as
(4.24): two equations in the two unknowns). For real poles the sign of s_i follows pattern
P1(i) = sign(alpha_m) sign(q_m)^i for i < n and P2(i) = sign(alpha_M) sign(q_M)^i for i >= n,
with n = ceil(nu) (4.31) (cases 1-4, 4.26-4.36; case 1: n = inf, cases 2 and 4: n = 0). The
unified closed form (4.34) is evaluated in the equivalent matrix form
    sum_{i>=n} rho^i s_i = rho^n L A_K^n (I - rho A_K)^{-1} B,   rho = +-1,
which is exact for every real case, including repeated and defective poles (non-diagonalisable
A_K: deadbeat, double pole), where (4.22) does not exist and s_i = q^(i-1) (s_0 q + c i),
c = s_1 - q s_0, changes sign at most once at i* = -s_0 q / c. The switch index n is verified
against the exact signs of s_{n-2..n+1} and moved if rounding put it off, so a nearly
equal pole pair (ill-conditioned alpha) stays exact.

For complex poles q e^{+-j theta} the series is (4.53), 2 alpha sum q^i |cos(i theta + phi)|.
We sum it exactly run by run (a run = consecutive i with constant sign of cos), each run in
closed form, for i < n, and add the tail 2 alpha q^n / (1 - q): the certified upper bound
(4.54) with the error (4.55) below ``TAIL_RTOL`` relative. theta > pi/2 is mapped to
pi - theta by A_K -> -A_K (|s_i| is unchanged), so every run has >= 2 terms.

Fast loops (both poles small, any kind). When the root rho^ of z^2 - |tr| z - |det| is at most
``RHO_DIRECT`` (rho^ = max |q| for real poles, <= (1 + sqrt 2) |q| for complex ones) the series
is summed directly, r = sum_{i<N} |s_i| + T, with s_i from the Cayley-Hamilton recurrence
s_{i+2} = tr s_{i+1} - det s_i and the rigorous tail T = ((1 - |tr|) t_N + t_{N+1}) /
(1 - |tr| - |det|) of the majorant t_{i+2} = |tr| t_{i+1} + |det| t_i >= |s_{i+2}| (t_N, t_{N+1}
= |s_N|, |s_{N+1}| plus their rounding bounds); N (a few terms) makes T <= ``DIRECT_RTOL`` r.
Reason: near deadbeat the closed forms are ill-posed although the series is trivial. E.g. poles
+-4e-5 with nearly equal |alpha| give a switch index n = 37 from (4.31) where s_n ~ 1e-160 and
||A_K|| / |q| ~ 5e4, so A_K^i B is pure rounding noise after a few steps (each product cancels
~5 digits): the sign check of ``_fix_switch`` then saw random signs and never settled, while
the terms it was deciding about are ~1e-160 of r. The recurrence instead contracts its own
rounding errors by rho^ per step, so the direct sum is accurate to ~1e-16 relative.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from controller.geometry import hull
from controller.models import dcm_row, input_key, jury_coefficients

TAIL_RTOL = 1e-10  # relative truncation tail of (4.54)-(4.55) for complex poles
ROUND_RTOL = 1e-13  # stated floating-point error estimate of the closed forms (not rigorous)
_NU_INF = 1e15  # a switch index beyond this is treated as n = inf (case 1)
RHO_DIRECT = 0.1  # majorant pole modulus below which the series is summed directly (few terms)
DIRECT_RTOL = 2.0**-56  # relative tail of the direct sum
_NEGLIGIBLE = 1e-15  # _fix_switch ignores terms below this times |s_0| + |s_1| (<= r)
_U = 2.0**-53  # unit roundoff
_G2 = 2.0 * _U / (1.0 - 2.0 * _U)  # gamma_2: relative error bound of a 2-term dot product


def _sgn(x: float) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


def _matvec(m, v):
    return (m[0] * v[0] + m[1] * v[1], m[2] * v[0] + m[3] * v[1])


def _matmul(m, p):
    return (m[0] * p[0] + m[1] * p[2], m[0] * p[1] + m[1] * p[3],
            m[2] * p[0] + m[3] * p[2], m[2] * p[1] + m[3] * p[3])


def _pow_apply(m, i: int, v):
    """m^i v for a 2x2 matrix m (tuple, row major) by binary exponentiation."""
    while i > 0:
        if i & 1:
            v = _matvec(m, v)
        i >>= 1
        if i:
            m = _matmul(m, m)
    return v


def _solve(m, v):
    det = m[0] * m[3] - m[1] * m[2]
    return ((m[3] * v[0] - m[1] * v[1]) / det, (m[0] * v[1] - m[2] * v[0]) / det)


@dataclass(frozen=True)
class Loop:
    """Precomputed data of a 2x2 closed loop (A_K, B), shared by every row L.

    Attributes: ``a`` (A_K row major), ``b``, ``ab`` = A_K B, ``w`` = {rho: (I - rho A_K)^{-1} B}
    for rho = +-1, trace ``tr``, determinant ``det``, discriminant ``disc`` = tr^2/4 - det.
    """

    a: tuple
    b: tuple
    ab: tuple
    w: dict
    tr: float
    det: float
    disc: float

    @staticmethod
    def of(a_k: np.ndarray, b: np.ndarray) -> Loop:
        (a00, a01), (a10, a11) = np.asarray(a_k, dtype=float).tolist()
        a = (a00, a01, a10, a11)
        bb = tuple(np.asarray(b, dtype=float).tolist())
        tr, det = a00 + a11, a00 * a11 - a01 * a10
        if not all(c > 0.0 for c in jury_coefficients(det, tr)):
            raise ValueError(f"a_k: closed loop not Schur stable (Jury 3.46-3.48): {tr=}, {det=}")
        w = {r: _solve((1.0 - r * a00, -r * a01, -r * a10, 1.0 - r * a11), bb) for r in (1, -1)}
        return Loop(a, bb, _matvec(a, bb), w, tr, det, 0.25 * tr * tr - det)

    @property
    def rho_hat(self) -> float:
        """Root of z^2 - |tr| z - |det|: |s_i| decays at least like rho_hat^i (majorant)."""
        t, d = abs(self.tr), abs(self.det)
        return 0.5 * (t + math.sqrt(t * t + 4.0 * d))

    @property
    def fast(self) -> bool:
        """Both poles small: ``_direct_sum`` applies (see the module docstring)."""
        return self.rho_hat <= RHO_DIRECT

    def s(self, l, i: int) -> float:
        """s_i = L A_K^i B (exact up to rounding)."""
        v = _pow_apply(self.a, i, self.b)
        return l[0] * v[0] + l[1] * v[1]

    def tail(self, l, rho: int, n: int) -> float:
        """sum_{i>=n} rho^i s_i = rho^n L A_K^n (I - rho A_K)^{-1} B (matrix form of 4.34)."""
        v = _pow_apply(self.a, n, self.w[rho])
        return (-1.0 if (rho < 0 and n % 2) else 1.0) * (l[0] * v[0] + l[1] * v[1])


@dataclass(slots=True)
class Pattern:
    """Sign structure of s_i = L A_K^i B for one row L.

    kind ``"switch"`` (real, repeated or scalar poles): sign(s_i) = sig1 rho1^i for i < n and
    sig2 rho2^i for i >= n (n = -1 means n = inf, case 1). kind ``"complex"``: sign(s_i) =
    flip^i sign(cos(i theta + phi)) (4.60) with s_i = flip^i 2 alpha q^i cos(i theta + phi).
    ``cases`` lists the thesis cases 1-4 that apply (real distinct poles only).
    """

    kind: str
    sig1: int = 1
    rho1: int = 1
    sig2: int = 1
    rho2: int = 1
    n: int = 0
    flip: int = 1
    q: float = 0.0
    theta: float = 0.0
    phi: float = 0.0
    two_alpha: float = 0.0
    poles: tuple = ()
    alphas: tuple = ()
    cases: frozenset = frozenset()

    def signs(self, length: int) -> np.ndarray:
        """sign(s_i) for i = 0..length-1 from the analytic pattern (4.19, 4.38, 4.41, 4.60)."""
        i = np.arange(length)
        if self.kind == "complex":
            c = np.sign(np.cos(i * self.theta + self.phi))
            return c * (self.flip ** (i % 2))
        p1 = self.sig1 * self.rho1 ** (i % 2)
        p2 = self.sig2 * self.rho2 ** (i % 2)
        if self.n < 0:
            return p1.astype(float)
        return np.where(i < self.n, p1, p2).astype(float)


def _real_pattern(lp: Loop, l, s0: float, s1: float) -> Pattern:
    """Cases 1-4 (4.26-4.36) for real distinct poles: the renaming rule and n = ceil(nu)."""
    h, sd = 0.5 * lp.tr, math.sqrt(lp.disc)
    q_big = h + sd if h >= 0 else h - sd
    q_m, q_big_m = lp.det / q_big, q_big  # |q_m| <= |q_M|
    diff = 2.0 * sd if h >= 0 else -2.0 * sd  # q_M - q_m, without cancellation
    num_m, num_mm = s1 - q_big_m * s0, s1 - q_m * s0
    a_m, a_mm = -num_m / diff, num_mm / diff  # alpha_m, alpha_M (4.24)
    equal_mod = abs(q_big_m) - abs(q_m) <= 1e-12 * abs(q_big_m)
    if equal_mod and abs(a_m) > abs(a_mm):  # rename rule |alpha_m| <= |alpha_M|
        q_m, q_big_m, a_m, a_mm, num_m, num_mm = q_big_m, q_m, a_mm, a_m, num_mm, num_m
    sig1, rho1, sig2, rho2 = _sgn(a_m), _sgn(q_m) or 1, _sgn(a_mm), _sgn(q_big_m) or 1
    cases = set()
    if abs(a_mm) <= 1e-12 * abs(a_m):
        cases.add(1)
    elif abs(a_m) <= abs(a_mm):
        cases.add(2)
    else:
        cases.add(3)
    if sig1 == sig2 and _sgn(q_m) == _sgn(q_big_m):
        cases.add(4)
    n = _switch_index(q_m, q_big_m, a_m, a_mm, num_m, num_mm, s0, diff)
    return Pattern("switch", sig1, rho1, sig2, rho2, n, poles=(q_m, q_big_m),
                   alphas=(a_m, a_mm), cases=frozenset(cases))


def _switch_index(q_m, q_mm, a_m, a_mm, num_m, num_mm, s0, diff) -> int:
    """n = ceil(nu), nu = ln|alpha_M/alpha_m| / ln|q_m/q_M| (4.31); -1 for n = inf."""
    if a_mm == 0.0:
        return -1
    if abs(a_m) <= abs(a_mm):
        return 0
    if q_m == 0.0:
        return 1
    x = diff * s0 / num_m  # ln|num_M/num_m| with num_M - num_m = (q_M - q_m) s0
    top = math.log1p(x) if abs(x) < 0.5 else math.log(abs(num_mm)) - math.log(abs(num_m))
    if q_m * q_mm > 0 and abs(diff) < 0.5 * abs(q_mm):
        bot = math.log1p(-abs(diff) / abs(q_mm))
    else:
        bot = math.log(abs(q_m)) - math.log(abs(q_mm))
    nu = top / bot if bot != 0.0 else math.inf
    return -1 if nu > _NU_INF else max(0, math.ceil(nu))


def _repeated_pattern(lp: Loop, s0: float, s1: float) -> Pattern:
    """Double pole q (disc = 0), possibly defective: s_i = q^(i-1) (s0 q + c i), c = s1 - q s0."""
    q = 0.5 * lp.tr
    c = s1 - q * s0
    if q == 0.0:  # nilpotent (deadbeat): s_0 = s0, s_1 = s1, s_i = 0 for i >= 2
        return Pattern("switch", _sgn(s0), 1, _sgn(s1), 1, 1, poles=(q, q))
    rho = _sgn(q)
    if c == 0.0:
        return Pattern("switch", _sgn(s0), rho, _sgn(s0), rho, 0, poles=(q, q))
    i_star = -s0 * q / c
    n = 0 if i_star < 0 else min(int(_NU_INF), math.floor(i_star) + 1)
    return Pattern("switch", _sgn(s0), rho, rho * _sgn(c), rho, n, poles=(q, q))


def _complex_pattern(lp: Loop, s0: float, s1: float) -> Pattern:
    """q e^{+-j theta}, alpha e^{+-j phi} (4.53); A_K -> -A_K when theta > pi/2 (flip = -1)."""
    flip = -1 if lp.tr < 0 else 1
    s1e, h = flip * s1, 0.5 * abs(lp.tr)
    beta = math.sqrt(-lp.disc)  # q sin(theta)
    q = math.sqrt(lp.det)
    x, y = s1e - h * s0, beta * s0  # s_1 - conj(q_1) s_0 = x + j y, alpha_1 = that / (2 j beta)
    two_alpha = math.hypot(x, y) / beta
    phi = math.atan2(y, x) - 0.5 * math.pi
    theta = math.atan2(beta, h)
    return Pattern("complex", flip=flip, q=q, theta=theta, phi=phi, two_alpha=two_alpha,
                   poles=(complex(flip * h, beta), complex(flip * h, -beta)),
                   alphas=(0.5 * two_alpha * complex(math.cos(phi), math.sin(phi)),
                           0.5 * two_alpha * complex(math.cos(phi), -math.sin(phi))))


def _pattern2(lp: Loop, l) -> tuple[Pattern, float, float]:
    s0 = l[0] * lp.b[0] + l[1] * lp.b[1]
    s1 = l[0] * lp.ab[0] + l[1] * lp.ab[1]
    if lp.disc > 0:
        return _real_pattern(lp, l, s0, s1), s0, s1
    if lp.disc == 0:
        return _repeated_pattern(lp, s0, s1), s0, s1
    return _complex_pattern(lp, s0, s1), s0, s1


def _fix_switch(lp: Loop, l, p: Pattern) -> int:
    """Move n until the exact signs of s_{n-2..n+1} agree with the pattern (rounding guard).

    Terms whose sign is lost in cancellation (|s_j| <= 1e-12 (|l_0 v_0| + |l_1 v_1|)) or that
    are negligible (|s_j| <= 1e-15 (|s_0| + |s_1|) <= 1e-15 r) are skipped: assigning them
    either sign changes r by at most 2 |s_j|. The second test matters when A_K^j B itself is
    rounding noise (near-nilpotent A_K, ||A_K|| >> |q|: the cancellation happens inside the
    products, invisible to the first test), where the signs would otherwise never settle.
    """
    n = p.n
    if n < 0 or (p.sig1 == p.sig2 and p.rho1 == p.rho2):
        return n
    floor = _NEGLIGIBLE * (abs(lp.s(l, 0)) + abs(lp.s(l, 1)))
    for _ in range(200):
        j0 = max(0, n - 2)
        v = _pow_apply(lp.a, j0, lp.b)
        moved = False
        for j in range(j0, n + 2):
            sj = l[0] * v[0] + l[1] * v[1]
            if abs(sj) <= max(floor, 1e-12 * (abs(l[0] * v[0]) + abs(l[1] * v[1]))):
                v = _matvec(lp.a, v)  # cancellation: the sign is rounding noise, term ~ 0
                continue
            if j < n and sj * p.sig1 * p.rho1 ** (j % 2) < 0:
                n, moved = j, True
                break
            if j >= n and sj * p.sig2 * p.rho2 ** (j % 2) < 0:
                n, moved = j + 1, True
                break
            v = _matvec(lp.a, v)
        if not moved:
            return n
    raise ArithmeticError("ratio: switch index did not settle (report this closed loop)")


def _switch_sum(lp: Loop, l, p: Pattern) -> float:
    """(4.34) in matrix form: sig1 sum_{i<n} rho1^i s_i + sig2 sum_{i>=n} rho2^i s_i."""
    n = _fix_switch(lp, l, p)
    if n < 0:
        return p.sig1 * lp.tail(l, p.rho1, 0)
    if n == 0:
        return p.sig2 * lp.tail(l, p.rho2, 0)
    head = lp.tail(l, p.rho1, 0) - lp.tail(l, p.rho1, n)
    return p.sig1 * head + p.sig2 * lp.tail(l, p.rho2, n)


def _complex_terms(p: Pattern, r_low: float) -> int:
    """n of (4.54) such that the tail 2 alpha q^n / (1 - q) <= TAIL_RTOL * r_low (4.55)."""
    arg = TAIL_RTOL * r_low * (1.0 - p.q) / p.two_alpha
    if p.q == 0.0 or arg >= 1.0:
        return 1
    return max(1, math.ceil(math.log(arg) / math.log(p.q)))


def _dot(l, v) -> float:
    return l[0] * v[0] + l[1] * v[1]


def _complex_rows(lp: Loop, rows: list) -> list[tuple[float, float]]:
    """(4.54) for several rows L of one complex loop, vectorised: list of (r', error).

    Each row is summed exactly run by run (a run = consecutive i with constant sign of
    cos(i theta + phi)) for i < n, then the tail 2 alpha q^n / (1 - q) is added. With f(i) =
    sum_{k>=i} s_k = L A^i (I - A)^{-1} B = q^i / sin(theta) [(L A w / q) sin(i theta) -
    L w sin((i-1) theta)] (Cayley-Hamilton with D_i = q^(i-1) sin(i theta)/sin(theta)), a run
    [a, b) contributes sign * (f(a) - f(b)); run starts a_k = ceil((pi/2 + k pi - phi) / theta).
    n is chosen from a lower bound of r (|s_0| + |s_1|, |sum s_i|, |sum (-1)^i s_i|) so that the
    tail is below TAIL_RTOL * r (4.55).
    """
    out: list = [None] * len(rows)
    ps, js = [], []
    for j, l in enumerate(rows):
        p, s0, s1 = _pattern2(lp, l)
        if s0 == 0.0 and s1 == 0.0:
            out[j] = (0.0, 0.0)
            continue
        r_low = max(abs(s0) + abs(s1), abs(_dot(l, lp.w[1])), abs(_dot(l, lp.w[-1])))
        ps.append((p, _complex_terms(p, r_low), l))
        js.append(j)
    if not ps:
        return out
    p0 = ps[0][0]
    th, q, fl = p0.theta, p0.q, p0.flip
    w = lp.w[fl]
    aw = _matvec(lp.a, w)
    if sum(n * th for _, n, _ in ps) < 120.0 * math.pi:  # few runs: plain Python is faster
        for j, (p, n, l) in zip(js, ps, strict=True):
            r, t = _complex_one(p, n, _dot(l, w), fl * _dot(l, aw) / q)
            out[j] = (r, t + ROUND_RTOL * r)
        return out
    phi = np.array([p[0].phi for p in ps])
    nn = np.array([float(p[1]) for p in ps])
    lw = np.array([_dot(p[2], w) for p in ps])
    law = np.array([fl * _dot(p[2], aw) for p in ps]) / q
    k0 = np.floor((phi - 0.5 * math.pi) / math.pi) + 1.0
    k1 = np.floor(((nn - 1.0) * th + phi - 0.5 * math.pi) / math.pi)
    ks = k0[:, None] + np.arange(max(1, int(np.max(k1 - k0)) + 1))[None, :]
    a = np.ceil((0.5 * math.pi + ks * math.pi - phi[:, None]) / th)
    a = np.clip(a, 0.0, nn[:, None])
    idx = np.hstack((np.zeros((len(ps), 1)), a, nn[:, None]))
    f = q**idx / math.sin(th) * (law[:, None] * np.sin(idx * th)
                                 - lw[:, None] * np.sin((idx - 1.0) * th))
    sg = 1.0 - 2.0 * np.mod(k0[:, None] + np.arange(idx.shape[1] - 1)[None, :], 2.0)
    part = np.sum(sg * (f[:, :-1] - f[:, 1:]), axis=1)
    tail = np.array([p[0].two_alpha for p in ps]) * q**nn / (1.0 - q)
    for j, r, t in zip(js, (part + tail).tolist(), tail.tolist(), strict=True):
        out[j] = (r, t + ROUND_RTOL * r)
    return out


def _complex_one(p: Pattern, n: int, lw: float, law: float) -> tuple[float, float]:
    """One row of ``_complex_rows`` in plain Python (few runs)."""
    th, ph, q = p.theta, p.phi, p.q
    k0 = math.floor((ph - 0.5 * math.pi) / math.pi) + 1
    k1 = math.floor(((n - 1) * th + ph - 0.5 * math.pi) / math.pi)
    idx = [0]
    for k in range(k0, k1 + 1):
        a = math.ceil((0.5 * math.pi + k * math.pi - ph) / th)
        if 0 < a < n:
            idx.append(a)
    idx.append(n)
    sth = math.sin(th)
    f = [q**i / sth * (law * math.sin(i * th) - lw * math.sin((i - 1) * th)) for i in idx]
    part = sum((f[j] - f[j + 1]) * (1 - 2 * ((k0 + j) % 2)) for j in range(len(idx) - 1))
    tail = p.two_alpha * q**n / (1.0 - q)
    return part + tail, tail


def _direct_sum(lp: Loop, l) -> tuple[float, float]:
    """(r, error) of a fast loop (``lp.fast``): direct sum plus rigorous tail (module docstring).

    s_0 = L B, s_1 = L (A_K B), s_{i+2} = tr s_{i+1} - det s_i (Cayley-Hamilton). Running
    first-order bounds e_i >= |fl(s_i) - s_i| (dot-product rounding of s_0, s_1, error of fl(tr),
    fl(det) and of each recurrence step) obey the same contracting majorant, so they stay
    ~1e-16 relative. Returns r = sum_{i<N} |fl(s_i)| + T (an upper bound like 4.54) and error =
    T + sum_{i<N} e_i, so the true value lies in [r - error, r + error].
    """
    a00, a01, a10, a11 = lp.a
    b0, b1 = lp.b
    t, d = lp.tr, lp.det
    ta = abs(t) * (1.0 + _U) + _U * (abs(a00) + abs(a11))  # >= |tr| of the exact A_K
    dd = _G2 * (abs(a00 * a11) + abs(a01 * a10))  # >= |fl(det) - det|
    da = abs(d) + dd
    den = 1.0 - ta - da
    if not den > 0.0:
        raise ValueError(f"_direct_sum: needs |tr| + |det| < 1, got {ta=}, {da=}")
    al = (abs(l[0]), abs(l[1]))
    s_prev = l[0] * b0 + l[1] * b1
    e_prev = _G2 * (al[0] * abs(b0) + al[1] * abs(b1))
    ab = lp.ab
    s_cur = l[0] * ab[0] + l[1] * ab[1]
    e_cur = _G2 * (al[0] * abs(ab[0]) + al[1] * abs(ab[1])) + _G2 * (
        al[0] * (abs(a00 * b0) + abs(a01 * b1)) + al[1] * (abs(a10 * b0) + abs(a11 * b1)))
    head, err = 0.0, 0.0
    for _ in range(2000):  # rho_hat <= 0.1: ~17 terms reach 2^-56; the cap is never reached
        tail = ((1.0 - ta) * (abs(s_prev) + e_prev) + abs(s_cur) + e_cur) / den
        if tail <= DIRECT_RTOL * head:
            break
        head += abs(s_prev)
        err += e_prev
        ts, ds = t * s_cur, d * s_prev
        s_next = ts - ds
        e_next = (ta * e_cur + da * e_prev + _U * (abs(t) + ta) * abs(s_cur) + dd * abs(s_prev)
                  + _G2 * (abs(ts) + abs(ds)))
        s_prev, e_prev, s_cur, e_cur = s_cur, e_cur, s_next, e_next
    tail *= 1.0 + 4.0 * _U  # rounding of the tail formula itself
    return head + tail, tail + err * (1.0 + 4.0 * _U)


def _ratio_loop(lp: Loop, l) -> tuple[float, float]:
    if lp.fast:
        return _direct_sum(lp, l)
    if lp.disc < 0:
        return _complex_rows(lp, [l])[0]
    p, s0, s1 = _pattern2(lp, l)
    if s0 == 0.0 and s1 == 0.0:
        return 0.0, 0.0
    r = _switch_sum(lp, l, p)
    return r, ROUND_RTOL * r


def _as_row(l) -> tuple:
    if isinstance(l, np.ndarray):
        return tuple(l.ravel().tolist())
    return tuple(float(x) for x in l)


def ratio_with_error(a_k: np.ndarray, b: np.ndarray, l: np.ndarray) -> tuple[float, float]:
    """(r_l, max_abs_error) of the ratio (4.21) r_l = sum_{i>=0} |L A_K^i B|.

    1x1: |L B| / (1 - |q|) (4.27 with one pole), error = rounding only. 2x2 real or repeated
    poles: exact closed form (4.34) (see module docstring), error = ROUND_RTOL * r (an
    estimate of rounding, not a proof). 2x2 complex poles: the upper bound r' (4.54), so the
    true value lies in [r' - error, r'] with error = tail (4.55) + ROUND_RTOL * r'. Fast 2x2
    loops (both poles small, ``Loop.fast``): the direct sum with rigorous tail, r = head + tail,
    error = tail + rounding bound of the head (true value in [r - error, r + error]).
    """
    a_k = np.asarray(a_k, dtype=float)
    if a_k.shape == (1, 1):
        q = float(a_k[0, 0])
        if not abs(q) < 1.0:
            raise ValueError(f"a_k: closed loop not stable, |q| = {abs(q)} >= 1 (3.54)")
        r = abs(float(np.ravel(l)[0]) * float(np.ravel(b)[0])) / (1.0 - abs(q))
        return r, ROUND_RTOL * r
    return _ratio_loop(Loop.of(a_k, b), _as_row(l))


def ratio(a_k: np.ndarray, b: np.ndarray, l: np.ndarray) -> float:
    """The ratio r_l (4.21) between the bound of L x~ and u_peak; see ``ratio_with_error``."""
    return ratio_with_error(a_k, b, l)[0]


def pattern(a_k: np.ndarray, b: np.ndarray, l: np.ndarray) -> Pattern:
    """Sign structure, poles, coefficients alpha (4.24) and thesis cases of one row L."""
    a_k = np.asarray(a_k, dtype=float)
    if a_k.shape == (1, 1):
        q = float(a_k[0, 0])
        s0 = float(np.ravel(l)[0]) * float(np.ravel(b)[0])
        return Pattern("switch", _sgn(s0), _sgn(q) or 1, _sgn(s0), _sgn(q) or 1, 0,
                       poles=(q,), alphas=(s0,))
    lp, row = Loop.of(a_k, b), _as_row(l)
    p = _pattern2(lp, row)[0]
    if p.kind == "switch":
        p = replace(p, n=_fix_switch(lp, row, p))
    return p


# --------------------------------------------------------------------------- bounds (4.8-4.14)

ROWS = {"pcc": ("c", "cdot", "xi", "pc"), "px": ("xi", "pc"), "pdxp": ("xi", "pc", "pc_des")}


@dataclass(frozen=True)
class TubeBounds:
    """Per-variable tracking-error bounds of eqs. (4.9)-(4.14).

    Attributes:
        model: ``"pcc"``, ``"px"`` or ``"pdxp"``.
        u_peak: disturbance bound u^_peak of V (4.16), in the unit of the input [m].
        ratios: r per key (dimensionless for positions; [1/s] for ``cdot``).
        errors: max abs error of each ratio (see ``ratio_with_error``).
    Keys: pcc ``c``, ``cdot`` (4.9), ``xi`` = c + cdot/omega, ``pc`` (cCoP, 4.10); px ``xi``
    (4.11), ``pc`` (4.12); pdxp ``xi``, ``pc`` (state p_c, 4.13), ``pc_des`` (input, 4.14).
    ``pc`` is always the cCoP tracking-error bound.
    """

    model: str
    u_peak: float
    ratios: dict
    errors: dict

    @property
    def bounds(self) -> dict:
        """Bound of |tracking error| per key = ratio * u_peak."""
        return {k: r * self.u_peak for k, r in self.ratios.items()}


def state_rows(model: str, omega: float | None = None) -> dict:
    """Row L (tuple of n floats) of each state variable whose bound (4.9), (4.11), (4.13) is
    reported: pcc ``c``, ``cdot``, ``xi`` = c + cdot/omega; px ``xi``; pdxp ``xi``, ``pc``."""
    if model == "pcc":
        if omega is None:
            raise ValueError("omega: required for model pcc (DCM row L = [1, 1/omega]) [1/s]")
        return {"c": (1.0, 0.0), "cdot": (0.0, 1.0), "xi": dcm_row(omega)}
    if model == "pdxp":
        return {"xi": (1.0, 0.0), "pc": (0.0, 1.0)}
    if model == "px":
        return {"xi": (1.0,)}
    raise ValueError(f"model: unknown {model!r}; valid choices: pcc, px, pdxp")


def tube_bounds(model: str, a_k, b, k_row, u_peak: float, omega: float | None = None) -> TubeBounds:
    """All bounds (4.9)-(4.14) for closed loop ``a_k`` (n,n), ``b`` (n,), gain ``k_row`` (n,).

    The input tracking error u~ = K x~ + u^ (4.8) is bounded by (1 + r_K) u_peak.
    """
    if not (math.isfinite(u_peak) and u_peak >= 0):
        raise ValueError(f"u_peak: must be finite and >= 0, got {u_peak!r}")
    rows = state_rows(model, omega)
    rows[input_key(model)] = _as_row(k_row)
    if len(rows["xi"]) == 1:
        ev = {k: ratio_with_error(a_k, b, np.array(r)) for k, r in rows.items()}
    else:
        lp = Loop.of(a_k, b)
        if lp.disc < 0 and not lp.fast:
            ev = dict(zip(rows, _complex_rows(lp, list(rows.values())), strict=True))
        else:
            ev = {k: _ratio_loop(lp, r) for k, r in rows.items()}
    ratios = {k: v[0] for k, v in ev.items()}
    ratios[input_key(model)] += 1.0
    return TubeBounds(model, float(u_peak), ratios, {k: v[1] for k, v in ev.items()})


def orthogonal_direction(b: np.ndarray) -> np.ndarray:
    """Unit vector (2,) orthogonal to b (2,)."""
    d = np.array([-float(b[1]), float(b[0])])
    return d / np.linalg.norm(d)


def orthogonal_peak(b: np.ndarray, w_peak: float) -> float:
    """Largest |s| of w = s d (d = orthogonal_direction(b)) with every |w_j| <= w_peak."""
    return float(w_peak) / float(np.abs(orthogonal_direction(b)).max())


def orthogonal_ratio(a_k, b, row, w_peak: float) -> float:
    """r_L(d) s_max = sum_i |L A_K^i d| s_max [m]: the largest part of L x~ a residual
    w = s d orthogonal to B, |w_j| <= w_peak, can drive (see orthogonal_bounds); 0 for a 1-state
    loop (no direction orthogonal to B) or w_peak = 0."""
    b = np.ravel(np.asarray(b, dtype=float))
    if b.size == 1 or w_peak == 0.0:
        return 0.0
    return ratio(a_k, orthogonal_direction(b), np.asarray(row, float)) * orthogonal_peak(b, w_peak)


def orthogonal_bounds(model: str, a_k, b, k_row, w_peak: float,
                      omega: float | None = None) -> dict:
    """Bound per key (as ``tube_bounds``) of the error part driven by a residual orthogonal to B.

    The testbed checks x~+ = A_K x~ + B u^ + w with w orthogonal to B and |w_j| <= w_peak (the
    within-period variation of a realised input, which the ZOH model (3.39) does not have). For
    n = 2, w = s d with d = ``orthogonal_direction(b)`` and |s| <= ``orthogonal_peak(b,
    w_peak)``, so its part sum_i A_K^i d s_i of the error is bounded on row L by
    r_L(d) s_max, r_L(d) = sum_i |L A_K^i d|: the series (4.21) with d in place of B (same
    closed forms, ``ratio``). The input error u~ = K x~ + u^ (4.8) gets no direct w term. A
    1-state loop has no direction orthogonal to B: all zero. Total bound: tube_bounds + this.
    """
    rows = state_rows(model, omega)
    rows[input_key(model)] = _as_row(k_row)
    return {k: orthogonal_ratio(a_k, b, r, w_peak) for k, r in rows.items()}


def variable_bounds(model: str, a_k, b, k_row, u_peak: float, omega: float | None = None) -> dict:
    """Bounds per key (see ``TubeBounds``) of the tracking errors, eqs. (4.9)-(4.14)."""
    return tube_bounds(model, a_k, b, k_row, u_peak, omega).bounds


def ratios(model: str, a_k, b, k_row, omega: float | None = None) -> dict:
    """Ratios bound / u_peak per key (see ``TubeBounds``)."""
    return tube_bounds(model, a_k, b, k_row, 1.0, omega).ratios


# ------------------------------------------------------------- worst-case sequences (4.19 ff.)

def worst_case_sequence(a_k, b, l, u_peak: float, length: int, current: bool = False) -> np.ndarray:
    """WCS (4.18)-(4.19), (4.37)-(4.42), (4.59)-(4.60) for row ``l``, oldest first.

    Returns u of shape (length,) with u[j] = sign(L A_K^(length-1-j) B) u_peak (zero terms get
    +u_peak): applied as x~+ = A_K x~ + B u[j] from x~ = 0, the final L x~ is the maximum
    sum_{i<length} |L A_K^i B| u_peak. With ``current=True`` (input row l = K, u~ = K x~ + u^,
    4.8/4.10) one more element +u_peak is appended: it is the current u^, applied after the
    last state update, so that K x~ + u[-1] reaches (r_K + 1) u_peak as length -> inf.
    """
    sg = pattern(a_k, b, l).signs(length)[::-1]
    u = np.where(sg < 0, -u_peak, u_peak).astype(float)
    return np.append(u, u_peak) if current else u


# ---------------------------------------------------------------- vertices (4.45-4.52, 4.62-4.67)

def _generators(a_k: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    """g_i = A_K^i B for i < count, shape (count, 2), by doubling blocks."""
    g = np.asarray(b, dtype=float).reshape(1, 2)
    p = np.asarray(a_k, dtype=float)
    while g.shape[0] < count:
        g = np.vstack((g, g @ p.T))
        p = p @ p
    return g[:count]


def _n_terms(a_k: np.ndarray, b: np.ndarray, rtol: float, max_terms: int) -> int:
    """Terms N so that the generator tail sum_{i>=N} |g_i| is below rtol * sum_i |g_i|."""
    q = float(np.max(np.abs(np.linalg.eigvals(a_k))))
    n = 8
    while n < max_terms:
        nrm = np.linalg.norm(_generators(a_k, b, n), axis=1)
        tail = nrm[-1] * q / (1.0 - q) * (1.0 + (n / max(1.0, n - 1.0)))  # slack for i q^i
        if q == 0.0 or tail <= rtol * nrm.sum():
            return n
        n *= 2
    return max_terms


def _chain(lp: Loop, g: np.ndarray, u: float, p1: tuple, p2: tuple) -> np.ndarray:
    """Vertices z_n, n = 0..N, of (4.52): recent n disturbances follow p1, older ones p2.

    z_0 = sig2 (I - rho2 A_K)^{-1} B u (the stationary vertex (4.45)-(4.47)); z_{n+1} = z_n +
    (p1(n) - p2(n)) A_K^n B u (the one-step recursion of (4.52)); the chain ends at the exact
    limit z_inf = sig1 (I - rho1 A_K)^{-1} B u.
    """
    i = np.arange(g.shape[0]) % 2
    d = (p1[0] * p1[1] ** i - p2[0] * p2[1] ** i)[:, None] * g * u
    z0 = p2[0] * np.array(lp.w[p2[1]]) * u
    z_inf = p1[0] * np.array(lp.w[p1[1]]) * u
    return np.vstack((z0, z0 + np.cumsum(d, axis=0), z_inf))


def vertices(a_k, b, u_peak: float, rtol: float = 1e-12, max_terms: int = 200_000) -> np.ndarray:
    """Vertices of Z (4.4), ordered counter-clockwise; 1x1: the interval endpoints, shape (2, 1).

    Real or repeated poles: the chains of (4.45)-(4.52) for both relative signs of the two
    pole patterns and both overall signs (Z is symmetric), each from its stationary vertex z_0
    through z_1, z_2, ... to the exact limit point; the chains converge geometrically, and are
    truncated at N terms where the generator tail is below ``rtol`` (relative) so successive
    vertices change by less than that. Complex poles: the vertices of the truncated zonotope
    sum_{i<N} A_K^i B V, i.e. the end points of the WCS (4.60) over all angles phi, but without
    the tail term of (4.62): every point lies in Z (inner version of 4.62-4.67). In all cases
    h_Z(d) - rtol * sum_i |d.g_i| <= max_v d.v <= h_Z(d) (up to rounding) for every direction d.
    Non-extreme points (e.g. equal-modulus or zero poles, where some z_n coincide or fall
    inside) are removed by a convex hull. An uncontrollable pair (B eigenvector) gives a segment.
    """
    a_k = np.asarray(a_k, dtype=float)
    if a_k.shape == (1, 1):
        r = ratio(a_k, b, np.ones(1)) * u_peak
        return np.array([[-r], [r]])
    b = np.asarray(b, dtype=float)
    ab = a_k @ b
    if abs(b[0] * ab[1] - b[1] * ab[0]) <= 1e-14 * (b @ b) * max(1.0, np.linalg.norm(a_k)):
        q = float(np.linalg.norm(ab) / np.linalg.norm(b)) if b.any() else 0.0
        return np.array([-b, b]) * u_peak / (1.0 - q)
    g = _generators(a_k, b, _n_terms(a_k, b, rtol, max_terms))
    lp = Loop.of(a_k, b)
    if lp.disc < 0:
        return _zonotope(g * u_peak)
    if lp.disc == 0:
        r = _sgn(lp.tr) or 1
        rm, rmm = r, r
    else:
        qs = np.roots([1.0, -lp.tr, lp.det])
        qs = qs[np.argsort(np.abs(qs))]
        rm, rmm = (_sgn(float(qs[0].real)) or 1), (_sgn(float(qs[1].real)) or 1)
    pts = [_chain(lp, g, u_peak, (1, rm), (s, rmm)) for s in (1, -1)]
    pts = np.vstack(pts)
    return hull(np.vstack((pts, -pts)))


def _zonotope(g: np.ndarray) -> np.ndarray:
    """Vertices (CCW) of sum_i [-1, 1] g_i in 2D: generators sorted by angle, cumulative sums."""
    g = np.where((g[:, 1] < 0) | ((g[:, 1] == 0) & (g[:, 0] < 0)), -1.0, 1.0)[:, None] * g
    g = g[np.argsort(np.arctan2(g[:, 1], g[:, 0]), kind="stable")]
    start = -g.sum(axis=0)
    half = start + 2.0 * np.cumsum(g, axis=0)
    return hull(np.vstack((start, half, -half)))


def support(verts: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Support function max_v d.v of a vertex set ``verts`` (m, n) for directions d (k, n)."""
    return np.max(np.atleast_2d(d) @ np.asarray(verts).T, axis=1)
