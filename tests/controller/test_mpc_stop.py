"""An emergency stop of the robust walking MPC is asked once: a second one changes nothing."""

from controller.certificate import make_certificate, tightening
from controller.models import CoMModel, Gains
from controller.uncertainty import SourceBounds
from controller.walking import MPCConfig, RobustWalkingMPC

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


def test_a_stop_before_the_first_step_takes_it_only_once_the_weight_shift_is_nearly_done():
    """A stop whose next plan is the last before the first lift-off (the plan at t_start -
    t_mpc = 0.4 s: any stop in [0.3, 0.4)) walks that step and stops, and so does one later; an
    earlier one cancels the walk."""
    t_mpc = WALK.t_mpc
    cancel, step = None, 0
    for t, steps in ((0.0, cancel), (WALK.t_start - 2 * t_mpc - 0.02, cancel),
                     (WALK.t_start - 2 * t_mpc, step), (WALK.t_start - t_mpc - 0.02, step),
                     (WALK.t_start - t_mpc, step), (WALK.t_start - 0.02, step)):
        walk = mpc()
        walk.stop(t)
        if steps is cancel:
            assert walk.timing.t_start == float("inf") and walk.timing.stop_step is None, t
        else:
            assert walk.timing.stop_step == steps and walk.timing.t_start == WALK.t_start, t
