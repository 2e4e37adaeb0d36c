"""Whole-body QP controller on TALOS (stiff ground): measurement, derivatives, realisation.

The realised cCoP p_c = c - c''/omega^2 (eqs. 2.15, 3.9) is measured from MuJoCo's contact forces
of each step and compared with the command held over the 10 ms feedback period.
"""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import robots
import wbc
from robots.standing import pd_gains, pd_torque
from tools import wbc_experiments as ex
from wbc import kernels, measure
from wbc.state import LWA, WholeBodyState
from wbc.tasks import corner_index, corner_jacobians, corner_selector

MM = 1e-3


@pytest.fixture(scope="module")
def talos():
    return robots.load("talos")


@pytest.fixture(scope="module")
def standing(talos):
    return ex.run_standing(talos, duration=10.0)


@pytest.fixture(scope="module", params=["left", "right"])
def single(request):
    robot = robots.load("talos")
    log, marks = ex.run_single_support(robot, request.param)
    return robot, log, marks


# ---------------------------------------------------------------- measurement
def test_com_acceleration_three_ways_agree(talos):
    """Contact forces + xfrc_applied, mj_rnePostConstraint, and finite differences of cdot."""
    m, d = talos.mj_model, talos.mj_data
    talos.reset()
    kp, kd = pd_gains(talos)
    worst_rne = worst_fd = 0.0
    for k in range(300):
        d.ctrl[:] = pd_torque(talos, kp, kd)
        d.xfrc_applied[1, :3] = [10.0 * math.sin(k / 30), 5.0, 0.0]
        mujoco.mj_forward(m, d)
        a_f, a_rne = measure.com_acceleration(talos), measure.com_acceleration_rne(talos)
        _, cd0 = measure.true_com(talos, recompute=False)
        mujoco.mj_step(m, d)
        _, cd1 = measure.true_com(talos)
        worst_rne = max(worst_rne, np.abs(a_rne - a_f).max())
        if k > 5:
            worst_fd = max(worst_fd, np.abs((cd1 - cd0) / m.opt.timestep - a_f).max())
    d.xfrc_applied[:] = 0.0
    assert worst_rne < 1e-9
    assert worst_fd < 2e-3  # m/s^2: O(h) of the discrete step, 0.2 mm of cCoP at most


def test_true_com_matches_pinocchio(talos):
    talos.reset()
    rng = np.random.default_rng(3)
    talos.mj_data.qvel[:] = rng.normal(size=talos.mj_model.nv) * 0.3
    c, cd = measure.true_com(talos)
    q, v = talos.state_pin()
    pd = talos.pin_model.createData()
    pin.centerOfMass(talos.pin_model, pd, q, v)
    np.testing.assert_allclose(c, pd.com[0], atol=1e-12)
    np.testing.assert_allclose(cd, pd.vcom[0], atol=1e-12)


