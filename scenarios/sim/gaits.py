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
from controller.uncertainty import SourceBounds
from controller.walking import (
    FEET,
    MPCConfig,
    RobustWalkingMPC,
)
from scenarios.spec import WalkSpec
from wbc import SwingTarget, swing_trajectory
from wbc.measure import robot_mass, sole_normal_forces

SIDES = FEET  # the soles, in the order every table of ours uses


def other(side: str) -> str:
    """The other sole."""
    return SIDES[1 - SIDES.index(side)]


# Contact events (walking). Touch-down: a touch-down is the swing sole's normal force above
# TOUCH_N once past half its swing (MuJoCo's contacts of the last step, not the clock), and the WBC
# switches to double support at the next step; the new sole's force cap then ramps from TOUCH_N to
# the weight over LOAD_S, so that the load does not jump onto a sole that has just met the floor
# (TALOS, walk at 0.2 m/s, tau 5 ms: 57 -> 12 mm instantaneous, 12 -> 2 mm zoh). A sole that has
# not touched by the schedule keeps going down at LATE_SPEED, and is taken as landed LATE_MAX
# after the schedule. The swing's horizontal motion ends at XY_FRACTION of it, so that the sole
# descends its last centimetres vertically and meets the floor with no horizontal speed for
# friction to stop (walk, 5 s: zoh 2.69 mm with XY_FRACTION 1, 1.13 mm with 0.85). The swing PD
# still carried the tracking lag of the horizontal quintic (about 1 mm at its end) and closed it at
# its slow rate, so the sole met the floor moving forward at 2-3 mm/s and the floor's friction
# stopped it within a few ms: a -7..-15 N horizontal pulse on the robot, a realised cCoP 7-15 mm
# off the input for 2-3 ms, then the rebound (walk, seed 11, tau 25 ms: 60 um s in the touch-down's
# period). So once the quintic has ended, the horizontal position gain fades to 0 over XY_DAMP_S
# and only the velocity is damped: the sole comes to rest (0.4-0.7 mm/s at contact) wherever the
# lag left it (0.5 mm from the target); the MPC re-plans from the sole as it lands.
# The swing ends at rest on the floor (LAND_SPEED = LAND_PRESS = 0). A soft landing at
# LAND_SPEED 0.01-0.05 m/s, LAND_PRESS 0.3-1 mm (wbc.swing_trajectory) was measured worse on
# TALOS at 0.2 m/s: the leg meets the stiff floor with 125-355 N in one step, and the zoh error of
# that tick rises (walk, 5 s: 2.25 mm before, 3.5-4.3 mm with it, 2.69 mm without).
# Lift-off stays on the clock: unloading the trailing sole first (its cap ramped to 10 N over the
# last 10-50 ms of the double support) while the MPC holds the cCoP midway between the feet, or
# with the MPC's cCoP in the new foot over the double support, was measured worse (zoh near
# lift-offs 0.62 -> 1.2-2 mm at tau 10 ms, 2.9 -> 4.9 mm at 2 ms): the WBC then realises the
# cCoP away from the true CoP through angular momentum (branch contact-events-liftoff-experiment).
# A slow approach (APPROACH_SPEED v_a over the swing's last APPROACH_S, wbc.swing_trajectory) with
# the landed sole held at TOUCH_N until LOAD_LEAD before the schedule (then the ramp) was measured
# (2026-12-17) on the ten walks of the ninth calibration with the largest zoh error and on the
# standard set (tools.contact_events --make). 2 mm/s over 50 ms, lead 15 ms: the ten's zoh maxima
# median 1.41 -> 0.62 mm (max 1.58 -> 0.97), but the sole still meets the floor ~21 ms early (it
# leads its reference by ~40 um), its load starts in one step at the ramp (instantaneous spikes
# median 8.4 -> 19.5 mm) and on the standard set every walk got worse (zoh 0.24 -> 0.38 mm at
# seed 11, 2.51 -> 25.2 mm at tau 2 ms with 1 bound and 3 assumption violations, spikes 5 ->
# 32-70 mm). 4 mm/s over 30 ms, no hold: the ten 1.41 -> 1.10 mm, the standard set mixed (tau 2 ms
# 2.51 -> 5.61 mm, a 33 mm spike at one stop). Neither is used: both default to off.
# Touch-down force compensation: the landing sole takes a horizontal force the WBC did not plan
# (friction, from the stiff floor stopping the sole's last mm/s: the landing leg's inertia couples
# the vertical stop into a horizontal push, 0.30 N per newton of normal force with the foot behind
# the pelvis, 0.035 N ahead; README "Backward walking"). For LANDING_S after the touch-down is
# detected, the WBC's cCoP input is shifted by LANDING_GAIN x that sole's measured-minus-planned
# horizontal force of the last step over m omega^2, so that the QP asks the other sole for the
# difference (the floor's force on the soles is what 6-axis ankle sensors measure). The window
# is the robot's (robots.RobotConfig.landing_window; LANDING_S overrides it when not None).
# LANDING_GAIN 0.7 is about the step-to-step decay of that force error (0.6-0.7): the shift
# predicts the next step's error from the last one. Measured (2026-12-17; zoh maxima in mm;
# walk at 0.2 m/s, tau 20 ms, backward seeds 11, 12 / forward seeds 11, 12 / the two
# calibration walks that were worst with gain 1, 9bcf39dda857 and a2feb173e653):
#   none:                          1.53 1.41 / 0.33 0.32 / 0.39 1.67
#   gain 1:                        0.30 0.47 / 0.28 0.27 / 0.39 2.81 (forward before the hold;
#                                  a2feb: a bouncing landing, the error fed back grew)
#   gain 0.7 (adopted):            0.59 0.62 / 0.31 0.33 / 0.39 0.62
#   the first 1-2 steps skipped:   0.62-0.98 / 0.32-0.33 / 0.49-0.50 0.73-1.23
# Windows of 8 and 30 ms (gain 1): 0.35-0.45 / 0.32 and a 12.8 mm spike. The total departure fed
# back in place of the sole's (an observer of the realised cCoP, 5-11 ms, gain 0.4-0.7, or its
# sum since the contact) made forward walks worse (0.32 -> 0.44-0.99 mm): it undoes the stance
# sole's own rebound, which cancels forward over the period.
# Seating: through the double support after a touch-down, each corner of the landed sole is
# pressed with at least SEAT_WEIGHT / 4 of the robot's weight (the WBC's corner floor,
# WBCCommand.fz_min; never above the landing ramp's cap). Without it the QP put the landed
# sole's load on its inner corners; the outer ones carried ~0 N and sat at ~0 um, out of
# MuJoCo's contact set. When the MPC's cCoP stepped onto the new sole at the scheduled
# double-support start, the load it moved onto those corners could not act in that 1 ms step:
# the sole rocked, its friction pushed ~70 N sideways and the realised cCoP went the wrong way,
# 60-83 mm off the command for one step (then -29 mm, decaying by ~0.67 a step). Measured
# (2026-12-17) on the 12 calibration walks with the largest such spikes and 12 others
# (fifteenth calibration, re-run):
#   floor 10 N a corner in double support: one walk still at 75 mm;
#   20 or 40 N (TALOS's weight x 0.088 or 0.18): all 12 at 10.7-23.2 mm (the touch-down's own
#   spike), zoh maxima unchanged (0.65 mm at most, medians 0.293 -> 0.296 mm);
#   a floor at every stance corner at all times (f_min 5-20 N): touch-down spikes 9 -> 13-31 mm;
#   no force on the corners out of contact (the QP told MuJoCo's contact set): the sole stayed
#   on three corners, zoh 0.33 -> 1.6-1.8 mm.
SEAT_WEIGHT = 0.088  # of the robot's weight, over the 4 corners (TALOS: 80 N; 0: off)
SEAT_S = None  # s after the later of the detection and the scheduled touch-down; None: t_double
LANDING_S = None  # s (0: off), or None: the robot's landing_window
LANDING_GAIN = 0.7
LANDING_HOLD = "fade"  # from the scheduled double-support start: "fade", "hold" or "" (fed back)
APPROACH_SPEED = 0.0  # m/s
APPROACH_S = 0.0  # s
LOAD_LEAD = None  # s, or None: the ramp starts at the touch-down
LAND_SPEED = 0.0  # m/s
LAND_PRESS = 0.0  # m
TOUCH_N = 5.0  # N
LATE_MAX = 0.05  # s
LOAD_S = 0.02  # s
LATE_SPEED = 0.01  # m/s
XY_FRACTION = 0.85  # the swing's horizontal motion ends at this fraction of it
XY_DAMP_S = 0.02  # s (> 0): then the horizontal position gain fades to 0 over this


