"""The thesis's figures, regenerated headless: ``boundwalk figures --out DIR``.

Every figure is a PNG whose name and title carry the thesis figure number, with the numbers behind
it in a JSON file of the same stem (``fig3.2_stable_gains_pcc.png`` + ``.json``), so a reader (or a
test) can check what was drawn without reading pixels:

- Figs. 3.2, 3.3: the stable gain sets of P->CCdot and Pd->XP, triangles in (1/k, lam) (Jury,
  3.46-3.60), vertices labelled with the caption formulas;
- Figs. 4.1, 4.2: minimum RPI sets Z (analytic vertices, ch. 4) with the worst-case sums reaching
  z0 (red) and the next vertices z1, z2, z3 (blue, green, orange), against the outer
  epsilon-approximation of Rakovic et al. 2005 (dotted): real poles both positive / of opposite
  signs (Fig. 4.1), complex poles (Fig. 4.2); the gains are placed to produce those poles;
- Figs. 5.1-5.5 (ch. 5 by title, DESIGN.md "Beyond the seed text"): maps over the gain plane:
  behaviour regions from the poles of A + BK, lines of gains for a given pole (tangent to the
  double-pole curve), level curves of the cCoP ratio r = 1 + sum |K A_K^i B| and of the cCoP bound
  r u_peak(K), with the optimal gain marked;
- Fig. 5.6: the optimal cCoP bound against the sampling period (1-300 ms), estimation- and
  actuation-dominated uncertainty;
- Figs. 5.11-5.13: Pd->XP on soft and stiff ground: level curves of r and of the bound, and the
  optimal bound against the compliance gamma and the period tau.

Pure numpy + matplotlib (Agg); MuJoCo is never imported (``--robot`` loads the robot description
only to read its omega).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm
from matplotlib.tri import Triangulation

from controller.models import CoMModel, Gains, closed_loop
from controller.mrpi import ratio, vertices, worst_case_sequence
from controller.optimal import optimal_gains
from controller.rakovic import outer_mrpi, segment
from controller.regions import (
    pcc_caption_vertices,
    pdxp_caption_ranges,
    stable_region,
)
from controller.uncertainty import SourceBounds, u_peak
from scenarios.runlog.mcap import jsonable

DEFAULT_OMEGA = 3.3463  # TALOS, 1/s (robots.load("talos").omega)
TAU_MAPS = 0.1  # s, period of the gain-plane figures (3.2-3.3, 4.x, 5.1-5.5, 5.11-5.12)
GAMMA = 20.0  # 1/s, CoP lag of Figs. 3.3 and 5.2
GAMMA_SOFT, GAMMA_STIFF = 10.0, 100.0  # 1/s, Figs. 5.11-5.13
U_PEAK = 0.01  # m, disturbance bound of the mRPI figures 4.1-4.2
GRID = 80  # points per axis of the gain-plane maps
DPI = 120
# sources of the bound maps (Figs. 5.5, 5.12) and of the compliance sweep (Fig. 5.13)
MAP_SOURCES = {"a_peak": 0.005, "est_peak": {"c": 0.005, "cdot": 0.02}}
PDXP_SOURCES = {"a_peak": 0.005, "est_peak": {"xi": 0.005}}
# Fig. 5.6: estimation-dominated (CoM position estimation) and actuation-dominated uncertainty
PERIOD_SOURCES = {
    "estimation": {"est_peak": {"c": 0.01}},
    "actuation": {"a_peak": 0.01},
}
WCS_COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:orange")
BEHAVIOURS = ("real positive", "real opposite signs", "real negative", "complex")
BEHAVIOUR_COLOURS = ("#8dd3c7", "#fdb462", "#bebada", "#80b1d3")
MODEL_LABEL = {"pcc": r"P$\to$C$\dot{\rm C}$", "pdxp": r"P$_{\rm d}\to$XP", "px": r"P$\to$X"}


# --------------------------------------------------------------------------- helpers


def _save(fig: plt.Figure, data: dict, out_dir: Path, stem: str) -> list[Path]:
    """Write ``stem.png`` and ``stem.json``; return both paths."""
    png, js = out_dir / f"{stem}.png", out_dir / f"{stem}.json"
    fig.savefig(png, dpi=DPI)
    plt.close(fig)
    js.write_text(json.dumps(jsonable(data, finite=True), indent=1, allow_nan=False))
    return [png, js]


def _sources(spec: dict) -> SourceBounds:
    return SourceBounds(**spec)


def _sources_text(spec: dict) -> str:
    parts = []
    if spec.get("a_peak"):
        parts.append(f"$\\hat a$ = {1e3 * spec['a_peak']:g} mm")
    for name, value in spec.get("est_peak", {}).items():
        unit, scale = ("mm/s", 1e3) if name == "cdot" else ("mm", 1e3)
        sym = {"c": "c", "cdot": r"\dot c", "xi": r"\xi", "pc": "p_c"}[name]
        parts.append(f"$\\hat {{{sym}}}$ = {scale * value:g} {unit}")
    return ", ".join(parts)


def jury_coefficients(model: CoMModel, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """det(A + BK) and tr(A + BK) as affine functions of K = (K1, K2): coefficient rows
    (c0, c1, c2) with value c0 + c1 K1 + c2 K2 (2-state models)."""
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


def _plane(region_vertices: np.ndarray, n: int, pad: float = 0.08) -> tuple[np.ndarray, ...]:
    """Grid over the bounding box of the triangle (padded), 1/k kept > 0: (x, lam, X, LAM)."""
    lo, hi = region_vertices.min(axis=0), region_vertices.max(axis=0)
    span = hi - lo
    x = np.linspace(max(lo[0] - pad * span[0], 0.5 * lo[0]), hi[0] + pad * span[0], n)
    lam = np.linspace(lo[1] - pad * span[1], hi[1] + pad * span[1], n)
    xx, ll = np.meshgrid(x, lam)
    return x, lam, xx, ll


def _poles_on_plane(model: CoMModel, tau: float, xx: np.ndarray, ll: np.ndarray) -> dict:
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


def _triangle(ax, verts: np.ndarray, **kw) -> None:
    closed = np.vstack((verts, verts[:1]))
    ax.plot(closed[:, 0], closed[:, 1], **{"color": "k", "lw": 1.5, **kw})


def _gain_axes(ax, model: CoMModel) -> None:
    ax.set_xlabel(r"$k^{-1}$")
    ax.set_ylabel(r"$\lambda$" + (" [s]" if model.model == "pcc" else ""))
    ax.grid(alpha=0.3)


def in_polygon(points: np.ndarray, poly: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """True for each point inside the convex CCW polygon ``poly`` (tolerance ``tol`` absolute)."""
    p = np.atleast_2d(points)
    e = np.roll(poly, -1, axis=0) - poly
    rel = p[:, None, :] - poly[None, :, :]
    cross = e[None, :, 0] * rel[:, :, 1] - e[None, :, 1] * rel[:, :, 0]
    scale = np.linalg.norm(e, axis=1)[None, :]
    return np.all(cross >= -tol * scale, axis=1)


# --------------------------------------------------------------------------- worst-case sums


def _n_terms(a_k: np.ndarray, rtol: float = 1e-12) -> int:
    q = float(np.abs(np.linalg.eigvals(a_k)).max())
    return int(min(5000, max(20, math.ceil(math.log(rtol * (1 - q)) / math.log(q)) + 5)))


def real_vertex_chain(a_k: np.ndarray, b: np.ndarray, u_pk: float, count: int = 4) -> dict:
    """Vertices z0..z_{count-1} of Z for real distinct poles (4.45-4.52) and their worst-case
    sums.

    z0 is the stationary vertex of U0: sign pattern sign(q_M)^i of the dominant pole (4.45-4.47).
    z_n = (A + BK) z_{n-1} + B u_n adds one recent disturbance (4.52): the sequence reaching z_n
    has, by age i (0 = most recent), signs a sign(q_m)^(n-1-i) for i < n (the subsequence U_n of
    the smaller pole, 4.48-4.50) and the U0 pattern sign(q_M)^(i-n) for i >= n. a = -sign(q_M)
    makes z1 differ from z0. Each sum is drawn term by term; its end is the exact vertex.
    """
    q = np.linalg.eigvals(a_k).real
    q_m, q_big = sorted(q, key=abs)
    rho1, rho2 = (1.0 if q_m >= 0 else -1.0), (1.0 if q_big >= 0 else -1.0)
    sig = 1.0
    a_sign = -rho2 * sig
    n_terms = _n_terms(a_k)
    g = [np.asarray(b, dtype=float)]
    for _ in range(n_terms + count):
        g.append(a_k @ g[-1])
    g = np.array(g)
    tail_op = np.linalg.inv(np.eye(2) - rho2 * a_k)
    chains = []
    for n in range(count):
        i = np.arange(n_terms)
        signs = np.where(i < n, a_sign * rho1 ** ((n - 1 - i) % 2),
                         sig * rho2 ** (np.maximum(i - n, 0) % 2))
        terms = signs[:, None] * g[:n_terms] * u_pk
        # exact vertex: recent terms + tail A^n (I - rho2 A)^-1 B of the U0 pattern
        exact = (signs[:n, None] * g[:n]).sum(axis=0) * u_pk
        exact = exact + sig * np.linalg.matrix_power(a_k, n) @ tail_op @ b * u_pk
        chains.append({"n": n, "wcs_by_age": signs * u_pk, "terms": terms,
                       "partial_sums": np.vstack((np.zeros(2), np.cumsum(terms, axis=0))),
                       "vertex": exact})
    _add_iterations(a_k, chains)
    return {"poles": [float(q_m), float(q_big)], "chains": chains}


def complex_vertex_chain(a_k: np.ndarray, b: np.ndarray, u_pk: float, l0: np.ndarray,
                         count: int = 4) -> dict:
    """Vertices z0..z_{count-1} of Z for complex poles (4.59-4.67) and their worst-case sums.

    z0 maximises L0 x over Z, reached by the WCS (4.60) of L0 (``worst_case_sequence``) summed
    over n terms (n such that the neglected tail of (4.62) is below 1e-12 relative). z_j =
    (A + BK) z_{j-1} + B u_j with u_j = sign(L0 A^-j B) u_peak (4.67): it maximises
    L_j = L0 (A + BK)^-j, whose own WCS is drawn too.
    """
    n_terms = _n_terms(a_k)
    a_inv = np.linalg.inv(a_k)
    chains = []
    l_j = np.asarray(l0, dtype=float)
    g = [np.asarray(b, dtype=float)]
    for _ in range(n_terms):
        g.append(a_k @ g[-1])
    g = np.array(g[:n_terms])
    for j in range(count):
        u = worst_case_sequence(a_k, b, l_j, u_pk, n_terms)[::-1]  # by age, most recent first
        terms = u[:, None] * g
        ps = np.vstack((np.zeros(2), np.cumsum(terms, axis=0)))
        chains.append({"n": j, "row": l_j.copy(), "wcs_by_age": u, "terms": terms,
                       "partial_sums": ps, "vertex": ps[-1],
                       "ratio_u_peak": ratio(a_k, b, l_j) * u_pk})
        l_j = l_j @ a_inv
    _add_iterations(a_k, chains)
    lam = np.linalg.eigvals(a_k)
    return {"poles": [[float(z.real), float(z.imag)] for z in lam], "chains": chains}


def _add_iterations(a_k: np.ndarray, chains: list[dict]) -> None:
    """z_n = (A + BK) z_{n-1} + B u_n (4.52, 4.67): store A z_{n-1} and the step B u_n."""
    for prev, c in itertools.pairwise(chains):
        c["a_z_prev"] = a_k @ prev["vertex"]
        c["b_u"] = c["vertex"] - c["a_z_prev"]


def _draw_chains(ax, chains: list[dict], scale: np.ndarray) -> None:
    """Each WCS sum term by term (arrows head to tail from the origin) and the one-step
    iterations z_{n-1} -> A z_{n-1} (grey dashed) -> z_n (thick arrow)."""
    for j, c in enumerate(chains):
        col = WCS_COLOURS[c["n"] % len(WCS_COLOURS)]
        ps = c["partial_sums"] * scale
        big = np.linalg.norm(np.diff(ps, axis=0), axis=1) > 1e-3 * np.ptp(ps, axis=0).max()
        k = max(2, int(np.sum(big)))
        lw = 1.8 if c["n"] == 0 else 1.1
        ax.plot(ps[:, 0], ps[:, 1], color=col, lw=lw, alpha=0.85,
                label=f"WCS sum reaching $z_{c['n']}$")
        ax.quiver(ps[:k - 1, 0], ps[:k - 1, 1], np.diff(ps[:k, 0]), np.diff(ps[:k, 1]),
                  angles="xy", scale_units="xy", scale=1.0, color=col, width=0.0035,
                  headwidth=4, headlength=5, minlength=0, alpha=0.85)
        v = c["vertex"] * scale
        if "a_z_prev" in c:
            az = c["a_z_prev"] * scale
            prev = chains[j - 1]["vertex"] * scale
            ax.annotate("", az, prev, arrowprops={"arrowstyle": "->", "color": "0.35",
                                                   "ls": "--", "lw": 1.0})
            ax.annotate("", v, az, arrowprops={"arrowstyle": "-|>", "color": col, "lw": 2.4})
        ax.plot(*v, "o", color=col, ms=7, mec="k", zorder=5)
        out = v / max(np.linalg.norm(v), 1e-300)
        ax.annotate(f"$z_{c['n']}$", v, textcoords="offset points", xytext=tuple(14 * out),
                    ha="center", va="center", fontsize=12, color=col, weight="bold")


def _mrpi_panel(ax, model: CoMModel, tau: float, gains: Gains, kind: str) -> dict:
    a, b = model.discretise(tau)
    k_row = gains.row(model.model)
    a_k = closed_loop(a, b, k_row)
    verts = vertices(a_k, b, U_PEAK)
    extent = float(np.abs(verts).max(axis=0).max())
    eps = 0.03 * extent
    outer = outer_mrpi(a_k, segment(b, U_PEAK), eps)
    rak = {"vertices": outer.vertices, "alpha": outer.alpha, "s": outer.s, "eps": eps,
           "method": outer.method}
    if kind == "complex":
        chain = complex_vertex_chain(a_k, b, U_PEAK, np.array([1.0, 0.0]))
    else:
        chain = real_vertex_chain(a_k, b, U_PEAK)
    scale = np.array([1e3, 1e3])  # m -> mm, m/s -> mm/s
    closed = np.vstack((verts, verts[:1])) * scale
    ax.fill(closed[:, 0], closed[:, 1], color="0.85", zorder=0)
    ax.plot(closed[:, 0], closed[:, 1], color="0.3", lw=1.0, label="min. RPI set Z (analytic)")
    rv = np.vstack((rak["vertices"], rak["vertices"][:1])) * scale
    ax.plot(rv[:, 0], rv[:, 1], "k:", lw=1.6,
            label=f"Rakovic 2005 outer approx. ($\\epsilon$ = {1e3 * rak['eps']:.2g} mm, "
                  f"s = {rak['s']})")
    _draw_chains(ax, chain["chains"], scale)
    ax.plot([], [], color="0.35", ls="--", lw=1.0,
            label=r"one iteration: $z_{n-1} \to A_K z_{n-1}$ (dashed) $\to z_n$"
                  r" (+$B\hat u$, thick)")
    ax.set_xlabel(r"$\tilde c$ [mm]")
    ax.set_ylabel(r"$\dot{\tilde c}$ [mm/s]")
    ax.grid(alpha=0.3)
    q = np.linalg.eigvals(a_k)
    qtxt = ", ".join(f"{z.real:.2f}" if abs(z.imag) < 1e-12 else f"{z.real:.2f}{z.imag:+.2f}j"
                     for z in q)
    ax.set_title(f"poles {qtxt}\n$k$ = {gains.k:.3g}, $\\lambda$ = {gains.lam:.3g} s", fontsize=10)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2)
    return {**chain, "kind": kind, "k": gains.k, "lam": gains.lam,
            "poles": [[z.real, z.imag] for z in q], "a_k": a_k, "b": b, "u_peak": U_PEAK,
            "mrpi_vertices": verts, "rakovic": rak}


# --------------------------------------------------------------------------- figures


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


def fig_3_2(ctx: Context, out: Path) -> list[Path]:
    model = ctx.pcc()
    region = stable_region(model, ctx.tau)
    cap = pcc_caption_vertices(ctx.omega, ctx.tau)
    labels = [
        r"$\left(\dfrac{\cosh\omega\tau-1}{\cosh\omega\tau+1},\;"
        r"\dfrac{\cosh\omega\tau-1}{\omega\sinh\omega\tau}\right)$",
        r"$\left(1,\;\dfrac{\cosh\omega\tau-1}{\omega\sinh\omega\tau}\right)$",
        r"$\left(1,\;\dfrac{\cosh\omega\tau+1}{\omega\sinh\omega\tau}\right)$",
    ]
    fig, ax = plt.subplots(figsize=(9, 6.5), layout="constrained")
    verts = region.vertices
    ax.fill(verts[:, 0], verts[:, 1], color="#cfe3f5")
    _triangle(ax, verts)
    offsets = [(20, 45), (-230, 45), (-250, -45)]
    for v, lab, off in zip(cap, labels, offsets, strict=True):
        ax.plot(*v, "ko", ms=6)
        ax.annotate(f"{lab}\n= ({v[0]:.4g}, {v[1]:.4g})", v, textcoords="offset points",
                    xytext=off, fontsize=13, arrowprops={"arrowstyle": "-", "color": "0.5"},
                    bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9})
    _gain_axes(ax, model)
    ax.set_xlim(-0.05, 1.15)
    ax.set_ylim(verts[:, 1].min() - 0.35, verts[:, 1].max() + 0.3)
    ax.set_title(f"Figure 3.2: set of stable gains for {MODEL_LABEL['pcc']} "
                 f"($\\omega$ = {ctx.omega:.4g} 1/s, $\\tau$ = {1e3 * ctx.tau:g} ms)")
    data = {"figure": "3.2", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
            "axes": ["inv_k", "lam"], "triangle_vertices": verts, "caption_vertices": cap,
            "caption_labels": labels}
    return _save(fig, data, out, "fig3.2_stable_gains_pcc")


def fig_3_3(ctx: Context, out: Path) -> list[Path]:
    model = ctx.pdxp()
    region = stable_region(model, ctx.tau)
    cap = pdxp_caption_ranges(ctx.omega, ctx.gamma, ctx.tau)
    verts = region.vertices
    # match the Jury vertices to the caption: (1/k max, lam max), (., lam min), (1/k min, lam_v)
    i_hi = int(np.argmax(verts[:, 0]))
    i_lo_lam = int(np.argmin(verts[:, 1]))
    i_lo = int(np.argmin(verts[:, 0]))
    e = r"e^{\omega\tau}"
    eg = r"e^{-\gamma\tau}"
    s = r"(\gamma+\omega)"
    labels = {
        i_hi: (rf"$k^{{-1}}=\dfrac{{\gamma({eg}-{e})}}{{{s}(1-{e})}}$" "\n"
               rf"$\lambda=\dfrac{{\omega({e}-1)+\gamma({eg}-1)}}{{{s}(1-{e})}}$"),
        i_lo_lam: rf"$\lambda=-\dfrac{{\omega({e}+1)+\gamma({eg}+1)}}{{{s}(1+{e})}}$",
        i_lo: (rf"$k^{{-1}}=\dfrac{{\gamma(1-{e})({eg}-{e})}}{{{s}(1+{e})^2}}$" "\n"
               r"$\lambda=\lambda_v$"),
    }
    caption_points = {
        "inv_k_max_lam_max": [cap["inv_k"][1], cap["lam"][1]],
        "lam_min": [float(verts[i_lo_lam, 0]), cap["lam"][0]],
        "inv_k_min_lam_v": [cap["inv_k"][0], float(verts[i_lo, 1])],
    }
    fig, ax = plt.subplots(figsize=(9, 6.5), layout="constrained")
    ax.fill(verts[:, 0], verts[:, 1], color="#f6dcc4")
    _triangle(ax, verts)
    offsets = {i_hi: (-190, -240), i_lo_lam: (40, -25), i_lo: (20, 60)}
    for i, lab in labels.items():
        v = verts[i]
        ax.plot(*v, "ko", ms=6)
        ax.annotate(f"{lab}\n= ({v[0]:.4g}, {v[1]:.4g})", v, textcoords="offset points",
                    xytext=offsets[i], fontsize=12, arrowprops={"arrowstyle": "-", "color": "0.5"},
                    bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9})
    _gain_axes(ax, model)
    span = np.ptp(verts, axis=0)
    ax.set_xlim(verts[:, 0].min() - 0.08 * span[0], verts[:, 0].max() + 0.08 * span[0])
    ax.set_ylim(verts[:, 1].min() - 0.2 * span[1], verts[:, 1].max() + 0.12 * span[1])
    ax.set_title(f"Figure 3.3: set of stable gains for {MODEL_LABEL['pdxp']} ($\\omega$ = "
                 f"{ctx.omega:.4g} 1/s, $\\gamma$ = {ctx.gamma:g} 1/s, $\\tau$ = "
                 f"{1e3 * ctx.tau:g} ms)", fontsize=10)
    data = {"figure": "3.3", "model": "pdxp", "omega": ctx.omega, "gamma": ctx.gamma,
            "tau": ctx.tau, "axes": ["inv_k", "lam"], "triangle_vertices": verts,
            "caption_ranges": cap, "caption_points": caption_points,
            "lam_v": float(verts[i_lo, 1])}
    return _save(fig, data, out, "fig3.3_stable_gains_pdxp")


# poles chosen for the mRPI figures (placed exactly; every choice is checked to be stable, k > 0)
POLES_4_1 = {"positive": (0.45, 0.8), "opposite": (-0.5, 0.75)}
POLE_4_2 = (0.8, 0.6)  # modulus, angle [rad]


def gains_for_poles(model: CoMModel, tau: float, q1: complex, q2: complex) -> Gains:
    gains = place_poles(model, tau, q1, q2)
    region = stable_region(model, tau)
    if gains.k <= 0.0 or not region.contains(gains):
        raise ValueError(f"poles {q1}, {q2}: the placed gains {gains} are outside the region")
    return gains


def fig_4_1(ctx: Context, out: Path) -> list[Path]:
    model = ctx.pcc()
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.8), layout="constrained")
    panels = {}
    for ax, (kind, qs) in zip(axes, POLES_4_1.items(), strict=True):
        gains = gains_for_poles(model, ctx.tau, *qs)
        panels[kind] = _mrpi_panel(ax, model, ctx.tau, gains, kind)
    axes[0].set_title("both poles positive\n" + axes[0].get_title(), fontsize=10)
    axes[1].set_title("poles of opposite signs\n" + axes[1].get_title(), fontsize=10)
    fig.suptitle(f"Figure 4.1: minimum RPI sets of {MODEL_LABEL['pcc']}, real poles "
                 f"($\\tau$ = {1e3 * ctx.tau:g} ms, $\\hat u_{{peak}}$ = {1e3 * U_PEAK:g} mm)")
    data = {"figure": "4.1", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
            "units": "m, m/s (drawn in mm, mm/s)", "panels": panels}
    return _save(fig, data, out, "fig4.1_mrpi_real_poles")


def fig_4_2(ctx: Context, out: Path) -> list[Path]:
    model = ctx.pcc()
    q, th = POLE_4_2
    gains = gains_for_poles(model, ctx.tau, q * np.exp(1j * th), q * np.exp(-1j * th))
    fig, ax = plt.subplots(figsize=(7.5, 6.2), layout="constrained")
    panel = _mrpi_panel(ax, model, ctx.tau, gains, "complex")
    ax.set_title(f"Figure 4.2: minimum RPI set of {MODEL_LABEL['pcc']}, complex poles\n"
                 + ax.get_title(), fontsize=10)
    data = {"figure": "4.2", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
            "units": "m, m/s (drawn in mm, mm/s)", "panels": {"complex": panel}}
    return _save(fig, data, out, "fig4.2_mrpi_complex_poles")


def _draw_behaviours(ax, model: CoMModel, tau: float, x: np.ndarray, lam: np.ndarray) -> dict:
    xx, ll = np.meshgrid(x, lam)
    p = _poles_on_plane(model, tau, xx, ll)
    code = classify(p["tr"], p["det"])
    cmap = ListedColormap(BEHAVIOUR_COLOURS)
    norm = BoundaryNorm(np.arange(-0.5, 4.5), cmap.N)
    ext = (x[0], x[-1], lam[0], lam[-1])
    ax.imshow(np.where(p["stable"], code, np.nan), origin="lower", extent=ext, aspect="auto",
              cmap=cmap, norm=norm, interpolation="nearest")
    ax.imshow(np.where(p["stable"], np.nan, code), origin="lower", extent=ext, aspect="auto",
              cmap=cmap, norm=norm, interpolation="nearest", alpha=0.3)
    ax.contour(xx, ll, p["disc"], levels=[0.0], colors="k", linewidths=1.2, linestyles="--")
    real = np.where(p["disc"] >= 0, p["tr"], np.nan)
    ax.contour(xx, ll, real, levels=[0.0], colors="tab:red", linewidths=1.2, linestyles="-.")
    return {**p, "code": code}


def _behaviour_map(ctx: Context, out: Path, model: CoMModel, number: str,
                   stem: str) -> list[Path]:
    region = stable_region(model, ctx.tau)
    x, lam, _, _ = _plane(region.vertices, ctx.grid * 5)
    fig, ax = plt.subplots(figsize=(10, 6), layout="constrained")
    p = _draw_behaviours(ax, model, ctx.tau, x, lam)
    _triangle(ax, region.vertices, lw=2)
    inset = None
    neg = (p["code"] == 2) & p["stable"]
    if neg.any():  # the both-negative set is a sliver at the vertex of the double pole -1
        xx, ll = np.meshgrid(x, lam)
        cx, cl = xx[neg], ll[neg]
        span = np.array([np.ptp(x), np.ptp(lam)])
        half = np.maximum(2.0 * np.array([np.ptp(cx), np.ptp(cl)]), 0.03 * span)
        mid = np.array([cx.mean(), cl.mean()])
        zx = np.linspace(max(mid[0] - half[0], x[0]), mid[0] + half[0], 300)
        zl = np.linspace(mid[1] - half[1], mid[1] + half[1], 300)
        corner = [0.05, 0.55] if mid[0] > x.mean() else [0.6, 0.05]
        axi = ax.inset_axes([*corner, 0.38, 0.4])
        _draw_behaviours(axi, model, ctx.tau, zx, zl)
        _triangle(axi, region.vertices, lw=1.5)
        axi.set_xlim(zx[0], zx[-1])
        axi.set_ylim(zl[0], zl[-1])
        axi.tick_params(labelsize=7)
        axi.set_title("zoom: real negative poles", fontsize=8)
        ax.indicate_inset_zoom(axi, edgecolor="0.2")
        inset = {"inv_k": [zx[0], zx[-1]], "lam": [zl[0], zl[-1]]}
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(lam[0], lam[-1])
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in BEHAVIOUR_COLOURS]
    handles += [plt.Line2D([], [], color="k", ls="--"),
                plt.Line2D([], [], color="tab:red", ls="-."), plt.Line2D([], [], color="k", lw=2)]
    names = [f"{b} poles" for b in BEHAVIOURS]
    names += ["double pole (discriminant = 0)", "equal and opposite poles\n$q_1 = -q_2$",
              "stable set (Jury)"]
    ax.legend(handles, names, fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _gain_axes(ax, model)
    extra = f", $\\gamma$ = {model.gamma:g} 1/s" if model.gamma else ""
    ax.set_title(f"Figure {number}: map of behaviours for {MODEL_LABEL[model.model]} "
                 f"(poles of A+BK; faded: unstable; $\\tau$ = {1e3 * ctx.tau:g} ms{extra})",
                 fontsize=10)
    counts = {b: int(np.sum((p["code"] == i) & p["stable"])) for i, b in enumerate(BEHAVIOURS)}
    data = {"figure": number, "model": model.model, "omega": ctx.omega, "gamma": model.gamma,
            "tau": ctx.tau, "inv_k": x, "lam": lam, "behaviours": list(BEHAVIOURS),
            "code": p["code"], "stable": p["stable"].astype(int),
            "stable_counts": counts, "inset": inset, "triangle_vertices": region.vertices}
    return _save(fig, data, out, stem)


def fig_5_1(ctx: Context, out: Path) -> list[Path]:
    return _behaviour_map(ctx, out, ctx.pcc(), "5.1", "fig5.1_behaviours_pcc")


def fig_5_2(ctx: Context, out: Path) -> list[Path]:
    return _behaviour_map(ctx, out, ctx.pdxp(), "5.2", "fig5.2_behaviours_pdxp")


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


def fig_5_3(ctx: Context, out: Path) -> list[Path]:
    model = ctx.pcc()
    region = stable_region(model, ctx.tau)
    x, lam, xx, ll = _plane(region.vertices, ctx.grid * 4, pad=0.1)
    p = _poles_on_plane(model, ctx.tau, xx, ll)
    qs = np.round(np.arange(-1.0, 1.0001, 0.1), 10)
    fig, ax = plt.subplots(figsize=(9, 6.2), layout="constrained")
    cmap = plt.get_cmap("coolwarm")
    lines = []
    box = (x[0], x[-1], lam[0], lam[-1])
    for q in qs:
        c = pole_line(model, ctx.tau, q)
        seg = _clip_line(c, box)
        touch = double_pole_gain(model, ctx.tau, q)
        lines.append({"q": float(q), "coefficients": c, "segment": seg, "double_pole": touch})
        if seg is None:
            continue
        lw = 2.2 if abs(abs(q) - 1.0) < 1e-12 else 0.9
        ax.plot(seg[:, 0], seg[:, 1], color=cmap(0.5 * (q + 1.0)), lw=lw)
        if box[0] <= touch[0] <= box[1] and box[2] <= touch[1] <= box[3]:
            ax.plot(*touch, "o", color=cmap(0.5 * (q + 1.0)), ms=4, mec="k", mew=0.5)
    ax.contour(xx, ll, p["disc"], levels=[0.0], colors="k", linewidths=1.5, linestyles="--")
    _triangle(ax, region.vertices, lw=1.5, color="0.2")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(-1, 1))
    fig.colorbar(sm, ax=ax, label="given real pole $q$")
    ax.plot([], [], "k--", label="double pole curve (envelope of the lines)")
    ax.plot([], [], "o", color="0.6", mec="k", ms=4, label="tangent point (double pole $q$)")
    ax.plot([], [], color="0.2", label="stable set (lines $q = \\pm 1$ and det = 1)")
    ax.legend(fontsize=8, loc="upper right")
    _gain_axes(ax, model)
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(lam[0], lam[-1])
    ax.set_title(f"Figure 5.3: tangent lines for {MODEL_LABEL['pcc']}: the gains giving A+BK "
                 f"a pole q lie on a line\n(q = -1..1 by 0.1; $\\tau$ = {1e3 * ctx.tau:g} ms)",
                 fontsize=10)
    data = {"figure": "5.3", "model": "pcc", "omega": ctx.omega, "tau": ctx.tau,
            "line_form": "c[0] * inv_k + c[1] + c[2] * lam = 0", "lines": lines,
            "triangle_vertices": region.vertices}
    return _save(fig, data, out, "fig5.3_pole_lines_pcc")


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


LEVEL_FACTORS = (1.02, 1.05, 1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0)


def _level_panel(ax, model: CoMModel, tau: float, grid: int, sources: SourceBounds | None,
                 label: str, unit_scale: float = 1.0, unit: str = "") -> dict:
    region = stable_region(model, tau)
    pts, tris = _tri_grid(region.vertices, int(1.4 * grid))
    z = _values_at(model, tau, pts, sources)
    best = optimal_gains(model, tau, sources if sources is not None else SourceBounds(a_peak=1.0))
    value = best.pc_bound  # with a_peak = 1 and no other source, this is the minimal r
    levels = [value * f for f in LEVEL_FACTORS]
    tri = Triangulation(pts[:, 0], pts[:, 1], tris)
    zs = z * unit_scale
    fill = np.geomspace(value * unit_scale, 100.0 * value * unit_scale, 41)
    cf = ax.tricontourf(tri, zs, levels=fill, cmap="viridis_r", norm=LogNorm(), alpha=0.6,
                        extend="max")
    cs = ax.tricontour(tri, zs, levels=[v * unit_scale for v in levels], colors="k",
                       linewidths=0.9)
    ax.clabel(cs, fmt=lambda v: f"{v:.3g}", fontsize=7)
    _triangle(ax, region.vertices, lw=1.5)
    bx, bl = 1.0 / best.gains.k, best.gains.lam
    ax.plot(bx, bl, marker="*", color="tab:red", ms=15, mec="k", ls="none",
            label=f"optimal: $k$ = {best.gains.k:.3g}, $\\lambda$ = {best.gains.lam:.3g}\n"
                  f"{label} = {value * unit_scale:.4g}{unit}")
    ax.plot([], [], "k-", lw=0.9, label="levels: min x " + ", ".join(f"{f:g}" for f in
                                                                      LEVEL_FACTORS))
    ax.legend(fontsize=8, loc="upper left")
    _gain_axes(ax, model)
    cb = plt.colorbar(cf, ax=ax, ticks=[value * unit_scale * f for f in (1, 2, 5, 10, 20, 50,
                                                                         100)])
    cb.ax.set_yticklabels([f"{value * unit_scale * f:.3g}" for f in (1, 2, 5, 10, 20, 50, 100)])
    cb.set_label(f"{label}{' [' + unit.strip() + ']' if unit else ''} (log scale, clipped)")
    return {"model": model.model, "gamma": model.gamma, "tau": tau,
            "points": pts, "triangles": tris, "values": z, "levels": levels,
            "triangle_vertices": region.vertices,
            "optimal": {"k": best.gains.k, "lam": best.gains.lam, "inv_k": bx,
                        "value": value, "u_peak": best.u_peak}}


def fig_5_4(ctx: Context, out: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=(7.5, 5.8), layout="constrained")
    panel = _level_panel(ax, ctx.pcc(), ctx.tau, ctx.grid, None, "r")
    ax.set_title(f"Figure 5.4: level curves of the ratio $r = 1 + \\sum_i |K A_K^i B|$, "
                 f"{MODEL_LABEL['pcc']} ($\\tau$ = {1e3 * ctx.tau:g} ms)", fontsize=10)
    data = {"figure": "5.4", "omega": ctx.omega, "quantity": "r = 1 + sum_i |K A_K^i B|",
            **panel}
    return _save(fig, data, out, "fig5.4_ratio_levels_pcc")


def fig_5_5(ctx: Context, out: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=(7.5, 5.8), layout="constrained")
    panel = _level_panel(ax, ctx.pcc(), ctx.tau, ctx.grid, _sources(MAP_SOURCES),
                         r"$\tilde p_{c,peak}$", 1e3, " mm")
    ax.set_title(f"Figure 5.5: level curves of the cCoP tracking error bound, "
                 f"{MODEL_LABEL['pcc']} ($\\tau$ = {1e3 * ctx.tau:g} ms)\n"
                 f"sources: {_sources_text(MAP_SOURCES)}", fontsize=10)
    data = {"figure": "5.5", "omega": ctx.omega, "quantity": "cCoP bound (1 + r_K) u_peak(K) [m]",
            "sources": MAP_SOURCES, **panel}
    return _save(fig, data, out, "fig5.5_bound_levels_pcc")


def period_grid() -> np.ndarray:
    """Sampling periods of Fig. 5.6: 1 ms, then 10 ms to 300 ms by 10 ms [s]."""
    return np.concatenate(([0.001, 0.005], np.arange(1, 31) * 0.01))


def fig_5_6(ctx: Context, out: Path) -> list[Path]:
    model = ctx.pcc()
    taus = period_grid()
    fig, (ax, axk) = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
    curves = {}
    for (name, spec), col in zip(PERIOD_SOURCES.items(), ("tab:blue", "tab:red"), strict=True):
        src = _sources(spec)
        best = [optimal_gains(model, float(t), src, grid=20) for t in taus]
        bound = np.array([b.pc_bound for b in best])
        curves[name] = {"sources": spec, "bound": bound, "k": [b.gains.k for b in best],
                        "lam": [b.gains.lam for b in best]}
        ax.plot(1e3 * taus, 1e3 * bound, "o-", color=col, ms=3,
                label=f"{name}-dominated: {_sources_text(spec)}")
        axk.semilogy(1e3 * taus, [b.gains.k for b in best], "o-", color=col, ms=3,
                     label=f"$k$, {name}")
        axk.semilogy(1e3 * taus, [b.gains.lam for b in best], "s--", color=col, ms=3,
                     label=f"$\\lambda$ [s], {name}")
    ax.axvline(200, color="0.5", ls=":", lw=1)
    ax.set_xlabel(r"sampling period $\tau$ [ms]")
    ax.set_ylabel(r"optimal cCoP bound $\tilde p_{c,peak}$ [mm]")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("minimal cCoP tracking-error bound", fontsize=10)
    axk.set_xlabel(r"sampling period $\tau$ [ms]")
    axk.set_ylabel("optimal gains")
    axk.grid(alpha=0.3, which="both")
    axk.legend(fontsize=8)
    axk.set_title("optimal gains", fontsize=10)
    fig.suptitle(f"Figure 5.6: cCoP tracking error bound vs sampling period with optimal gains, "
                 f"{MODEL_LABEL['pcc']} ($\\omega$ = {ctx.omega:.4g} 1/s)")
    data = {"figure": "5.6", "model": "pcc", "omega": ctx.omega, "tau": taus, "curves": curves}
    return _save(fig, data, out, "fig5.6_bound_vs_period")


def _soft_stiff(ctx: Context, out: Path, number: str, sources: dict | None, stem: str,
                title: str) -> list[Path]:
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), layout="constrained")
    panels = {}
    for ax, (name, gamma) in zip(axes, (("soft", GAMMA_SOFT), ("stiff", GAMMA_STIFF)),
                                 strict=True):
        model = ctx.pdxp(gamma)
        if sources is None:
            panels[name] = _level_panel(ax, model, ctx.tau, ctx.grid, None, "r")
        else:
            panels[name] = _level_panel(ax, model, ctx.tau, ctx.grid, _sources(sources),
                                        r"$\tilde p_{c,peak}$", 1e3, " mm")
        ax.set_title(f"{name} ground, $\\gamma$ = {gamma:g} 1/s", fontsize=10)
    src = f"\nsources: {_sources_text(sources)}" if sources else ""
    fig.suptitle(f"Figure {number}: {title}, {MODEL_LABEL['pdxp']} ($\\tau$ = "
                 f"{1e3 * ctx.tau:g} ms){src}", fontsize=11)
    data = {"figure": number, "model": "pdxp", "omega": ctx.omega, "tau": ctx.tau,
            "sources": sources, "panels": panels}
    return _save(fig, data, out, stem)


def fig_5_11(ctx: Context, out: Path) -> list[Path]:
    return _soft_stiff(ctx, out, "5.11", None, "fig5.11_ratio_levels_soft_stiff",
                       "level curves of the ratio r with soft and stiff ground")


def fig_5_12(ctx: Context, out: Path) -> list[Path]:
    return _soft_stiff(ctx, out, "5.12", PDXP_SOURCES, "fig5.12_bound_levels_soft_stiff",
                       "level curves of the cCoP tracking error bound, soft and stiff ground")


COMPLIANCE_GAMMAS = (5.0, 10.0, 30.0, 100.0, 300.0)
COMPLIANCE_TAUS = (0.01, 0.05, 0.1, 0.2)


def _optimal_bound(model: CoMModel, tau: float, src: SourceBounds, failures: list) -> float:
    """Minimal cCoP bound, NaN (and the case listed in ``failures``) if the search raises."""
    try:
        return optimal_gains(model, tau, src, grid=16).pc_bound
    except ArithmeticError as exc:
        failures.append({"gamma": model.gamma, "tau": tau, "error": str(exc)})
        return float("nan")


def fig_5_13(ctx: Context, out: Path) -> list[Path]:
    src = _sources(PDXP_SOURCES)
    taus = np.concatenate(([0.001], np.arange(1, 13) * 0.025))
    gammas = np.geomspace(2.0, 1000.0, 12)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.2), layout="constrained")
    vs_tau, vs_gamma, failures = {}, {}, []
    cmap = plt.get_cmap("viridis")
    for i, gamma in enumerate(COMPLIANCE_GAMMAS):
        model = ctx.pdxp(gamma)
        b = np.array([_optimal_bound(model, float(t), src, failures) for t in taus])
        vs_tau[str(gamma)] = b
        ax1.plot(1e3 * taus, 1e3 * b, "o-", ms=3, color=cmap(i / (len(COMPLIANCE_GAMMAS) - 1)),
                 label=f"$\\gamma$ = {gamma:g} 1/s")
    for i, tau in enumerate(COMPLIANCE_TAUS):
        b = np.array([_optimal_bound(ctx.pdxp(float(g)), tau, src, failures) for g in gammas])
        vs_gamma[str(tau)] = b
        ax2.semilogx(gammas, 1e3 * b, "o-", ms=3, color=cmap(i / (len(COMPLIANCE_TAUS) - 1)),
                     label=f"$\\tau$ = {1e3 * tau:g} ms")
    ax1.set_xlabel(r"sampling period $\tau$ [ms]")
    ax2.set_xlabel(r"CoP convergence rate $\gamma$ [1/s] (soft $\leftarrow$ $\rightarrow$ stiff)")
    for ax in (ax1, ax2):
        ax.set_ylabel(r"optimal cCoP bound $\tilde p_{c,peak}$ [mm]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    ax1.set_title("against the sampling period", fontsize=10)
    ax2.set_title("against the compliance", fontsize=10)
    fig.suptitle(f"Figure 5.13: cCoP tracking error bound, compliance and sampling period, "
                 f"{MODEL_LABEL['pdxp']} with optimal gains\nsources: "
                 f"{_sources_text(PDXP_SOURCES)}", fontsize=11)
    data = {"figure": "5.13", "model": "pdxp", "omega": ctx.omega, "sources": PDXP_SOURCES,
            "tau": taus, "gamma": gammas, "bound_vs_tau": vs_tau, "bound_vs_gamma": vs_gamma,
            "failures": failures}
    if failures:
        print(f"Figure 5.13: warning: {len(failures)} optimal-gain searches failed "
              f"(gaps in the curves): {failures}")
    return _save(fig, data, out, "fig5.13_bound_vs_compliance_period")


FIGURES: dict[str, Callable[[Context, Path], list[Path]]] = {
    "3.2": fig_3_2, "3.3": fig_3_3, "4.1": fig_4_1, "4.2": fig_4_2,
    "5.1": fig_5_1, "5.2": fig_5_2, "5.3": fig_5_3, "5.4": fig_5_4, "5.5": fig_5_5,
    "5.6": fig_5_6, "5.11": fig_5_11, "5.12": fig_5_12, "5.13": fig_5_13,
}


def make_figures(out_dir: str | Path, omega: float = DEFAULT_OMEGA, tau: float = TAU_MAPS,
                 gamma: float = GAMMA, grid: int = GRID, only: list[str] | None = None,
                 quiet: bool = True) -> list[Path]:
    """Write the figures (all, or the thesis numbers in ``only``) into ``out_dir``; return the
    paths written (PNG and JSON per figure)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(FIGURES) if not only else list(only)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"figure: unknown {unknown}; valid choices: {', '.join(FIGURES)}")
    ctx = Context(omega=float(omega), tau=float(tau), gamma=float(gamma), grid=int(grid))
    paths: list[Path] = []
    for name in names:
        start = time.perf_counter()
        written = FIGURES[name](ctx, out)
        paths.extend(written)
        if not quiet:
            print(f"Figure {name}: {written[0].name} ({time.perf_counter() - start:.1f} s)")
    return paths


