"""The drawing of the level maps, Figs. 5.4-5.5 and 5.11-5.12 (matplotlib, Agg).

Level curves of the ratio r (or of the cCoP bound) over the stable gain triangle, the optimum
starred. The level labels are placed once the layout is final, on each curve where they overlap
neither the optimum's star, the legend nor another label; the colour bar and the labels print
their numbers in one fixed-point format per panel.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.ticker import NullFormatter
from matplotlib.tri import Triangulation

from scenarios.figures.compute import GAMMA_SOFT, GAMMA_STIFF, LEVEL_FACTORS, MAP_SOURCES
from scenarios.figures.draw import MM, MODEL_LABEL, FigureData, _gain_axes, _sources_text, _triangle

BOUND_LABEL = (r"$\tilde p_{c,peak}$", MM, " mm")  # label, scale and unit of the bound maps
COLOURBAR_FACTORS = (1, 2, 5, 10, 20, 50, 100)  # colour bar ticks, multiples of the minimum
LABEL_PT = 7  # font size of the level labels [pt]
STAR_CLEARANCE = 26.0  # [px] between a label's box and the optimum's star


def number_format(smallest: float) -> str:
    """One fixed-point format for a panel's numbers: two significant digits at ``smallest``."""
    decimals = max(0, 1 - math.floor(math.log10(abs(smallest)))) if smallest else 0
    return f"{{:.{decimals}f}}"


def _level_panel(ax, p: dict, label: str, unit_scale: float = 1.0, unit: str = "") -> dict:
    """Level curves of r (or of the bound) over the triangle, the optimum starred (ch. 5); returns
    what :func:`label_levels` needs once the layout is final."""
    opt = p["optimal"]
    value = opt["value"] * unit_scale
    fmt = number_format(value)
    tri = Triangulation(p["points"][:, 0], p["points"][:, 1], p["triangles"])
    zs = p["values"] * unit_scale
    # log colours clipped at 100x the minimum: near the unstable edges r grows without bound
    fill = np.geomspace(value, 100.0 * value, 41)
    cf = ax.tricontourf(tri, zs, levels=fill, cmap="viridis_r", norm=LogNorm(), alpha=0.6,
                        extend="max")
    cs = ax.tricontour(tri, zs, levels=[v * unit_scale for v in p["levels"]], colors="k",
                       linewidths=0.9)
    _triangle(ax, p["triangle_vertices"], lw=1.5)
    ax.plot(opt["inv_k"], opt["lam"], marker="*", color="tab:red", ms=15, mec="k", ls="none",
            label=f"optimal: $k$ = {opt['k']:.3g}, $\\lambda$ = {opt['lam']:.3g}\n"
                  f"{label} = {value:.4g}{unit}")
    ax.plot([], [], "k-", lw=0.9, label="levels: min x " + ", ".join(f"{f:g}" for f in
                                                                      LEVEL_FACTORS))
    ax.legend(fontsize=8, loc="upper left")
    _gain_axes(ax, p["model"])
    cb = plt.colorbar(cf, ax=ax, ticks=[value * f for f in COLOURBAR_FACTORS])
    cb.ax.minorticks_off()
    cb.ax.yaxis.set_minor_formatter(NullFormatter())
    cb.ax.set_yticklabels([fmt.format(value * f) for f in COLOURBAR_FACTORS])
    cb.set_label(f"{label}{' [' + unit.strip() + ']' if unit else ''} (log scale, clipped)")
    return {"ax": ax, "cs": cs, "star": (opt["inv_k"], opt["lam"]), "fmt": fmt}


def _label_box(xy: np.ndarray, text: str, px_per_pt: float) -> np.ndarray:
    """Half width and half height [px] of a label of ``text`` centred at ``xy`` (a bound on the
    rotated text's box: the larger of its width and height both ways, plus a margin)."""
    w = 0.62 * LABEL_PT * len(text) * px_per_pt
    h = 1.2 * LABEL_PT * px_per_pt
    half = 0.5 * max(w, h) + 3.0
    return np.array([half, 0.5 * min(w, h) + 0.5 * half])


