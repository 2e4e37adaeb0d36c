"""Whole-body QP controller (Pinocchio + ProxSuite): commanded cCoP -> joint torques.

    import robots, wbc
    robot = robots.load("talos")
    controller = wbc.WholeBodyController(robot)              # wbc.WBCConfig() by default
    out = controller.step(wbc.WBCCommand(p_c_cmd=np.array([x, y])))   # cCoP, m, world xy
    robot.mj_data.ctrl[:] = out.tau; mujoco.mj_step(robot.mj_model, robot.mj_data)

    wbc.measure.realised_ccop(robot)      # what it realised (eqs. 2.15, 3.9)
    wbc.budget("talos")                   # the measured realisation budget

A command the controller refuses raises :class:`WBCError`; a robot with no measured budget
:class:`BudgetError` (both ``controller.errors.BoundwalkError``). The budgets in wbc/budgets/ are
measured by ``python -m tools.wbc_experiments <robot>`` (instantaneous) and ``python -m
tools.calibrate`` (zero-order-hold equivalent), which both write through :func:`update_budget`.
"""

from wbc import measure
from wbc.budget import budget, update_budget
from wbc.controller import WholeBodyController
from wbc.errors import BudgetError, WBCError
from wbc.swing import SwingSample, swing_trajectory
from wbc.types import SwingTarget, WBCCommand, WBCConfig, WBCOutput

__all__ = [
    "BudgetError",
    "SwingSample",
    "SwingTarget",
    "WBCCommand",
    "WBCConfig",
    "WBCError",
    "WBCOutput",
    "WholeBodyController",
    "budget",
    "measure",
    "swing_trajectory",
    "update_budget",
]
