"""The errors of wbc/: a command the controller refuses, and a missing or unreadable budget."""

from __future__ import annotations

from controller.errors import BoundwalkError

__all__ = ["BudgetError", "WBCError"]


class WBCError(BoundwalkError):
    """A command the whole-body controller refuses (e.g. an empty stance)."""


class BudgetError(WBCError):
    """No measured WBC budget (or an unreadable one) for the robot; the message names the command
    that measures it."""
