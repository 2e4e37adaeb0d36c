"""Small typed containers of the WBC: configuration, per-tick command, per-tick output."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.walking.schedule import FEET

SIDES = FEET  # the soles, in the order of every table of ours (one definition: the schedule's)


SWING_GAINS = (400.0, 40.0)  # (kp 1/s^2, kd 1/s) of the swing task of a robot that has none


@dataclass(frozen=True)
class WBCConfig:
    """Weights, gains, contact model and solver settings of the whole-body QP.

    Contact: mu friction coefficient of the (inner, 4-facet) pyramid, f_min / f_max N bounds of
    each corner's normal force; kd_contact 1/s damps the stance soles' velocity
    (J vdot + Jdot v = -kd_contact J v).
    Task weights (residuals in m/s^2 or rad/s^2; force tasks divided by the mass): w_com_xy the
    cCoP task (eq. 3.9), w_com_z height, w_angmom centroidal angular momentum rate, w_base trunk
    orientation, w_swing swing sole 6D, w_posture joints, w_reg_vdot / w_reg_f regularisation.
    Gains: kp 1/s^2, kd 1/s; k_angmom 1/s (L' = -k_angmom L). kp_swing, kd_swing None: the
    robot's own (robots.RobotConfig.swing_gains), else SWING_GAINS; the controller resolves them.
    Solver: ProxQP dense eps_abs, eps_rel, max_iter; compiled: fill the QP with the numba
    kernels of wbc.kernels (False: the numpy reference build).
    """

    mu: float = 0.7
    f_min: float = 1.0
    f_max: float = 3000.0
    kd_contact: float = 20.0
    w_com_xy: float = 1e5
    w_com_z: float = 1e3
    w_angmom: float = 1.0
    w_base: float = 10.0
    w_swing: float = 1e2
    w_posture: float = 0.1
    w_reg_vdot: float = 1e-4
    w_reg_f: float = 1e-1
    kp_com_z: float = 100.0
    kd_com_z: float = 20.0
    k_angmom: float = 10.0
    kp_base: float = 100.0
    kd_base: float = 20.0
    kp_swing: float | None = None
    kd_swing: float | None = None
    kp_posture: float = 25.0
    kd_posture: float = 10.0
    eps_abs: float = 1e-6
    eps_rel: float = 0.0
    max_iter: int = 200
    compiled: bool = True
    torque_limit_scale: float = 1.0


@dataclass(frozen=True)
class SwingTarget:
    """Desired pose of a swing sole frame, world: position (3,) m, velocity (3,) m/s,
    acceleration (3,) m/s^2 (feed-forward), rotation (3, 3) (None: flat, yaw 0).

    stiffness_xy in [0, 1] scales the position gain (WBCConfig.kp_swing) of the two horizontal
    axes: 1 tracks the position, 0 only damps the horizontal velocity towards the target's (the
    landing: the sole comes to rest horizontally before it meets the floor, wherever its
    position error left it)."""

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray | None = None
    stiffness_xy: float = 1.0


@dataclass(frozen=True)
class WBCCommand:
    """What the WBC must realise this tick.

    p_c_cmd: commanded cCoP (2,) m, world (held by the caller over the feedback period).
    stance: soles in contact, a subset of ("left", "right"), non-empty.
    swing: side -> SwingTarget for soles not in stance (missing: hold the lift-off pose).
    com_height_ref: CoM height reference m (None: robot.com_height).
    posture_ref: Pinocchio configuration (nq,) for the posture task (None: robot.q_stand_pin).
    base_rotation: trunk orientation reference (3, 3) (None: the standing one).
    fz_max: side -> upper bound N of the sole's total normal force (each corner <= fz_max / 4);
        ramp it down before lifting a sole and up after touchdown for smooth load transfer.
    fz_min: side -> lower bound N of the sole's total normal force (each corner >= fz_min / 4,
        never above its cap; never below WBCConfig.f_min): a sole pressed on all four corners
        stays seated flat, so that a load the cCoP command moves onto it can act at once.
    """

    p_c_cmd: np.ndarray
    stance: tuple[str, ...] = SIDES
    swing: dict[str, SwingTarget] = field(default_factory=dict)
    com_height_ref: float | None = None
    posture_ref: np.ndarray | None = None
    base_rotation: np.ndarray | None = None
    fz_max: dict[str, float] = field(default_factory=dict)
    fz_min: dict[str, float] = field(default_factory=dict)


@dataclass
class WBCOutput:
    """Result of one tick.

    tau: motor torques (nu,) N m in MuJoCo actuator order (write to mj_data.ctrl).
    status: "solved" or "fallback"; qp_status: ProxQP status name; qp_iter: iterations.
    qp_solve_us: ProxQP update + solve, build_us: state update + QP build, tick_us: whole
        tick (both, torques, output), microseconds (wall clock).
    com_acc_cmd: CoM acceleration (3,) m/s^2 asked (xy = omega^2 (c - p_c_cmd)).
    com_acc_qp: CoM acceleration (3,) of the QP solution (sum f / m + g).
    forces: side -> corner forces (4, 3) N, world, of the QP solution (stance soles only).
    vdot: QP joint accelerations (nv,), Pinocchio order.
    tau_excess: max(|tau before clipping| - tau_max, 0) N m (0 when the QP holds the limits).
    """

    tau: np.ndarray
    status: str
    qp_status: str
    qp_iter: int
    qp_solve_us: float
    tick_us: float
    com_acc_cmd: np.ndarray
    com_acc_qp: np.ndarray
    forces: dict[str, np.ndarray]
    vdot: np.ndarray
    tau_excess: float = 0.0
    build_us: float = 0.0
