"""An emergency stop of the robust walking MPC is asked once: a second one changes nothing."""

import math

import numpy as np

from controller.certificate import make_certificate, tightening
from controller.models import CoMModel, Gains, dcm
from controller.uncertainty import SourceBounds
from controller.walking import MPCConfig, RobustWalkingMPC
from controller.walking.mpc import STOP_LATE, WEIGHT_SHIFT_STEP

OMEGA, TAU = 3.35, 0.02
MODEL = CoMModel("pcc", OMEGA)
GAINS = Gains(k=2.5, lam=1.0 / OMEGA)
WALK = MPCConfig(v_cmd=(0.2, 0.0), t_start=0.5, t_single=0.8, t_double=0.1)


def mpc() -> RobustWalkingMPC:
    sources = SourceBounds(a_peak=0.004)
    tight = tightening(make_certificate(MODEL, TAU, GAINS, sources, 0.0), sources)
    return RobustWalkingMPC(MODEL, TAU, GAINS, WALK, tight, tight)


def test_a_second_stop_keeps_the_first_ones_last_step():
    """The walk's own end is a stop at its last lift-off; an emergency stop later in that step
    must not add a step (it did, and the MPC went infeasible: 5 of 540 envelope runs)."""
    early = WALK.t_start + 0.1 * WALK.t_single
    late = WALK.t_start + 0.9 * WALK.t_single
    walk = mpc()
    walk.stop(early)
    walk.stop(late)
    assert walk.timing.stop_step == 0
    alone = mpc()
    alone.stop(late)  # alone, a late stop does take one more step
    assert alone.timing.stop_step == 1


def _stopped_at(t: float) -> RobustWalkingMPC:
    """A walk planned open loop on its own reference up to ``t`` [s] (a plan every t_mpc, the
    one at t's grid instant included), then stopped at t."""
    walk, x = mpc(), np.zeros((2, MODEL.n_states))
    k = 0
    while k * WALK.t_mpc <= t + 1e-9:
        plan = walk.solve(k * WALK.t_mpc, x)
        k += 1
        x, _ = plan.reference_at(k * WALK.t_mpc)
    walk.stop(t)
    return walk


def _shift_at_next_plan(t: float) -> float:
    """How far the reference DCM at the plan a stop at t acts at has gone from the feet's
    midpoint to the first stance foot (feet side by side: the y axis)."""
    walk = _stopped_at(t)  # the same plans; the stop does not change the one already made
    t_next = (math.floor(t / WALK.t_mpc + 1e-9) + 1) * WALK.t_mpc
    x_ref, _ = walk.plan.reference_at(t_next)
    stance = walk.schedule.positions[0]
    return float(dcm(x_ref[1, 0], x_ref[1, 1], OMEGA) / stance[1])


def test_a_stop_before_the_first_step_takes_it_once_the_weight_shift_is_well_under_way():
    """A stop before the first lift-off walks that step as its last when the plan it acts at
    finds the reference DCM past WEIGHT_SHIFT_STEP of the way to the first stance foot, and
    cancels the walk before; before any plan it cancels. On this gait the DCM passes the
    threshold between the 0.3 s and 0.4 s plans, so a stop in [0.3, 0.5) steps."""
    before_any_plan = mpc()
    before_any_plan.stop(0.0)
    assert before_any_plan.timing.t_start == math.inf
    seen = set()
    for t in np.arange(0.0, WALK.t_start, 0.025):
        walk, shift = _stopped_at(t), _shift_at_next_plan(t)
        steps = shift > WEIGHT_SHIFT_STEP
        seen.add(steps)
        if steps:
            assert walk.timing.stop_step == 0 and walk.timing.t_start == WALK.t_start, (t, shift)
        else:
            assert walk.timing.t_start == math.inf and walk.timing.stop_step is None, (t, shift)
        assert steps == (t >= WALK.t_start - 2 * WALK.t_mpc - 1e-9), (t, shift)
    assert seen == {True, False}


def test_a_stop_in_single_support_is_late_by_the_progress_at_the_plan_it_acts_at():
    """A stop asked at progress 0.25 (below STOP_LATE) whose plan, the next grid instant, finds
    the single support at 0.375 (past it) takes one more step; one whose plan is still below
    STOP_LATE ends the walk with the step in progress."""
    t_single, t_mpc = WALK.t_single, WALK.t_mpc
    asked = WALK.t_start + 0.25 * t_single  # 0.7 s: a grid instant, so it acts at 0.8 s
    assert math.isclose(asked / t_mpc, round(asked / t_mpc))
    late = _stopped_at(asked)
    acting = (late._next_plan_time(asked) - WALK.t_start) / t_single
    assert 0.25 < STOP_LATE <= acting
    assert late.timing.stop_step == 1  # step 0 in progress, then one more
    early_ask = WALK.t_start + 0.05 * t_single  # 0.54 s, acts at the 0.6 s plan (0.125)
    early = _stopped_at(early_ask)
    assert (early._next_plan_time(early_ask) - WALK.t_start) / t_single < STOP_LATE
    assert early.timing.stop_step == 0
