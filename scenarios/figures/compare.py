"""The figure of ``boundwalk compare``: every run's errors over time against its own bounds.

One panel per variable and axis; each run one colour, its error solid and its +- bound dashed in
the same colour (runs of other periods or budgets have other bounds). The y-range is set by the
largest bound and error, so a run that crossed its bound shows where.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from scenarios.figures.report_draw import save_png

__all__ = ["compare_figure", "draw_compare"]

COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def draw_compare(runs: list, path: Path) -> Path:
    """Draw ``runs`` (:class:`scenarios.compare.RunView`) into ``path`` (PNG); return it."""
    save_png(compare_figure(runs), path)
    return Path(path)


def compare_figure(runs: list) -> plt.Figure:
    """The figure: panel ``<var>_<axis> [unit]`` per variable and axis, in each a run's error
    (the first line of the run's colour) and its +- bound (the Z gauge: its upper bound 1)."""
    keys = list(dict.fromkeys(s.key for run in runs for s in run.series))
    axes = list(dict.fromkeys(s.axis for run in runs for s in run.series))
    fig, grid = plt.subplots(len(keys), len(axes), figsize=(6.5 * len(axes), 2.2 * len(keys)),
                             sharex=True, squeeze=False, layout="constrained")
    for i, key in enumerate(keys):
        for j, axis in enumerate(axes):
            ax = grid[i, j]
            top, unit, one_sided = 0.0, "", False
            for n, run in enumerate(runs):
                colour = COLOURS[n % len(COLOURS)]
                for s in run.series:
                    if (s.key, s.axis) != (key, axis):
                        continue
                    unit = s.unit
                    util = np.nanmax(np.abs(s.value)) / s.bound if s.bound > 0 else np.nan
                    ax.plot(s.t, s.value, color=colour, lw=0.9,
                            label=f"{run.label}: max/bound {util:.3f}")
                    bounds = [s.bound] if s.one_sided else [s.bound, -s.bound]
                    ax.hlines(bounds, s.t[0], s.t[-1], colors=colour, lw=0.9, linestyles="--")
                    top = max(top, s.bound, float(np.nanmax(np.abs(s.value))))
                    one_sided = s.one_sided
            ax.set_title(f"{key}_{axis} [{unit}]", fontsize=9)
            if top > 0:
                ax.set_ylim(-0.05 * top if one_sided else -1.15 * top, 1.15 * top)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="lower left", ncols=len(runs), framealpha=0.6)
    for ax in grid[-1]:
        ax.set_xlabel("simulated time [s]")
    fig.suptitle("errors (solid) against each run's +- bound (dashed, same colour): "
                 + ", ".join(f"{r.label} = {r.path.name}" for r in runs), fontsize=10)
    return fig