# ---------------------------------------------------------------- derivatives
def test_swing_trajectory_derivatives_and_boundaries():
    p0, p1, T = np.array([0.0, 0.1, 0.0]), np.array([0.3, 0.1, 0.02]), 0.8
    h = 1e-6
    for t in np.linspace(0.01, T - 0.01, 23):
        s, sp, sm = (wbc.swing_trajectory(p0, p1, t + e, T) for e in (0.0, h, -h))
        np.testing.assert_allclose(s.velocity, (sp.position - sm.position) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(s.acceleration, (sp.velocity - sm.velocity) / (2 * h),
                                   atol=1e-6)
    for t, p in ((0.0, p0), (T, p1)):
        s = wbc.swing_trajectory(p0, p1, t, T)
        np.testing.assert_allclose(s.position, p, atol=1e-15)
        np.testing.assert_allclose(s.velocity, 0.0, atol=1e-12)
        np.testing.assert_allclose(s.acceleration, 0.0, atol=1e-12)
    mid = wbc.swing_trajectory(p0, p1, T / 2, T, apex=0.05)
    assert mid.position[2] == pytest.approx(0.01 + 0.05)


def test_sole_drift_and_corner_jacobians_match_finite_differences(talos):
    """Jdot v (classical, LWA) = d/dt (J v) along q(t) = q + t v, a(t) = 0; corner J vs FD."""
    rng = np.random.default_rng(7)
    st = WholeBodyState(talos)
    q = talos.q_stand_pin.copy()
    q[7:] += rng.normal(size=30) * 0.1
    v = rng.normal(size=st.model.nv)
    st.update(q, v)
    pm, h = st.model, 1e-6
    for side in ("left", "right"):
        fid = st.fids[side]

        def jv(t, fid=fid):
            qt = pin.integrate(pm, q, v * t)
            d = pm.createData()
            pin.computeJointJacobians(pm, d, qt)
            pin.updateFramePlacements(pm, d)
            return pin.getFrameJacobian(pm, d, fid, LWA) @ v

        np.testing.assert_allclose(st.drift[side], (jv(h) - jv(-h)) / (2 * h), atol=2e-6)
        Jc = np.zeros((12, pm.nv))
        corner_jacobians(st, side, Jc, corner_selector(), corner_index())
        dq = rng.normal(size=pm.nv)
        fd = []
        for e in (h, -h):
            d = pm.createData()
            pin.framesForwardKinematics(pm, d, pin.integrate(pm, q, dq * e))
            M = d.oMf[fid]
            fd.append((st.corners_local[side] @ M.rotation.T + M.translation).ravel())
        np.testing.assert_allclose(Jc @ dq, (fd[0] - fd[1]) / (2 * h), atol=1e-7)


# ---------------------------------------------------------------- realisation
def _check_constraints(log, robot, cfg: wbc.WBCConfig | None = None):
    cfg = cfg or wbc.WBCConfig()
    tol = 1e-4  # N, of the ProxQP eps_abs = 1e-6 on the scaled problem
    for forces in log.forces:
        for f in forces.values():
            assert (f[:, 2] >= cfg.f_min - tol).all()
            assert (np.abs(f[:, :2]) <= cfg.mu * f[:, 2:3] + tol).all()
    tau = np.asarray(log.tau)
    assert (np.abs(tau) <= robot.torque_limits + 1e-9).all()
    assert max(log.tau_excess) < 1e-3


@pytest.mark.slow
def test_standing_realises_the_ccop(standing, talos):
    """10 s standing under CoM feedback (tau = 10 ms): p99 <= 2 mm, max <= 5 mm."""
    st = standing.error_stats(standing.after(ex.SETTLE))
    print(f"standing: p99 {st['p99'] / MM:.4f} mm, max {st['max'] / MM:.4f} mm, "
          f"p50 {st['p50'] / MM:.6f} mm; including settle: max {standing.error().max() / MM:.2f}")
    assert standing.failures == 0
    assert st["p99"] <= 2 * MM and st["max"] <= 5 * MM
    assert all(standing.soles_only)
    assert np.ptp(standing.base_z) < 2e-3


@pytest.mark.slow
def test_standing_constraints_hold_on_every_tick(standing, talos):
    _check_constraints(standing, talos)
    assert set(standing.status) == {"solved"}


def test_ccop_step_realised_within_the_period(talos):
    """The command jumps 3 cm forward at t = 0.5 s for 100 ms (and back)."""
    log = ex.run_step(talos, amplitude=0.03, t_step=0.5, hold=0.1)
    e, i0 = log.error(), 500
    print("step error per ms (mm):", np.round(e[i0:i0 + 12] / MM, 2),
          f"max from 3 ms: {e[i0 + 3:i0 + 100].max() / MM:.2f} mm")
    assert log.failures == 0
    assert e[i0 + 3:i0 + 100].max() < 3 * MM
    assert e[i0 + 6:i0 + 10].max() < 2 * MM
    assert e[i0 + 103:i0 + 200].max() < 3 * MM


@pytest.mark.slow
def test_single_support_and_transfer(single):
    robot, log, marks = single
    ss = ex.single_mask(log)
    e = log.error()
    hold = log.after(marks[3]) & ~log.after(marks[4])
    print(f"{log.stance[int(marks[3] * 1000)]}: single support p99 "
          f"{np.quantile(e[ss], 0.99) / MM:.3f} mm max {e[ss].max() / MM:.3f} mm; hold max "
          f"{e[hold].max() / MM:.3f} mm; whole run max {e[log.after(ex.SETTLE)].max() / MM:.2f}")
    assert log.failures == 0
    assert all(log.soles_only)
    assert np.ptp(log.base_z) < 0.02
    assert e[hold].max() < 0.5 * MM
    assert np.quantile(e[ss], 0.99) < 2 * MM and e[ss].max() < 8 * MM
    # the touchdown spike: 11.6 mm on the stiff ground of robots.config (impedance 0.99-0.9999)
    assert e[log.after(ex.SETTLE)].max() < 15 * MM
    _check_constraints(log, robot)
    com = np.asarray(log.com)
    assert np.abs(com[-1, :2] - com[0, :2]).max() < 5 * MM


# ---------------------------------------------------------------- failures
def _tick(robot, ctrl, n=1):
    c, _ = measure.true_com(robot)
    out = None
    for _ in range(n):
        out = ctrl.step(wbc.WBCCommand(p_c_cmd=c[:2].copy()))
        robot.mj_data.ctrl[:] = out.tau
        mujoco.mj_step(robot.mj_model, robot.mj_data)
    return out


def test_fallback_on_solver_failure_is_reported_and_counted(talos):
    talos.reset()
    ctrl = wbc.WholeBodyController(talos, wbc.WBCConfig(max_iter=1, eps_abs=1e-12))
    c, _ = measure.true_com(talos)
    # a cCoP far outside the soles: some force row binds, so ProxQP (not wbc.kkt) must solve
    out = ctrl.step(wbc.WBCCommand(p_c_cmd=c[:2] + 0.5))
    assert out.status == "fallback" and out.qp_status != "PROXQP_SOLVED"
    assert ctrl.failures == 1 and ctrl.ticks == 1 and ctrl.fast_path == 0
    assert np.isfinite(out.tau).all() and (np.abs(out.tau) <= talos.torque_limits).all()
    pd_tau = ctrl._fallback(wbc.WBCCommand(p_c_cmd=np.zeros(2)))
    assert np.isfinite(pd_tau).all()


def test_fallback_holds_last_solved_torques_on_non_finite_data(talos):
    talos.reset()
    ctrl = wbc.WholeBodyController(talos)
    good = _tick(talos, ctrl, 5)
    assert good.status == "solved" and ctrl.failures == 0
    out = ctrl.step(wbc.WBCCommand(p_c_cmd=np.array([np.nan, 0.0])))
    assert out.status == "fallback" and ctrl.failures == 1
    np.testing.assert_array_equal(out.tau, good.tau)


def test_infeasible_qp_falls_back_to_posture_pd(talos):
    """A negative friction coefficient makes the pyramids empty: infeasible from the first tick."""
    talos.reset()
    ctrl = wbc.WholeBodyController(talos, wbc.WBCConfig(mu=-0.1, max_iter=100))
    _tick(talos, ctrl, 2)
    q, v = talos.state_pin()
    out = ctrl.step(wbc.WBCCommand(p_c_cmd=np.zeros(2)))
    assert out.status == "fallback" and ctrl.failures == 3
    kp, kd = pd_gains(talos)
    act = talos.act_to_pin_v
    expected = kp * (talos.q_stand_pin[7:] - q[7:])[act - 6] - kd * v[act]
    np.testing.assert_allclose(out.tau, np.clip(expected, -talos.torque_limits,
                                                 talos.torque_limits), atol=1e-9)


def test_bad_stance_is_refused(talos):
    ctrl = wbc.WholeBodyController(talos)
    with pytest.raises(wbc.WBCError, match="stance"):
        ctrl.step(wbc.WBCCommand(p_c_cmd=np.zeros(2), stance=()))


def test_torque_rows_enter_only_when_a_limit_binds(talos, monkeypatch):
    """The QP without the torque rows is the whole QP when they are inactive (same solution);
    when a limit binds, the whole problem is solved and the torques hold the limits: by ProxQP
    (the active-set iteration off), and exactly by the active set holding the torque rows."""
    talos.reset()
    ctrl = wbc.WholeBodyController(talos)
    _tick(talos, ctrl, 50)
    assert ctrl.limited_solves == 0 and ctrl.failures == 0
    mode = ctrl.modes[("left", "right")]
    c, _ = measure.true_com(talos)
    ctrl._build(mode, wbc.WBCCommand(p_c_cmd=c[:2] + 0.01))
    assert mode.solve_free()[0]
    x_free = mode.x.copy()
    assert mode.solve()[0]
    # ProxQP eps_abs = 1e-6 on both: forces N, accelerations rad/s^2
    np.testing.assert_allclose(x_free, mode.x, atol=1e-4)

    for solves, excess in ((0, 1e-3), (wbc.qp.ACTIVE_SOLVES, 1e-8)):
        monkeypatch.setattr(wbc.qp, "ACTIVE_SOLVES", solves)
        talos.reset()
        weak = wbc.WholeBodyController(talos, wbc.WBCConfig(torque_limit_scale=0.25))
        outs = [_tick(talos, weak, 1) for _ in range(50)]
        assert weak.failures == 0
        assert (weak.limited_solves if solves == 0 else weak.active_set) > 0
        # the QP holds the limits itself: no torque needed clipping beyond the solver's
        # tolerance (ProxQP's eps_abs, or the active set's KKT_TOL)
        assert max(o.tau_excess for o in outs) < excess


def test_compiled_build_matches_the_numpy_build(talos):
    """wbc.kernels fills every mode's QP and the torques exactly as the numpy reference does,
    at random states and commands (rtol 1e-12 on each array, relative to its largest entry)."""
    rng = np.random.default_rng(4)
    compiled = wbc.WholeBodyController(talos)
    reference = wbc.WholeBodyController(talos, wbc.WBCConfig(compiled=False))
    pm = talos.pin_model
    for trial in range(12):
        q = talos.q_stand_pin.copy()
        q[:3] += rng.normal(size=3) * 0.02
        q[7:] += rng.normal(size=pm.nv - 6) * 0.1
        v = rng.normal(size=pm.nv) * 0.3
        stance = [("left", "right"), ("left",), ("right",)][trial % 3]
        # every other trial: a swing rotation, a landing's fading xy gain, a trunk and height
        # reference of its own (the compiled references, wbc.kernels.trunk_and_com_refs and
        # swing_ref, against wbc.tasks)
        turned = trial % 2 == 1
        swing = {s: wbc.SwingTarget(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3),
                                    rotation=pin.exp3(rng.normal(size=3)) if turned else None,
                                    stiffness_xy=float(rng.uniform()) if turned else 1.0)
                 for s in ("left", "right") if s not in stance}
        cmd = wbc.WBCCommand(p_c_cmd=rng.normal(size=2) * 0.05, stance=stance, swing=swing,
                             fz_max={stance[0]: float(rng.uniform(10.0, 900.0))},
                             fz_min={stance[-1]: float(rng.uniform(0.0, 400.0))},
                             base_rotation=pin.exp3(rng.normal(size=3) * 0.3) if turned else None,
                             com_height_ref=float(rng.uniform(0.7, 1.0)) if turned else None)
        out = []
        for ctrl in (compiled, reference):
            ctrl.st.update(q, v)
            mode = ctrl.modes[stance]
            a_com = ctrl._build(mode, cmd)
            mode.x[:] = rng.normal(size=mode.n) if ctrl is compiled else out[0][-1]
            out.append((a_com, mode.H, mode.g, mode.A, mode.b, mode.C, mode.l, mode.u,
                        ctrl._torques(mode), ctrl._excess, mode.x.copy()))
        for a, b in zip(out[0][:-1], out[1][:-1], strict=True):
            a, b = np.atleast_1d(a), np.atleast_1d(b)
            finite = np.isfinite(b)
            np.testing.assert_array_equal(np.isfinite(a), finite)
            scale = max(float(np.abs(b[finite]).max(initial=0.0)), 1.0)
            np.testing.assert_allclose(a[finite], b[finite], rtol=0, atol=1e-12 * scale)


