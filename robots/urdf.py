"""Locate example-robot-data and rewrite a URDF into the text both models are built from."""

from __future__ import annotations

import re
from functools import cache
from importlib import metadata
from pathlib import Path

from robots.config import RobotConfig
from robots.errors import RobotError


@cache
def erd_robots_dir() -> Path:
    """Directory `.../share/example-robot-data/robots` of the installed example-robot-data."""
    dist = metadata.distribution("example-robot-data")
    for f in dist.files or ():
        s = str(f).replace("\\", "/")
        if s.endswith("example-robot-data/robots/talos_data/robots/talos_reduced.urdf"):
            return Path(dist.locate_file(f)).parents[2]
    raise FileNotFoundError("example-robot-data is installed but its robots/ directory is missing")


def resolve_packages(text: str) -> str:
    """Replace `package://example-robot-data/...` (and any `package://X/`) by absolute paths."""
    share = erd_robots_dir().parents[1]
    return re.sub(r"package://", str(share) + "/", text)


def lock_joints(text: str, joints: tuple[str, ...]) -> str:
    """Turn each named joint into a fixed joint (its child then sits at joint angle 0)."""
    for name in joints:
        pat = re.compile(r'(<joint\s+name="' + re.escape(name) + r'"\s+type=")(\w+)(")')
        text, n = pat.subn(r"\1fixed\3", text)
        if n != 1:
            raise RobotError(f"locked_joints: cannot lock joint {name!r}: the URDF defines it "
                             f"{n} times (must be once)")
    return text


def add_sole_links(text: str, cfg: RobotConfig) -> str:
    """Add a massless fixed link for each sole frame that the URDF lacks."""
    extra = []
    for sole in cfg.soles.values():
        if sole.offset_xyz is None:
            if f'<link name="{sole.frame}"' not in text:
                raise RobotError(f"soles: sole frame {sole.frame!r} is not in the URDF and no "
                                 "offset_xyz adds it")
            continue
        xyz = " ".join(f"{x:.10g}" for x in sole.offset_xyz)
        extra.append(
            f'<link name="{sole.frame}"/>'
            f'<joint name="{sole.frame}_joint" type="fixed"><parent link="{sole.parent_link}"/>'
            f'<child link="{sole.frame}"/><origin xyz="{xyz}" rpy="0 0 0"/></joint>'
        )
    return text.replace("</robot>", "".join(extra) + "</robot>")


def urdf_text(cfg: RobotConfig) -> str:
    """The URDF of `cfg` with absolute mesh paths, locked joints and sole links (str)."""
    text = (erd_robots_dir() / cfg.urdf).read_text()
    return add_sole_links(lock_joints(resolve_packages(text), cfg.locked_joints), cfg)


def with_mujoco_compiler(text: str) -> str:
    """Insert the `<mujoco><compiler/></mujoco>` extension MuJoCo's URDF importer reads."""
    ext = '<mujoco><compiler discardvisual="false" fusestatic="true" strippath="false"/></mujoco>'
    return re.sub(r"(<robot\b[^>]*>)", lambda m: m.group(1) + ext, text, count=1)


def srdf_posture(path: Path, state: str) -> dict[str, float]:
    """Joint angles {name: rad} of SRDF `group_state` `state` (single-valued joints only)."""
    text = path.read_text()
    m = re.search(r'<group_state\s+name="' + re.escape(state) + r'"[^>]*>(.*?)</group_state>',
                  text, re.S)
    if m is None:
        raise RobotError(f"posture: group_state {state!r} is not in {path}")
    out = {}
    for name, value in re.findall(r'<joint\s+name="([^"]+)"\s+value="([^"]+)"', m.group(1)):
        vals = value.split()
        if len(vals) == 1:
            out[name] = float(vals[0])
    return out


def srdf_rotor_armature(path: Path) -> dict[str, float]:
    """Reflected rotor inertia {joint: kg m^2} = rotor inertia * gear_ratio^2 (SRDF rotor_params).

    (The SRDF attribute `mass` holds the rotor inertia, as Pinocchio's loadRotorParameters reads.)
    """
    block = re.search(r"<rotor_params>(.*?)</rotor_params>", path.read_text(), re.S)
    if block is None:
        return {}
    pat = r'<joint\s+name="([^"]+)"\s+mass="([^"]+)"\s+gear_ratio="([^"]+)"'
    return {n: float(m) * float(g) ** 2 for n, m, g in re.findall(pat, block.group(1))}
