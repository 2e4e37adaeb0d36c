"""The one error base class of boundwalk: every refused input derives from it.

A :class:`BoundwalkError` is a one-line message naming the field, the value and the valid range or
choices; the CLI prints it and exits 2. It derives from ``ValueError`` so that callers catching
``ValueError`` keep working. It lives in ``controller`` (which imports nothing of ours) so that
every package can derive its own errors from it.
"""

from __future__ import annotations

__all__ = ["BoundwalkError"]


class BoundwalkError(ValueError):
    """Bad input to boundwalk: the message names the field and its valid range or choices."""