def test_a_sole_floor_presses_every_corner_and_yields_to_its_cap(talos):
    """WBCCommand.fz_min: each corner of the floored sole carries at least fz_min / 4 at the QP's
    optimum (to the solver's tolerance), the other sole keeps WBCConfig.f_min; a floor above the
    sole's cap is the cap (the landing ramp wins); both with the compiled and the numpy build."""
    for compiled in (True, False):
        ctrl = wbc.WholeBodyController(talos, wbc.WBCConfig(compiled=compiled))
        p = measure.true_com(talos)[0][:2].copy()
        p[1] += 0.06  # the load mostly on the left sole: the right one is light
        out = ctrl.step(wbc.WBCCommand(p_c_cmd=p, fz_min={"right": 160.0}))
        assert out.status == "solved"
        assert out.forces["right"][:, 2].min() >= 40.0 - 1e-6
        assert out.forces["left"][:, 2].min() >= ctrl.cfg.f_min - 1e-6
        capped = ctrl.step(wbc.WBCCommand(p_c_cmd=p, fz_max={"right": 60.0},
                                          fz_min={"right": 160.0}))
        np.testing.assert_allclose(capped.forces["right"][:, 2], 15.0, atol=1e-6)
        free = ctrl.step(wbc.WBCCommand(p_c_cmd=p))
        assert free.forces["right"][:, 2].min() < 40.0  # the floor is what pressed them


