"""MuJoCo side: MjSpec from the same URDF text, with a free base, motors, sole boxes and a floor."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robots.config import GroundConfig, RobotConfig
from robots.errors import RobotError
from robots.urdf import with_mujoco_compiler

TIMESTEP = 0.001  # s
FREEJOINT = "root"
FLOOR = "floor"
# Sole-floor contacts are explicit pairs (so friction can be stiffer than the normal direction);
# contype/conaffinity bits: only the mesh variant's URDF collision meshes collide automatically
# (with the floor and with each other, parent-child excluded); nothing else does.
_FLOOR_BITS = (1, 2)
_MESH_BITS = {"floor": (2, 1), "all": (2, 3)}  # meshes vs floor only / also with each other


@dataclass(frozen=True)
class VisualMesh:
    """One visual mesh: attached to MuJoCo body `body`, file `file`, geom pose in the body frame.

    pos (3,) m and quat (4,) w,x,y,z are the compiled geom pose; MuJoCo may re-centre the mesh
    vertices, so draw `mj_model.mesh_vert` of `mesh_id` (already in the geom frame) at that pose.
    """

    body: str
    file: str
    mesh_id: int
    geom_id: int
    pos: np.ndarray
    quat: np.ndarray


def sole_site_name(side: str) -> str:
    """MuJoCo site at the sole frame of `side`."""
    return f"{side}_sole"


def sole_geom_name(side: str) -> str:
    """MuJoCo box geom of the sole of `side`."""
    return f"{side}_sole_box"


def _set_contact(el, ground: GroundConfig) -> None:
    """Ground contact parameters on a geom or a contact pair."""
    el.solref = ground.solref
    el.solimp = ground.solimp
    el.condim = 3


def _strip_urdf_geoms(spec: mujoco.MjSpec, mesh_collisions: str) -> None:
    """URDF collision geoms (group 0): deleted ("none"), or kept colliding ("floor", "all").

    Visual geoms (group 1) never collide.
    """
    if mesh_collisions not in ("none", *_MESH_BITS):
        raise RobotError(f"mesh_collisions: unknown value {mesh_collisions!r}; valid: "
                         f"{', '.join(('none', *_MESH_BITS))}")
    for g in list(spec.geoms):
        if g.group == 0 and mesh_collisions == "none":
            spec.delete(g)
        elif g.group == 0:
            g.contype, g.conaffinity = _MESH_BITS[mesh_collisions]
        else:
            g.contype = g.conaffinity = 0
            g.group = 1


PAD_PREFIX = "pad_"


def pad_joint_names(side: str) -> tuple[str, str, str]:
    """The MuJoCo-only joints (slide z, hinge y, hinge x) of the compliant pad under `side`."""
    return tuple(f"{PAD_PREFIX}{side}_{a}" for a in ("z", "pitch", "roll"))


def _add_pad(spec: mujoco.MjSpec, body, side: str, sole, pads, hz: float):
    """A plate body under the sole on spring-damper joints; returns the body carrying the box."""
    hx, hy = sole.half_size
    k_z = pads.stiffness_z
    k = {"z": k_z, "pitch": k_z * (2 * hx) ** 2 / 12, "roll": k_z * (2 * hy) ** 2 / 12}
    pad = body.add_body(name=f"{PAD_PREFIX}{side}", pos=[*sole.centre, 0.0])
    m = pads.mass
    pad.mass = m
    pad.inertia = [m * (hy**2 + hz**2) / 3, m * (hx**2 + hz**2) / 3, m * (hx**2 + hy**2) / 3]
    pad.ipos = [0, 0, hz]
    pad.explicitinertial = True
    axes = {"z": [0, 0, 1], "pitch": [0, 1, 0], "roll": [1, 0, 0]}
    for name, a in zip(pad_joint_names(side), ("z", "pitch", "roll"), strict=True):
        j = pad.add_joint(name=name, axis=axes[a], pos=[0, 0, 0],
                          type=mujoco.mjtJoint.mjJNT_SLIDE if a == "z"
                          else mujoco.mjtJoint.mjJNT_HINGE)
        j.stiffness = [k[a], 0.0, 0.0]
        j.damping = [k[a] / pads.rate, 0.0, 0.0]
        j.armature = k[a] / pads.pad_omega**2
    parent = spec.body(sole.parent_link)
    parent.mass = parent.mass - m
    return pad


def _add_soles(spec: mujoco.MjSpec, cfg: RobotConfig, ground: GroundConfig) -> None:
    """A site at each sole frame and a box whose bottom face is the sole rectangle (on a
    compliant pad body if the ground has pads)."""
    hz = cfg.sole_box_half_height
    for side, sole in cfg.soles.items():
        body = spec.body(sole.frame)
        body.add_site(name=sole_site_name(side), pos=[0, 0, 0], size=[0.005, 0, 0])
        holder, pos = body, [*sole.centre, hz]
        if ground.pads is not None:
            holder, pos = _add_pad(spec, body, side, sole, ground.pads, hz), [0, 0, hz]
        box = holder.add_geom(
            name=sole_geom_name(side), type=mujoco.mjtGeom.mjGEOM_BOX, group=2,
            size=[*sole.half_size, hz], pos=pos, rgba=[0.2, 0.6, 0.9, 0.5],
            mass=0.0, contype=0, conaffinity=0,
        )
        _set_contact(box, ground)
        pair = spec.add_pair(name=f"{side}_sole_floor", geomname1=FLOOR,
                             geomname2=sole_geom_name(side))
        _set_contact(pair, ground)
        pair.solreffriction = ground.solref_friction or ground.solref
        mu = ground.friction
        pair.friction = [mu, mu, 0.005, 0.0001, 0.0001]


def _add_floor(spec: mujoco.MjSpec, ground: GroundConfig) -> None:
    floor = spec.worldbody.add_geom(
        name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], rgba=[0.8, 0.8, 0.8, 1]
    )
    floor.contype, floor.conaffinity = _FLOOR_BITS
    _set_contact(floor, ground)
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])


def _set_joints(spec: mujoco.MjSpec, cfg: RobotConfig, effort: dict[str, float],
                armature: dict[str, float]) -> None:
    """Armature, frictionloss, limits on; one motor (gear 1, ctrl = torque N m) per joint."""
    for j in spec.joints:
        if j.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        j.armature = armature.get(j.name, 0.0)
        if not cfg.keep_frictionloss:
            j.frictionloss = 0.0
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        act = spec.add_actuator(name=j.name, target=j.name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()
        act.gear = [1, 0, 0, 0, 0, 0]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-effort[j.name], effort[j.name]]


def build_spec(text: str, cfg: RobotConfig, ground: GroundConfig, effort: dict[str, float],
               armature: dict[str, float], mesh_collisions: str = "none") -> mujoco.MjSpec:
    """MjSpec of the robot from URDF text (absolute mesh paths).

    effort: joint -> torque limit N m; armature: joint -> kg m^2; mesh_collisions: "none",
    "floor" (URDF collision meshes also collide with the floor) or "all" (and with each other).
    """
    spec = mujoco.MjSpec.from_string(with_mujoco_compiler(text))
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # needed for a separate solreffriction
    spec.worldbody.first_body().add_freejoint(name=FREEJOINT)
    _strip_urdf_geoms(spec, mesh_collisions)
    _add_floor(spec, ground)
    _set_joints(spec, cfg, effort, armature)
    _add_soles(spec, cfg, ground)  # after the motors: pad joints are passive
    return spec


def visual_meshes(spec: mujoco.MjSpec, model: mujoco.MjModel) -> list[VisualMesh]:
    """The visual mesh geoms of a compiled model, with their mesh files."""
    out = []
    for gid in range(model.ngeom):
        if model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_MESH or model.geom_group[gid] != 1:
            continue
        mid = int(model.geom_dataid[gid])
        out.append(VisualMesh(
            body=model.body(int(model.geom_bodyid[gid])).name, file=spec.meshes[mid].file,
            mesh_id=mid, geom_id=gid, pos=model.geom_pos[gid].copy(),
            quat=model.geom_quat[gid].copy(),
        ))
    return out
