"""The drawing of a run's report (matplotlib, Agg): the figures of ``boundwalk report``.

Each function takes the loaded run (``report_data.load_run``) and the data its figure shows, and
returns the matplotlib figure; the numbers are all in ``scenarios.figures.report_data``.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from scenarios.figures.report_data import LEVELS

DPI = 110
UNITS = {"c": "m", "cdot": "m/s", "xi": "m", "pc": "m", "pc_des": "m"}
LABELS = {"c": r"$\tilde c$", "cdot": r"$\dot{\tilde c}$", "xi": r"$\tilde\xi$",
          "pc": r"$\tilde p_c$", "pc_des": r"$\tilde p_{c,des}$"}
PATH_STYLE = {
    "CoM": ("tab:blue", "-", 1.4), "CoM reference": ("tab:blue", ":", 1.0),
    "DCM": ("tab:purple", "-", 1.4), "DCM reference": ("tab:purple", ":", 1.0),
    "cCoP realised": ("tab:green", "-", 1.0), "cCoP reference": ("tab:green", ":", 1.0),
    "cCoP commanded": ("tab:orange", "-", 0.6), "cCoP desired (input)": ("tab:orange", "-", 0.6),
}


def save_png(fig: plt.Figure, path) -> None:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _title(run: dict) -> str:
    scenario = run["scenario"]
    return (f"{scenario.name}: model {run['model']}, "
            f"tau = {1e3 * scenario.tau:g} ms, k = {run['certificate']['k']:.4g}, "
            f"lam = {run['certificate']['lam']:.4g}, u_peak = "
            f"{1e3 * run['certificate']['u_peak']:.4g} mm")


def _error_panel(ax, t: np.ndarray, e: np.ndarray, b: float, title: str, unit: str) -> None:
    """One error series inside its +- bound band (the certificate's bounds, eqs. 4.9-4.14)."""
    ax.fill_between(t, -b, b, color="tab:red", alpha=0.12, lw=0, label="$\\pm$ bound")
    ax.axhline(b, color="tab:red", lw=0.8)
    ax.axhline(-b, color="tab:red", lw=0.8)
    ax.plot(t, e, color="tab:blue", lw=0.9, label="error")
    util = float(np.max(np.abs(e)) / b) if b > 0 else float("nan")
    ax.set_title(f"{title}: max |error| / bound = {util:.3f}", fontsize=9)
    ax.set_ylabel(f"[{unit}]")
    ax.set_ylim(-1.15 * b, 1.15 * b) if b > 0 else None
    ax.grid(alpha=0.3)


def errors_vs_time(run: dict) -> plt.Figure:
    """Each tracking error over time, one row per variable and one column per axis."""
    keys, axes = run["keys"], run["axes"]
    bounds = run["certificate"]["bounds"]
    fig, grid = plt.subplots(len(keys), len(axes), figsize=(6.5 * len(axes), 2.3 * len(keys)),
                             sharex=True, squeeze=False, layout="constrained")
    for i, key in enumerate(keys):
        for j, a in enumerate(axes):
            t = run["t"] if key == run["input_key"] else run["t_state"]
            _error_panel(grid[i][j], t, run["per_axis"][a]["errors"][key], float(bounds[key]),
                         f"{LABELS.get(key, key)} ({a})", UNITS.get(key, ""))
            if i == len(keys) - 1:
                grid[i][j].set_xlabel("time [s]")
    grid[0][0].legend(fontsize=8, loc="upper right")
    fig.suptitle("Tracking errors and their bounds\n" + _title(run), fontsize=10)
    return fig


def fig_5_10(run: dict, data: dict) -> plt.Figure:
    """Thesis Fig. 5.10: cumulated time of each tracking error size relative to its bound."""
    fig, axes = plt.subplots(1, len(run["axes"]), figsize=(6.2 * len(run["axes"]), 4.6),
                             squeeze=False, layout="constrained")
    colours = plt.get_cmap("tab10")
    for j, a in enumerate(run["axes"]):
        ax = axes[0][j]
        for i, key in enumerate(run["keys"]):
            d = data["variables"][f"{key}_{a}"]
            ax.plot(LEVELS, 100.0 * d["fraction"], color=colours(i), lw=1.6,
                    label=f"{LABELS.get(key, key)} (max {d['max_utilisation']:.3f})")
        ax.set_xlabel("error size relative to its bound, $s$ = |error| / bound")
        ax.set_ylabel("time with |error| / bound $\\geq s$ [% of the run]")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"axis {a}", fontsize=10)
    fig.suptitle(f"Figure 5.10: cumulated time of each tracking error size "
                 f"({data['duration_s']:.3g} s, {len(run['t'])} feedback ticks)\n" + _title(run),
                 fontsize=10)
    return fig