def test_compiled_log3_is_pinocchios():
    """wbc.kernels.log3 equals pinocchio.log3 to 1e-12 rad on random rotations of every angle up
    to 3 rad (each angle decade near 0 included: the WBC's trunk and sole errors are small);
    near pi, where both lose precision (the antisymmetric part is 2 sin(theta) small, the
    diagonal formula is precise to about sqrt(eps)), it is a rotation vector of the same
    rotation: its norm is theta and exp3 of it gives R back, to 1e-7."""
    rng = np.random.default_rng(11)
    out = np.zeros(3)
    for theta in (0.0, 1e-9, 1e-6, 5e-5, 1.3e-4, 1e-3, 0.1, 1.0, 2.0, 3.0):
        for _ in range(50):
            axis = rng.normal(size=3)
            R = pin.exp3(theta * axis / np.linalg.norm(axis))
            kernels.log3(R, out)
            np.testing.assert_allclose(out, pin.log3(R), rtol=0, atol=1e-12)
    for theta in (np.pi - 1e-2 - 1e-6, np.pi - 1e-2, np.pi - 1e-4, np.pi - 1e-8, np.pi):
        for _ in range(50):
            axis = rng.normal(size=3)
            R = pin.exp3(theta * axis / np.linalg.norm(axis))
            kernels.log3(R, out)
            assert abs(np.linalg.norm(out) - theta) < 1e-7
            np.testing.assert_allclose(pin.exp3(out), R, rtol=0, atol=1e-7)