def _cmd_figures(args: argparse.Namespace) -> int:
    omega = args.omega
    if args.robot:
        import robots  # lazily: only the robot description, to read its omega

        omega = robots.load(args.robot).omega
    only = [s.strip() for s in args.only.split(",")] if args.only else None
    start = time.perf_counter()
    paths = make_figures(args.out, omega, args.tau, args.gamma, args.grid, only,
                         quiet=args.quiet)
    print(f"{len(paths)} files in {args.out} ({time.perf_counter() - start:.1f} s)")
    return 0


def add_commands(sub) -> None:
    """Register ``boundwalk figures`` on an argparse subparsers object."""
    p = sub.add_parser("figures", help="regenerate the thesis's figures (PNG + JSON data)")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--omega", type=float, default=DEFAULT_OMEGA,
                   help=f"natural frequency [1/s] (default {DEFAULT_OMEGA}, TALOS)")
    p.add_argument("--robot", help="take omega from this robot's description (e.g. talos, g1)")
    p.add_argument("--tau", type=float, default=TAU_MAPS,
                   help=f"period of the gain-plane figures [s] (default {TAU_MAPS})")
    p.add_argument("--gamma", type=float, default=GAMMA,
                   help=f"CoP lag of Figs. 3.3, 5.2 [1/s] (default {GAMMA})")
    p.add_argument("--grid", type=int, default=GRID, help=f"map points per axis ({GRID})")
    p.add_argument("--only", help=f"comma-separated figure numbers ({', '.join(FIGURES)})")
    p.add_argument("--quiet", action="store_true", help="no per-figure line")
    p.set_defaults(func=_cmd_figures)


if __name__ == "__main__":
    import sys

    from scenarios.cli import main

    sys.exit(main(["figures", *sys.argv[1:]]))
