"""The drawing of the thesis's figures (matplotlib, Agg): one ``fig_*`` per figure.

Each takes the :class:`~scenarios.figures.compute.FigureData` of its figure and returns the
matplotlib figure; nothing here computes a number that is written to a data file.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap

from scenarios.figures.chains import U_PEAK
from scenarios.figures.compute import (
    BEHAVIOURS,
    COMPLIANCE_GAMMAS,
    COMPLIANCE_TAUS,
    PDXP_SOURCES,
    FigureData,
    pdxp_caption_indices,
)

DPI = 120
WCS_COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:orange")
BEHAVIOUR_COLOURS = ("#8dd3c7", "#fdb462", "#bebada", "#80b1d3")
MODEL_LABEL = {"pcc": r"P$\to$C$\dot{\rm C}$", "pdxp": r"P$_{\rm d}\to$XP", "px": r"P$\to$X"}
MM = 1e3  # m -> mm: the figures are drawn in mm


def save_png(fig: plt.Figure, path) -> None:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _sources_text(spec: dict) -> str:
    parts = []
    if spec.get("a_peak"):
        parts.append(f"$\\hat a$ = {1e3 * spec['a_peak']:g} mm")
    for name, value in spec.get("est_peak", {}).items():
        unit, scale = ("mm/s", 1e3) if name == "cdot" else ("mm", 1e3)
        sym = {"c": "c", "cdot": r"\dot c", "xi": r"\xi", "pc": "p_c"}[name]
        parts.append(f"$\\hat {{{sym}}}$ = {scale * value:g} {unit}")
    return ", ".join(parts)


def _triangle(ax, verts: np.ndarray, **kw) -> None:
    closed = np.vstack((verts, verts[:1]))
    ax.plot(closed[:, 0], closed[:, 1], **{"color": "k", "lw": 1.5, **kw})


def _gain_axes(ax, model: str) -> None:
    ax.set_xlabel(r"$k^{-1}$")
    ax.set_ylabel(r"$\lambda$" + (" [s]" if model == "pcc" else ""))
    ax.grid(alpha=0.3)


def _label_vertex(ax, v, text: str, offset, fontsize: int) -> None:
    ax.plot(*v, "ko", ms=6)
    ax.annotate(f"{text}\n= ({v[0]:.4g}, {v[1]:.4g})", v, textcoords="offset points",
                xytext=offset, fontsize=fontsize, arrowprops={"arrowstyle": "-", "color": "0.5"},
                bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9})


# --------------------------------------------------------------------------- Figs. 3.2-3.3


def fig_3_2(fd: FigureData) -> plt.Figure:
    """Fig. 3.2: the stable triangle of P->CCdot, vertices labelled with the caption formulas."""
    d = fd.data
    verts = d["triangle_vertices"]
    fig, ax = plt.subplots(figsize=(9, 6.5), layout="constrained")
    ax.fill(verts[:, 0], verts[:, 1], color="#cfe3f5")
    _triangle(ax, verts)
    offsets = [(20, 45), (-230, 45), (-250, -45)]
    for v, lab, off in zip(d["caption_vertices"], d["caption_labels"], offsets, strict=True):
        _label_vertex(ax, v, lab, off, 13)
    _gain_axes(ax, "pcc")
    ax.set_xlim(-0.05, 1.15)
    ax.set_ylim(verts[:, 1].min() - 0.35, verts[:, 1].max() + 0.3)
    ax.set_title(f"Figure 3.2: set of stable gains for {MODEL_LABEL['pcc']} "
                 f"($\\omega$ = {d['omega']:.4g} 1/s, $\\tau$ = {1e3 * d['tau']:g} ms)")
    return fig


def _pdxp_caption_labels(verts: np.ndarray) -> dict[int, str]:
    """Fig. 3.3's caption formulas keyed by the index of the vertex they give."""
    i_hi, i_lo_lam, i_lo = pdxp_caption_indices(verts)
    e, eg, s = r"e^{\omega\tau}", r"e^{-\gamma\tau}", r"(\gamma+\omega)"
    return {
        i_hi: (rf"$k^{{-1}}=\dfrac{{\gamma({eg}-{e})}}{{{s}(1-{e})}}$" "\n"
               rf"$\lambda=\dfrac{{\omega({e}-1)+\gamma({eg}-1)}}{{{s}(1-{e})}}$"),
        i_lo_lam: rf"$\lambda=-\dfrac{{\omega({e}+1)+\gamma({eg}+1)}}{{{s}(1+{e})}}$",
        i_lo: (rf"$k^{{-1}}=\dfrac{{\gamma(1-{e})({eg}-{e})}}{{{s}(1+{e})^2}}$" "\n"
               r"$\lambda=\lambda_v$"),
    }


