"""The numbers behind the thesis's figures, without drawing (pure numpy via ``controller.*``).

Each ``fig_*`` function returns a :class:`FigureData`: ``data`` is exactly what is written to the
figure's JSON file, ``drawn`` the arrays that are only drawn (the contour fields of the gain-plane
maps). The mRPI panels of Figs. 4.1-4.2 (worst-case sums) are in ``scenarios.figures.chains``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.errors import BoundwalkError
from controller.models import CoMModel, Gains, closed_loop
from controller.mrpi import ratio
from controller.optimal import optimal_gains, pc_bound
from controller.regions import pcc_caption_vertices, pdxp_caption_ranges, stable_region
from controller.uncertainty import SourceBounds, u_peak
from scenarios.figures.chains import mrpi_panel

DEFAULT_OMEGA = 3.3463  # TALOS, 1/s (robots.load("talos").omega)
TAU_MAPS = 0.1  # s, period of the gain-plane figures (3.2-3.3, 4.x, 5.1-5.5, 5.11-5.12)
GAMMA = 20.0  # 1/s, CoP lag of Figs. 3.3 and 5.2
GAMMA_SOFT, GAMMA_STIFF = 10.0, 100.0  # 1/s, Figs. 5.11-5.13
GRID = 80  # points per axis of the gain-plane maps
# sources of the bound maps (Figs. 5.5, 5.12) and of the compliance sweep (Fig. 5.13)
MAP_SOURCES = {"a_peak": 0.005, "est_peak": {"c": 0.005, "cdot": 0.02}}
PDXP_SOURCES = {"a_peak": 0.005, "est_peak": {"xi": 0.005}}
# Fig. 5.6: estimation-dominated (CoM position estimation) and actuation-dominated uncertainty
PERIOD_SOURCES = {
    "estimation": {"est_peak": {"c": 0.01}},
    "actuation": {"a_peak": 0.01},
}
LAM_REL = 1e-6  # Fig. 5.6: relative tolerance on the bound of the canonical lam
BEHAVIOURS = ("real positive", "real opposite signs", "real negative", "complex")
LEVEL_FACTORS = (1.02, 1.05, 1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0)
COMPLIANCE_GAMMAS = (5.0, 10.0, 30.0, 100.0, 300.0)
COMPLIANCE_TAUS = (0.01, 0.05, 0.1, 0.2)
# poles chosen for the mRPI figures (placed exactly; every choice is checked to be stable, k > 0)
POLES_4_1 = {"positive": (0.45, 0.8), "opposite": (-0.5, 0.75)}
POLE_4_2 = (0.8, 0.6)  # modulus, angle [rad]
# Fig. 3.2's vertex labels are part of its data file, so they live here and not with the drawing
PCC_CAPTION_LABELS = [
    r"$\left(\dfrac{\cosh\omega\tau-1}{\cosh\omega\tau+1},\;"
    r"\dfrac{\cosh\omega\tau-1}{\omega\sinh\omega\tau}\right)$",
    r"$\left(1,\;\dfrac{\cosh\omega\tau-1}{\omega\sinh\omega\tau}\right)$",
    r"$\left(1,\;\dfrac{\cosh\omega\tau+1}{\omega\sinh\omega\tau}\right)$",
]


@dataclass(frozen=True)
class Context:
    """Parameters shared by all figures."""

    omega: float
    tau: float = TAU_MAPS
    gamma: float = GAMMA
    grid: int = GRID

    def pcc(self) -> CoMModel:
        return CoMModel("pcc", self.omega)

    def pdxp(self, gamma: float | None = None) -> CoMModel:
        return CoMModel("pdxp", self.omega, gamma if gamma is not None else self.gamma)


@dataclass(frozen=True)
class FigureData:
    """One figure's numbers: ``data`` is its JSON file, ``drawn`` what is drawn but not written."""

    data: dict
    drawn: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- gain plane


def sources(spec: dict) -> SourceBounds:
    return SourceBounds(**spec)


