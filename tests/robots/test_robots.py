"""robots/: the MuJoCo and Pinocchio models of each robot agree, and the robot stands."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import robots
from robots.standing import floor_contacts, pd_gains, pd_torque

NAMES = ["talos", "g1"]


@pytest.fixture(scope="module", params=NAMES)
def robot(request):
    return robots.load(request.param)


def random_q(r: robots.Robot, rng: np.random.Generator) -> np.ndarray:
    """Random Pinocchio configuration: joints uniform within limits, random base pose."""
    pm = r.pin_model
    q = rng.uniform(pm.lowerPositionLimit.clip(-4, 4), pm.upperPositionLimit.clip(-4, 4))
    q[:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    return q


def S_matrix(r: robots.Robot, q_pin: np.ndarray) -> np.ndarray:
    """(nv, nv) with v_mj = S v_pin."""
    nv = r.pin_model.nv
    return np.column_stack([r.v_pin_to_mj(e, q_pin) for e in np.eye(nv)])


def mj_at(r: robots.Robot, q_pin, v_pin=None) -> mujoco.MjData:
    d = mujoco.MjData(r.mj_model)
    d.qpos[:] = r.q_pin_to_mj(q_pin)
    if v_pin is not None:
        d.qvel[:] = r.v_pin_to_mj(v_pin, q_pin)
    mujoco.mj_forward(r.mj_model, d)
    return d


def test_mass(robot):
    assert robot.mj_model.body_mass.sum() == pytest.approx(robot.mass, rel=1e-9)
    assert robot.mass == pytest.approx(pin.computeTotalMass(robot.pin_model), rel=1e-12)


def test_com_random(robot):
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = random_q(robot, rng)
        d = mj_at(robot, q)
        c = pin.centerOfMass(robot.pin_model, robot.pin_data, q)
        np.testing.assert_allclose(d.subtree_com[0], c, atol=1e-9)


def test_sole_jacobians(robot):
    rng = np.random.default_rng(1)
    m, pm, pd = robot.mj_model, robot.pin_model, robot.pin_data
    for _ in range(10):
        q = random_q(robot, rng)
        d = mj_at(robot, q)
        pin.computeJointJacobians(pm, pd, q)
        pin.updateFramePlacements(pm, pd)
        S = S_matrix(robot, q)
        for side, fid in robot.sole_frame_ids.items():
            sid = robot.mj_sole_sites[side]
            np.testing.assert_allclose(d.site_xpos[sid], pd.oMf[fid].translation, atol=1e-9)
            np.testing.assert_allclose(d.site_xmat[sid].reshape(3, 3), pd.oMf[fid].rotation,
                                       atol=1e-9)
            jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jp, jr, sid)
            J = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(np.vstack([jp, jr]) @ S, J, atol=1e-8)


def test_mass_matrix_and_bias(robot):
    rng = np.random.default_rng(2)
    m, pm, pd = robot.mj_model, robot.pin_model, robot.pin_data
    for _ in range(10):
        q = random_q(robot, rng)
        v = rng.normal(size=pm.nv)
        d = mj_at(robot, q, v)
        S = S_matrix(robot, q)
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        M = pin.crba(pm, pd, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(S.T @ M_mj @ S, M, atol=1e-8)
        # gravity alone
        g = pin.computeGeneralizedGravity(pm, pd, q)
        np.testing.assert_allclose(S.T @ mj_at(robot, q).qfrc_bias, g, atol=1e-6)
        # full bias: b_pin = S^T b_mj + M_pin [omega x v_lin; 0] (dS/dt term of the base)
        b = S.T @ d.qfrc_bias + M[:, :3] @ np.cross(v[3:6], v[:3])
        np.testing.assert_allclose(b, pin.nonLinearEffects(pm, pd, q, v), atol=1e-6)


def test_maps_round_trip_and_integration(robot):
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = random_q(robot, rng)
        v = rng.normal(size=robot.pin_model.nv)
        qm = robot.q_pin_to_mj(q)
        np.testing.assert_allclose(robot.q_mj_to_pin(qm), q, atol=1e-15)
        np.testing.assert_allclose(robot.v_mj_to_pin(robot.v_pin_to_mj(v, q), qm), v, atol=1e-12)
        # velocities mean the same motion: integrate in both conventions
        qm_next = qm.copy()
        mujoco.mj_integratePos(robot.mj_model, qm_next, robot.v_pin_to_mj(v, q), 1e-5)
        q_next = pin.integrate(robot.pin_model, q, v * 1e-5)  # exp vs Euler: O(h^2)
        np.testing.assert_allclose(robot.q_mj_to_pin(qm_next), q_next, atol=1e-9)
    tau = rng.normal(size=robot.pin_model.nv)
    ctrl = robot.joints.tau_pin_to_ctrl(tau)
    assert np.array_equal(ctrl, tau[robot.act_to_pin_v])
    for i, name in enumerate(robot.actuated_joints):
        j = robot.pin_model.getJointId(name)
        assert robot.act_to_pin_v[i] == robot.pin_model.idx_vs[j]
        m = robot.mj_model
        assert robot.act_to_mj_v[i] == m.jnt_dofadr[m.actuator_trnid[i, 0]]


def test_standing_posture(robot):
    pm, pd, q = robot.pin_model, robot.pin_data, robot.q_stand_pin
    pin.framesForwardKinematics(pm, pd, q)
    mids = []
    for side, fid in robot.sole_frame_ids.items():
        M = pd.oMf[fid]
        assert abs(M.translation[2]) < 1e-4
        assert np.arccos(np.clip(M.rotation[2, 2], -1, 1)) < 1e-3
        rect = robot.sole_rectangles[side]
        mids.append(M.act(np.array([*rect.centre, 0.0])))
        sid = robot.mj_sole_sites[side]
        assert abs(robot.mj_data.site_xpos[sid][2]) < 1e-4
    com = pin.centerOfMass(pm, pd, q)
    np.testing.assert_allclose(com[:2], np.mean(mids, 0)[:2], atol=1e-6)
    assert robot.com_height == pytest.approx(com[2])
    assert robot.omega == pytest.approx(np.sqrt(9.81 / com[2]))
    assert not robot.mj_data.qvel.any()


def test_standing_no_mesh_touches_floor(robot):
    """At the standing posture no URDF collision mesh reaches 1 mm below the floor.

    (TALOS's foot mesh bottom is 0.4 mm below its URDF sole frame, so it touches.)
    """
    r = robots.load(robot.name, mesh_collisions="floor")
    d = r.mj_data
    for c in d.contact[: d.ncon]:
        if int(c.geom[1]) not in r.mj_sole_geoms.values():
            assert c.dist > -1e-3, r.mj_model.body(int(r.mj_model.geom_bodyid[c.geom[1]])).name


@pytest.mark.parametrize("ground", ["stiff", "compliant"])
def test_pd_stands(robot, ground):
    r = robot if ground == "stiff" else robots.load(robot.name, ground)
    r.reset()
    m, d = r.mj_model, r.mj_data
    kp, kd = pd_gains(r)
    z0, soles = d.qpos[2], set(r.mj_sole_geoms.values())
    for _ in range(2000):
        d.ctrl[:] = pd_torque(r, kp, kd)
        mujoco.mj_step(m, d)
        assert abs(d.qpos[2] - z0) < 0.03
        assert set(floor_contacts(r)) <= soles
    assert set(floor_contacts(r)) == soles
    assert np.linalg.norm(d.qpos[:2] - r.q_stand_mj[:2]) < 0.05
    r.reset()


def test_model_settings(robot):
    m = robot.mj_model
    assert m.opt.timestep == 0.001
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.nu == m.nv - 6 == len(robot.torque_limits)
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], robot.torque_limits)
    assert (m.actuator_gear[:, 0] == 1).all() and m.actuator_ctrllimited.all()
    assert m.jnt_limited[1:].all()
    np.testing.assert_allclose(m.dof_armature[robot.act_to_mj_v],
                               robot.pin_model.armature[robot.act_to_pin_v])
    colliding = {g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]}
    assert colliding == {robot.mj_floor_geom}  # soles collide through explicit pairs only
    assert {int(m.pair_geom2[i]) for i in range(m.npair)} == set(robot.mj_sole_geoms.values())
    assert robot.visual_meshes and all(v.file for v in robot.visual_meshes)
    assert robot.ground == "stiff" and robot.ground_gamma is None
    assert robot.wbc_budget == {}


def test_compliant_pads_are_mujoco_only_and_keep_the_models_equal():
    """The pads' joints exist in MuJoCo only; mass, CoM and the joint maps still agree."""
    r = robots.load("talos", "compliant")
    m, pm = r.mj_model, r.pin_model
    pads = [m.joint(j).name for j in range(m.njnt) if m.joint(j).name.startswith("pad_")]
    assert len(pads) == 6 and m.nv == pm.nv + 6 and m.nu == pm.nv - 6
    assert float(m.body_subtreemass[1]) == pytest.approx(pin.computeTotalMass(pm), rel=1e-9)
    q_mj = r.joints.q_pin_to_mj(r.q_stand_pin)
    np.testing.assert_allclose(r.joints.q_mj_to_pin(q_mj), r.q_stand_pin, atol=1e-12)
    d = mujoco.MjData(m)
    d.qpos[:] = q_mj
    mujoco.mj_forward(m, d)
    data = pm.createData()
    pin.centerOfMass(pm, data, r.q_stand_pin)
    np.testing.assert_allclose(d.subtree_com[1], data.com[0], atol=1e-4)  # pads at rest length


def test_unknown_names():
    with pytest.raises(robots.RobotError, match=r"'atlas'; valid: talos, g1"):
        robots.load("atlas")
    with pytest.raises(robots.RobotError, match=r"'ice'; valid: stiff, compliant"):
        robots.load("talos", ground="ice")
    with pytest.raises(robots.RobotError, match=r"'some'; valid: none, floor, all"):
        robots.load("talos", mesh_collisions="some")
    assert {"talos", "g1"} <= set(robots.available())