def fig_3_3(fd: FigureData) -> plt.Figure:
    """Fig. 3.3: the stable triangle of Pd->XP, vertices labelled with the caption formulas."""
    d = fd.data
    verts = d["triangle_vertices"]
    i_hi, i_lo_lam, i_lo = pdxp_caption_indices(verts)
    fig, ax = plt.subplots(figsize=(9, 6.5), layout="constrained")
    ax.fill(verts[:, 0], verts[:, 1], color="#f6dcc4")
    _triangle(ax, verts)
    offsets = {i_hi: (-190, -240), i_lo_lam: (40, -25), i_lo: (20, 60)}
    for i, lab in _pdxp_caption_labels(verts).items():
        _label_vertex(ax, verts[i], lab, offsets[i], 12)
    _gain_axes(ax, "pdxp")
    span = np.ptp(verts, axis=0)
    ax.set_xlim(verts[:, 0].min() - 0.08 * span[0], verts[:, 0].max() + 0.08 * span[0])
    ax.set_ylim(verts[:, 1].min() - 0.2 * span[1], verts[:, 1].max() + 0.12 * span[1])
    ax.set_title(f"Figure 3.3: set of stable gains for {MODEL_LABEL['pdxp']} ($\\omega$ = "
                 f"{d['omega']:.4g} 1/s, $\\gamma$ = {d['gamma']:g} 1/s, $\\tau$ = "
                 f"{1e3 * d['tau']:g} ms)", fontsize=10)
    return fig


# --------------------------------------------------------------------------- Figs. 4.1-4.2


def _draw_chain(ax, c: dict, prev: dict | None, scale: np.ndarray) -> None:
    """One WCS sum term by term (arrows head to tail from the origin) and the one-step
    iteration z_{n-1} -> A z_{n-1} (grey dashed) -> z_n (thick arrow) (4.52, 4.67)."""
    col = WCS_COLOURS[c["n"] % len(WCS_COLOURS)]
    ps = c["partial_sums"] * scale
    # arrows only while the terms are visible: the geometric tail would be a pile of heads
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
        ax.annotate("", az, prev["vertex"] * scale,
                    arrowprops={"arrowstyle": "->", "color": "0.35", "ls": "--", "lw": 1.0})
        ax.annotate("", v, az, arrowprops={"arrowstyle": "-|>", "color": col, "lw": 2.4})
    ax.plot(*v, "o", color=col, ms=7, mec="k", zorder=5)
    out = v / max(np.linalg.norm(v), 1e-300)
    ax.annotate(f"$z_{c['n']}$", v, textcoords="offset points", xytext=tuple(14 * out),
                ha="center", va="center", fontsize=12, color=col, weight="bold")


def _mrpi_panel(ax, p: dict) -> None:
    scale = np.array([MM, MM])  # m -> mm, m/s -> mm/s
    closed = np.vstack((p["mrpi_vertices"], p["mrpi_vertices"][:1])) * scale
    ax.fill(closed[:, 0], closed[:, 1], color="0.85", zorder=0)
    ax.plot(closed[:, 0], closed[:, 1], color="0.3", lw=1.0, label="min. RPI set Z (analytic)")
    rak = p["rakovic"]
    rv = np.vstack((rak["vertices"], rak["vertices"][:1])) * scale
    ax.plot(rv[:, 0], rv[:, 1], "k:", lw=1.6, label="Rakovic 2005 outer approx.")
    chains = p["chains"]
    for j, c in enumerate(chains):
        _draw_chain(ax, c, chains[j - 1] if j else None, scale)
    ax.plot([], [], color="0.35", ls="--", lw=1.0,
            label="one iteration: $z_{n-1} \\to A_K z_{n-1}$ (dashed)\n"
                  r"$\to z_n$ (+$B\hat u$, thick)")
    ax.set_xlabel(r"$\tilde c$ [mm]")
    ax.set_ylabel(r"$\dot{\tilde c}$ [mm/s]")
    ax.grid(alpha=0.3)
    qtxt = ", ".join(f"{re:.2f}" if abs(im) < 1e-12 else f"{re:.2f}{im:+.2f}j"
                     for re, im in p["poles"])
    ax.set_title(f"poles {qtxt}\n$k$ = {p['k']:.3g}, $\\lambda$ = {p['lam']:.3g} s; Rakovic: "
                 f"$\\epsilon$ = {1e3 * rak['eps']:.2g} mm, s = {rak['s']}", fontsize=10)


