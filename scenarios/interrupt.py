"""SIGINT and SIGTERM as a request to stop a run at its next feedback tick.

Python's default turns SIGINT into a KeyboardInterrupt wherever the interpreter happens to be
(inside an MCAP chunk write, say), which leaves a log whose index claims unreadable messages.
Here the signal only sets a flag that the plant loops poll at each tick boundary, so the loop
ends, the MCAP closes consistently and the summary says ``"status": "interrupted"``. A second
signal while stopping raises KeyboardInterrupt: a user can always get out.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["StopRequest"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """``with StopRequest() as stop:`` ... ``if stop.requested: ...``; ``stop.signal`` names it.

    Installs its handlers only in the main thread (where Python delivers signals); elsewhere it
    is a flag nobody sets, and the caller's own handling stays.
    """

    def __init__(self):
        self.signal: str = ""
        self._previous: dict[int, object] = {}

    @property
    def requested(self) -> bool:
        return bool(self.signal)

    def _handle(self, signum, _frame) -> None:
        if self.signal:
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum).name

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
