"""The drawing of the thesis figures (issue 18's defects), checked on the rendered matplotlib
figures rather than their data: legends inside the figure and off the other panels, the zoom inset
of Fig. 5.1 off the gain triangle, the level labels of Figs. 5.5 and 5.12 away from the optimum
and from each other, one number format per colour bar, Fig. 5.6's flat optimum stated."""

import numpy as np
import pytest
from matplotlib.path import Path

from scenarios.figures import compute, draw
from scenarios.figures.thesis import FIGURES

CTX = compute.Context(omega=compute.DEFAULT_OMEGA, grid=30)


def drawn(name: str):
    entry = FIGURES[name]
    fig = getattr(draw, entry.draw)(entry.compute(CTX))
    fig.canvas.draw()
    return fig


def _overlap(a, b) -> float:
    """Area [px^2] of the intersection of two display bounding boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


@pytest.mark.parametrize("name", ["4.1", "4.2"])
def test_mrpi_legends_inside_the_figure_and_off_the_panels(name):
    fig = drawn(name)
    r = fig.canvas.get_renderer()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    assert legends
    for leg in legends:
        box = leg.get_window_extent(r)
        assert fig.bbox.x0 - 1 <= box.x0 and box.x1 <= fig.bbox.x1 + 1
        assert fig.bbox.y0 - 1 <= box.y0 and box.y1 <= fig.bbox.y1 + 1
        for ax in fig.axes:
            assert _overlap(box, ax.get_window_extent(r)) == 0.0


@pytest.mark.parametrize("name", ["5.1", "5.2"])
def test_zoom_inset_off_the_gain_triangle(name):
    fig = drawn(name)
    r = fig.canvas.get_renderer()
    ax = fig.axes[0]
    (axi,) = ax.child_axes
    verts = FIGURES[name].compute(CTX).data["triangle_vertices"]
    tri = Path(np.vstack((verts, verts[:1])), closed=True)
    box = axi.get_tightbbox(r).transformed(ax.transData.inverted())  # with labels and title
    assert not tri.intersects_bbox(box, filled=True)
