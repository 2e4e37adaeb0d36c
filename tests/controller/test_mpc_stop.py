"""Emergency stops at any phase of the walk (the closed loop of test_mpc, ch. 6)."""

import numpy as np
import pytest
from test_mpc import OMEGA, TAU, TIGHT, WALK, run

from controller.walking.mpc import STOP_LATE


@pytest.mark.parametrize("phase", [0.1, 0.6, 0.95, 1.05])  # of step 1: single support < 1
def test_emergency_stop_at_any_phase_comes_to_rest_with_at_most_one_more_step(phase):
    """A stop early in a single support finishes the step; later (or in double support) it
    takes one more step; the plans stay feasible and the DCM comes to rest in the support."""
    t_step = WALK.t_single + WALK.t_double
    t_stop = round((WALK.t_start + t_step + phase * WALK.t_single) / TAU) * TAU
    settle = 2.0 + 2 * t_step
    mpc, log = run(WALK, t_end=t_stop + settle + 0.5, seed=5, stop_at=t_stop)
    assert mpc.n_infeasible == 0, mpc.last_failure
    assert mpc.timing.stop_step == (1 if phase < STOP_LATE else 2)
    t, x = log["t"], log["x"]
    assert np.all(log["u"] >= log["lo"] - 1e-12) and np.all(log["u"] <= log["hi"] + 1e-12)
    late = t >= t_stop + settle
    xi = x[late, :, 0] + x[late, :, 1] / OMEGA
    assert np.all(xi >= log["lo"][late]) and np.all(xi <= log["hi"][late])
    assert np.abs(x[late, :, 1]).max() < 0.01 + np.abs(TIGHT.z_vertices[:, 1]).max()
    assert mpc.schedule.contact_at(t[-1]).stance == ("left", "right")
    if STOP_LATE <= phase < 1.0:  # the foot in the air when stopped late lands where planned
        before = [p for p in log["plans"] if p.t0 < t_stop]
        planned = next(f.position for f in before[-1].footsteps if f.index == 2)
        np.testing.assert_allclose(mpc.schedule.positions[2], planned, atol=1e-9)