def test_compiled_com_acceleration_is_numpys_bit_for_bit():
    """The output's CoM acceleration (sum of the corner forces / m + g) from wbc.kernels equals
    the numpy reference's bits, for one and two stance soles (36 + 12 and 36 + 24 unknowns)."""
    rng = np.random.default_rng(5)
    gravity = np.array([0.0, 0.0, -9.81])
    for nf in (12, 24):
        x = rng.normal(size=36 + nf) * 300.0
        out = np.empty(3)
        kernels.com_acceleration(x, 36, 93.7, gravity, out)
        ref = x[36:].reshape(-1, 3).sum(axis=0) / 93.7 + gravity
        np.testing.assert_array_equal(out, ref)


def test_soft_landing_swing_meets_the_floor_moving_down_and_keeps_going():
    p0, p1, T, v, d = np.zeros(3), np.array([0.3, 0.05, 0.0]), 0.8, 0.02, 0.0005
    h = 1e-6
    for t in np.linspace(0.0, T - 1e-3, 17):  # velocity and acceleration are the derivatives
        s, sp, sm = (wbc.swing_trajectory(p0, p1, t + e, T, land_speed=v, press=d)
                     for e in (0.0, h, -h))
        np.testing.assert_allclose((sp.position - sm.position) / (2 * h), s.velocity, atol=1e-6)
        np.testing.assert_allclose((sp.velocity - sm.velocity) / (2 * h), s.acceleration,
                                   atol=1e-4)
    start = wbc.swing_trajectory(p0, p1, 0.0, T, land_speed=v, press=d)
    np.testing.assert_allclose(start.velocity, 0.0, atol=1e-12)
    end = wbc.swing_trajectory(p0, p1, T, T, land_speed=v, press=d)
    np.testing.assert_allclose(end.position, p1 - [0.0, 0.0, d], atol=1e-12)
    np.testing.assert_allclose(end.velocity, [0.0, 0.0, -v], atol=1e-12)
    late = wbc.swing_trajectory(p0, p1, T + 0.1, T, land_speed=v, press=d)
    np.testing.assert_allclose(late.position, p1 - [0.0, 0.0, d + 0.1 * v], atol=1e-12)
    # the floor (z = 0) is crossed about d / v before T, at close to the landing speed
    ts = np.linspace(0.9 * T, T, 2001)
    z = np.array([wbc.swing_trajectory(p0, p1, t, T, land_speed=v, press=d).position[2]
                  for t in ts])
    t_cross = ts[np.argmax(z < 0.0)]
    assert abs((T - t_cross) - d / v) < 0.01
    vz = wbc.swing_trajectory(p0, p1, t_cross, T, land_speed=v, press=d).velocity[2]
    assert -1.3 * v < vz < -0.7 * v