@dataclass
class Contact:
    """What the WBC needs this step: stance soles and swing targets (sole frame, world)."""

    stance: tuple[str, ...] = SIDES
    swing: dict[str, SwingTarget] = field(default_factory=dict)
    fz_max: dict[str, float] = field(default_factory=dict)
    fz_min: dict[str, float] = field(default_factory=dict)


def sole_centre(robot, side: str) -> np.ndarray:
    """World position (3,) of the centre of ``side``'s sole rectangle [m]."""
    d = robot.mj_data
    sid = robot.mj_sole_sites[side]
    cx, cy = robot.sole_rectangles[side].centre
    return d.site_xpos[sid] + d.site_xmat[sid].reshape(3, 3) @ np.array([cx, cy, 0.0])


def support_box(robot) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (2,) [m] of the rectangle hull of both soles as they are now
    (the double support, exact for feet side by side and aligned)."""
    corners = []
    for side in SIDES:
        centre = sole_centre(robot, side)[:2]
        half = np.asarray(robot.sole_rectangles[side].half_size)
        corners += [centre - half, centre + half]
    return np.min(corners, axis=0), np.max(corners, axis=0)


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

    def contact_at(self, t: float, robot, sole_fn: np.ndarray | None = None) -> Contact:
        return self.contact

    def landing_shift(self, t: float, sole_fn: np.ndarray, sole_fxy: np.ndarray,
                      planned: dict) -> np.ndarray | None:
        """No touch-downs: nothing to compensate."""
        return None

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
        self.swinging: str | None = None  # the sole of the current (or last) swing
        self.landed: dict[str, float] = {}  # its touch-down time, once detected
        self.t_land = 0.0  # its scheduled touch-down [s]
        self.t_lift = 0.0  # its lift-off [s]
        self.target = np.zeros(3)  # its sole-frame target
        self.events: list[dict] = []  # touch-downs and lift-offs not yet logged
        self.swing_force_max = 0.0  # N on a sole the WBC modelled as swing, since last logged
        self.modelled_swing: str | None = None  # the sole modelled as swing at the last step
        self.weight = float(robot.mass * np.linalg.norm(robot.mj_model.opt.gravity))
        # N per m of realised cCoP (c - F_xy / (m omega^2)); the touch-down compensation's
        # buffer (unplanned_shift) and the shift held from the schedule's double support
        self.force_per_m = float(robot_mass(robot) * robot.omega**2)
        self._shift, self._held, self._holding = np.zeros(2), np.zeros(2), False
        own = getattr(getattr(robot, "config", None), "landing_window", 0.0)
        self.landing_window = float(own if LANDING_S is None else LANDING_S)

    def replan(self, t: float, x_est: np.ndarray, robot) -> None:
        """Solve the MPC at an MPC sample time from the estimated state (2, n)."""
        contact = self.mpc.schedule.contact_at(t)
        feet = {s: sole_centre(robot, s)[:2] for s in contact.stance}
        self.plan = self.mpc.solve(t, x_est, feet)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref (2, n), u_ref (2,)) of the current plan at the feedback tick t (3.38)."""
        return self.plan.reference_at(t)

    def contact_at(self, t: float, robot, sole_fn: np.ndarray | None = None) -> Contact:
        """The contact state handed to the WBC at step t: the schedule's, except that a swing
        sole joins the stance when it touches the floor (early or late), see TOUCH_N.

        sole_fn: the soles' normal forces N of the last step in SIDES order, if the caller has
        them already (wbc.measure.FloorForces); else read from robot."""
        state = self.mpc.schedule.contact_at(t)
        # of the last step, whose WBC mode modelled_swing was
        forces = sole_normal_forces(robot) if sole_fn is None else dict(
            zip(SIDES, sole_fn.tolist(), strict=True))
        if self.modelled_swing is not None:
            self.swing_force_max = max(self.swing_force_max, forces[self.modelled_swing])
        self.modelled_swing = None
        side = state.swing
        if side is None and self.swinging is not None and self.swinging not in self.landed:
            side = self.swinging  # the schedule is in double support, the sole is not down yet
            if forces[side] > TOUCH_N or t - self.t_land >= LATE_MAX:
                self._land(side, t, forces[side])
                return self._landed_contact(SIDES, t)
            return self._swing(side, t, (other(side),))
        if side is None:
            self.lift_off.clear()
            self.swinging = None
            return self._landed_contact(tuple(state.stance), t)
        if side not in self.lift_off:
            self.t_lift = state.phase.t_begin
            mujoco.mj_kinematics(robot.mj_model, robot.mj_data)
            self.lift_off[side] = robot.mj_data.site_xpos[robot.mj_sole_sites[side]].copy()
            self.lifts += 1
            self.swinging, self.landed = side, {}
            self.t_land = state.phase.t_end
            self.events.append({"event": "lift_off", "side": side, "t": t, "fz": forces[side]})
            # the MPC's stop lets the step in progress finish: asked at the N-th lift-off, it
            # ends the walk after N steps (asked at the N+1-th, it took one more)
            if self.lifts >= self.max_steps:
                self.mpc.stop(t)
        if side in self.landed:
            return self._landed_contact(SIDES, t)
        if state.swing_phase >= 0.5 and forces[side] > TOUCH_N:
            self._land(side, t, forces[side])
            return self._landed_contact(SIDES, t)
        self.target = np.array([*state.swing_target, 0.0]) - self.offset[side]
        return self._swing(side, t, tuple(state.stance))

    def _swing(self, side: str, t: float, stance: tuple) -> Contact:
        """Single support on `stance` with `side` on its swing trajectory (from its lift-off
        t_lift to the scheduled touch-down, then down at LATE_SPEED until contact)."""
        self.modelled_swing = side
        T = self.config.t_single
        smp = swing_trajectory(self.lift_off[side], self.target, t - self.t_lift, T,
                               land_speed=LAND_SPEED, press=LAND_PRESS, xy_fraction=XY_FRACTION,
                               approach_speed=APPROACH_SPEED, approach_time=APPROACH_S)
        pos, vel = smp.position, smp.velocity
        late = t - self.t_lift - T
        # a late touch-down: go down slowly until contact (the approach goes on down itself)
        if late > 0.0 and LAND_SPEED == 0.0 and APPROACH_SPEED == 0.0:
            pos[2] -= LATE_SPEED * late
            vel[2] = -LATE_SPEED
        # once the horizontal quintic has ended, its position gain fades out over XY_DAMP_S: the
        # sole's horizontal speed is damped to rest before it meets the floor
        since = t - self.t_lift - XY_FRACTION * T
        stiffness = min(max(1.0 - since / XY_DAMP_S, 0.0), 1.0)
        return Contact(stance, {side: SwingTarget(pos, vel, smp.acceleration,
                                                  stiffness_xy=stiffness)})

    def _land(self, side: str, t: float, fz: float) -> None:
        self.landed[side] = t
        self.events.append({"event": "touch_down", "side": side, "t": t, "fz": fz,
                            "t_schedule": self.t_land, "time_error": t - self.t_land})

    def _landed_contact(self, stance: tuple, t: float) -> Contact:
        """The stance soles with the landed sole's load cap and seating floor at step t."""
        return Contact(stance, fz_max=self._caps(t), fz_min=self._floors(t))

    def _floors(self, t: float) -> dict[str, float]:
        """Normal-force floors N (SEAT_WEIGHT x the weight): a landed sole, from its
        touch-down until SEAT_S after the later of the detection and the scheduled touch-down."""
        if not SEAT_WEIGHT:
            return {}
        seat_s = self.config.t_double if SEAT_S is None else SEAT_S
        return {side: SEAT_WEIGHT * self.weight for side, t_down in self.landed.items()
                if t < max(t_down, self.t_land) + seat_s - 1e-9}

    def _caps(self, t: float) -> dict[str, float]:
        """Normal-force caps N: a sole that touched down LOAD_S ago or less is loaded from
        TOUCH_N up to the weight over LOAD_S (from LOAD_LEAD before the schedule at the
        earliest, if set)."""
        caps = {}
        for side, t_down in self.landed.items():
            if LOAD_LEAD is not None:
                t_down = max(t_down, self.t_land - LOAD_LEAD)
            if t - t_down < LOAD_S:
                caps[side] = TOUCH_N + max(t - t_down, 0.0) / LOAD_S * self.weight
        return caps

    def landing_shift(self, t: float, sole_fn: np.ndarray, sole_fxy: np.ndarray,
                      planned: dict) -> np.ndarray | None:
        """The shift (2,) m of the WBC's cCoP input at step t: while a sole touched down
        landing_window ago or less, the last step's unplanned horizontal force on the landing
        sole (unplanned_shift of the floor's forces sole_fn, sole_fxy and the WBC's plan
        `planned` of that step) over m omega^2, times LANDING_GAIN; None otherwise.

        From the scheduled double-support start on (the MPC's cCoP steps there, and the floor's
        forces follow the step over a few ms: fed back, that lag would read as an unplanned
        force) the shift is no longer updated: the last one is held and faded to 0 at the
        window's end (LANDING_HOLD). Fed back across the step, one calibration walk in 360
        had a 63 mm step realised 83 mm past (zoh 3.08 mm; the others 1.07 mm at most); cut at
        the step, the shift's own step came on top of the MPC's (walk seed 1, actuation 4 mm:
        zoh 0.28 -> 0.90 mm)."""
        if not self.landing_window:
            return None
        for t_down in self.landed.values():
            end = t_down + self.landing_window
            if not t_down <= t < end - 1e-9:
                continue
            if LANDING_HOLD and t_down < self.t_land <= t:
                if not self._holding:
                    self._held[:] = self.unplanned_shift(sole_fn, sole_fxy, planned)
                    self._holding = True
                fade = (end - t) / (end - self.t_land) if LANDING_HOLD == "fade" else 1.0
                return LANDING_GAIN * fade * self._held
            self._holding = False
            return LANDING_GAIN * self.unplanned_shift(sole_fn, sole_fxy, planned)
        self._holding = False
        return None

    def unplanned_shift(self, sole_fn: np.ndarray, sole_fxy: np.ndarray,
                        planned: dict) -> np.ndarray:
        """The floor's horizontal force (sole_fxy (2, 2) N, world, SIDES order; sole_fn (2,) N
        its normal forces) on the sole of the current swing and on a landed one, minus what the
        WBC planned for it (planned: side -> corner forces (4, 3) N, world; a swing sole's plan
        is 0), over m omega^2 [m] (2,); the gait's own buffer, rewritten at each call."""
        shift = self._shift
        shift[:] = 0.0
        for i, side in enumerate(SIDES):
            if sole_fn[i] <= 0.0 or (side != self.swinging and side not in self.landed):
                continue
            shift += sole_fxy[i]
            if side in planned:
                shift -= planned[side][:, :2].sum(axis=0)
        shift /= self.force_per_m
        return shift

    def stop(self, t: float) -> None:
        self.mpc.stop(t)
