"""The drawing of the thesis figures (issue 18's defects), checked on the rendered matplotlib
figures rather than their data: legends inside the figure and off the other panels, the zoom inset
of Fig. 5.1 off the gain triangle, the level labels of Figs. 5.5 and 5.12 away from the optimum
and from each other, one number format per colour bar, Fig. 5.6's flat optimum stated."""

import re

import numpy as np
import pytest
from matplotlib.path import Path

from scenarios.figures import compute
from scenarios.figures.thesis import FIGURES

CTX = compute.Context(omega=compute.DEFAULT_OMEGA, grid=30)


def drawn(name: str):
    entry = FIGURES[name]
    fig = entry.drawing()(entry.compute(CTX))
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


def _decimals(text: str) -> int | None:
    """Decimals of a fixed-point number, None if it is not one (an exponent, a 'g' format)."""
    m = re.fullmatch(r"-?\d+(?:\.(\d+))?", text.replace("\u2212", "-"))
    return None if m is None else len(m.group(1) or "")


@pytest.mark.parametrize("name", ["5.4", "5.5", "5.11", "5.12"])
def test_level_maps_one_number_format_and_labels_off_the_optimum(name):
    fig = drawn(name)
    r = fig.canvas.get_renderer()
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    maps = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(bars) == len(maps) == (2 if name in ("5.11", "5.12") else 1)
    for bar, ax in zip(bars, maps, strict=True):
        ticks = [t.get_text() for t in bar.get_yticklabels() if t.get_text()]
        assert len(ticks) == 7
        decimals = {_decimals(t) for t in ticks}
        assert len(decimals) == 1 and None not in decimals, ticks
        labels = [t for t in ax.texts if t.get_text()]
        assert len(labels) >= 3  # most levels labelled (the legend lists all of them)
        assert {_decimals(t.get_text()) for t in labels} == decimals  # the colour bar's format
        (star,) = [ln for ln in ax.lines if ln.get_marker() == "*"]
        centre = ax.transData.transform(np.column_stack(star.get_data()))[0]
        radius = 0.5 * star.get_markersize() * fig.dpi / 72.0
        boxes = [t.get_window_extent(r) for t in labels]
        for box in boxes:
            gap_x = max(box.x0 - centre[0], centre[0] - box.x1, 0.0)
            gap_y = max(box.y0 - centre[1], centre[1] - box.y1, 0.0)
            assert np.hypot(gap_x, gap_y) > radius + 5.0  # clear of the star
            assert _overlap(box, ax.get_legend().get_window_extent(r)) == 0.0
        for i, a in enumerate(boxes):
            assert all(_overlap(a, b) == 0.0 for b in boxes[i + 1:])


def test_period_figure_draws_the_canonical_lam_and_says_the_optimum_is_flat():
    fig = drawn("5.6")
    gains = fig.axes[1]
    assert "canonical" in gains.get_title() and "flat" in gains.get_title()
    d = FIGURES["5.6"].compute(CTX).data["curves"]["estimation"]
    name = r"$\lambda$ [s], estimation (canonical)"
    (line,) = [ln for ln in gains.lines if ln.get_label() == name]
    np.testing.assert_array_equal(line.get_ydata(), d["lam_canonical"])
    r = fig.canvas.get_renderer()
    box = gains.title.get_window_extent(r)
    assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1  # the title is not cut
