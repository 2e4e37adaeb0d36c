"""Garbage collection kept out of the 1 kHz tick.

CPython's automatic collector runs whenever allocations outnumber deallocations by a threshold
(700 objects by default), inside whatever call made the last allocation: measured in the WBC
benchmark's single-support manoeuvre (TALOS, 6500 ticks), 99 collections fell in the loop, the
youngest generation's about 50 us each, the middle one's 0.9 ms, a full one 69 ms, so about 1.5 %
of the ticks paid for one. A loop inside `collection_between_ticks` freezes what exists already
(gc.freeze: never scanned again) and collects only where it calls `collect`, at its own
housekeeping points (a feedback-period boundary), never inside a tick. The objects a tick makes
are freed by reference counting as before; collect() frees the reference cycles, if any.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["collect", "collection_between_ticks"]

FULL_EVERY = 100  # youngest-generation collections between two of the middle generation


@contextmanager
def collection_between_ticks() -> Iterator[None]:
    """Within: the objects made so far frozen and automatic collection off. On exit (an error
    too) both undone: the frozen objects back in the oldest generation, automatic collection
    as it was."""
    was_enabled = gc.isenabled()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


def collect() -> None:
    """Collect the youngest generation (the middle one too once FULL_EVERY youngest collections
    have run since its last: gc's own count of them): what the automatic collector would have
    done, at a point the caller chose."""
    gc.collect(1 if gc.get_count()[1] >= FULL_EVERY else 0)
