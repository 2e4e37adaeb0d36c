"""Robust walking MPC (thesis ch. 6) in closed loop on the exact linear LIP, per axis.

The margins and Z are computed here by brute force (SERIES_TERMS = 5000 terms of the series, Z as
the hull of worst-case-sequence end points over many directions), independently of controller.mrpi.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from controller.models import SERIES_TERMS, CoMModel, Gains, closed_loop, jury_violations
from controller.walking import (
    GaitTiming,
    MPCConfig,
    MPCError,
    RobustWalkingMPC,
    Tightening,
    TighteningError,
    mpc_closed_loop,
    standing_box,
    z_facets,
)

OMEGA = 3.35
TAU = 0.02
U_PEAK = 0.004
GAINS = Gains(k=2.5, lam=1.0 / OMEGA)
MODEL = CoMModel("pcc", OMEGA)


def series_and_hull(model: CoMModel, tau: float, gains: Gains, u_peak: float,
                    n_terms: int = SERIES_TERMS):
    """(terms A_K^i B (n_terms, 2), hull of Z) by direct summation: Z as the hull of the
    worst-case-sequence end points over 720 directions."""
    a, b = model.discretise(tau)
    a_k = closed_loop(a, b, gains.row(model.model))
    assert not jury_violations(a_k)
    terms = np.empty((n_terms, 2))
    v = b.copy()
    for i in range(n_terms):
        terms[i] = v
        v = a_k @ v
    ang = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    pts = np.sign(d @ terms.T) @ terms * u_peak
    return terms, pts, ConvexHull(pts)


def brute_force(model: CoMModel, tau: float, gains: Gains, u_peak: float,
                n_terms: int = SERIES_TERMS):
    """(Tightening, hull equations of Z) by direct summation."""
    terms, pts, hull = series_and_hull(model, tau, gains, u_peak, n_terms)
    k_row = gains.row(model.model)
    pc = (np.abs(terms @ k_row).sum() + 1.0) * u_peak
    c = np.abs(terms[:, 0]).sum() * u_peak
    xi = np.abs(terms @ np.array([1.0, 1.0 / model.omega])).sum() * u_peak
    return Tightening(pc=pc, c=c, xi=xi, z_vertices=pts[hull.vertices]), hull.equations


TIGHT, Z_EQ = brute_force(MODEL, TAU, GAINS, U_PEAK)


def in_z(e: np.ndarray, tol: float = 1e-9) -> bool:
    return bool(np.all(Z_EQ[:, :2] @ e + Z_EQ[:, 2] <= tol))


def run(
    cfg: MPCConfig,
    t_end: float,
    seed: int = 0,
    stop_at: float | None = None,
    u_peak: float = U_PEAK,
    x0: np.ndarray | None = None,
):
    """Closed loop x+ = A x + B (u_ref + K (x - x_ref) + u_hat), |u_hat| <= u_peak, both axes."""
    mpc = RobustWalkingMPC(MODEL, TAU, GAINS, cfg, TIGHT, TIGHT)
    log = {key: [] for key in ("t", "x", "x_ref", "u", "lo", "hi", "plans", "replan_err")}
    for tick in mpc_closed_loop(mpc, t_end, u_peak, seed, stop_at, x0):
        if tick.plan is not None:
            log["plans"].append(tick.plan)
            log["replan_err"].append(tick.x - tick.plan.x_ref0 if tick.plan.feasible else None)
        lo, hi = mpc.schedule.support_box(tick.t)
        for key, val in (("t", tick.t), ("x", tick.x), ("x_ref", tick.x_ref), ("u", tick.u),
                         ("lo", lo), ("hi", hi)):
            log[key].append(np.copy(val))
    for key in ("t", "x", "x_ref", "u", "lo", "hi"):
        log[key] = np.array(log[key])
    return mpc, log


WALK = MPCConfig(v_cmd=(0.2, 0.0), t_start=0.5, t_single=0.8, t_double=0.1)


@pytest.fixture(scope="module")
def walk():
    return run(WALK, t_end=10.5, seed=1)


def test_walk_constraints_hold_on_realised_trajectory(walk):
    mpc, log = walk
    assert mpc.n_infeasible == 0, mpc.last_failure
    assert all(p.feasible for p in log["plans"])
    u, lo, hi = log["u"], log["lo"], log["hi"]
    # realised cCoP inside the nominal support (the set certainly inside the true polygon)
    assert np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12)
    # CoM in its kinematic box around the support centre
    centre = 0.5 * (lo + hi)
    c = log["x"][:, :, 0]
    assert np.all(np.abs(c - centre) <= np.array(WALK.com_max) + 1e-12)
    # the margins are used: somewhere the cCoP gets within the cCoP bound of an edge
    slack = np.minimum(u - lo, hi - u).min()
    assert slack < TIGHT.pc


def test_walk_initial_constraint_and_tube(walk):
    _, log = walk
    for e in log["replan_err"]:
        for ax in (0, 1):
            assert in_z(e[ax]), e[ax]
    err = log["x"] - log["x_ref"]
    for ax in (0, 1):
        assert all(in_z(e, 1e-9) for e in err[:, ax])
    assert np.abs(err[:, :, 0]).max() <= TIGHT.c + 1e-12


def assert_footsteps_in_stepping_area(mpc: RobustWalkingMPC, t_end: float) -> None:
    """At least 10 steps landed by t_end, alternating feet, each inside the stepping area
    relative to the previous foot (step_x forward, step_width to the foot's own side)."""
    tm = mpc.timing
    landed = [m for m in range(1, 40) if tm.t_land(m) <= t_end]
    assert len(landed) >= 10
    pos = mpc.schedule.positions
    w0, w1 = WALK.step_width
    for m in landed:
        d = pos[m] - pos[m - 1]
        assert tm.foot_of(m) != tm.foot_of(m - 1)
        assert WALK.step_x[0] - 1e-9 <= d[0] <= WALK.step_x[1] + 1e-9
        if tm.foot_of(m) == "left":
            assert w0 - 1e-9 <= d[1] <= w1 + 1e-9
        else:
            assert -w1 - 1e-9 <= d[1] <= -w0 + 1e-9


def test_walk_footsteps_alternate_and_respect_stepping_area(walk):
    mpc, log = walk
    assert_footsteps_in_stepping_area(mpc, log["t"][-1])
    # the plans report the footsteps they place, alternating
    feet = [f.foot for f in log["plans"][-1].footsteps]
    assert all(a != b for a, b in itertools.pairwise(feet))


def test_walk_follows_commanded_velocity(walk):
    _, log = walk
    t, c = log["t"], log["x"][:, :, 0]
    walked = c[-1, 0] - c[t <= WALK.t_start][-1, 0]
    expected = WALK.v_cmd[0] * (t[-1] - WALK.t_start)
    assert abs(walked - expected) <= 0.2 * expected, (walked, expected)
    assert abs(c[-1, 1]) < 0.15  # no lateral drift


def test_reference_is_exact_zoh_at_tau():
    tau = 0.005
    mpc = RobustWalkingMPC(MODEL, tau, GAINS, WALK, TIGHT, TIGHT)
    plan = mpc.solve(0.0, np.array([[0.01, 0.02], [-0.005, 0.01]]))
    assert plan.feasible
    a, b = MODEL.discretise(tau)
    a_t, b_t = MODEL.discretise(WALK.t_mpc)
    m = round(WALK.t_mpc / tau)
    n_ticks = plan.u_ref.shape[1] * m + 3 * m  # beyond the horizon too (capture hold)
    x_prev, u_prev = plan.reference_at(0.0)
    np.testing.assert_array_equal(x_prev, plan.x_ref0)
    x_sample = plan.x_ref0.copy()
    for k in range(1, n_ticks):
        x, u = plan.reference_at(k * tau)
        np.testing.assert_allclose(x, x_prev @ a.T + u_prev[:, None] * b, rtol=0, atol=1e-12)
        if k % m == 0 and k // m <= plan.u_ref.shape[1]:
            j = k // m - 1
            x_sample = x_sample @ a_t.T + plan.u_ref[:, j][:, None] * b_t
            np.testing.assert_allclose(x, x_sample, rtol=0, atol=1e-9)
            if k // m < plan.u_ref.shape[1]:
                np.testing.assert_array_equal(u, plan.u_ref[:, k // m])
        x_prev, u_prev = x, u
    with pytest.raises(MPCError, match="feedback grid"):
        plan.reference_at(0.5 * tau)


def test_emergency_stop_brings_robot_to_rest():
    rng = np.random.default_rng(7)
    t_stop = round(rng.uniform(2.0, 5.0) / TAU) * TAU
    settle = 2.0 + WALK.t_single  # finish the step in progress, then ~2 s
    mpc, log = run(WALK, t_end=t_stop + settle + 0.5, seed=3, stop_at=t_stop)
    assert mpc.n_infeasible == 0, mpc.last_failure
    t, x, x_ref = log["t"], log["x"], log["x_ref"]
    assert np.all(log["u"] >= log["lo"] - 1e-12) and np.all(log["u"] <= log["hi"] + 1e-12)
    late = t >= t_stop + settle
    # no more steps after the one in progress (and one more when stopped late in it)
    k_stop = mpc.timing.stop_step
    assert k_stop is not None and mpc.timing.t_land(k_stop + 1) <= t_stop + 2 * WALK.t_step + 1e-9
    assert all(f.index <= k_stop + 1 for p in log["plans"][-3:] for f in p.footsteps)
    # reference at rest, real robot within its error bounds of it, DCM inside the support
    assert np.abs(x_ref[late, :, 1]).max() < 0.01
    xi = x[late, :, 0] + x[late, :, 1] / OMEGA
    assert np.all(xi >= log["lo"][late]) and np.all(xi <= log["hi"][late])
    c = x[late, :, 0]
    assert np.all(c >= log["lo"][late]) and np.all(c <= log["hi"][late])
    assert np.abs(x[late, :, 1]).max() < 0.01 + np.abs(TIGHT.z_vertices[:, 1]).max()
    # both feet down at the end
    assert mpc.schedule.contact_at(t[-1]).stance == ("left", "right")


def test_standing_mode_keeps_both_feet_and_balance():
    cfg = MPCConfig(standing=True)
    mpc, log = run(cfg, t_end=3.0, seed=5, x0=np.array([[0.02, 0.05], [-0.03, 0.0]]))
    assert mpc.n_infeasible == 0, mpc.last_failure
    assert all(not p.footsteps for p in log["plans"])
    assert mpc.schedule.contact_at(2.0).stance == ("left", "right")
    lo, hi = log["lo"][0], log["hi"][0]
    # feet side by side and aligned: the support is the rectangle hull of both feet
    np.testing.assert_allclose(lo, [-0.10, -0.15])
    np.testing.assert_allclose(hi, [0.10, 0.15])
    assert np.all(log["u"] >= lo) and np.all(log["u"] <= hi)
    assert np.abs(log["x_ref"][-1, :, 1]).max() < 0.01


def test_empty_tightened_support_refuses_to_start():
    big = Tightening(pc=0.06, c=0.01, xi=0.02, z_vertices=TIGHT.z_vertices)
    with pytest.raises(TighteningError, match=r"0\.06 m \(axis y\) >= foot half-size 0\.05 m"):
        RobustWalkingMPC(MODEL, TAU, GAINS, WALK, TIGHT, big)
    far_c = Tightening(pc=0.01, c=0.5, xi=0.02, z_vertices=TIGHT.z_vertices)
    with pytest.raises(TighteningError, match="CoM"):
        RobustWalkingMPC(MODEL, TAU, GAINS, WALK, far_c, TIGHT)


def test_infeasible_start_is_reported_and_previous_plan_kept():
    mpc = RobustWalkingMPC(MODEL, TAU, GAINS, WALK, TIGHT, TIGHT)
    good = mpc.solve(0.0, np.zeros((2, 2)))
    assert good.feasible and good.status == "solved"
    far = np.array([[1.5, 0.0], [0.0, 0.0]])  # CoM 1.5 m ahead of the feet
    bad = mpc.solve(0.1, far)
    assert not bad.feasible and bad.status == "infeasible"
    assert "axis x" in bad.cause and "kinematic" in bad.cause
    assert mpc.n_infeasible == 1 and "t = 0.100 s" in mpc.last_failure
    np.testing.assert_array_equal(bad.u_ref, good.u_ref)  # the previous plan, still running
    assert bad.t0 == good.t0
    x_good, _ = good.reference_at(0.2)
    x_bad, _ = bad.reference_at(0.2)
    np.testing.assert_array_equal(x_good, x_bad)
    again = mpc.solve(0.2, x_good)  # back in the tube: feasible again
    assert again.feasible and mpc.n_infeasible == 1


def test_config_validation():
    with pytest.raises(MPCError, match="multiple of t_mpc"):
        RobustWalkingMPC(MODEL, TAU, GAINS, MPCConfig(t_double=0.05), TIGHT, TIGHT)
    with pytest.raises(MPCError, match="divide"):
        RobustWalkingMPC(MODEL, 0.03, GAINS, WALK, TIGHT, TIGHT)
    with pytest.raises(MPCError, match="unstable"):
        RobustWalkingMPC(MODEL, TAU, Gains(k=0.5, lam=0.0), WALK, TIGHT, TIGHT)
    mpc = RobustWalkingMPC(MODEL, TAU, GAINS, WALK, TIGHT, TIGHT)
    with pytest.raises(MPCError, match="off the MPC grid"):
        mpc.solve(0.05, np.zeros((2, 2)))


def test_z_facets_inner_polygon():
    f, g = z_facets(TIGHT.z_vertices, max_facets=16)
    assert f.shape[0] <= 16
    # every facet of the inner polygon is inside Z: its vertices satisfy Z's inequalities
    assert np.all(f @ np.zeros(2) <= g)
    inside = TIGHT.z_vertices[np.all(TIGHT.z_vertices @ f.T <= g + 1e-12, axis=1)]
    assert len(inside) >= 16
    # degenerate Z = {0}: x_ref(0) = x_measured
    f0, g0 = z_facets(np.zeros((3, 2)))
    np.testing.assert_array_equal(g0, 0.0)
    assert f0.shape == (4, 2)


def test_numeric_tightening_matches_brute_force():
    t = Tightening.numeric(MODEL, TAU, GAINS, U_PEAK, n_terms=SERIES_TERMS, n_dirs=720)
    assert t.pc == pytest.approx(TIGHT.pc, rel=1e-12)
    assert t.c == pytest.approx(TIGHT.c, rel=1e-12)
    assert t.xi == pytest.approx(TIGHT.xi, rel=1e-12)


def test_contact_schedule():
    cfg = WALK
    mpc = RobustWalkingMPC(MODEL, TAU, GAINS, cfg, TIGHT, TIGHT)
    mpc.solve(0.0, np.zeros((2, 2)))
    sch = mpc.schedule
    st = sch.contact_at(0.2)
    assert st.stance == ("left", "right") and st.swing is None
    st = sch.contact_at(0.5 + 0.4)  # middle of the first single support
    assert st.stance == ("left",) and st.swing == "right"
    assert st.swing_phase == pytest.approx(0.5)
    np.testing.assert_allclose(st.swing_start, [0.0, -0.1])
    assert st.swing_target is not None and st.swing_target[1] < 0.0
    st = sch.contact_at(0.5 + 0.8 + 0.05)
    assert st.stance == ("left", "right") and set(st.feet) == {"left", "right"}
    tm = GaitTiming(0.8, 0.1, 0.0, "left")
    assert tm.phase_at(0.9).kind == "single" and tm.phase_at(0.9).step == 1
    assert tm.foot_of(1) == "left" and tm.foot_of(2) == "right"
    # the standing box never leaves the hull of two offset feet (midpoint fallback)
    lo, hi = standing_box(np.array([0.0, 0.1]), np.array([0.3, -0.1]), np.array([0.1, 0.05]))
    np.testing.assert_allclose(0.5 * (lo + hi), [0.15, 0.0])


def test_pdxp_model_standing():
    gamma = 20.0
    model = CoMModel("pdxp", OMEGA, gamma)
    tau = 0.02
    a, b = model.discretise(tau)
    gains = Gains(k=7.0, lam=-0.137)  # spectral radius ~0.67 at tau = 0.02 s
    assert not jury_violations(closed_loop(a, b, gains.row("pdxp")))
    u_peak = 0.002
    t_pd = Tightening.numeric(model, tau, gains, u_peak)
    mpc = RobustWalkingMPC(model, tau, gains, MPCConfig(standing=True), t_pd, t_pd)
    rng = np.random.default_rng(2)
    x = np.array([[0.03, 0.0], [-0.02, 0.01]])  # (xi, p_c) per axis
    k_row = gains.row("pdxp")
    for k in range(round(3.0 / tau)):
        t = k * tau
        if k % 5 == 0:
            plan = mpc.solve(t, x)
        x_ref, u_ref = plan.reference_at(t)
        lo, hi = mpc.schedule.support_box(t)
        # the realised cCoP is the state p_c: inside the nominal support
        assert np.all(x[:, 1] >= lo) and np.all(x[:, 1] <= hi)
        u = u_ref + (x - x_ref) @ k_row + rng.uniform(-u_peak, u_peak, 2)
        x = x @ a.T + u[:, None] * b[None, :]
    assert mpc.n_infeasible == 0, mpc.last_failure
    assert np.abs(x_ref[:, 0] - x_ref[:, 1]).max() < 1e-3  # DCM at rest on the cCoP


def test_measured_feet_replace_landed_footsteps():
    cfg = MPCConfig(standing=True)
    mpc = RobustWalkingMPC(MODEL, TAU, GAINS, cfg, TIGHT, TIGHT)
    feet = {"left": np.array([0.02, 0.12]), "right": np.array([0.0, -0.1])}
    plan = mpc.solve(0.0, np.zeros((2, 2)), feet=feet)
    assert plan.feasible
    st = mpc.schedule.contact_at(0.0)
    np.testing.assert_allclose(st.feet["left"], feet["left"])
    _, hi = mpc.schedule.support_box(0.0)
    assert hi[1] == pytest.approx(0.12 + 0.05)


# ---------------------------------------------------------------- Pd->XP walking
PD_GAMMA = 50.0
PD_TAU = 0.01
PD_U_PEAK = 0.002
PD_MODEL = CoMModel("pdxp", OMEGA, PD_GAMMA)
PD_GAINS = Gains(k=3.0, lam=-0.2)


def brute_force_pdxp(model: CoMModel, tau: float, gains: Gains, u_peak: float,
                     n_terms=SERIES_TERMS):
    """(Tightening, hull equations of Z) of Pd->XP by direct summation: pc = [0 1] Z,
    xi = [1 0] Z, pc_des = K Z + V."""
    terms, pts, hull = series_and_hull(model, tau, gains, u_peak, n_terms)
    pc = np.abs(terms[:, 1]).sum() * u_peak
    xi = np.abs(terms[:, 0]).sum() * u_peak
    pc_des = (np.abs(terms @ gains.row("pdxp")).sum() + 1.0) * u_peak
    tight = Tightening(pc=pc, c=0.0, xi=xi, z_vertices=pts[hull.vertices], pc_des=pc_des)
    return tight, hull.equations


PD_TIGHT, PD_Z_EQ = brute_force_pdxp(PD_MODEL, PD_TAU, PD_GAINS, PD_U_PEAK)


def support_polygon_eq(mpc: RobustWalkingMPC, t: float) -> np.ndarray:
    """Hull equations (a, b, c: a x + b y + c <= 0) of the true support polygon at t: the convex
    hull of the rectangles of the feet in contact."""
    h = mpc.half
    corners = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * h
    feet = mpc.schedule.contact_at(t).feet
    pts = np.vstack([np.asarray(p) + corners for p in feet.values()])
    return ConvexHull(pts).equations


def run_pdxp(cfg: MPCConfig, t_end: float, seed: int = 0, stop_at: float | None = None):
    """Closed loop x+ = A x + B (u_ref + K (x - x_ref) + u_hat) of Pd->XP, x = (xi, p_c)."""
    mpc = RobustWalkingMPC(PD_MODEL, PD_TAU, PD_GAINS, cfg, PD_TIGHT, PD_TIGHT)
    a, b = PD_MODEL.discretise(PD_TAU)
    k_row = PD_GAINS.row("pdxp")
    rng = np.random.default_rng(seed)
    m = round(cfg.t_mpc / PD_TAU)
    x = np.zeros((2, 2))
    log = {"t": [], "x": [], "x_ref": [], "u": [], "inside": [], "u_inside": [], "replan_err": []}
    plan = None
    for k in range(round(t_end / PD_TAU) + 1):
        t = k * PD_TAU
        if stop_at is not None and abs(t - stop_at) < 1e-9:
            mpc.stop(t)
        if k % m == 0:
            plan = mpc.solve(t, x)
            log["replan_err"].append(x - plan.x_ref0 if plan.feasible else None)
        x_ref, u_ref = plan.reference_at(t)
        u = u_ref + (x - x_ref) @ k_row + rng.uniform(-PD_U_PEAK, PD_U_PEAK, 2)
        eq = support_polygon_eq(mpc, t)
        # margin of the realised p_c (the state) and p_c_des inside the true support polygon
        log["inside"].append(-(eq[:, :2] @ x[:, 1] + eq[:, 2]).max())
        log["u_inside"].append(-(eq[:, :2] @ u + eq[:, 2]).max())
        for key, val in (("t", t), ("x", x), ("x_ref", x_ref), ("u", u)):
            log[key].append(np.copy(val))
        x = x @ a.T + u[:, None] * b[None, :]
    for key in ("t", "x", "x_ref", "u", "inside", "u_inside"):
        log[key] = np.array(log[key])
    return mpc, log


@pytest.fixture(scope="module")
def pd_walk():
    return run_pdxp(WALK, t_end=10.5, seed=4)


def test_pdxp_walk_margins_are_small():
    assert 0.0 < PD_TIGHT.pc < PD_TIGHT.pc_des < 0.01
    t = Tightening.numeric(PD_MODEL, PD_TAU, PD_GAINS, PD_U_PEAK, n_terms=SERIES_TERMS, n_dirs=720)
    assert t.pc == pytest.approx(PD_TIGHT.pc, rel=1e-12)
    assert t.xi == pytest.approx(PD_TIGHT.xi, rel=1e-12)
    assert t.pc_des == pytest.approx(PD_TIGHT.pc_des, rel=1e-12)
    # pc_des defaults to pc
    assert Tightening(pc=0.01, c=0.0, xi=0.0, z_vertices=np.zeros((1, 2))).pc_des == 0.01


def test_pdxp_walk_cop_state_inside_support(pd_walk):
    mpc, log = pd_walk
    assert mpc.n_infeasible == 0, mpc.last_failure
    # the realised cCoP (the state p_c) and the command p_c_des are inside the true support
    # polygon (single foot, or the convex hull of both feet in double support) at every tick
    assert log["inside"].min() >= -1e-12, log["inside"].min()
    assert log["u_inside"].min() >= -1e-12, log["u_inside"].min()
    # at single-support ticks also inside the instant support box (the foot), and the margins
    # are used somewhere
    lo = np.array([mpc.schedule.instant_support_box(t)[0] for t in log["t"]])
    hi = np.array([mpc.schedule.instant_support_box(t)[1] for t in log["t"]])
    single = np.array([mpc.schedule.contact_at(t).swing is not None for t in log["t"]])
    pc = log["x"][:, :, 1]
    assert np.all(pc[single] >= lo[single] - 1e-12) and np.all(pc[single] <= hi[single] + 1e-12)
    assert np.minimum(pc - lo, hi - pc)[single].min() < PD_TIGHT.pc_des


def test_pdxp_walk_initial_constraint_and_tube(pd_walk):
    _, log = pd_walk

    def in_pd_z(e, tol=1e-9):
        return bool(np.all(PD_Z_EQ[:, :2] @ e + PD_Z_EQ[:, 2] <= tol))

    assert all(e is not None for e in log["replan_err"])
    for e in log["replan_err"]:
        for ax in (0, 1):
            assert in_pd_z(e[ax]), e[ax]
    err = log["x"] - log["x_ref"]
    for ax in (0, 1):
        assert all(in_pd_z(e) for e in err[:, ax])


def test_pdxp_walk_footsteps_and_velocity(pd_walk):
    mpc, log = pd_walk
    t = log["t"]
    assert_footsteps_in_stepping_area(mpc, t[-1])
    xi = log["x"][:, :, 0]
    walked = xi[-1, 0] - xi[t <= WALK.t_start][-1, 0]
    expected = WALK.v_cmd[0] * (t[-1] - WALK.t_start)
    assert abs(walked - expected) <= 0.2 * expected, (walked, expected)
    assert abs(xi[-1, 1]) < 0.15


def test_pdxp_emergency_stop_brings_robot_to_rest():
    t_stop = 3.0
    mpc, log = run_pdxp(WALK, t_end=t_stop + WALK.t_single + 2.5, seed=9, stop_at=t_stop)
    assert mpc.n_infeasible == 0, mpc.last_failure
    assert log["inside"].min() >= -1e-12 and log["u_inside"].min() >= -1e-12
    late = log["t"] >= t_stop + WALK.t_single + 2.0
    x_ref = log["x_ref"][late]
    assert np.abs(x_ref[:, :, 0] - x_ref[:, :, 1]).max() < 1e-3  # DCM at rest on the cCoP
    assert mpc.schedule.contact_at(log["t"][-1]).stance == ("left", "right")


def test_instant_supports_connect_across_phases():
    mpc = RobustWalkingMPC(PD_MODEL, PD_TAU, PD_GAINS, WALK, PD_TIGHT, PD_TIGHT)
    mpc.solve(0.0, np.zeros((2, 2)))
    sch = mpc.schedule
    sch.positions[1] = np.array([0.18, -0.1])
    sch.positions[2] = np.array([0.36, 0.1])
    t_ds = WALK.t_start + WALK.t_single
    for t in (t_ds, t_ds + WALK.t_double, t_ds + 0.5 * WALK.t_double):
        left, right = sch.instant_support_box(t, left=True), sch.instant_support_box(t)
        for a, b in zip(left, right, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)
    lo, hi = sch.instant_support_box(t_ds)  # start of the double support: the stance foot
    np.testing.assert_allclose(0.5 * (lo + hi), sch.positions[0])
    lo, hi = sch.instant_support_box(t_ds + WALK.t_double, left=True)  # end: the new foot
    np.testing.assert_allclose(0.5 * (lo + hi), sch.positions[1])



