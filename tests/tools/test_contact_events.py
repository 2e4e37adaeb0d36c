"""tools.contact_events: where the worst zero-order-hold tick falls against the touch-downs."""

import numpy as np

from tools.contact_events import _cell, worst_tick_offset


def test_worst_tick_offset_is_its_start_minus_the_nearest_touch_down():
    ticks = np.arange(0.0, 1.0, 0.02)
    zoh = np.full(ticks.size, 1e-4)
    zoh[24] = 2e-3  # the tick [0.48, 0.50) holds the largest error
    down = np.array([0.1, 0.486, 0.9])
    assert np.isclose(worst_tick_offset(ticks, zoh, down), 0.48 - 0.486)


def test_worst_tick_offset_without_touch_downs_or_ticks_is_none_and_shown_as_a_dash():
    assert worst_tick_offset(np.arange(3.0), np.ones(3), np.zeros(0)) is None
    assert worst_tick_offset(np.zeros(0), np.zeros(0), np.ones(2)) is None
    assert _cell({"zoh_max_from_td": None}, "zoh_max_from_td", 1e3, 0) == "-"
    assert _cell({"zoh_max_from_td": -0.0061}, "zoh_max_from_td", 1e3, 0) == "-6"