def _mrpi_legend(fig: plt.Figure, ax, ncol: int) -> None:
    """One legend for the figure, below its panels (constrained layout makes room for it): the
    entries are the same in every panel, the per-panel numbers are in the panel titles."""
    fig.legend(*ax.get_legend_handles_labels(), fontsize=8, loc="outside lower center",
               ncol=ncol)


def fig_4_1(fd: FigureData) -> plt.Figure:
    """Fig. 4.1: mRPI sets and worst-case sums, real poles (4.45-4.52)."""
    d = fd.data
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.8), layout="constrained")
    for ax, p in zip(axes, d["panels"].values(), strict=True):
        _mrpi_panel(ax, p)
    axes[0].set_title("both poles positive\n" + axes[0].get_title(), fontsize=10)
    axes[1].set_title("poles of opposite signs\n" + axes[1].get_title(), fontsize=10)
    _mrpi_legend(fig, axes[0], ncol=4)
    fig.suptitle(f"Figure 4.1: minimum RPI sets of {MODEL_LABEL['pcc']}, real poles "
                 f"($\\tau$ = {1e3 * d['tau']:g} ms, $\\hat u_{{peak}}$ = {1e3 * U_PEAK:g} mm)")
    return fig


def fig_4_2(fd: FigureData) -> plt.Figure:
    """Fig. 4.2: mRPI set and worst-case sums, complex poles (4.59-4.67)."""
    fig, ax = plt.subplots(figsize=(7.5, 6.2), layout="constrained")
    _mrpi_panel(ax, fd.data["panels"]["complex"])
    _mrpi_legend(fig, ax, ncol=2)
    ax.set_title(f"Figure 4.2: minimum RPI set of {MODEL_LABEL['pcc']}, complex poles\n"
                 + ax.get_title(), fontsize=10)
    return fig


# --------------------------------------------------------------------------- Figs. 5.1-5.3


def _behaviours(ax, x: np.ndarray, lam: np.ndarray, p: dict) -> None:
    """Behaviour regions (faded where unstable), the double-pole curve and the q1 = -q2 line."""
    xx, ll = np.meshgrid(x, lam)
    cmap = ListedColormap(BEHAVIOUR_COLOURS)
    norm = BoundaryNorm(np.arange(-0.5, 4.5), cmap.N)
    ext = (x[0], x[-1], lam[0], lam[-1])
    code = p["code"]
    ax.imshow(np.where(p["stable"], code, np.nan), origin="lower", extent=ext, aspect="auto",
              cmap=cmap, norm=norm, interpolation="nearest")
    ax.imshow(np.where(p["stable"], np.nan, code), origin="lower", extent=ext, aspect="auto",
              cmap=cmap, norm=norm, interpolation="nearest", alpha=0.3)
    ax.contour(xx, ll, p["disc"], levels=[0.0], colors="k", linewidths=1.2, linestyles="--")
    real = np.where(p["disc"] >= 0, p["tr"], np.nan)
    ax.contour(xx, ll, real, levels=[0.0], colors="tab:red", linewidths=1.2, linestyles="-.")


# inset corners tried in turn (axes fractions of the lower-left corner; size INSET_SIZE), and the
# room its tick labels (left, below) and title (above) take, in axes fractions
INSET_CORNERS = ((0.08, 0.56), (0.62, 0.56), (0.62, 0.08), (0.08, 0.08))
INSET_SIZE = (0.34, 0.36)
INSET_PAD = (0.07, 0.06, 0.05)