def jury_coefficients(model: CoMModel, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """det(A + BK) and tr(A + BK) as affine functions of K = (K1, K2): coefficient rows
    (c0, c1, c2) with value c0 + c1 K1 + c2 K2 (2-state models, Jury 3.46-3.48)."""
    a, b = model.discretise(tau)

    def det_tr(k_row):
        a_k = closed_loop(a, b, np.asarray(k_row, dtype=float))
        return float(np.linalg.det(a_k)), float(np.trace(a_k))

    d0, t0 = det_tr((0.0, 0.0))
    d1, t1 = det_tr((1.0, 0.0))
    d2, t2 = det_tr((0.0, 1.0))
    return np.array([d0, d1 - d0, d2 - d0]), np.array([t0, t1 - t0, t2 - t0])


def place_poles(model: CoMModel, tau: float, q1: complex, q2: complex) -> Gains:
    """The gains K = k (1, lam) giving A + BK the poles q1, q2 (a conjugate pair or two reals)."""
    det_c, tr_c = jury_coefficients(model, tau)
    tr, det = (q1 + q2).real, (q1 * q2).real
    mat = np.array([tr_c[1:], det_c[1:]])
    k1, k2 = np.linalg.solve(mat, np.array([tr - tr_c[0], det - det_c[0]]))
    return Gains(k=float(k1), lam=float(k2 / k1))


def gains_for_poles(model: CoMModel, tau: float, q1: complex, q2: complex) -> Gains:
    """``place_poles``, refusing gains outside the stable triangle (Figs. 4.1-4.2 need k > 0)."""
    gains = place_poles(model, tau, q1, q2)
    region = stable_region(model, tau)
    if gains.k <= 0.0 or not region.contains(gains):
        raise BoundwalkError(f"poles {q1}, {q2}: the placed gains {gains} are outside the region")
    return gains


def _plane(region_vertices: np.ndarray, n: int, pad: float = 0.08) -> tuple[np.ndarray, ...]:
    """Grid over the bounding box of the triangle (padded), 1/k kept > 0: (x, lam, X, LAM)."""
    lo, hi = region_vertices.min(axis=0), region_vertices.max(axis=0)
    span = hi - lo
    x = np.linspace(max(lo[0] - pad * span[0], 0.5 * lo[0]), hi[0] + pad * span[0], n)
    lam = np.linspace(lo[1] - pad * span[1], hi[1] + pad * span[1], n)
    xx, ll = np.meshgrid(x, lam)
    return x, lam, xx, ll


def poles_on_plane(model: CoMModel, tau: float, xx: np.ndarray, ll: np.ndarray) -> dict:
    """tr, det, discriminant tr^2/4 - det and stability (Jury) of A + BK on a (1/k, lam) grid."""
    det_c, tr_c = jury_coefficients(model, tau)
    k1, k2 = 1.0 / xx, ll / xx
    det = det_c[0] + det_c[1] * k1 + det_c[2] * k2
    tr = tr_c[0] + tr_c[1] * k1 + tr_c[2] * k2
    stable = (det < 1.0) & (1.0 - tr + det > 0.0) & (1.0 + tr + det > 0.0)
    return {"tr": tr, "det": det, "disc": 0.25 * tr * tr - det, "stable": stable}


def classify(tr: np.ndarray, det: np.ndarray) -> np.ndarray:
    """Behaviour code per point, indices into BEHAVIOURS: 0 both real poles positive, 1 real of
    opposite signs, 2 both real negative, 3 complex conjugate."""
    disc = 0.25 * tr * tr - det
    code = np.full(np.shape(tr), 3, dtype=int)
    real = disc >= 0.0
    code[real & (det < 0.0)] = 1
    code[real & (det >= 0.0) & (tr > 0.0)] = 0
    code[real & (det >= 0.0) & (tr <= 0.0)] = 2
    return code


def behaviour_field(model: CoMModel, tau: float, x: np.ndarray, lam: np.ndarray) -> dict:
    """``poles_on_plane`` on the grid x (1/k) by lam, with the behaviour ``code`` per point."""
    xx, ll = np.meshgrid(x, lam)
    p = poles_on_plane(model, tau, xx, ll)
    return {**p, "code": classify(p["tr"], p["det"])}


# --------------------------------------------------------------------------- Figs. 3.2-3.3


def fig_3_2(ctx: Context) -> FigureData:
    """Stable gains of P->CCdot: the Jury triangle and the caption's closed-form vertices."""
    verts = stable_region(ctx.pcc(), ctx.tau).vertices
    cap = pcc_caption_vertices(ctx.omega, ctx.tau)
    return FigureData({"figure": "3.2", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
                       "axes": ["inv_k", "lam"], "triangle_vertices": verts,
                       "caption_vertices": cap, "caption_labels": PCC_CAPTION_LABELS})


def pdxp_caption_indices(verts: np.ndarray) -> tuple[int, int, int]:
    """Indices of the Jury vertices matched to Fig. 3.3's caption: (1/k max, lam max),
    (., lam min), (1/k min, lam_v)."""
    return (int(np.argmax(verts[:, 0])), int(np.argmin(verts[:, 1])),
            int(np.argmin(verts[:, 0])))


def fig_3_3(ctx: Context) -> FigureData:
    """Stable gains of Pd->XP: the Jury triangle and the caption's ranges of 1/k and lam."""
    verts = stable_region(ctx.pdxp(), ctx.tau).vertices
    cap = pdxp_caption_ranges(ctx.omega, ctx.gamma, ctx.tau)
    _, i_lo_lam, i_lo = pdxp_caption_indices(verts)
    caption_points = {
        "inv_k_max_lam_max": [cap["inv_k"][1], cap["lam"][1]],
        "lam_min": [float(verts[i_lo_lam, 0]), cap["lam"][0]],
        "inv_k_min_lam_v": [cap["inv_k"][0], float(verts[i_lo, 1])],
    }
    return FigureData({"figure": "3.3", "model": "pdxp", "omega": ctx.omega,
                       "gamma": ctx.gamma, "tau": ctx.tau, "axes": ["inv_k", "lam"],
                       "triangle_vertices": verts, "caption_ranges": cap,
                       "caption_points": caption_points, "lam_v": float(verts[i_lo, 1])})


# --------------------------------------------------------------------------- Figs. 4.1-4.2


def fig_4_1(ctx: Context) -> FigureData:
    """mRPI sets of P->CCdot with real poles, both positive and of opposite signs (ch. 4)."""
    model = ctx.pcc()
    panels = {kind: mrpi_panel(model, ctx.tau, gains_for_poles(model, ctx.tau, *qs), kind)
              for kind, qs in POLES_4_1.items()}
    return FigureData({"figure": "4.1", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
                       "units": "m, m/s (drawn in mm, mm/s)", "panels": panels})


def fig_4_2(ctx: Context) -> FigureData:
    """mRPI set of P->CCdot with complex poles (4.59-4.67)."""
    model = ctx.pcc()
    q, th = POLE_4_2
    gains = gains_for_poles(model, ctx.tau, q * np.exp(1j * th), q * np.exp(-1j * th))
    panel = mrpi_panel(model, ctx.tau, gains, "complex")
    return FigureData({"figure": "4.2", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
                       "units": "m, m/s (drawn in mm, mm/s)", "panels": {"complex": panel}})


# --------------------------------------------------------------------------- Figs. 5.1-5.3


def _negative_zoom(model: CoMModel, tau: float, x: np.ndarray, lam: np.ndarray,
                   p: dict) -> dict | None:
    """The zoom on the stable both-negative set, a sliver at the vertex of the double pole -1
    too thin to see on the whole map; None when the map has none."""
    neg = (p["code"] == 2) & p["stable"]
    if not neg.any():
        return None
    xx, ll = np.meshgrid(x, lam)
    cx, cl = xx[neg], ll[neg]
    span = np.array([np.ptp(x), np.ptp(lam)])
    half = np.maximum(2.0 * np.array([np.ptp(cx), np.ptp(cl)]), 0.03 * span)
    mid = np.array([cx.mean(), cl.mean()])
    zx = np.linspace(max(mid[0] - half[0], x[0]), mid[0] + half[0], 300)
    zl = np.linspace(mid[1] - half[1], mid[1] + half[1], 300)
    return {"inv_k": zx, "lam": zl, "mid": mid, "field": behaviour_field(model, tau, zx, zl)}


def behaviour_map(ctx: Context, model: CoMModel, number: str) -> FigureData:
    """Figs. 5.1-5.2: the behaviour of the poles of A + BK over the gain plane."""
    region = stable_region(model, ctx.tau)
    x, lam, _, _ = _plane(region.vertices, ctx.grid * 5)
    p = behaviour_field(model, ctx.tau, x, lam)
    zoom = _negative_zoom(model, ctx.tau, x, lam, p)
    inset = None if zoom is None else {"inv_k": [zoom["inv_k"][0], zoom["inv_k"][-1]],
                                       "lam": [zoom["lam"][0], zoom["lam"][-1]]}
    counts = {b: int(np.sum((p["code"] == i) & p["stable"])) for i, b in enumerate(BEHAVIOURS)}
    data = {"figure": number, "model": model.model, "omega": ctx.omega, "gamma": model.gamma,
            "tau": ctx.tau, "inv_k": x, "lam": lam, "behaviours": list(BEHAVIOURS),
            "code": p["code"], "stable": p["stable"].astype(int),
            "stable_counts": counts, "inset": inset, "triangle_vertices": region.vertices}
    return FigureData(data, {"field": p, "zoom": zoom})


def fig_5_1(ctx: Context) -> FigureData:
    return behaviour_map(ctx, ctx.pcc(), "5.1")


def fig_5_2(ctx: Context) -> FigureData:
    return behaviour_map(ctx, ctx.pdxp(), "5.2")


def pole_line(model: CoMModel, tau: float, q: float) -> np.ndarray:
    """Coefficients (c_x, c_0, c_lam) of the line c_x k^-1 + c_0 + c_lam lam = 0 of the gains
    for which A + BK has the real pole q: det(qI - A - BK) = q^2 - q tr + det = 0 is affine in
    K = (k, k lam); multiplying by k^-1 makes it affine in (k^-1, lam) (sec. 5.2.4)."""
    det_c, tr_c = jury_coefficients(model, tau)
    return np.array([q * q - q * tr_c[0] + det_c[0], det_c[1] - q * tr_c[1],
                     det_c[2] - q * tr_c[2]])


def double_pole_gain(model: CoMModel, tau: float, q: float) -> np.ndarray:
    """(k^-1, lam) of the gains giving the double pole q: where the line of q touches the
    double-pole curve (the lines are its tangents, sec. 5.2.4-5.2.6)."""
    g = place_poles(model, tau, q, q)
    return np.array([1.0 / g.k, g.lam])


def _clip_line(c: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray | None:
    """End points of c[0] x + c[1] + c[2] y = 0 inside the box (x0, x1, y0, y1), or None."""
    x0, x1, y0, y1 = box
    pts = []
    if abs(c[2]) > 1e-15:
        pts += [(x, -(c[0] * x + c[1]) / c[2]) for x in (x0, x1)]
    if abs(c[0]) > 1e-15:
        pts += [(-(c[2] * y + c[1]) / c[0], y) for y in (y0, y1)]
    tol = 1e-12 * max(abs(x1 - x0), abs(y1 - y0))
    pts = [p for p in pts if x0 - tol <= p[0] <= x1 + tol and y0 - tol <= p[1] <= y1 + tol]
    if len(pts) < 2:
        return None
    pts = np.array(sorted(pts))
    return np.array([pts[0], pts[-1]])


def fig_5_3(ctx: Context) -> FigureData:
    """P->CCdot: the lines of gains giving A + BK a real pole q = -1..1 (sec. 5.2.4)."""
    model = ctx.pcc()
    region = stable_region(model, ctx.tau)
    x, lam, xx, ll = _plane(region.vertices, ctx.grid * 4, pad=0.1)
    p = poles_on_plane(model, ctx.tau, xx, ll)
    box = (x[0], x[-1], lam[0], lam[-1])
    lines = []
    for q in np.round(np.arange(-1.0, 1.0001, 0.1), 10):
        c = pole_line(model, ctx.tau, q)
        lines.append({"q": float(q), "coefficients": c, "segment": _clip_line(c, box),
                      "double_pole": double_pole_gain(model, ctx.tau, q)})
    data = {"figure": "5.3", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
            "line_form": "c[0] * inv_k + c[1] + c[2] * lam = 0", "lines": lines,
            "triangle_vertices": region.vertices}
    return FigureData(data, {"inv_k": x, "lam": lam, "disc": p["disc"]})


# --------------------------------------------------------------------------- level maps


def _tri_grid(verts: np.ndarray, n: int, margin: float = 2e-3) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric lattice of the triangle (shrunk by ``margin`` towards the centroid, so every
    point is strictly stable): points (m, 2) in (1/k, lam) and triangles (t, 3)."""
    idx, pts = {}, []
    for i in range(n + 1):
        for j in range(n + 1 - i):
            w = np.array([i, j, n - i - j], dtype=float) / n
            w = (1.0 - 3.0 * margin) * w + margin
            idx[i, j] = len(pts)
            pts.append(w @ verts)
    tris = []
    for i in range(n):
        for j in range(n - i):
            tris.append((idx[i, j], idx[i + 1, j], idx[i, j + 1]))
            if i + j + 1 < n:
                tris.append((idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]))
    return np.array(pts), np.array(tris)


def _values_at(model: CoMModel, tau: float, pts: np.ndarray,
               sources: SourceBounds | None) -> np.ndarray:
    """r = 1 + sum_i |K A_K^i B| (or the cCoP bound r u_peak(K) with ``sources``) per point."""
    a, b = model.discretise(tau)
    out = np.full(len(pts), np.nan)
    for i, (inv_k, lam) in enumerate(pts):
        gains = Gains(k=1.0 / inv_k, lam=lam)
        k_row = gains.row(model.model)
        a_k = closed_loop(a, b, k_row)
        if np.abs(np.linalg.eigvals(a_k)).max() >= 1.0:
            continue
        try:
            r = 1.0 + ratio(a_k, b, k_row)
        except ArithmeticError:  # a closed loop controller.mrpi cannot sum: left blank
            continue
        out[i] = r if sources is None else r * u_peak(model, gains, tau, sources)
    return out


def level_panel(model: CoMModel, tau: float, grid: int, sources: SourceBounds | None) -> dict:
    """Figs. 5.4-5.5, 5.11-5.12: r (or the cCoP bound) on a lattice of the stable triangle, its
    level curves at multiples of the minimum, and the optimal gains (ch. 5)."""
    region = stable_region(model, tau)
    pts, tris = _tri_grid(region.vertices, int(1.4 * grid))
    z = _values_at(model, tau, pts, sources)
    best = optimal_gains(model, tau, sources if sources is not None else SourceBounds(a_peak=1.0))
    value = best.pc_bound  # with a_peak = 1 and no other source, this is the minimal r
    return {"model": model.model, "gamma": model.gamma, "tau": tau,
            "points": pts, "triangles": tris, "values": z,
            "levels": [value * f for f in LEVEL_FACTORS],
            "triangle_vertices": region.vertices,
            "optimal": {"k": best.gains.k, "lam": best.gains.lam, "inv_k": 1.0 / best.gains.k,
                        "value": value, "u_peak": best.u_peak}}


def fig_5_4(ctx: Context) -> FigureData:
    """P->CCdot: level curves of the ratio r = 1 + sum_i |K A_K^i B|."""
    panel = level_panel(ctx.pcc(), ctx.tau, ctx.grid, None)
    return FigureData({"figure": "5.4", "omega": ctx.omega,
                       "quantity": "r = 1 + sum_i |K A_K^i B|", **panel})


def fig_5_5(ctx: Context) -> FigureData:
    """P->CCdot: level curves of the cCoP bound r u_peak(K) for MAP_SOURCES."""
    panel = level_panel(ctx.pcc(), ctx.tau, ctx.grid, sources(MAP_SOURCES))
    return FigureData({"figure": "5.5", "omega": ctx.omega,
                       "quantity": "cCoP bound (1 + r_K) u_peak(K) [m]",
                       "sources": MAP_SOURCES, **panel})


def _soft_stiff(ctx: Context, number: str, spec: dict | None) -> FigureData:
    """Figs. 5.11-5.12: one level panel of Pd->XP on soft and one on stiff ground."""
    src = None if spec is None else sources(spec)
    panels = {name: level_panel(ctx.pdxp(gamma), ctx.tau, ctx.grid, src)
              for name, gamma in (("soft", GAMMA_SOFT), ("stiff", GAMMA_STIFF))}
    return FigureData({"figure": number, "model": "pdxp", "omega": ctx.omega, "tau": ctx.tau,
                       "sources": spec, "panels": panels})


def fig_5_11(ctx: Context) -> FigureData:
    return _soft_stiff(ctx, "5.11", None)


def fig_5_12(ctx: Context) -> FigureData:
    return _soft_stiff(ctx, "5.12", PDXP_SOURCES)


# --------------------------------------------------------------------------- sweeps


def period_grid() -> np.ndarray:
    """Sampling periods of Fig. 5.6: 1 ms, then 10 ms to 300 ms by 10 ms [s]."""
    return np.concatenate(([0.001, 0.005], np.arange(1, 31) * 0.01))


def canonical_lam(model: CoMModel, tau: float, src: SourceBounds, best, rel: float) -> float:
    """The smallest lam, at the optimal k, whose cCoP bound is within ``rel`` (relative) of the
    optimal bound: the optimum of the estimation-dominated case is flat in lam (a whole interval
    of lam gives the same bound to rounding), where the optimiser's lam is any point of it.
    Bisection between (just above) the stable set's smallest lam and the optimiser's (the bound
    decreases towards the flat interval from below)."""
    limit = best.pc_bound * (1.0 + rel)
    hi = best.gains.lam
    edge = float(stable_region(model, tau).vertices[:, 1].min())
    lo = edge + 0.01 * (hi - edge)  # off the marginally stable edge, where the sums diverge

    def within(lam: float) -> bool:
        try:
            return pc_bound(model, Gains(k=best.gains.k, lam=lam), tau, src) <= limit
        except ArithmeticError:
            return False

    if within(lo):
        return lo
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if within(mid) else (mid, hi)
    return hi


def fig_5_6(ctx: Context) -> FigureData:
    """P->CCdot: the optimal cCoP bound and gains against the sampling period; lam also as the
    canonical one (:func:`canonical_lam`), which the figure draws."""
    model = ctx.pcc()
    taus = period_grid()
    curves = {}
    for name, spec in PERIOD_SOURCES.items():
        src = sources(spec)
        best = [optimal_gains(model, float(t), src, grid=20) for t in taus]
        curves[name] = {"sources": spec, "bound": np.array([b.pc_bound for b in best]),
                        "k": [b.gains.k for b in best], "lam": [b.gains.lam for b in best],
                        "lam_canonical": [canonical_lam(model, float(t), src, b, LAM_REL)
                                          for t, b in zip(taus, best, strict=True)]}
    return FigureData({"figure": "5.6", "model": "pcc", "omega": ctx.omega, "tau": taus,
                       "lam_canonical": "smallest lam at the optimal k with a bound within "
                                        "lam_rel (relative) of the optimal bound",
                       "lam_rel": LAM_REL,
                       "curves": curves})


def _optimal_bound(model: CoMModel, tau: float, src: SourceBounds, failures: list) -> float:
    """Minimal cCoP bound, NaN (and the case listed in ``failures``) if the search raises."""
    try:
        return optimal_gains(model, tau, src, grid=16).pc_bound
    except ArithmeticError as exc:
        failures.append({"gamma": model.gamma, "tau": tau, "error": str(exc)})
        return float("nan")


def fig_5_13(ctx: Context) -> FigureData:
    """Pd->XP: the optimal cCoP bound against the sampling period and the compliance gamma."""
    src = sources(PDXP_SOURCES)
    taus = np.concatenate(([0.001], np.arange(1, 13) * 0.025))
    gammas = np.geomspace(2.0, 1000.0, 12)
    failures: list[dict] = []
    vs_tau = {str(gamma): np.array([_optimal_bound(ctx.pdxp(gamma), float(t), src, failures)
                                    for t in taus]) for gamma in COMPLIANCE_GAMMAS}
    vs_gamma = {str(tau): np.array([_optimal_bound(ctx.pdxp(float(g)), tau, src, failures)
                                    for g in gammas]) for tau in COMPLIANCE_TAUS}
    return FigureData({"figure": "5.13", "model": "pdxp", "omega": ctx.omega,
                       "sources": PDXP_SOURCES, "tau": taus, "gamma": gammas,
                       "bound_vs_tau": vs_tau, "bound_vs_gamma": vs_gamma,
                       "failures": failures})

