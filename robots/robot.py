"""`Robot`: a matched MuJoCo / Pinocchio pair built from one URDF, and `load`."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from robots.config import ALIASES, GROUNDS, ROBOTS, RobotConfig, SoleConfig, available
from robots.errors import RobotError
from robots.maps import JointMap
from robots.mjmodel import FLOOR, VisualMesh, build_spec, sole_geom_name, sole_site_name
from robots.mjmodel import visual_meshes as _visual_meshes
from robots.pinmodel import build_pin_model, set_armature, standing_q
from robots.urdf import erd_robots_dir, srdf_posture, srdf_rotor_armature, urdf_text


@dataclass(frozen=True)
class SoleRectangle:
    """Contact rectangle of a sole, in its sole frame: half-lengths (hx, hy) m, centre (x, y) m."""

    half_size: tuple[float, float]
    centre: tuple[float, float]

    def vertices(self) -> np.ndarray:
        """Corners (4, 2) in the sole frame, m, counter-clockwise."""
        hx, hy = self.half_size
        cx, cy = self.centre
        return np.array([[cx + hx, cy + hy], [cx - hx, cy + hy], [cx - hx, cy - hy],
                         [cx + hx, cy - hy]])


@dataclass
class Robot:
    """A robot in both models. Indices/arrays over actuated joints are in MuJoCo actuator order.

    q_* (nq,), v (nv,); torque_limits, joint_damping (nu,) N m and N m s/rad; com_height m;
    omega 1/s; mass kg; ground_gamma 1/s (thesis eq. 3.4) or None for the stiff ground.
    """

    name: str
    config: RobotConfig
    mj_model: mujoco.MjModel
    mj_data: mujoco.MjData
    pin_model: pin.Model
    pin_data: pin.Data
    joints: JointMap
    sole_frames: dict[str, str]
    sole_frame_ids: dict[str, int]
    sole_rectangles: dict[str, SoleRectangle]
    mj_sole_sites: dict[str, int]
    mj_sole_geoms: dict[str, int]
    mj_floor_geom: int
    q_stand_pin: np.ndarray
    q_stand_mj: np.ndarray
    com_height: float
    omega: float
    mass: float
    torque_limits: np.ndarray
    joint_damping: np.ndarray
    actuated_joints: tuple[str, ...]
    act_to_pin_v: np.ndarray
    act_to_mj_v: np.ndarray
    ground: str
    ground_gamma: float | None
    visual_meshes: list[VisualMesh]
    wbc_budget: dict = field(default_factory=dict)

    def q_pin_to_mj(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) -> MuJoCo qpos (nq,)."""
        return self.joints.q_pin_to_mj(q)

    def q_mj_to_pin(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo qpos (nq,) -> Pinocchio configuration (nq,)."""
        return self.joints.q_mj_to_pin(q)

    def v_pin_to_mj(self, v: np.ndarray, q_pin: np.ndarray) -> np.ndarray:
        """Pinocchio velocity (nv,) at Pinocchio configuration q_pin -> MuJoCo qvel (nv,)."""
        return self.joints.v_pin_to_mj(v, q_pin)

    def v_mj_to_pin(self, v: np.ndarray, q_mj: np.ndarray) -> np.ndarray:
        """MuJoCo qvel (nv,) at MuJoCo qpos q_mj -> Pinocchio velocity (nv,)."""
        return self.joints.v_mj_to_pin(v, q_mj)

    def state_pin(self) -> tuple[np.ndarray, np.ndarray]:
        """Current MuJoCo state as Pinocchio (q (nq,), v (nv,))."""
        d = self.mj_data
        return self.q_mj_to_pin(d.qpos), self.v_mj_to_pin(d.qvel, d.qpos)

    def reset(self, q_pin: np.ndarray | None = None) -> None:
        """MuJoCo data at q_pin (default: standing posture), zero velocity and controls."""
        mujoco.mj_resetData(self.mj_model, self.mj_data)
        q = self.q_stand_pin if q_pin is None else q_pin
        self.mj_data.qpos[:] = self.q_pin_to_mj(q)
        mujoco.mj_forward(self.mj_model, self.mj_data)


def _config(name: str) -> RobotConfig:
    key = ALIASES.get(name, name)
    if key not in ROBOTS:
        raise RobotError(f"robot: unknown robot {name!r}; valid: {', '.join(available())}")
    return ROBOTS[key]


def _posture(cfg: RobotConfig) -> dict[str, float]:
    if isinstance(cfg.posture, dict):
        return dict(cfg.posture)
    return srdf_posture(erd_robots_dir() / cfg.srdf, cfg.posture)


def _armature(cfg: RobotConfig, joints: list[str]) -> dict[str, float]:
    """{joint: reflected rotor inertia kg m^2}: SRDF rotor_params if asked, else cfg.armature."""
    srdf = srdf_rotor_armature(erd_robots_dir() / cfg.srdf) if cfg.armature_from_srdf else {}
    return {j: srdf.get(j, cfg.armature) for j in joints}


def _rectangles(soles: dict[str, SoleConfig]) -> dict[str, SoleRectangle]:
    return {s: SoleRectangle(tuple(c.half_size), tuple(c.centre)) for s, c in soles.items()}


def load(name: str, ground: str = "stiff", mesh_collisions: str = "none") -> Robot:
    """Build the MuJoCo and Pinocchio models of robot `name` standing on `ground`.

    name: one of `available()`. ground: "stiff" or "compliant" (see robots.config.GROUNDS).
    mesh_collisions: "none"; "floor" or "all" keep the URDF collision meshes colliding with the
    floor (and, "all", with each other: they overlap at the standing posture) -- benchmark only.
    """
    cfg = _config(name)
    if ground not in GROUNDS:
        raise RobotError(f"ground: unknown ground {ground!r}; valid: {', '.join(GROUNDS)}")
    gcfg = GROUNDS[ground]
    text = urdf_text(cfg)
    pm = build_pin_model(text)
    armature = _armature(cfg, list(pm.names[2:]))
    set_armature(pm, armature)
    effort = {pm.names[j]: float(pm.effortLimit[pm.idx_vs[j]]) for j in range(2, pm.njoints)}
    spec = build_spec(text, cfg, gcfg, effort, armature, mesh_collisions)
    mm = spec.compile()
    jm = JointMap.build(pm, mm)
    q_stand = standing_q(pm, cfg, _posture(cfg))
    pd = pm.createData()
    com = pin.centerOfMass(pm, pd, q_stand)
    g = float(np.linalg.norm(pm.gravity.linear))
    acts = tuple(mm.actuator(i).name for i in range(mm.nu))
    robot = Robot(
        name=cfg.name, config=cfg, mj_model=mm, mj_data=mujoco.MjData(mm),
        pin_model=pm, pin_data=pd, joints=jm,
        sole_frames={s: c.frame for s, c in cfg.soles.items()},
        sole_frame_ids={s: pm.getFrameId(c.frame) for s, c in cfg.soles.items()},
        sole_rectangles=_rectangles(cfg.soles),
        mj_sole_sites={s: mm.site(sole_site_name(s)).id for s in cfg.soles},
        mj_sole_geoms={s: mm.geom(sole_geom_name(s)).id for s in cfg.soles},
        mj_floor_geom=mm.geom(FLOOR).id,
        q_stand_pin=q_stand, q_stand_mj=jm.q_pin_to_mj(q_stand),
        com_height=float(com[2]), omega=float(np.sqrt(g / com[2])),
        mass=float(pin.computeTotalMass(pm)),
        torque_limits=np.array([effort[a] for a in acts]),
        joint_damping=mm.dof_damping[jm.act_mj_v].copy(),
        actuated_joints=acts, act_to_pin_v=jm.act_pin_v, act_to_mj_v=jm.act_mj_v,
        ground=ground, ground_gamma=gcfg.gamma.get(cfg.name),
        visual_meshes=_visual_meshes(spec, mm),
    )
    robot.reset()
    return robot
