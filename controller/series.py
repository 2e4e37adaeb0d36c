"""The ratio r_l = sum_i |L A_K^i B| (4.21) of the mRPI bounds in closed form (thesis ch. 4).

A_K = A + B K; the bound of L x~ is r_l u_peak (``controller.mrpi``). ``a_k`` has shape (n, n),
``b`` and ``l`` shape (n,), n = 1 or 2; the ratio is dimensionless relative to the input.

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

from controller.models import ModelError, jury_coefficients

TAIL_RTOL = 1e-10  # relative truncation tail of (4.54)-(4.55) for complex poles
ROUND_RTOL = 1e-13  # stated floating-point error estimate of the closed forms (not rigorous)
_NU_INF = 1e15  # a switch index beyond this is treated as n = inf (case 1)
RHO_DIRECT = 0.1  # majorant pole modulus below which the series is summed directly (few terms)
DIRECT_RTOL = 2.0**-56  # relative tail of the direct sum
_NEGLIGIBLE = 1e-15  # _fix_switch ignores terms below this times |s_0| + |s_1| (<= r)
_U = 2.0**-53  # unit roundoff
_G2 = 2.0 * _U / (1.0 - 2.0 * _U)  # gamma_2: relative error bound of a 2-term dot product


def sgn(x: float) -> int:
    """Sign of x as an int (0 for 0)."""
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
            raise ModelError(f"a_k: closed loop not Schur stable (Jury 3.46-3.48): {tr=}, {det=}")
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
    sig1, rho1, sig2, rho2 = sgn(a_m), sgn(q_m) or 1, sgn(a_mm), sgn(q_big_m) or 1
    cases = set()
    if abs(a_mm) <= 1e-12 * abs(a_m):
        cases.add(1)
    elif abs(a_m) <= abs(a_mm):
        cases.add(2)
    else:
        cases.add(3)
    if sig1 == sig2 and sgn(q_m) == sgn(q_big_m):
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
        return Pattern("switch", sgn(s0), 1, sgn(s1), 1, 1, poles=(q, q))
    rho = sgn(q)
    if c == 0.0:
        return Pattern("switch", sgn(s0), rho, sgn(s0), rho, 0, poles=(q, q))
    i_star = -s0 * q / c
    n = 0 if i_star < 0 else min(int(_NU_INF), math.floor(i_star) + 1)
    return Pattern("switch", sgn(s0), rho, rho * sgn(c), rho, n, poles=(q, q))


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
        raise ModelError(f"_direct_sum: needs |tr| + |det| < 1, got {ta=}, {da=}")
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


def as_row(l) -> tuple:
    """Row L as a tuple of floats (the closed forms work on plain floats)."""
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
            raise ModelError(f"a_k: closed loop not stable, |q| = {abs(q)} >= 1 (3.54)")
        r = abs(float(np.ravel(l)[0]) * float(np.ravel(b)[0])) / (1.0 - abs(q))
        return r, ROUND_RTOL * r
    return _ratio_loop(Loop.of(a_k, b), as_row(l))


def ratio(a_k: np.ndarray, b: np.ndarray, l: np.ndarray) -> float:
    """The ratio r_l (4.21) between the bound of L x~ and u_peak; see ``ratio_with_error``."""
    return ratio_with_error(a_k, b, l)[0]


def pattern(a_k: np.ndarray, b: np.ndarray, l: np.ndarray) -> Pattern:
    """Sign structure, poles, coefficients alpha (4.24) and thesis cases of one row L."""
    a_k = np.asarray(a_k, dtype=float)
    if a_k.shape == (1, 1):
        q = float(a_k[0, 0])
        s0 = float(np.ravel(l)[0]) * float(np.ravel(b)[0])
        return Pattern("switch", sgn(s0), sgn(q) or 1, sgn(s0), sgn(q) or 1, 0,
                       poles=(q,), alphas=(s0,))
    lp, row = Loop.of(a_k, b), as_row(l)
    p = _pattern2(lp, row)[0]
    if p.kind == "switch":
        p = replace(p, n=_fix_switch(lp, row, p))
    return p


def loop_ratios(a_k: np.ndarray, b: np.ndarray, rows: dict) -> dict[str, tuple[float, float]]:
    """(r_l, max_abs_error) per key of several rows (tuples) of one 2x2 loop: the rows share the
    loop data, and complex-pole rows are summed together (``_complex_rows``)."""
    lp = Loop.of(a_k, b)
    if lp.disc < 0 and not lp.fast:
        return dict(zip(rows, _complex_rows(lp, list(rows.values())), strict=True))
    return {k: _ratio_loop(lp, r) for k, r in rows.items()}
