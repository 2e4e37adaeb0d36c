"""The exit codes of every ``boundwalk`` command, and the --help epilog that states them.

CI reads them: 1 must only ever mean that the controller failed (a violation or a fall), never a
crash, a typo or a damaged log, which are 2; an interrupted run is 130 (128 + SIGINT, as shells
report it).
"""

from __future__ import annotations

__all__ = ["BAD_INPUT", "EPILOG", "FAILED", "INTERRUPTED", "OK"]

OK = 0
FAILED = 1
BAD_INPUT = 2
INTERRUPTED = 130

EPILOG = (f"exit codes: {OK} pass; {FAILED} a bound or assumption violated, or the robot fell "
          f"(FELL); {BAD_INPUT} bad input, a crashed run, a run whose recording failed to build "
          f"(the log and summary complete; a violation or fall is still {FAILED}), or a bad, "
          f"damaged, incomplete or mismatched log; {INTERRUPTED} interrupted (SIGINT/SIGTERM)")