def test_swing_with_early_horizontal_end_descends_vertically():
    p0, p1, T = np.zeros(3), np.array([0.3, 0.05, 0.0]), 0.8
    for t in np.linspace(0.85 * T, T, 7):  # past 0.85 T: only the height moves
        s = wbc.swing_trajectory(p0, p1, t, T, xy_fraction=0.85)
        np.testing.assert_allclose(s.position[:2], p1[:2], atol=1e-12)
        np.testing.assert_allclose(s.velocity[:2], 0.0, atol=1e-12)
    h = 1e-6
    for t in np.linspace(0.01, T - 0.01, 13):
        s, sp, sm = (wbc.swing_trajectory(p0, p1, t + e, T, xy_fraction=0.85) for e in (0, h, -h))
        np.testing.assert_allclose((sp.position - sm.position) / (2 * h), s.velocity, atol=1e-6)
        np.testing.assert_allclose((sp.velocity - sm.velocity) / (2 * h), s.acceleration,
                                   atol=1e-3)
    mid = wbc.swing_trajectory(p0, p1, 0.425 * T, T, xy_fraction=0.85)
    np.testing.assert_allclose(mid.position[:2], 0.5 * p1[:2], atol=1e-12)


def test_slow_approach_swing_ends_descending_at_the_approach_speed():
    """The approach (wbc.swing_trajectory approach_speed / approach_time): velocity and
    acceleration are the derivatives of the position (central differences, h = 1 us, atol
    1e-6 m/s and 1e-4 m/s^2), the sole starts at rest, is h_a = v_a t_a above the end at
    T - t_a moving down at exactly v_a, crosses the end height at T and goes on down at v_a;
    the horizontal motion ends at xy_fraction T, and below h_a the sole never moves faster
    than v_a (it meets a floor anywhere within h_a of the end at v_a)."""
    rng = np.random.default_rng(5)
    for _ in range(5):
        p0 = np.array([0.0, 0.0, rng.uniform(-0.01, 0.01)])
        p1 = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.05, 0.05), 0.0])
        T, v_a, t_a, xyf = 0.8, rng.uniform(0.001, 0.005), rng.uniform(0.02, 0.08), 0.85

        def at(t, p0=p0, p1=p1, T=T, v_a=v_a, t_a=t_a, xyf=xyf):
            return wbc.swing_trajectory(p0, p1, t, T, xy_fraction=xyf, approach_speed=v_a,
                                        approach_time=t_a)

        h = 1e-6
        for t in np.linspace(1e-3, T + 0.05, 41):
            s, sp, sm = at(t), at(t + h), at(t - h)
            np.testing.assert_allclose((sp.position - sm.position) / (2 * h), s.velocity,
                                       atol=1e-6)
            np.testing.assert_allclose((sp.velocity - sm.velocity) / (2 * h),
                                       s.acceleration, atol=1e-4)
        np.testing.assert_allclose(at(0.0).position, p0, atol=1e-12)
        np.testing.assert_allclose(at(0.0).velocity, 0.0, atol=1e-12)
        start = at(T - t_a)
        np.testing.assert_allclose(start.position, p1 + np.array([0.0, 0.0, v_a * t_a]), atol=1e-12)
        np.testing.assert_allclose(start.velocity, [0.0, 0.0, -v_a], atol=1e-12)
        np.testing.assert_allclose(at(T).position, p1, atol=1e-12)
        np.testing.assert_allclose(at(T + 0.03).position, p1 - np.array([0.0, 0.0, 0.03 * v_a]),
                                   atol=1e-12)
        np.testing.assert_allclose(at(xyf * T).position[:2], p1[:2], atol=1e-12)
        for t in np.linspace(0.5 * T, T, 501):
            s = at(t)
            if s.position[2] - p1[2] < v_a * t_a:
                assert abs(s.velocity[2]) <= v_a * (1 + 1e-9) + 1e-12
