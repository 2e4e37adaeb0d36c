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