def label_levels(fig: plt.Figure, panels: list[dict]) -> None:
    """Label each level curve once, where the label overlaps neither the optimum's star, the
    legend, the axes' edges, another level's curve nor a label already placed; on the curve, the
    point in the direction of the triangle's interior from the optimum is preferred (the levels
    spread out there)."""
    fig.draw_without_rendering()  # the final layout: display coordinates are now those drawn
    px_per_pt = fig.dpi / 72.0
    r = fig.canvas.get_renderer()
    for pan in panels:
        ax, cs, fmt = pan["ax"], pan["cs"], pan["fmt"]
        to_px = ax.transData.transform
        star = to_px(np.array([pan["star"]]))[0]
        frame = ax.get_window_extent(r)
        leg = ax.get_legend().get_window_extent(r)
        centre = to_px(np.array([np.mean(cs.get_paths()[-1].vertices, axis=0)]))[0] \
            if len(cs.get_paths()[-1].vertices) else star + 1.0
        prefer = np.arctan2(*(centre - star)[::-1])
        placed: list[tuple[np.ndarray, np.ndarray]] = []
        where, which = [], []
        curves = [to_px(path.vertices) for path in cs.get_paths()]
        for j, (level, path) in enumerate(zip(cs.levels, cs.get_paths(), strict=True)):
            if not len(path.vertices):
                continue
            text = fmt.format(level)
            pts = to_px(path.vertices)
            half = _label_box(pts[0], text, px_per_pt)
            d = pts - star
            ok = (np.abs(d[:, 0]) > half[0] + STAR_CLEARANCE) | \
                 (np.abs(d[:, 1]) > half[1] + STAR_CLEARANCE)
            ok &= (pts[:, 0] - half[0] > frame.x0) & (pts[:, 0] + half[0] < frame.x1)
            ok &= (pts[:, 1] - half[1] > frame.y0) & (pts[:, 1] + half[1] < frame.y1)
            ok &= ~((pts[:, 0] + half[0] > leg.x0) & (pts[:, 0] - half[0] < leg.x1)
                    & (pts[:, 1] + half[1] > leg.y0) & (pts[:, 1] - half[1] < leg.y1))
            for xy, hh in placed:
                ok &= (np.abs(pts[:, 0] - xy[0]) > half[0] + hh[0]) | \
                      (np.abs(pts[:, 1] - xy[1]) > half[1] + hh[1])
            others = [c for m, c in enumerate(curves) if m != j and len(c)]
            if others and ok.any():  # no other level's curve through the label
                o, core = np.vstack(others), 0.55 * half  # the glyphs, not the rotation bound
                for i in np.flatnonzero(ok):
                    ok[i] = not np.any((np.abs(o[:, 0] - pts[i, 0]) < core[0])
                                       & (np.abs(o[:, 1] - pts[i, 1]) < core[1]))
            if not ok.any():
                continue  # no room on this curve: the legend lists every level
            turn = np.abs(np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - prefer))))
            i = int(np.argmin(np.where(ok, turn, np.inf)))
            placed.append((pts[i], half))
            where.append(path.vertices[i])
            which.append(level)
        if where:
            ax.clabel(cs, levels=which, manual=where, fmt=lambda v, f=fmt: f.format(v),
                      fontsize=LABEL_PT, inline=True)


def fig_5_4(fd: FigureData) -> plt.Figure:
    """Fig. 5.4: level curves of the ratio r, P->CCdot."""
    fig, ax = plt.subplots(figsize=(7.5, 5.8), layout="constrained")
    pan = _level_panel(ax, fd.data, "r")
    ax.set_title(f"Figure 5.4: level curves of the ratio $r = 1 + \\sum_i |K A_K^i B|$, "
                 f"{MODEL_LABEL['pcc']} ($\\tau$ = {1e3 * fd.data['tau']:g} ms)", fontsize=10)
    label_levels(fig, [pan])
    return fig


def fig_5_5(fd: FigureData) -> plt.Figure:
    """Fig. 5.5: level curves of the cCoP tracking error bound, P->CCdot."""
    fig, ax = plt.subplots(figsize=(7.5, 5.8), layout="constrained")
    pan = _level_panel(ax, fd.data, *BOUND_LABEL)
    ax.set_title(f"Figure 5.5: level curves of the cCoP tracking error bound, "
                 f"{MODEL_LABEL['pcc']} ($\\tau$ = {1e3 * fd.data['tau']:g} ms)\n"
                 f"sources: {_sources_text(MAP_SOURCES)}", fontsize=10)
    label_levels(fig, [pan])
    return fig


def _soft_stiff(fd: FigureData, title: str) -> plt.Figure:
    """Figs. 5.11-5.12: a soft-ground and a stiff-ground level panel side by side."""
    d = fd.data
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), layout="constrained")
    panels = []
    for ax, (name, gamma) in zip(axes, (("soft", GAMMA_SOFT), ("stiff", GAMMA_STIFF)),
                                 strict=True):
        if d["sources"] is None:
            panels.append(_level_panel(ax, d["panels"][name], "r"))
        else:
            panels.append(_level_panel(ax, d["panels"][name], *BOUND_LABEL))
        ax.set_title(f"{name} ground, $\\gamma$ = {gamma:g} 1/s", fontsize=10)
    src = f"\nsources: {_sources_text(d['sources'])}" if d["sources"] else ""
    fig.suptitle(f"Figure {d['figure']}: {title}, {MODEL_LABEL['pdxp']} ($\\tau$ = "
                 f"{1e3 * d['tau']:g} ms){src}", fontsize=11)
    label_levels(fig, panels)
    return fig


def fig_5_11(fd: FigureData) -> plt.Figure:
    return _soft_stiff(fd, "level curves of the ratio r with soft and stiff ground")


def fig_5_12(fd: FigureData) -> plt.Figure:
    return _soft_stiff(fd, "level curves of the cCoP tracking error bound, soft and stiff ground")
