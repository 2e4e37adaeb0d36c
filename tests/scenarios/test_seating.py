"""Seating (scenarios.sim.gaits, "Seating"): through the double support after a touch-down every
corner of the landed sole is pressed, so that the MPC's cCoP step onto the new sole acts in the
step it is asked (no corner of the sole is out of MuJoCo's contact set when the load comes)."""

import numpy as np
import pytest

import scenarios
from controller.walking.schedule import GaitTiming
from scenarios import schema
from scenarios.runlog.mcap import read_mcap
from scenarios.sim import gaits
from scenarios.sim.gaits import WalkingGait
from tools.contact_events import analyse

WEIGHT = 912.0  # N, about TALOS's


def bare_gait(t_double: float = 0.1) -> WalkingGait:
    """A WalkingGait holding only what the floors and caps read (no MPC, no robot)."""
    gait = WalkingGait.__new__(WalkingGait)
    gait.landed, gait.t_land, gait.weight = {}, 1.3, WEIGHT
    gait.config = type("Config", (), {"t_double": t_double})()
    return gait


@pytest.mark.parametrize(("t_down", "seated", "free"), [
    (1.29, [1.29, 1.35, 1.399], [1.4, 1.45]),  # early: from the detection to t_double after
    # the scheduled touch-down
    (1.32, [1.32, 1.419], [1.42]),  # late: t_double after the detection
])
def test_the_landed_sole_is_floored_through_its_double_support(t_down, seated, free):
    gait = bare_gait()
    assert gait._floors(1.28) == {}  # nothing landed: no floor (standing, single support)
    gait.landed = {"right": t_down}
    for t in seated:
        assert gait._floors(t) == {"right": pytest.approx(gaits.SEAT_WEIGHT * WEIGHT)}
        contact = gait._landed_contact(gaits.SIDES, t)
        assert contact.fz_min == gait._floors(t) and contact.stance == gaits.SIDES
    for t in free:
        assert gait._floors(t) == {}


def test_seating_can_be_switched_off(monkeypatch):
    monkeypatch.setattr(gaits, "SEAT_WEIGHT", 0.0)
    gait = bare_gait()
    gait.landed = {"right": 1.29}
    assert gait._floors(1.3) == {}


# A calibration walk of the fifteenth (corner) calibration: backward at 0.2 m/s, tau 50 ms, every
# source at its top and a 10 ms delay. Without seating its double-support start at 2.2 s was
# realised 69.6 mm off the command for one step (the rocking sole); seated, 10.7 mm at most.
ROCKING_WALK = {
    "name": "walk", "tau": 0.05, "duration": 6.0, "seed": 1421845896,
    "actuation.peak": 0.002, "actuation.profile": "random-extreme", "actuation.period": 0.793,
    "model_error.peak": 0.002, "model_error.profile": "uniform", "model_error.period": 1.79,
    "estimation.c": 0.001, "estimation.cdot": 0.002, "estimation.profile": "random-extreme",
    "estimation.period": 1.125, "delay.seconds": 0.01, "worst_case.target": "pc",
    "worst_case.axis": "both", "certificate.wbc_budget": 0.003,
    "certificate.wbc_instantaneous": 0.003, "walk.speed": -0.2, "walk.steps": 10,
    "record.rerun": False,
}


def _spike_at_double_support_starts(run_dir) -> float:
    """The largest instantaneous realised-vs-commanded cCoP error [m] in the first 3 ms of each
    scheduled double-support start (the schedule's touch-down times of the first 6 steps)."""
    msgs, _ = read_mcap(run_dir / "data.mcap", ["/wbc"])
    rows = msgs["/wbc"]
    t = np.concatenate([m["t"] for m in rows])

    def cat(key: str) -> np.ndarray:
        return np.concatenate([np.asarray(m[key], float) for m in rows])

    err = cat("pc_realised") - (cat("pc_cmd") - cat("n"))
    inst = np.abs(err).max(axis=1)
    walk = schema.load(run_dir / "scenario.toml").walk
    timing = GaitTiming(walk.t_single, walk.t_double, walk.t_start)
    starts = [timing.t_land(m) for m in range(1, 7)]
    near = np.zeros(t.shape, bool)
    for s in starts:
        near |= (t > s) & (t <= s + 0.003 + 1e-9)
    return float(inst[near].max())


@pytest.mark.slow
def test_the_cCoP_step_onto_a_seated_sole_is_realised_in_its_step(tmp_path, monkeypatch):
    """Measured: 69.6 mm without seating, 10.7 mm with it (zoh 0.29 mm both). Asserted: above
    50 mm without (the rocking this is for), below 20 mm with, the zoh maximum no worse than
    1.05x."""
    out = {}
    for label, seat in (("seated", gaits.SEAT_WEIGHT), ("unseated", 0.0)):
        monkeypatch.setattr(gaits, "SEAT_WEIGHT", seat)
        sc = scenarios.override(scenarios.load("walk"), ROCKING_WALK)
        scenarios.run(sc, tmp_path / label, quiet=True, force=True, uncertified=True)
        result = analyse(tmp_path / label)
        assert not result["fell"] and result["violations"] == 0
        out[label] = (_spike_at_double_support_starts(tmp_path / label), result["zoh_max"])
    assert out["unseated"][0] > 0.050
    assert out["seated"][0] < 0.020
    assert out["seated"][1] <= 1.05 * out["unseated"][1]
