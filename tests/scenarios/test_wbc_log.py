"""The /wbc message: orjson when every number is finite, json (NaN kept) otherwise; the same
decoded message either way."""

import json
import math

import numpy as np

from scenarios.runlog.mcap import McapLog, read_contents
from scenarios.sim.records import WbcLog


class _Out:
    qp_solve_us, tick_us, status = 21.5, 97.25, "solved"


def _period(rng, steps=25, bad=None) -> WbcLog:
    log = WbcLog(steps, 2)
    for k in range(steps):
        log.next_x()[:] = rng.normal(size=(2, 2)) * 10.0 ** rng.integers(-12, 3)
        margin = math.inf if k == 3 else float(rng.uniform())  # a step with no sole loaded
        log.add(k * 1e-3, _Out, rng.normal(size=2), rng.normal(size=2) * 1e-7,
                rng.normal(size=2), rng.normal(size=2), margin, ("left",))
    if bad is not None:
        log.x[bad] = np.nan
    return log


def _written(tmp_path, log: WbcLog) -> dict:
    expected = json.loads(json.dumps(log.message()))
    mcap = McapLog(tmp_path / "data.mcap")
    log.flush(mcap)
    mcap.close()
    got = read_contents(tmp_path / "data.mcap").messages["/wbc"]
    assert len(got) == 1
    return got[0], expected


def test_a_finite_period_decodes_to_the_numbers_json_would_give(tmp_path):
    got, expected = _written(tmp_path, _period(np.random.default_rng(2)))
    assert got == expected  # every float bit for bit (shortest round-trip on both sides)
    assert got["cop_margin"][3] is None


def test_a_non_finite_state_is_written_as_nan_not_null(tmp_path):
    got, _ = _written(tmp_path, _period(np.random.default_rng(3), bad=5))
    assert all(math.isnan(v) for row in got["x"][5] for v in row)
