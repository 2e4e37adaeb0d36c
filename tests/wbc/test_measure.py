"""The vectorised contact-force sum and the cfrc_ext external force equal MuJoCo's
per-contact mj_contactForce (plus the applied push), to 1e-9."""

import mujoco
import numpy as np

import robots
from wbc import WBCCommand, WholeBodyController, measure


def test_total_contact_force_matches_mj_contact_force():
    robot = robots.load("talos")
    robot.reset()
    ctrl = WholeBodyController(robot)
    checked = 0
    for k in range(400):
        c, _ = measure.true_com(robot)
        offset = 0.02 * np.array([np.sin(0.05 * k), np.cos(0.07 * k)])
        robot.mj_data.xfrc_applied[1, :2] = 10.0 * np.sin(0.03 * k), -4.0  # a push on the base
        robot.mj_data.ctrl[:] = ctrl.step(WBCCommand(p_c_cmd=c[:2] + offset)).tau
        mujoco.mj_step(robot.mj_model, robot.mj_data)
        fast = measure.total_contact_force(robot)
        loop = sum((f for _, _, f in measure.contact_forces(robot)), np.zeros(3))
        np.testing.assert_allclose(fast, loop, rtol=1e-9, atol=1e-9)
        pushed = loop + robot.mj_data.xfrc_applied[1:, :3].sum(axis=0)
        np.testing.assert_allclose(measure.external_force(robot), pushed, rtol=1e-9, atol=1e-9)
        checked += robot.mj_data.ncon > 0
    assert checked > 300


def test_true_cop_is_the_normal_force_weighted_mean_of_the_contact_points():
    robot = robots.load("talos")
    robot.reset()
    ctrl = WholeBodyController(robot)
    lo = hi = None
    for k in range(300):
        c, _ = measure.true_com(robot)
        offset = 0.02 * np.array([np.sin(0.05 * k), np.cos(0.07 * k)])
        robot.mj_data.ctrl[:] = ctrl.step(WBCCommand(p_c_cmd=c[:2] + offset)).tau
        mujoco.mj_step(robot.mj_model, robot.mj_data)
        contacts = measure.contact_forces(robot)  # mj_contactForce, contact by contact
        fz = np.array([f[2] for _, _, f in contacts])
        points = np.array([p[:2] for _, p, _ in contacts])
        expected = (points * fz[:, None]).sum(axis=0) / fz.sum()
        np.testing.assert_allclose(measure.true_cop(robot), expected, rtol=1e-9, atol=1e-12)
        lo = points.min(axis=0) if lo is None else np.minimum(lo, points.min(axis=0))
        hi = points.max(axis=0) if hi is None else np.maximum(hi, points.max(axis=0))
        cop = measure.true_cop(robot)
        assert np.all(cop >= points.min(axis=0) - 1e-12) and np.all(cop <= points.max(axis=0)
                                                                    + 1e-12)
    assert np.all(hi - lo > 0.05)  # the contacts spanned the soles: a real check of the mean


def test_floor_forces_equal_the_separate_measurements():
    """FloorForces (one compiled pass per step, the plant's) gives the gait's sole forces bit for
    bit and the true CoP and realised cCoP of true_cop and realised_ccop (cfrc_ext) to 1e-12,
    each sole's horizontal force that of mj_contactForce contact by contact (contact_forces) to
    1e-9 N, with an applied push and the cCoP moving over the soles; soles_only agrees with the
    per-contact reading."""
    robot = robots.load("talos")
    robot.reset()
    ctrl = WholeBodyController(robot)
    floor = measure.FloorForces(robot)
    worst_cop = worst_pc = worst_fxy = largest_fxy = 0.0
    sole_of = {g: i for i, g in enumerate(robot.mj_sole_geoms[s] for s in measure.SIDES)}
    for k in range(400):
        c, _ = measure.true_com(robot)
        offset = 0.03 * np.array([np.sin(0.05 * k), np.cos(0.07 * k)])
        robot.mj_data.xfrc_applied[1, :2] = 10.0 * np.sin(0.03 * k), -4.0
        robot.mj_data.ctrl[:] = ctrl.step(WBCCommand(p_c_cmd=c[:2] + offset)).tau
        mujoco.mj_step(robot.mj_model, robot.mj_data)
        floor.update()
        assert np.array_equal(floor.sole_fn, measure.sole_normal_force_array(robot))
        assert floor.sole_forces() == measure.sole_normal_forces(robot)
        worst_cop = max(worst_cop, float(np.abs(floor.cop - measure.true_cop(robot)).max()))
        worst_pc = max(worst_pc, float(np.abs(floor.pc - measure.realised_ccop(robot)).max()))
        fxy = np.zeros((len(measure.SIDES), 2))
        for g, _, f in measure.contact_forces(robot):
            if g in sole_of:
                fxy[sole_of[g]] += f[:2]
        worst_fxy = max(worst_fxy, float(np.abs(floor.sole_fxy - fxy).max()))
        largest_fxy = max(largest_fxy, float(np.abs(fxy).max()))
        soles = set(robot.mj_sole_geoms.values())
        assert measure.soles_only(robot) == all(
            g in soles for g, _, _ in measure.contact_forces(robot))
    assert worst_cop < 1e-12 and worst_pc < 1e-12
    assert worst_fxy < 1e-9 and largest_fxy > 1.0  # the push loaded the soles sideways


def test_floor_forces_with_nothing_on_the_floor():
    robot = robots.load("talos")
    robot.reset()
    robot.mj_data.qpos[2] += 0.5  # lifted clear of the floor
    mujoco.mj_forward(robot.mj_model, robot.mj_data)
    floor = measure.FloorForces(robot)
    floor.update()
    assert robot.mj_data.ncon == 0 and measure.soles_only(robot)
    assert np.all(floor.sole_fn == 0.0) and np.all(np.isnan(floor.cop))
    assert np.all(floor.sole_fxy == 0.0)
    np.testing.assert_allclose(floor.pc, measure.realised_ccop(robot), atol=1e-12)
