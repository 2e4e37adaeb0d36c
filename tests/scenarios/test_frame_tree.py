"""FrameTree.moving_transforms (quaternion products written out, every pose sample of a run)
equals the same composition done with scipy's Rotation, at a random posture and trunk
orientation, to rounding."""

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

import robots
from robots.urdf import urdf_text
from scenarios.runlog.frames import FrameTree


def test_moving_transforms_equal_scipy_composition():
    robot = robots.load("talos")
    robot.reset()
    m, d = robot.mj_model, robot.mj_data
    rng = np.random.default_rng(1)
    d.qpos[7:] += rng.normal(scale=0.3, size=m.nq - 7)
    d.qpos[3:7] = rng.normal(size=4) / 2.0  # not unit: MuJoCo normalises, so do both sides
    mujoco.mj_kinematics(m, d)
    tree = FrameTree(urdf_text(robot.config), {m.body(b).name: b for b in range(m.nbody)})
    got = tree.moving_transforms(d.xpos, d.xquat)
    rot = Rotation.from_quat(d.xquat[:, [1, 2, 3, 0]])
    pb, cb = tree._parent_body, tree._child_body
    r_parent = rot[pb] * Rotation.from_quat(tree._parent_quat)
    p_parent = d.xpos[pb] + rot[pb].apply(tree._parent_pos)
    r_rel = r_parent.inv() * rot[cb]
    p_rel = r_parent.inv().apply(d.xpos[cb] - p_parent)
    assert len(got) == 1 + len(tree.moving)
    np.testing.assert_allclose(got[0][2], d.xpos[tree._root_body], atol=1e-15)
    np.testing.assert_allclose(got[0][3], rot[tree._root_body].as_quat(), atol=1e-15)
    np.testing.assert_allclose([g[2] for g in got[1:]], p_rel, atol=1e-14)
    np.testing.assert_allclose([g[3] for g in got[1:]], r_rel.as_quat(), atol=1e-14)
    assert all(isinstance(v, float) for g in got for v in (*g[2], *g[3]))
