"""A progress bar in simulated seconds with the real-time factor (tqdm); silent with --quiet.

The factor is the loop's: its clock starts at :meth:`Progress.start`, which the plant calls when
its loop begins (loading the robot and settling it are not the loop), and the plant's summary
counts from the same instant, so the bar and summary.json give the same factor.
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm

__all__ = ["Progress"]

EVERY = 0.1  # s of simulated time between refreshes


class Progress:
    """Progress over ``duration`` simulated seconds; ``clock`` (seconds) is for the tests."""

    def __init__(self, duration: float, quiet: bool = False, clock=time.perf_counter):
        self._clock = clock
        self._start = clock()
        self._bar = None if quiet else tqdm(
            total=round(duration, 3), unit="sim s", file=sys.stderr, leave=False,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s {postfix}")
        self._shown = 0.0
        self.real_time_factor = 0.0  # the last one shown (computed also when quiet)

    def start(self) -> float:
        """Start the loop's clock now; return the instant (the summary's wall time starts
        there too)."""
        self._start = self._clock()
        return self._start

    def due(self, sim_time: float) -> bool:
        """Whether :meth:`update` at ``sim_time`` reports it (shown, or counted when quiet)."""
        # the tolerance: 1.0 - 0.9 is just below 0.1 in floating point
        return sim_time - self._shown >= EVERY - 1e-9

    def update(self, sim_time: float) -> None:
        if not self.due(sim_time):
            return
        self.real_time_factor = sim_time / max(self._clock() - self._start, 1e-9)
        if self._bar is not None:
            self._bar.update(round(sim_time - self._shown, 3))
            self._bar.set_postfix_str(f"RTF {self.real_time_factor:.2f}", refresh=False)
        self._shown = sim_time

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
