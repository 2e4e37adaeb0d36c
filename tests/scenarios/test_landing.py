"""Touch-down force compensation (scenarios.sim.gaits, "Touch-down force compensation"): for a
short window after a detected touch-down the WBC's cCoP input cancels the landing sole's
unplanned horizontal force, and backward touch-downs then leave the zero-order-hold error of
forward ones."""

import numpy as np
import pytest

import scenarios
from scenarios.sim import gaits
from scenarios.sim.gaits import WalkingGait
from tools.contact_events import analyse

FORCE_PER_M = 900.0 * 3.35**2  # N per m of cCoP: m omega^2 of a 900 N-ish robot


def bare_gait(window: float = 0.015) -> WalkingGait:
    """A WalkingGait holding only what the compensation reads (no MPC, no robot); the
    shift it returns is LANDING_GAIN times the one it measured."""
    gait = WalkingGait.__new__(WalkingGait)
    gait.landed, gait.swinging, gait.t_land = {}, "right", 1.3
    gait._shift, gait.force_per_m, gait.landing_window = np.zeros(2), FORCE_PER_M, window
    gait._held, gait._holding = np.zeros(2), False
    return gait


def corner_forces(fxy) -> np.ndarray:
    """(4, 3) corner forces of a sole summing to fxy horizontally, 100 N down each."""
    f = np.zeros((4, 3))
    f[:, :2] = np.asarray(fxy) / 4.0
    f[:, 2] = 100.0
    return f


def measured(shift) -> tuple[np.ndarray, np.ndarray, dict]:
    """(sole_fn, sole_fxy, planned) of a step whose right (landing) sole took, unplanned, the
    horizontal force of a cCoP shift `shift` (2,) m."""
    fxy = np.zeros((2, 2))
    fxy[1] = np.asarray(shift) * FORCE_PER_M
    return np.array([400.0, 30.0]), fxy, {}


def test_the_shift_is_the_landing_soles_unplanned_horizontal_force_over_m_omega2():
    gait = bare_gait()
    fxy = np.array([[3.0, -1.0], [8.0, 2.0]])  # left (stance), right (landing) [N]
    loaded = np.array([400.0, 30.0])
    # swinging, modelled as swing: its whole force is unplanned; the stance sole is not counted
    shift = gait.unplanned_shift(loaded, fxy, {"left": corner_forces([3.0, -1.0])})
    np.testing.assert_allclose(shift, np.array([8.0, 2.0]) / FORCE_PER_M, rtol=1e-12)
    # landed and planned: only measured minus planned
    gait.landed = {"right": 1.29}
    shift = gait.unplanned_shift(loaded, fxy, {"left": corner_forces([3.0, -1.0]),
                                               "right": corner_forces([5.0, 0.5])})
    np.testing.assert_allclose(shift, np.array([3.0, 1.5]) / FORCE_PER_M, rtol=1e-12)
    # an unloaded sole carries no friction: nothing to cancel
    shift = gait.unplanned_shift(np.array([400.0, 0.0]), fxy,
                                 {"left": corner_forces([3.0, -1.0])})
    assert np.all(shift == 0.0)


@pytest.mark.parametrize(("t_down", "active", "idle"), [
    (1.29, [1.29, 1.295, 1.299], [1.289, 1.305, 1.31]),  # early, the usual (9-16 ms)
    (1.31, [1.31, 1.324], [1.3, 1.325]),  # late: the window after the touch-down
])
def test_the_shift_acts_from_the_touch_down_for_the_window(t_down, active, idle):
    gait = bare_gait()
    gait.landed = {"right": t_down}
    shift = np.array([1e-3, -2e-3])
    for t in active:
        np.testing.assert_allclose(gait.landing_shift(t, *measured(shift)),
                                   gaits.LANDING_GAIN * shift, rtol=1e-12)
    for t in idle:
        assert gait.landing_shift(t, *measured(shift)) is None
    off = bare_gait(window=0.0)
    off.landed = {"right": t_down}
    assert all(off.landing_shift(t, *measured(shift)) is None for t in active)


def test_from_the_double_support_start_the_shift_is_held_and_fades_to_zero(monkeypatch):
    """A touch-down 10 ms early (window 15 ms): the shift of the last step before the
    schedule's double-support start (1.3 s; measured at 1.299, read at 1.3) is held from it,
    whatever is measured next, and fades linearly to 0 at the window's end (1.305 s)."""
    monkeypatch.setattr(gaits, "LANDING_HOLD", "fade")
    gait = bare_gait()
    gait.landed = {"right": 1.29}
    before, lag = measured([2e-3, -1e-3]), measured([9.0, 9.0])
    held = gaits.LANDING_GAIN * np.array([2e-3, -1e-3])
    np.testing.assert_allclose(gait.landing_shift(1.299, *before), held, rtol=1e-12)
    np.testing.assert_allclose(gait.landing_shift(1.3, *before), held, rtol=1e-12)
    for t, fade in ((1.302, 0.6), (1.304, 0.2)):  # the lag of the MPC's step: not fed back
        np.testing.assert_allclose(gait.landing_shift(t, *lag), fade * held, rtol=1e-9)
    assert gait.landing_shift(1.305, *lag) is None
    monkeypatch.setattr(gaits, "LANDING_HOLD", "hold")
    again = bare_gait()
    again.landed = {"right": 1.29}
    again.landing_shift(1.3, *before)
    np.testing.assert_allclose(again.landing_shift(1.304, *lag), held, rtol=1e-12)


def test_the_window_is_the_robots():
    """Both robots compensate their touch-downs over 15 ms (robots.config); a robot config
    leaves it off unless it says so."""
    import robots
    from robots.config import RobotConfig

    assert robots.load("talos").config.landing_window == pytest.approx(0.015)
    assert robots.load("g1").config.landing_window == pytest.approx(0.015)
    assert RobotConfig("x", "x.urdf", {}, "half_sitting").landing_window == 0.0


def test_backward_touch_downs_lose_the_error_forward_ones_never_had(tmp_path, monkeypatch):
    """Measured without it: 1.5 mm backward (friction on a foot landing behind the pelvis),
    0.3 mm forward; with it about 0.6 and 0.3 mm. Asserted: backward at most half, forward no
    worse than 1.1x."""
    with_it, without = {}, {}
    for speed in (-0.2, 0.2):
        monkeypatch.setattr(gaits, "LANDING_S", None)  # the robot's window
        with_it[speed] = _run_zoh(tmp_path, speed, "with")
        monkeypatch.setattr(gaits, "LANDING_S", 0.0)
        without[speed] = _run_zoh(tmp_path, speed, "without")
    assert without[-0.2] > 3.0 * without[0.2]  # the gap the compensation is for
    assert with_it[-0.2] <= 0.5 * without[-0.2]
    assert with_it[0.2] <= 1.1 * without[0.2]


def _run_zoh(tmp_path, speed: float, label: str) -> float:
    """The largest zoh error [m] of the periods near a touch-down of TALOS walking at `speed`
    (tau 20 ms, seed 11, 2.3 s: two touch-downs), with the gait module as it is set."""
    name = f"v{speed:+.1f}-{label}"
    sc = scenarios.override(scenarios.load("walk"), {
        "name": name, "duration": 2.3, "walk.speed": speed, "seed": 11, "tau": 0.02,
        "record": {"rerun": False}})
    scenarios.run(sc, tmp_path / name, quiet=True, force=True, uncertified=True)
    result = analyse(tmp_path / name)
    assert not result["fell"] and result["violations"] == 0
    return result["zoh_touch_down"]