def _zoom_com(ax, pths: dict) -> None:
    """Inset on the CoM and DCM paths when they are much smaller than the whole view."""
    small = [p for n, p in pths.items() if n.startswith(("CoM", "DCM"))]
    if not small or not pths:
        return
    every = np.vstack(list(pths.values()))
    sm = np.vstack(small)
    span_all, span_small = np.ptp(every, axis=0).max(), np.ptp(sm, axis=0).max()
    if not span_all > 0 or span_small > 0.2 * span_all:
        return
    mid, half = 0.5 * (sm.min(axis=0) + sm.max(axis=0)), 0.6 * max(span_small, 1e-9)
    axi = ax.inset_axes([0.03, 0.03, 0.36, 0.36])
    for name in pths:
        if name.startswith(("CoM", "DCM")):
            col, ls, lw = PATH_STYLE.get(name, ("k", "-", 1.0))
            axi.plot(pths[name][:, 0], pths[name][:, 1], color=col, ls=ls, lw=lw)
    axi.set_xlim(mid[0] - half, mid[0] + half)
    axi.set_ylim(mid[1] - half, mid[1] + half)
    axi.set_aspect("equal")
    axi.tick_params(labelsize=6)
    axi.set_title("CoM and DCM (zoom)", fontsize=7)
    axi.ticklabel_format(style="sci", scilimits=(-2, 2))


def _supports(ax, supports: dict) -> None:
    for polys, style, label in ((supports["nominal"], {"color": "0.4", "ls": "-", "lw": 1.0},
                                 "support polygon (nominal)"),
                                (supports["tightened"], {"color": "tab:red", "ls": "--",
                                                         "lw": 1.0},
                                 "support polygon (tightened by the cCoP bound)")):
        for i, p in enumerate(polys):
            closed = np.vstack((p, p[:1]))
            ax.plot(closed[:, 0], closed[:, 1], **style, label=label if i == 0 else None)


def _extent(data: dict) -> tuple[float, float]:
    """Width and height [m] of everything the top view draws."""
    pts = [p for p in data["paths"].values()] + [np.asarray(data["footsteps"]).reshape(-1, 2)]
    pts += [p for polys in data["supports"].values() for p in polys]
    pts = np.vstack([p for p in pts if len(p)]) if any(len(p) for p in pts) else np.zeros((1, 2))
    return float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1]))


def top_view(run: dict, data: dict) -> plt.Figure:
    """Footsteps, support polygons (nominal, tightened), CoM, DCM and cCoP paths from above."""
    extent = _extent(data)
    ratio = float(np.clip(extent[1] / max(extent[0], 1e-9), 0.1, 1.2))  # height / width
    fig, ax = plt.subplots(figsize=(10, 9.5 * ratio + 1.9), layout="constrained")
    _supports(ax, data["supports"])
    steps = data["footsteps"]
    if len(steps):
        ax.plot(steps[:, 0], steps[:, 1], "ks", ms=7, mfc="none", label="footsteps (taken)")
        for i, s in enumerate(steps):  # one label per step, away from the walk's centre line
            up = s[1] >= np.median(steps[:, 1])
            ax.annotate(str(i), s, textcoords="offset points", xytext=(0, 9 if up else -9),
                        ha="center", va="bottom" if up else "top", fontsize=7)
    pths = data["paths"]
    for name, p in pths.items():
        col, ls, lw = PATH_STYLE.get(name, ("k", "-", 1.0))
        z = 3 if name.startswith(("CoM", "DCM")) else 2  # the small CoM/DCM paths on top
        ax.plot(p[:, 0], p[:, 1], color=col, ls=ls, lw=lw, label=name, zorder=z)
        if ls == "-":
            ax.plot(*p[0], "o", color=col, ms=4, zorder=z)
    _zoom_com(ax, pths)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="box")  # the axes fit the walk: no empty y-range
    ax.grid(alpha=0.3)
    fig.legend(fontsize=8, loc="outside lower center", ncol=4)
    absent = [f"no {name} in the log" for name in ("footsteps", "supports") if not run[name]]
    extra = f" ({'; '.join(absent)})" if absent else ""
    ax.set_title("Top view: CoM, DCM and cCoP paths" + extra + "\n" + _title(run), fontsize=9)
    return fig
