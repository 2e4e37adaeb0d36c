"""Per-robot and per-ground configuration, written down once.

Every number here is either read from the example-robot-data description (and the comment says
where) or a documented modelling choice. Lengths in m, angles in rad, times in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class SoleConfig:
    """One sole: a frame at the sole plane and the contact rectangle in it.

    parent_link: URDF link the sole is rigidly attached to.
    frame: name of the sole frame; if absent from the URDF it is added as a fixed link under
        parent_link at `offset_xyz` (identically in both models, by rewriting the URDF text).
    half_size: (hx, hy) half-lengths of the contact rectangle, m.
    centre: (x, y) of the rectangle centre in the sole frame, m.
    """

    parent_link: str
    frame: str
    half_size: tuple[float, float]
    centre: tuple[float, float] = (0.0, 0.0)
    offset_xyz: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class RobotConfig:
    """Everything `robots.load` needs to know about one robot.

    urdf, srdf: paths relative to example-robot-data's `robots/` directory.
    posture: SRDF group_state name (str) or {joint name: angle in rad} (joints not given are 0).
    locked_joints: URDF joints turned into fixed joints (at angle 0) before both models are built.
    sole_box_half_height: half thickness of the sole contact box, m (its bottom face is the sole
        plane; the box sits inside the foot).
    keep_frictionloss: keep URDF `<dynamics friction>` as MuJoCo frictionloss (default off:
        Coulomb friction is not in the Pinocchio model the WBC uses).
    armature: reflected rotor inertia, kg m^2, of every revolute joint the SRDF `rotor_params`
        (used when armature_from_srdf) does not give. Set identically in both models.
    swing_gains: (kp 1/s^2, kd 1/s) of the whole-body controller's swing-sole task for this
        robot, where its wbc.WBCConfig leaves them unset (None: wbc.types.SWING_GAINS).
    landing_window: s after a detected touch-down during which the WBC's input cancels the
        landing sole's unplanned horizontal force (scenarios.sim.gaits, LANDING_GAIN); 0: off.
    """

    name: str
    urdf: str
    soles: dict[str, SoleConfig]
    posture: str | dict[str, float]
    srdf: str | None = None
    locked_joints: tuple[str, ...] = ()
    sole_box_half_height: float = 0.01
    keep_frictionloss: bool = False
    armature: float = 0.0
    armature_from_srdf: bool = False
    swing_gains: tuple[float, float] | None = None
    landing_window: float = 0.0


# Measured cCoP convergence rate on the compliant ground, 1/s (tools.identify_gamma: a 2 cm
# command step under the WBC, fit residual 5.5 % of the step; the stiff ground fits at 3250 1/s).
# G1 has none: its 35 kg barely compresses the pads (fitted 927 1/s), so Pd->XP on G1's compliant
# ground is refused.
GAMMA_TALOS = 116.1


@dataclass(frozen=True)
class PadConfig:
    """Compliant pad under each sole: a plate on slide-z + hinge-y (pitch) + hinge-x (roll)
    joints at the sole centre, each a spring-damper, contacting the floor stiffly.

    stiffness_z N/m per sole; the hinges get the moments of a uniform spring bed over the sole
    rectangle (k_z (2 h)^2 / 12 per axis); damping = stiffness / rate (rate 1/s, every axis);
    mass kg of each plate (taken off the foot link, so the total mass is unchanged);
    pad_omega rad/s: each pad joint gets the armature k / pad_omega^2. That is a physical
    inerter between sole and plate (278 kg on slide-z at 1e6 N/m and 60 rad/s), part of the
    ground's dynamics: without it a 0.05 kg plate on these springs rings at ~4500 rad/s, which
    the 1 ms step does not resolve, and the robot rocks on its pads. Armature acts between the
    two bodies only, so the robot's momentum balance (hence the measured cCoP) is unchanged.
    With it the realised cCoP answers a command step by ~30 % within the step, then lags.
    """

    stiffness_z: float
    rate: float
    mass: float = 0.05
    pad_omega: float = 300.0


@dataclass(frozen=True)
class GroundConfig:
    """Floor contact parameters of the sole boxes.

    solref: MuJoCo (timeconst s, dampratio) of the sole-floor contact.
    solimp: MuJoCo impedance (dmin, dmax, width m, midpoint, power).
    solref_friction: solref of the tangential (friction) directions (None: same as solref).
    gamma: CoP convergence rate of thesis eq. 3.4, p' = gamma (p_des - p), 1/s; measured by
        `tools.identify_gamma` (None: treated as rigid).
    """

    name: str
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    friction: float = 1.0
    solref_friction: tuple[float, float] | None = None
    gamma: dict[str, float] = field(default_factory=dict)
    pads: PadConfig | None = None


# TALOS foot (URDF leg_*_6_link collision mesh talos_data/meshes/v2/ankle_X_collision.stl, measured
# in the ankle frame): outline x in [-0.116, 0.105], y in [-0.067, 0.067]; bottom flat within 1 mm
# at z = -0.1074 over x in [-0.103, 0.092], y in [-0.055, 0.062]. The URDF's left/right_sole_link
# is at z = -0.107. We use the conventional 0.20 x 0.10 m TALOS sole (the thesis authors' value,
# slightly inside the flat bottom), centred at the flat bottom's x centre, -0.006 m.
_TALOS_SOLE = {"half_size": (0.10, 0.05), "centre": (-0.006, 0.0)}

TALOS = RobotConfig(
    name="talos",
    urdf="talos_data/robots/talos_reduced.urdf",
    srdf="talos_data/srdf/talos.srdf",
    posture="half_sitting",
    # The grippers are not in the SRDF posture, rest on their joint limit at 0, have 1 N m of
    # effort and nothing to do with balance: locked, leaving the 30 joints of the TALOS body.
    locked_joints=("gripper_left_joint", "gripper_right_joint"),
    # Rotor inertia 1e-5 kg m^2 x gear ratio 100^2 = 0.1 kg m^2 on every joint (SRDF rotor_params).
    armature_from_srdf=True,
    # Swing PD stiffer than wbc.types.SWING_GAINS (critically damped at 25 rad/s, not 20): walk,
    # 20 runs, median per-run impulse max 58 -> 20 um s, zoh 0.35 -> 0.34 mm. Its soles land 9-15
    # ms before the scheduled double support (with 400 / 40 some landed up to 5 ms after it, into
    # the MPC's cCoP step); a swing that only ends earlier did not reproduce the gain, so the
    # mechanism is not isolated. G1 keeps the default (625 / 50 there: 22 -> 150 um s).
    swing_gains=(625.0, 50.0),
    # The touch-down force compensation (scenarios.sim.gaits, "Touch-down force compensation"):
    # walk at 0.2 m/s, tau 20 ms, backward touch-downs' zoh maxima 1.41-1.53 -> 0.59-0.62 mm,
    # forward 0.32-0.33 -> 0.31-0.33 mm.
    landing_window=0.015,
    soles={
        "left": SoleConfig("leg_left_6_link", "left_sole_link", **_TALOS_SOLE),
        "right": SoleConfig("leg_right_6_link", "right_sole_link", **_TALOS_SOLE),
    },
)

# G1 foot (URDF *_ankle_roll_link collision: four spheres r = 0.005 at z = -0.03, x in {-0.05,
# 0.12}, y = +-0.025 (heel) / +-0.03 (toe)); the sole plane is z = -0.035 (mesh bottom -0.0354).
# No sole frame in the URDF: we add one at (0, 0, -0.035), under the ankle; the rectangle is the
# bounding box of the sphere centres: x in [-0.05, 0.12], y in [-0.03, 0.03].
_G1_SOLE = {"half_size": (0.085, 0.03), "centre": (0.035, 0.0), "offset_xyz": (0.0, 0.0, -0.035)}

G1 = RobotConfig(
    name="g1",
    urdf="g1_description/urdf/g1_29dof_rev_1_0.urdf",
    # No SRDF ships with g1_description: knees-bent stance (MuJoCo Menagerie's g1 "knees_bent"
    # keyframe for the legs, arms slightly away from the body). Feet are made flat by IK anyway.
    posture={
        "left_hip_pitch_joint": -0.312,
        "left_knee_joint": 0.669,
        "left_ankle_pitch_joint": -0.363,
        "right_hip_pitch_joint": -0.312,
        "right_knee_joint": 0.669,
        "right_ankle_pitch_joint": -0.363,
        "left_shoulder_roll_joint": 0.2,
        "right_shoulder_roll_joint": -0.2,
        "left_elbow_joint": 1.0,
        "right_elbow_joint": 1.0,
    },
    # The touch-down force compensation, as TALOS (since G1's ninth calibration, 2026-12-17): zoh
    # budget 7.63 -> 2.88 mm, corner cCoP bound 26.8 -> 15.3 mm of 30. Its instantaneous budget
    # rose 21.5 -> 26.0 mm: the MPC's cCoP step at the double-support start after a compensated
    # landing is realised 19-40 mm off for a millisecond (walk-g1, gain 1: 5 mm without); why
    # is not understood.
    landing_window=0.015,
    soles={
        "left": SoleConfig("left_ankle_roll_link", "left_sole_link", **_G1_SOLE),
        "right": SoleConfig("right_ankle_roll_link", "right_sole_link", **_G1_SOLE),
    },
    sole_box_half_height=0.005,
    # The URDF has no rotor data; G1 links as light as 0.07 kg (ankle pitch) and 0.09 kg (waist
    # roll) make the joint-space dynamics too stiff for a 1 ms explicit PD without it. 0.01 kg m^2
    # is the order of a G1 joint's reflected rotor inertia (an estimate, not a datasheet value).
    armature=0.01,
)

ROBOTS: dict[str, RobotConfig] = {"talos": TALOS, "g1": G1}
# Accepted aliases (example-robot-data names).
ALIASES: dict[str, str] = {"talos_reduced": "talos", "g1_29dof": "g1"}


def available() -> list[str]:
    """Names accepted by ``robots.load`` (canonical names first, then example-robot-data
    aliases)."""
    return [*ROBOTS, *ALIASES]

# Stiff: timeconst 0.005 s (5 h; MuJoCo needs >= 2 h), critically damped, impedance rising from
# 0.99 at first touch to 0.9999 at 1 mm penetration. MuJoCo applies that fraction of the rigid
# constraint force at once, so the realised cCoP follows the WBC within the step. Measured with the
# WBC standing under a +-2 cm cCoP command alternating every 10 ms: max realisation error 16 mm
# with the default impedance (0.9, 0.95), 1.7 mm with (0.99, 0.9999), 17 um with (0.9999,
# 0.99999); but the near-rigid contact makes load transfers between feet chatter (0.2 m spikes of
# the realised cCoP in the single-support manoeuvre) where (0.99, 0.9999) gives 12 mm.
# Compliant: each sole rests on a sprung, damped pad (PadConfig: 1e6 N/m per sole, it sinks 0.44 mm
# under TALOS's weight on one foot; damping rate 50 1/s) that touches the floor with the stiff
# contact parameters. An earlier compliant ground was MuJoCo's soft contact (impedance 0.1): its
# contact force mixes in 90 % of the unconstrained acceleration at once, so the realised cCoP jumped
# the wrong way by 4-8 cm under a 2 cm command step and no first-order lag described it (budget
# 16.5 mm, pc bound 57 mm). On the pads the realised cCoP is a first-order lag of the command
# (fit residual 6 %, no wrong-way jump), as eq. 3.4 models it. Softer pads (3e5 N/m) bring a
# wrong-way jump back: the rotational stiffness must stay well above m g h.
# gamma (1/s, eq. 3.4) per robot: measured by tools.identify_gamma (tests re-measure it).
GROUNDS: dict[str, GroundConfig] = {
    "stiff": GroundConfig(
        "stiff", solref=(0.005, 1.0), solimp=(0.99, 0.9999, 0.001, 0.5, 2.0)
    ),
    "compliant": GroundConfig(
        "compliant", solref=(0.005, 1.0), solimp=(0.99, 0.9999, 0.001, 0.5, 2.0),
        gamma={"talos": GAMMA_TALOS}, pads=PadConfig(stiffness_z=1.0e6, rate=50.0, pad_omega=60.0),
    ),
}
