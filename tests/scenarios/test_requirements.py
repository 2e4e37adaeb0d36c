"""boundwalk requirements: the answer is the boundary of the certified region, found to 1e-6."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from scenarios import catalog, schema
from scenarios.cli import main
from scenarios.requirements import assess, solve, support_of, with_value
from scenarios.requirements_cli import parse_fix
from scenarios.requirements_map import feasible_map, write_map

LINEAR_STAND = {"plant": "linear", "record.rerun": False}
FIVE_83 = (1.0 + math.sqrt(2.0)) ** 2  # cCoP bound per unit CoM estimation error, optimal gains


def linear_stand(**changes):
    return schema.override(catalog.load("stand"), {**LINEAR_STAND, **changes})


@pytest.mark.parametrize("tau", [0.01, 0.05, 0.2])
def test_com_estimation_alone_has_the_closed_form_answer(tau):
    """The cCoP bound is (1 + sqrt 2)^2 c^ for tau up to 200 ms, so the largest c^ is the
    standing margin divided by 5.83 (the linear plant adds no WBC budget)."""
    answer = solve(linear_stand(tau=tau), "c")
    margin = min(support_of("talos").standing)
    assert answer.value == pytest.approx(margin / FIVE_83, rel=2e-6)
    assert answer.fits.feasible and not answer.fails.feasible
    assert (answer.above - answer.value) <= 1e-6 * answer.value


def test_the_answer_agrees_with_a_root_of_the_bound_itself():
    base = schema.override(catalog.load("stand"), {"actuation.peak": 0.004})
    answer = solve(base, "c")
    limit = answer.binding.limit  # the standing margin on the binding axis

    def excess(c: float) -> float:
        return assess(with_value(base, answer.source, c)).bounds["pc"] - limit

    root = brentq(excess, 1e-4, 0.2, xtol=1e-12, rtol=1e-12)
    assert answer.value == pytest.approx(root, rel=1e-6)
    assert answer.binding.what == "cCoP (standing support)" and answer.binding.axis == "x"


def test_the_answer_shrinks_as_another_source_grows():
    answers = [solve(linear_stand(**{"actuation.peak": a}), "c", rtol=1e-4).value
               for a in (0, 0.002, 0.004)]
    assert answers[0] > answers[1] > answers[2] > 0.0


def test_walking_names_the_foot_constraint():
    changes = {"actuation.peak": 0.004, "model_error.peak": 0.0, "estimation.c": 0.0,
               "estimation.cdot": 0.0}
    talos = solve(schema.override(catalog.load("walk"), changes), "c", rtol=1e-4)
    assert talos.binding.what in ("cCoP", "DCM (terminal)") and talos.binding.axis == "y"
    assert talos.binding.bound >= talos.binding.limit > talos.fits.bounds["pc"]


def test_g1s_smaller_sole_affords_less_standing_and_walking():
    talos = solve(linear_stand(), "a", rtol=1e-4)
    g1 = solve(linear_stand(robot="g1"), "a", rtol=1e-4)
    assert 0.0 < g1.value < talos.value
    # G1 walking (its envelope's budget, 5.4 mm): the CoM estimation error it affords at 0.1 m/s
    # is below TALOS's, and TALOS's catalogue disturbances (2 mm each, 0.2 m/s) leave it less
    # or none
    walk = catalog.load("walk-g1")
    g1_c = solve(walk, "c", rtol=1e-3)
    assert g1_c.value is not None and g1_c.fits.feasible and not g1_c.fails.feasible
    talos_c = solve(schema.override(walk, {"robot": "talos"}), "c", rtol=1e-3)
    assert 0.0 < g1_c.value < talos_c.value
    heavy = solve(schema.override(catalog.load("walk"), {"robot": "g1"}), "c", rtol=1e-3)
    assert heavy.value is None or heavy.value < g1_c.value


def test_the_delay_answer_is_whole_milliseconds_and_the_next_one_fails():
    answer = solve(linear_stand(**{"actuation.peak": 0.01}), "delay")
    assert answer.value * 1e3 == pytest.approx(round(answer.value * 1e3), abs=1e-9)
    assert answer.above == pytest.approx(answer.value + 1e-3, abs=1e-12)
    assert answer.fits.feasible and not answer.fails.feasible


def test_fix_values_take_units_and_bad_ones_are_refused():
    assert parse_fix("a=4mm") == ("a", pytest.approx(0.004))
    assert parse_fix("delay=20ms") == ("delay", pytest.approx(0.02))
    assert parse_fix("cdot=0.002") == ("cdot", 0.002)
    with pytest.raises(ValueError, match=r"^--fix: 'a:4' is not SOURCE=VALUE"):
        parse_fix("a:4")
    with pytest.raises(ValueError, match=r"^solve: unknown source 'q'; valid: a, n, c"):
        parse_fix("q=1mm")


def test_cli_json_answer(capsys):
    assert main(["requirements", "--solve", "c", "--fix", "a=4mm", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["answer"]
    assert out["source"] == "c" and out["unit"] == "m" and 0.0 < out["value"] < 0.02
    assert out["binding"]["constraint"] == "cCoP (standing support)"
    assert out["first_value_that_fails"] > out["value"]


def test_the_map_is_the_region_below_each_answer(tmp_path):
    data = feasible_map(linear_stand(), "c", "a", grid=5)
    ok = data["feasible"]
    assert ok.shape == (len(data["b"]), len(data["a"])) and ok[0, 0] and not ok[-1, -1]
    # a feasible point stays feasible when either source shrinks (both bounds grow with each)
    for i, j in zip(*np.nonzero(ok), strict=True):
        assert ok[: i + 1, : j + 1].all()
    path = write_map(data, tmp_path)
    assert path.exists() and path.with_suffix(".png").stat().st_size > 1000


@pytest.mark.slow
def test_verify_passes_at_098_and_refuses_102(tmp_path, capsys):
    code = main(["requirements", "--solve", "c", "--fix", "a=4mm", "--verify",
                 "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.count("verify c ") == 3 and "FAILED" not in out and "no longer fits" in out
    assert out.count("wcs") == 1  # one worst-case run, two random-extreme ones
