"""Robot descriptions from example-robot-data as matched MuJoCo and Pinocchio models.

    import robots
    robot = robots.load("talos")             # stiff ground; robots.load("g1", "compliant")
    robot.mj_model, robot.mj_data            # MuJoCo, at the standing posture
    robot.pin_model, robot.q_stand_pin       # Pinocchio, the same robot
    robots.available()                       # ['talos', 'g1', 'talos_reduced', 'g1_29dof']

An unknown robot, ground or mesh_collisions raises :class:`RobotError` (a
``controller.errors.BoundwalkError``) listing the valid choices. The compliant ground's cCoP lag
gamma is measured with the WBC: ``python -m tools.identify_gamma``.
"""

from typing import Any

from robots.config import available
from robots.errors import RobotError

__all__ = ["Robot", "RobotError", "SoleRectangle", "available", "load"]


def __getattr__(name: str) -> Any:
    # MuJoCo and Pinocchio load with the first robot, not with `import robots`
    if name in ("Robot", "SoleRectangle", "load"):
        from robots import robot

        return getattr(robot, name)
    raise AttributeError(f"module 'robots' has no attribute {name!r}")
