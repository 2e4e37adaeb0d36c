"""The robot's frame tree in data.mcap, as Foxglove's 3D panel draws a URDF from it.

``/robot_description`` carries the URDF the models were built from (``{"data": text}``, the
``std_msgs/String`` layout Foxglove reads; meshes as ``file://`` URIs of this machine), and
``/tf`` the URDF's own tree as ``foxglove.FrameTransform``: ``world`` to the root link, and each
joint's parent link to its child link, with the URDF link names as frame ids. The fixed joints
are sent once at t = 0 (MuJoCo fuses their links into their parents: they never move relative to
them); the root and every moving joint at each pose sample, from MuJoCo's body poses.

:func:`world_poses` composes the tree back into each link's pose in ``world`` (the Rerun
recording places the meshes with it).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["DESCRIPTION_TOPIC", "WORLD", "FrameTree", "UrdfJoint", "urdf_joints",
           "viewer_urdf", "world_poses"]

DESCRIPTION_TOPIC = "/robot_description"
WORLD = "world"


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: its type, parent and child links and origin (xyz [m], quaternion x, y,
    z, w of its rpy)."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray
    quat: np.ndarray


def urdf_joints(text: str) -> list[UrdfJoint]:
    """Every joint of a URDF, in file order."""
    out = []
    for j in ET.fromstring(text).findall("joint"):
        origin = j.find("origin")
        xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None
                                  else "0 0 0").split()]
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None
                                  else "0 0 0").split()]
        out.append(UrdfJoint(j.get("name"), j.get("type"), j.find("parent").get("link"),
                             j.find("child").get("link"), np.array(xyz),
                             Rotation.from_euler("xyz", rpy).as_quat()))
    return out


def viewer_urdf(text: str) -> str:
    """The URDF with absolute mesh paths as ``file://`` URIs (a viewer resolves a URI, not a
    bare path)."""
    return re.sub(r'filename="(/[^"]+)"', r'filename="file://\1"', text)


class FrameTree:
    """The URDF's frames from MuJoCo's body poses. ``bodies``: MuJoCo body name -> id (the
    moving links are bodies, with the URDF link's frame; fused fixed links are not)."""

    def __init__(self, text: str, bodies: dict[str, int]):
        self.joints = urdf_joints(text)
        children = {j.child for j in self.joints}
        roots = {j.parent for j in self.joints} - children
        if len(roots) != 1:
            raise ValueError(f"URDF: {len(roots)} root links ({sorted(roots)}), need one")
        self.root = roots.pop()
        by_child = {j.child: j for j in self.joints}
        self.fixed = [j for j in self.joints if j.kind == "fixed"]
        self.moving = [j for j in self.joints if j.kind != "fixed"]
        for link in [self.root, *(j.child for j in self.moving)]:
            if link not in bodies:
                raise ValueError(f"URDF link {link!r} moves but is no MuJoCo body")

        def anchor(link: str) -> tuple[int, Rotation, np.ndarray]:
            """(body, rotation, offset): the link's frame in the body it was fused into."""
            if link in bodies:
                return bodies[link], Rotation.identity(), np.zeros(3)
            j = by_child[link]  # a fused link hangs on a fixed joint
            body, rot, pos = anchor(j.parent)
            return body, rot * Rotation.from_quat(j.quat), pos + rot.apply(j.xyz)

        parents = [anchor(j.parent) for j in self.moving]
        self._parent_body = np.array([p[0] for p in parents], dtype=int)
        self._parent_quat = Rotation.concatenate([p[1] for p in parents]).as_quat()
        self._parent_pos = np.array([p[2] for p in parents]).reshape(-1, 3)
        self._child_body = np.array([bodies[j.child] for j in self.moving], dtype=int)
        self._root_body = bodies[self.root]

    def static(self) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
        """(parent, child, xyz, quat x y z w) of every fixed joint: its URDF origin."""
        return [(j.parent, j.child, j.xyz, j.quat) for j in self.fixed]

    def moving_transforms(self, xpos: np.ndarray, xquat: np.ndarray
                          ) -> list[tuple[str, str, list[float], list[float]]]:
        """(parent, child, xyz, quat x y z w): world to the root link, and each moving joint's
        parent link to child link, from MuJoCo's ``xpos`` (nbody, 3) and ``xquat`` (w, x, y,
        z); plain floats (what the /tf writer formats fastest).

        Quaternion products written out on the stacked joints (scipy's Rotation did the same
        in ~10 calls of ~20 us each: this runs every pose sample of every run)."""
        q = xquat[:, [1, 2, 3, 0]]
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        qb = q[self._parent_body]
        r_parent = _quat_mul(qb, self._parent_quat)
        p_parent = xpos[self._parent_body] + _quat_apply(qb, self._parent_pos)
        inv = r_parent * _CONJ
        r_rel = _quat_mul(inv, q[self._child_body])
        p_rel = _quat_apply(inv, xpos[self._child_body] - p_parent)
        out = [(WORLD, self.root, xpos[self._root_body].tolist(), q[self._root_body].tolist())]
        out += [(j.parent, j.child, p, r) for j, p, r in
                zip(self.moving, p_rel.tolist(), r_rel.tolist(), strict=True)]
        return out


_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])  # x, y, z, w: the inverse of a unit quaternion


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a b of stacked quaternions (N, 4), x, y, z, w."""
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.column_stack([aw * bx + ax * bw + ay * bz - az * by,
                            aw * by - ax * bz + ay * bw + az * bx,
                            aw * bz + ax * by - ay * bx + az * bw,
                            aw * bw - ax * bx - ay * by - az * bz])


def _quat_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Stacked unit quaternions q (N, 4) (x, y, z, w) applied to vectors v (N, 3):
    v + 2 w (u x v) + 2 u x (u x v), u the vector part."""
    u, w = q[:, :3], q[:, 3:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b of (N, 3) arrays (np.cross costs ~10 us of checks on 31 rows)."""
    return a[:, [1, 2, 0]] * b[:, [2, 0, 1]] - a[:, [2, 0, 1]] * b[:, [1, 2, 0]]


def world_poses(transforms: list[dict]) -> dict[str, tuple[np.ndarray, ...]]:
    """Each frame's pose in ``world`` over time from FrameTransform messages: {frame: (t (T,),
    position (T, 3), quaternion x y z w (T, 4))}, at the instants its own transform or an
    ancestor's was sent (a frame's transform holds until its next one)."""
    series: dict[str, list] = {}
    parent_of: dict[str, str] = {}
    for tf in transforms:
        t = tf["timestamp"]["sec"] + 1e-9 * tf["timestamp"]["nsec"]
        tr, q = tf["translation"], tf["rotation"]
        parent_of[tf["child_frame_id"]] = tf["parent_frame_id"]
        series.setdefault(tf["child_frame_id"], []).append(
            (t, tr["x"], tr["y"], tr["z"], q["x"], q["y"], q["z"], q["w"]))
    done: dict[str, tuple[np.ndarray, ...]] = {}

    def pose(frame: str) -> tuple[np.ndarray, ...]:
        if frame in done:
            return done[frame]
        a = np.array(sorted(series[frame]))
        t, p, q = a[:, 0], a[:, 1:4], a[:, 4:8]
        parent = parent_of[frame]
        if parent != WORLD:
            tp, pp, qp = pose(parent)
            times = np.union1d(t, tp)
            # the latest transform at or before each instant (the first one before it starts)
            mine = np.clip(np.searchsorted(t, times, side="right") - 1, 0, None)
            theirs = np.clip(np.searchsorted(tp, times, side="right") - 1, 0, None)
            r_parent = Rotation.from_quat(qp[theirs])
            p = pp[theirs] + r_parent.apply(p[mine])
            q = (r_parent * Rotation.from_quat(q[mine])).as_quat()
            t = times
        done[frame] = (t, p, q)
        return done[frame]

    for frame in series:
        pose(frame)
    return done