def inset_corner(x: np.ndarray, lam: np.ndarray, verts: np.ndarray,
                 avoid: tuple[float, float, float, float]) -> tuple[float, float]:
    """The first corner where the inset (with its labels) covers neither the gain triangle nor
    the zoomed box ``avoid`` (x0, x1, lam0, lam1); else the one covering the least triangle."""
    from matplotlib.path import Path
    from matplotlib.transforms import Bbox

    tri = Path(np.vstack((verts, verts[:1])), closed=True)
    to_x = lambda f: x[0] + f * (x[-1] - x[0])  # noqa: E731
    to_l = lambda f: lam[0] + f * (lam[-1] - lam[0])  # noqa: E731
    w, h = INSET_SIZE
    left, below, above = INSET_PAD
    gx, gl = np.meshgrid(np.linspace(x[0], x[-1], 60), np.linspace(lam[0], lam[-1], 60))
    inside = tri.contains_points(np.column_stack((gx.ravel(), gl.ravel())))
    best, covered = INSET_CORNERS[0], np.inf
    for fx, fl in INSET_CORNERS:
        box = Bbox([[to_x(fx - left), to_l(fl - below)], [to_x(fx + w), to_l(fl + h + above)]])
        zoomed = Bbox([[avoid[0], avoid[2]], [avoid[1], avoid[3]]])
        if not tri.intersects_bbox(box, filled=True) and not box.overlaps(zoomed):
            return fx, fl
        hit = ((gx.ravel() >= box.x0) & (gx.ravel() <= box.x1) & (gl.ravel() >= box.y0)
               & (gl.ravel() <= box.y1) & inside).sum()
        if hit < covered:
            best, covered = (fx, fl), hit
    return best


def _zoom_inset(ax, x: np.ndarray, lam: np.ndarray, zoom: dict, verts: np.ndarray) -> None:
    zx, zl = zoom["inv_k"], zoom["lam"]
    corner = inset_corner(x, lam, verts, (zx[0], zx[-1], zl[0], zl[-1]))
    axi = ax.inset_axes([*corner, *INSET_SIZE])
    _behaviours(axi, zx, zl, zoom["field"])
    _triangle(axi, verts, lw=1.5)
    axi.set_xlim(zx[0], zx[-1])
    axi.set_ylim(zl[0], zl[-1])
    axi.tick_params(labelsize=7)
    axi.set_title("zoom: real negative poles", fontsize=8)
    ax.indicate_inset_zoom(axi, edgecolor="0.2")


def behaviour_map(fd: FigureData) -> plt.Figure:
    """Figs. 5.1-5.2: map of behaviours of the poles of A + BK over the gain plane."""
    d = fd.data
    x, lam = d["inv_k"], d["lam"]
    fig, ax = plt.subplots(figsize=(10, 6), layout="constrained")
    _behaviours(ax, x, lam, fd.drawn["field"])
    _triangle(ax, d["triangle_vertices"], lw=2)
    if fd.drawn["zoom"] is not None:
        _zoom_inset(ax, x, lam, fd.drawn["zoom"], d["triangle_vertices"])
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(lam[0], lam[-1])
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in BEHAVIOUR_COLOURS]
    handles += [plt.Line2D([], [], color="k", ls="--"),
                plt.Line2D([], [], color="tab:red", ls="-."), plt.Line2D([], [], color="k", lw=2)]
    names = [f"{b} poles" for b in BEHAVIOURS]
    names += ["double pole (discriminant = 0)", "equal and opposite poles\n$q_1 = -q_2$",
              "stable set (Jury)"]
    ax.legend(handles, names, fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _gain_axes(ax, d["model"])
    extra = f", $\\gamma$ = {d['gamma']:g} 1/s" if d["gamma"] else ""
    ax.set_title(f"Figure {d['figure']}: map of behaviours for {MODEL_LABEL[d['model']]} "
                 f"(poles of A+BK; faded: unstable; $\\tau$ = {1e3 * d['tau']:g} ms{extra})",
                 fontsize=10)
    return fig


def fig_5_3(fd: FigureData) -> plt.Figure:
    """Fig. 5.3: lines of the gains giving a real pole q, tangent to the double-pole curve."""
    d, x, lam = fd.data, fd.drawn["inv_k"], fd.drawn["lam"]
    xx, ll = np.meshgrid(x, lam)
    fig, ax = plt.subplots(figsize=(9, 6.2), layout="constrained")
    cmap = plt.get_cmap("coolwarm")
    box = (x[0], x[-1], lam[0], lam[-1])
    for line in d["lines"]:
        q, seg, touch = line["q"], line["segment"], line["double_pole"]
        if seg is None:
            continue
        lw = 2.2 if abs(abs(q) - 1.0) < 1e-12 else 0.9  # q = +-1: the stability boundaries
        ax.plot(seg[:, 0], seg[:, 1], color=cmap(0.5 * (q + 1.0)), lw=lw)
        if box[0] <= touch[0] <= box[1] and box[2] <= touch[1] <= box[3]:
            ax.plot(*touch, "o", color=cmap(0.5 * (q + 1.0)), ms=4, mec="k", mew=0.5)
    ax.contour(xx, ll, fd.drawn["disc"], levels=[0.0], colors="k", linewidths=1.5,
               linestyles="--")
    _triangle(ax, d["triangle_vertices"], lw=1.5, color="0.2")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(-1, 1))
    fig.colorbar(sm, ax=ax, label="given real pole $q$")
    ax.plot([], [], "k--", label="double pole curve (envelope of the lines)")
    ax.plot([], [], "o", color="0.6", mec="k", ms=4, label="tangent point (double pole $q$)")
    ax.plot([], [], color="0.2", label="stable set (lines $q = \\pm 1$ and det = 1)")
    ax.legend(fontsize=8, loc="upper right")
    _gain_axes(ax, "pcc")
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(lam[0], lam[-1])
    ax.set_title(f"Figure 5.3: tangent lines for {MODEL_LABEL['pcc']}: the gains giving A+BK "
                 f"a pole q lie on a line\n(q = -1..1 by 0.1; $\\tau$ = {1e3 * d['tau']:g} ms)",
                 fontsize=10)
    return fig


