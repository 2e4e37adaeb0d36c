"""Robot descriptions from example-robot-data as matched MuJoCo and Pinocchio models.

    robot = robots.load("talos", ground="stiff")   # or "g1"; ground "compliant"
    robots.available()                             # ["talos", "g1", ...]

The compliant ground's cCoP lag gamma is measured with the WBC: tools.identify_gamma.
"""

from robots.robot import Robot, SoleRectangle, available, load

__all__ = ["Robot", "SoleRectangle", "available", "load"]
