"""The robust (tube) walking MPC of thesis ch. 6 and its fixed-timing contact schedule.

    from controller.walking import MPCConfig, RobustWalkingMPC, Tightening

    tight = Tightening.numeric(model, tau, gains, u_peak)  # or controller.certificate.tightening
    mpc = RobustWalkingMPC(model, tau, gains, MPCConfig(), tight, tight)
    plan = mpc.solve(0.0, x_measured)  # every t_mpc; plan.reference_at(t) between samples

Modules: ``config`` (errors, margins, parameters), ``schedule`` (contacts and supports),
``assemble`` (the per-axis QP), ``solve`` (ProxQP), ``diagnose`` (failure causes), ``plan`` (the
reference between samples), ``mpc`` (the MPC itself), ``loop`` (closed loop on the exact LIP).
"""

from __future__ import annotations

from controller.walking.config import (
    Footstep,
    Margin,
    MPCConfig,
    MPCError,
    MPCWeights,
    Tightening,
    TighteningError,
    tightening_margins,
    z_facets,
)
from controller.walking.loop import LoopTick, mpc_closed_loop
from controller.walking.mpc import RobustWalkingMPC
from controller.walking.plan import Plan
from controller.walking.schedule import (
    FEET,
    ContactSchedule,
    ContactState,
    GaitTiming,
    Phase,
    ScheduleError,
    SupportSet,
    other_foot,
    standing_box,
)

__all__ = [
    "FEET",
    "ContactSchedule",
    "ContactState",
    "Footstep",
    "GaitTiming",
    "LoopTick",
    "MPCConfig",
    "MPCError",
    "MPCWeights",
    "Margin",
    "Phase",
    "Plan",
    "RobustWalkingMPC",
    "ScheduleError",
    "SupportSet",
    "Tightening",
    "TighteningError",
    "mpc_closed_loop",
    "other_foot",
    "standing_box",
    "tightening_margins",
    "z_facets",
]