# --------------------------------------------------------------------------- sweeps


def fig_5_6(fd: FigureData) -> plt.Figure:
    """Fig. 5.6: optimal cCoP bound and gains against the sampling period, P->CCdot."""
    d = fd.data
    taus = d["tau"]
    fig, (ax, axk) = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
    for (name, c), col in zip(d["curves"].items(), ("tab:blue", "tab:red"), strict=True):
        ax.plot(1e3 * taus, 1e3 * c["bound"], "o-", color=col, ms=3,
                label=f"{name}-dominated: {_sources_text(c['sources'])}")
        axk.semilogy(1e3 * taus, c["k"], "o-", color=col, ms=3, label=f"$k$, {name}")
        axk.semilogy(1e3 * taus, c["lam_canonical"], "s--", color=col, ms=3,
                     label=f"$\\lambda$ [s], {name} (canonical)")
        flat = np.abs(np.asarray(c["lam"]) - np.asarray(c["lam_canonical"])) > 1e-3
        if flat.any():  # the optimiser's lam where it is not the canonical one: a flat optimum
            axk.semilogy(1e3 * taus[flat], np.asarray(c["lam"])[flat], "x", color=col, ms=4,
                         alpha=0.5, label=f"$\\lambda$ [s], {name}: optimiser's (same bound)")
    ax.axvline(200, color="0.5", ls=":", lw=1)  # the estimation-dominated bound is flat up to it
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
    axk.set_title(f"optimal gains; canonical $\\lambda$: the smallest within a relative "
                  f"{d['lam_rel']:g} of the optimal bound\n(estimation-dominated: the optimum is "
                  "flat in $\\lambda$, an interval of $\\lambda$ gives one bound)", fontsize=9)
    fig.suptitle(f"Figure 5.6: cCoP tracking error bound vs sampling period with optimal gains, "
                 f"{MODEL_LABEL['pcc']} ($\\omega$ = {d['omega']:.4g} 1/s)")
    return fig


def fig_5_13(fd: FigureData) -> plt.Figure:
    """Fig. 5.13: optimal cCoP bound against the period and the compliance, Pd->XP."""
    d = fd.data
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.2), layout="constrained")
    cmap = plt.get_cmap("viridis")
    for i, gamma in enumerate(COMPLIANCE_GAMMAS):
        ax1.plot(1e3 * d["tau"], 1e3 * d["bound_vs_tau"][str(gamma)], "o-", ms=3,
                 color=cmap(i / (len(COMPLIANCE_GAMMAS) - 1)), label=f"$\\gamma$ = {gamma:g} 1/s")
    for i, tau in enumerate(COMPLIANCE_TAUS):
        ax2.semilogx(d["gamma"], 1e3 * d["bound_vs_gamma"][str(tau)], "o-", ms=3,
                     color=cmap(i / (len(COMPLIANCE_TAUS) - 1)),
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
    return fig
