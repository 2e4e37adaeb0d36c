"""References and contact plans for the MuJoCo runs: standing, and walking with the robust MPC.

A gait answers, per feedback tick, the reference (x_ref, u_ref) of each axis and whether it was
re-planned, and per 1 ms step the contact state handed to the WBC (stance soles, swing target).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from controller.certificate import Certificate, tightening
from controller.models import capture_point, dcm
from controller.uncertainty import (
    SourceBounds,
)
from controller.walking import (
    FEET,
    MPCConfig,
    RobustWalkingMPC,
)
from scenarios.spec import WalkSpec
from wbc import SwingTarget, swing_trajectory

SIDES = FEET  # the soles, in the order every table of ours uses


@dataclass
class Contact:
    """What the WBC needs this step: stance soles and swing targets (sole frame, world)."""

    stance: tuple[str, ...] = SIDES
    swing: dict[str, SwingTarget] = field(default_factory=dict)


def sole_centre(robot, side: str) -> np.ndarray:
    """World position (3,) of the centre of ``side``'s sole rectangle [m]."""
    d = robot.mj_data
    sid = robot.mj_sole_sites[side]
    cx, cy = robot.sole_rectangles[side].centre
    return d.site_xpos[sid] + d.site_xmat[sid].reshape(3, 3) @ np.array([cx, cy, 0.0])


def capture_input(model, x: np.ndarray) -> np.ndarray:
    """The constant input (2,) whose trajectory from state x (2, n) stays bounded: it comes to
    rest with no divergent component (pcc, px: the DCM; pdxp: xi + omega/gamma (xi - p_c))."""
    if model.model == "pcc":
        return dcm(x[:, 0], x[:, 1], model.omega)
    if model.model == "px":
        return x[:, 0].copy()
    return capture_point(x[:, 0], x[:, 1], model.omega, model.gamma)


def remove_divergent_mode(model, x: np.ndarray, u: np.ndarray) -> None:
    """Set the divergent component of x (2, n) relative to the rest point u (2,) to exactly 0.

    Propagating an unstable reference with (3.38) amplifies rounding by e^{omega t}: after 12 s
    a 1e-17 m error is metres. Zeroing the mode it should not have keeps the reference exact.
    """
    if model.model == "pcc":
        x[:, 1] = model.omega * (u - x[:, 0])
    elif model.model == "px":
        x[:, 0] = u
    else:
        w, g = model.omega, float(model.gamma)
        x[:, 0] = u + w / (w + g) * (x[:, 1] - u)


class StandingGait:
    """Both soles down; the reference starts at the true state (x~(0) = 0, in Z) and holds the
    input at the capture point: a trajectory of (3.38) that comes to rest over it."""

    walking = False

    def __init__(self, cert: Certificate, x0: np.ndarray):
        self.model = cert.model
        self.a, self.b = cert.model.discretise(cert.tau)
        self.x_ref = np.array(x0, dtype=float)  # (2, n)
        self.u_ref = capture_input(cert.model, self.x_ref)  # (2,)
        self.contact = Contact()

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref (2, n), u_ref (2,)) at the feedback tick t; call once per tick."""
        out = self.x_ref.copy()
        self.x_ref = self.x_ref @ self.a.T + np.outer(self.u_ref, self.b)
        remove_divergent_mode(self.model, self.x_ref, self.u_ref)
        return out, self.u_ref.copy()

    def replan(self, t: float, x_est: np.ndarray, robot) -> None:
        """Standing has nothing to re-plan."""

    def contact_at(self, t: float, robot) -> Contact:
        return self.contact

    def stop(self, t: float) -> None:
        """Already at rest."""








class WalkingGait:
    """The robust walking MPC (ch. 6) re-planned every t_mpc from the estimated state."""

    walking = True

    def __init__(self, cert: Certificate, sources: SourceBounds, robot, walk: WalkSpec):
        feet = {s: sole_centre(robot, s)[:2] for s in SIDES}
        width = float(feet["left"][1] - feet["right"][1])
        hx, hy = robot.sole_rectangles["left"].half_size
        low, high = walk.step_width
        self.config = MPCConfig(t_mpc=walk.t_mpc, t_single=walk.t_single,
                                t_double=walk.t_double, t_start=walk.t_start,
                                foot_size=(2 * hx, 2 * hy), nominal_width=width,
                                step_width=(low * width, high * width), v_cmd=(walk.speed, 0.0))
        tight = tightening(cert, sources)
        self.mpc = RobustWalkingMPC(cert.model, cert.tau, cert.gains, self.config, tight, tight,
                                    initial_feet=feet)
        self.offset = {s: np.array([*robot.sole_rectangles[s].centre, 0.0]) for s in SIDES}
        self.max_steps = walk.steps
        self.plan = None
        self.lift_off: dict[str, np.ndarray] = {}
        self.lifts = 0  # swings started

    def replan(self, t: float, x_est: np.ndarray, robot) -> None:
        """Solve the MPC at an MPC sample time from the estimated state (2, n)."""
        contact = self.mpc.schedule.contact_at(t)
        feet = {s: sole_centre(robot, s)[:2] for s in contact.stance}
        self.plan = self.mpc.solve(t, x_est, feet)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref (2, n), u_ref (2,)) of the current plan at the feedback tick t (3.38)."""
        return self.plan.reference_at(t)

    def contact_at(self, t: float, robot) -> Contact:
        state = self.mpc.schedule.contact_at(t)
        if state.swing is None:
            self.lift_off.clear()
            return Contact(tuple(state.stance))
        side = state.swing
        if side not in self.lift_off:
            mujoco.mj_kinematics(robot.mj_model, robot.mj_data)
            self.lift_off[side] = robot.mj_data.site_xpos[robot.mj_sole_sites[side]].copy()
            self.lifts += 1
            # the MPC's stop lets the step in progress finish: asked at the N-th lift-off, it
            # ends the walk after N steps (asked at the N+1-th, it took one more)
            if self.lifts >= self.max_steps:
                self.mpc.stop(t)
        target = np.array([*state.swing_target, 0.0]) - self.offset[side]
        duration = self.config.t_single
        smp = swing_trajectory(self.lift_off[side], target, state.swing_phase * duration, duration)
        return Contact(tuple(state.stance),
                       {side: SwingTarget(smp.position, smp.velocity, smp.acceleration)})

    def stop(self, t: float) -> None:
        self.mpc.stop(t)
