"""The error of robots/: a robot that cannot be built as asked (name, ground, configuration)."""

from __future__ import annotations

from controller.errors import BoundwalkError

__all__ = ["RobotError"]


class RobotError(BoundwalkError):
    """Unknown robot name or ground, bad mesh_collisions, or a RobotConfig its URDF contradicts;
    the message names the field and the valid choices."""
