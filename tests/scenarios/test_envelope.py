"""Declared envelopes: a scenario of a family runs certified only inside its envelope; the
calibration and validation samples stay inside it and never share a seed; a cell's budget
follows the spread of its per-run maxima."""

import dataclasses
import json
import math
import re

import numpy as np
import pytest
from scipy import stats

from scenarios import catalog, schema
from scenarios.campaign.plans import calibration_campaign, validation_campaign
from scenarios.campaign.spec import CampaignError, expand
from scenarios.envelope import (
    ENVELOPE_DIR,
    Limit,
    envelope_of,
    judge,
    load_envelope,
    refuse_outside,
)
from scenarios.spec import ScenarioError
from tools.envelope_budget import cell_budgets, gumbel_budget

WALKING = ENVELOPE_DIR / "talos_walking.toml"


def walk(**changes):
    return schema.override(catalog.load("walk"), changes)


UNSPLIT_EXCLUDED = ('\n[[excluded]]\ncells = ["tau=0.01,speed<=0.1", "tau=0.01,speed<=0.2", '
                    '"tau=0.01,speed<=0.3", "tau=0.02,speed<=0.3", "tau=0.025,speed<=0.3"]\n'
                    'reason = "measured"\n')


def unsplit_text(excluded: bool = True) -> str:
    """The shipped walking envelope with one cell per tau and speed class for both directions
    (no split_direction; ``excluded``: the shipped exclusions but 50 ms / 0.3 m/s, else none):
    the cell mechanics below hold either way."""
    text = WALKING.read_text().split("[[excluded]]")[0]
    text = re.sub(r"^split_direction = true$", "", text, flags=re.M)
    return text + (UNSPLIT_EXCLUDED if excluded else "")


def unsplit_envelope(tmp_path):
    path = tmp_path / "unsplit.toml"
    path.write_text(unsplit_text())
    return load_envelope(path)


def test_the_shipped_walks_are_inside_the_walking_envelope_and_standing_has_none():
    for name in ("walk", "emergency-stop", "walk-all-disturbances"):
        verdict = judge(catalog.load(name))
        assert verdict.envelope.name == "talos-walking" and verdict.certified, verdict.outside
    for name in ("stand", "lip-worst-case", "compliant-ground", "force-lag"):
        verdict = judge(catalog.load(name))
        assert verdict.envelope is None and not verdict.certified
        assert "no declared envelope" in verdict.summary()["note"]


@pytest.mark.parametrize(("changes", "message"), [
    ({"tau": 0.005}, r"tau: 0\.005 outside the certified one of 0\.01, 0\.02"),
    ({"walk.speed": 0.35}, r"walk\.speed: 0\.35 outside the certified \[-0\.3, 0\.3\]"),
    ({"actuation.peak": 0.003}, r"actuation\.peak: 0\.003 outside the certified \[0, 0\.002\]"),
    ({"walk.t_single": 0.6}, r"walk\.t_single: 0\.6 differs from the calibrated default 0\.8"),
    ({"certificate.wbc_budget": 0.001}, r"certificate\.wbc_budget: 0\.001 differs"),
    ({"gains.mode": "fixed"}, r"gains\.mode: 'fixed' outside the certified one of 'optimal'"),
])
def test_a_scenario_outside_is_refused_naming_the_field_and_the_certified_range(changes,
                                                                                message):
    verdict = judge(walk(**changes))
    assert not verdict.certified
    with pytest.raises(ScenarioError, match=message) as err:
        refuse_outside(verdict)
    assert "--uncertified" in str(err.value) and "talos_walking.toml" in str(err.value)


def test_every_field_outside_is_listed_and_free_fields_are_not():
    verdict = judge(walk(**{"tau": 0.005, "walk.speed": 0.4, "seed": 99, "name": "x",
                            "record.rerun": False}))
    assert [m.split(":")[0] for m in verdict.outside] == ["tau", "walk.speed"]


def test_limits_admit_ranges_choices_and_any_with_rounding_slack():
    assert Limit(0.0, 0.3).admits(0.3 + 1e-13) and not Limit(0.0, 0.3).admits(0.31)
    assert not Limit(0.0, 0.3).admits(None)
    assert Limit(choices=(0.01, 0.02)).admits(0.1 / 10) and not Limit(choices=(0.01,)).admits(0.02)
    assert Limit(choices=(True,)).admits(True) and not Limit(choices=(True,)).admits(1)
    assert Limit().admits(None) and Limit().admits(3.0)


def test_a_malformed_envelope_is_refused_naming_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[applies]\nrobot = "talos"\n[certified]\n"walk.sped" = {low = 0, high = 1}\n')
    with pytest.raises(ScenarioError, match=r"'walk\.sped' is not a scenario field"):
        load_envelope(bad)
    bad.write_text('[applies]\nrobot = "talos"\n[certified]\ntau = {low = 1}\n')
    with pytest.raises(ScenarioError, match=r"certified\.tau: expected \{low"):
        load_envelope(bad)
    bad.write_text('[applies]\nrobot = "talos"\n')
    with pytest.raises(ScenarioError, match=r"\[certified\] missing"):
        load_envelope(bad)


def test_the_calibration_sample_fills_every_cell_and_runs_uncertified():
    envelope = load_envelope(WALKING)
    campaign = calibration_campaign(envelope)
    runs = expand(campaign)
    per_cell = {}
    for run in runs:
        sc = run.scenario
        per_cell.setdefault(envelope.cell(sc.tau, sc.walk.speed), []).append(sc)
        # only the provisional budget puts it outside: every condition is certified
        outside = judge(sc).outside
        assert all(m.startswith("certificate.") for m in outside), outside
    cells = {key for key in envelope.cells() if key not in envelope.excluded}
    assert set(per_cell) == cells
    # split by direction: each certified class of each tau has a forward and a backward cell
    assert {key.rsplit(",", 1)[1] for key in cells} == {"forward", "backward"}
    assert all((sc.walk.speed < 0) == key.endswith("backward")
               for key, scs in per_cell.items() for sc in scs)
    assert {len(v) for v in per_cell.values()} == {envelope.calibration["runs_per_cell"]}
    assert campaign.uncertified
    # corners: some runs carry every magnitude at its top
    top = {k: envelope.certified[k].high for k in ("actuation.peak", "model_error.peak")}
    assert any(sc.actuation.peak == top["actuation.peak"]
               and sc.model_error.peak == top["model_error.peak"]
               and sc.delay.seconds == envelope.certified["delay.seconds"].high
               for sc in per_cell["tau=0.02,speed<=0.1,forward"])


def test_a_probe_samples_one_cell_even_an_excluded_one_and_names_the_valid_cells():
    envelope = load_envelope(WALKING)
    cell = "tau=0.01,speed<=0.3,backward"
    assert envelope.excluded.get(cell)
    runs = expand(calibration_campaign(envelope, only=cell))
    assert len(runs) == envelope.calibration["runs_per_cell"]
    assert {envelope.cell(r.scenario.tau, r.scenario.walk.speed) for r in runs} == {cell}
    with pytest.raises(CampaignError, match=r"cell: 'tau=0\.3' is not a cell .* valid: tau="):
        calibration_campaign(envelope, only="tau=0.3")


def test_each_cell_draws_its_own_sample_so_a_probe_or_an_exclusion_moves_no_other_cell():
    envelope = load_envelope(WALKING)
    full = {r.run_id: r for r in expand(calibration_campaign(envelope))}
    cell = next(c for c in envelope.cells() if c not in envelope.excluded)
    probe = {r.run_id for r in expand(calibration_campaign(envelope, only=cell))}
    assert probe <= set(full)  # the probe's runs are the calibration's runs of that cell
    fewer = dataclasses.replace(envelope, excluded={**envelope.excluded, cell: "test"})
    rest = {r.run_id for r in expand(calibration_campaign(fewer))}
    assert rest == set(full) - probe


def test_the_validation_sample_is_inside_the_envelope_and_never_the_calibrations():
    envelope = load_envelope(WALKING)
    runs = expand(validation_campaign(envelope, runs=60))
    assert all(judge(r.scenario).certified for r in runs)
    calibration = {r.run_id for r in expand(calibration_campaign(envelope))}
    assert not calibration & {r.run_id for r in runs}
    stops = [r.scenario.walk.stop_at for r in runs]
    assert any(s is None for s in stops) and any(s is not None for s in stops)
    with pytest.raises(CampaignError, match="is the calibration's"):
        validation_campaign(envelope, runs=5, seed=envelope.calibration["seed"])


def test_a_gumbel_budget_covers_the_quantile_of_a_known_law_and_never_less_than_the_max():
    rng = np.random.default_rng(0)
    loc, scale = 0.002, 0.0003
    maxima = stats.gumbel_r.rvs(loc, scale, size=400, random_state=rng)
    fit = gumbel_budget(list(maxima), 1e-3)
    truth = stats.gumbel_r.ppf(1 - 1e-3, loc, scale)
    assert fit["budget"] == pytest.approx(truth, rel=0.1)  # 400 samples: a 10 % fit
    assert fit["budget"] >= fit["largest"] == pytest.approx(maxima.max())
    assert gumbel_budget([1.0] * 6, 1e-3)["budget"] == 1.0
    with pytest.raises(ValueError, match="at least 5"):
        gumbel_budget([1.0, 2.0, math.nan], 1e-3)


def test_the_confidence_limit_covers_the_true_quantile_at_about_its_stated_rate():
    """60 samples of 20 maxima from a known Gumbel law: the 90 % bootstrap limit of the 1e-4
    quantile is at or above the true quantile in about 90 % of them (binomial, 60 trials: 3
    standard deviations is 0.12), the point estimate in about half."""
    rng = np.random.default_rng(3)
    loc, scale, exceedance = 0.002, 0.0003, 1e-4
    truth = stats.gumbel_r.ppf(1 - exceedance, loc, scale)
    upper, point = [], []
    for i in range(60):
        maxima = list(stats.gumbel_r.rvs(loc, scale, size=20, random_state=rng))
        fit = gumbel_budget(maxima, exceedance, confidence=0.9, seed=i, samples=200)
        upper.append(fit["quantile"] >= truth)
        point.append(fit["quantile_point"] >= truth)
        assert fit["quantile"] >= fit["quantile_point"] and fit["budget"] >= fit["largest"]
    assert 0.78 <= np.mean(upper) <= 1.0
    assert 0.25 <= np.mean(point) <= 0.75
    again = gumbel_budget(maxima, exceedance, confidence=0.9, seed=59, samples=200)
    assert again["quantile"] == fit["quantile"]  # seeded: a refit reproduces the table


@pytest.mark.parametrize(("key", "value"), [("exceedance", 0.0), ("exceedance", 0.7),
                                            ("confidence", 1.0), ("confidence", "high")])
def test_an_envelope_with_a_calibration_probability_out_of_range_is_refused(tmp_path, key,
                                                                             value):
    text = re.sub(rf"^{key} = .*$", f"{key} = {json.dumps(value)}", WALKING.read_text(),
                  count=1, flags=re.M)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=f"calibration.{key}: .*valid: a number in"):
        load_envelope(path)


def test_cell_budgets_group_runs_by_cell_and_ignore_failed_runs(tmp_path):
    envelope = unsplit_envelope(tmp_path)
    rows = []
    for i in range(6):
        for tau, speed in ((0.01, 0.1), (0.01, 0.25)):
            rows.append({"status": "ok", "fell": False, "tau": tau, "walk.speed": speed,
                         "wbc_error_max_m": 0.001 * (1 + i) * (2 if speed > 0.15 else 1),
                         "between_impulse_max_m_s": 1e-5, "w_perp_max_m": 1e-6,
                         "between_deviation_max_m": 0.02})
    rows.append({**rows[0], "status": "error", "wbc_error_max_m": 1.0})
    rows.append({**rows[0], "fell": True, "wbc_error_max_m": 1.0})
    cells = cell_budgets(envelope, rows)
    assert set(cells) == {"tau=0.01,speed<=0.1", "tau=0.01,speed<=0.3"}
    slow, fast = cells["tau=0.01,speed<=0.1"], cells["tau=0.01,speed<=0.3"]
    assert slow["runs"] == 6 and slow["zoh"] >= 0.006 and fast["zoh"] >= 0.012
    assert slow["zoh"] < 0.05  # the failed rows' 1 m is not a measurement
    assert slow["instantaneous"] == pytest.approx(0.01)


def test_envelope_of_matches_the_family_only():
    assert envelope_of(walk()).name == "talos-walking"
    assert envelope_of(walk(robot="g1")).name == "g1-walking"  # one envelope per robot
    assert envelope_of(walk(ground="compliant")) is None
    assert envelope_of(catalog.load("stand")) is None


def test_an_excluded_cell_is_outside_and_never_sampled(tmp_path):
    text = unsplit_text() + (
        '\n[[excluded]]\ncells = ["tau=0.05,speed<=0.3"]\nreason = "measured: too big"\n')
    path = tmp_path / "cut.toml"
    path.write_text(text)
    envelope = load_envelope(path)
    assert envelope.excluded["tau=0.05,speed<=0.3"] == "measured: too big"
    assert envelope.is_excluded(0.05, 0.25) and not envelope.is_excluded(0.05, 0.2)
    assert envelope.is_excluded(0.05, -0.25)  # backward walks by their speed's magnitude
    runs = expand(validation_campaign(envelope, runs=80))
    assert not any(envelope.is_excluded(r.scenario.tau, r.scenario.walk.speed) for r in runs)
    assert not any(envelope.is_excluded(r.scenario.tau, r.scenario.walk.speed)
                   for r in expand(calibration_campaign(envelope)))
    path.write_text(unsplit_text() + '\n[[excluded]]\ncells = ["tau=0.3"]\nreason = "x"\n')
    with pytest.raises(ScenarioError, match=r"'tau=0\.3' is not a cell"):
        load_envelope(path)


def test_a_scenario_in_an_excluded_cell_is_refused_with_the_reason(tmp_path, monkeypatch):
    import scenarios.envelope

    path = tmp_path / "cut.toml"
    path.write_text(unsplit_text(excluded=False) + (
        '\n[[excluded]]\ncells = ["tau=0.025,speed<=0.2"]\nreason = "measured: too big"\n'))
    monkeypatch.setattr(scenarios.envelope, "envelopes", lambda: [load_envelope(path)])
    with pytest.raises(ScenarioError, match=r"cell tau=0\.025,speed<=0\.2 excluded from the "
                       r"envelope \(measured: too big\)"):
        refuse_outside(judge(walk()))
    assert judge(walk(**{"walk.speed": 0.25})).certified


def test_a_cell_whose_budget_left_its_range_is_not_certifiable():
    """A calibration run that broke down (a 1.3 m departure) makes its cell's budget leave the
    schema's range: the corner check says so instead of raising."""
    from tools.envelope_budget import corner_check

    envelope = load_envelope(WALKING)
    cell = {"zoh": 0.002, "instantaneous": 1.33, "w_perp": 1e-5, "impulse": 3e-4}
    for key in ("tau=0.02,speed<=0.2,forward", "tau=0.02,speed<=0.2,backward"):
        verdict = corner_check(envelope, key, cell)
        assert not verdict["certifiable"] and "out of range" in verdict["binding"]
        assert corner_check(envelope, key, {**cell, "instantaneous": 0.02})["certifiable"]


def test_corner_runs_are_fitted_apart_and_the_larger_budget_kept(tmp_path):
    """Ten corner runs (every magnitude at its top) with larger maxima and ten interior ones:
    the cell's budget is the corner stratum's own Gumbel quantile."""
    from tools.envelope_budget import is_corner

    envelope = unsplit_envelope(tmp_path)
    tops = {k: lim.high for k, lim in envelope.certified.items()
            if lim.low is not None and k not in ("duration", "walk.steps", "walk.stop_at",
                                                 "walk.speed") and not k.endswith(".period")}
    rng = np.random.default_rng(1)
    rows = []
    for i in range(20):
        corner = i % 2 == 0
        magnitudes = tops if corner else {k: 0.5 * v for k, v in tops.items()}
        zoh = (0.006 if corner else 0.001) * (1 + 0.3 * rng.random())
        rows.append({"status": "ok", "fell": False, "tau": 0.02, "walk.speed": 0.25,
                     **magnitudes, "wbc_error_max_m": zoh, "between_impulse_max_m_s": 1e-4,
                     "w_perp_max_m": 1e-5, "between_deviation_max_m": 0.05})
    assert sum(is_corner(envelope, r) for r in rows) == 10
    cell = cell_budgets(envelope, rows)["tau=0.02,speed<=0.3"]
    corners = [r["wbc_error_max_m"] for r in rows if is_corner(envelope, r)]
    plan = envelope.calibration
    corner_fit = gumbel_budget(corners, plan["exceedance"], plan["confidence"],
                               cell["fits"]["zoh"]["seed"])
    assert cell["zoh"] == pytest.approx(corner_fit["budget"])
    assert cell["zoh"] >= max(corners)
    assert cell["fits"]["zoh"]["strata"] == [10, 10]


def test_backward_walking_is_sampled_in_every_class_by_its_speed_magnitude(tmp_path):
    """Unsplit, an envelope certifying -0.3..0.3 m/s has each class hold forward and backward
    walks of its |speed|, its corners at +-top; the validation's corners too."""
    envelope = unsplit_envelope(tmp_path)
    assert envelope.certified["walk.speed"].low == -0.3
    speeds: dict[str, list[float]] = {}
    for run in expand(calibration_campaign(envelope)):
        sc = run.scenario
        speeds.setdefault(envelope.cell(sc.tau, sc.walk.speed), []).append(sc.walk.speed)
    low = 0.0
    for top in (0.1, 0.2, 0.3):
        got = speeds[f"tau=0.05,speed<={top:g}"]
        assert min(got) < 0 < max(got)  # both directions in the class
        assert all(low - 1e-9 <= abs(v) <= top + 1e-9 for v in got)
        assert {top, -top} <= {round(v, 3) for v in got}  # corners both ways
        low = top + 0.01
    runs = expand(validation_campaign(envelope, runs=80))
    assert any(r.scenario.walk.speed == -0.2 for r in runs)
    assert any(r.scenario.walk.speed == 0.2 for r in runs)


def test_a_faster_class_never_gets_a_smaller_budget_than_a_slower_one(tmp_path):
    """Slow walks with large maxima, fast ones with small: the fast cell takes the slow cell's
    budgets and says where they come from; a fast cell above the slow one keeps its own."""
    envelope = unsplit_envelope(tmp_path)
    rng = np.random.default_rng(3)

    def rows(speed, zoh, impulse):
        return [{"status": "ok", "fell": False, "tau": 0.02, "walk.speed": speed,
                 "wbc_error_max_m": zoh * (1 + 0.2 * rng.random()),
                 "between_impulse_max_m_s": impulse * (1 + 0.2 * rng.random()),
                 "w_perp_max_m": 1e-5 * (1 + 0.2 * rng.random()),
                 "between_deviation_max_m": 0.02 * (1 + 0.2 * rng.random())} for _ in range(12)]

    cells = cell_budgets(envelope, rows(0.05, 0.004, 1e-4) + rows(0.15, 0.001, 3e-4)
                         + rows(0.25, 0.002, 2e-4))
    slow, mid, fast = (cells[f"tau=0.02,speed<={v}"] for v in ("0.1", "0.2", "0.3"))
    assert mid["zoh"] == slow["zoh"] > mid["fits"]["zoh"]["budget"]
    assert mid["raised_from"]["zoh"] == "tau=0.02,speed<=0.1"
    assert mid["impulse"] == mid["fits"]["impulse"]["budget"] > slow["impulse"]
    assert "impulse" not in mid["raised_from"]
    assert fast["zoh"] == slow["zoh"] and fast["impulse"] == mid["impulse"]
    assert fast["raised_from"]["zoh"] == "tau=0.02,speed<=0.1"
    assert fast["raised_from"]["impulse"] == "tau=0.02,speed<=0.2"
    for name in ("zoh", "impulse", "w_perp", "instantaneous"):  # monotone, each measure
        assert slow[name] <= mid[name] <= fast[name]


def test_validation_corners_sit_at_the_fastest_certified_class_when_the_top_is_excluded():
    """G1's fast class is excluded at every tau: the validation's corners (one in four) walk at
    the top of the fastest class left, and drawing the sample terminates."""
    envelope = load_envelope(ENVELOPE_DIR / "g1_walking.toml")
    runs = expand(validation_campaign(envelope, runs=40))
    speeds = [abs(r.scenario.walk.speed) for r in runs]
    assert all(not envelope.is_excluded(r.scenario.tau, r.scenario.walk.speed) for r in runs)
    assert max(speeds) == pytest.approx(0.1) and speeds.count(0.1) >= 10


def _stop_class(t: float, timing: tuple[float, float, float]) -> str:
    """The gait-phase class of a stop instant, from the schedule alone (an independent read of
    controller.walking.schedule's timing: standing until t_start, then single / double)."""
    t_start, t_single, t_double = timing
    if t < t_start:
        return "weight_shift"
    into = (t - t_start) % (t_single + t_double)
    if into >= t_single:
        return "double"
    return "single_early" if into < 0.5 * t_single else "single_late"


def test_calibration_stops_cover_every_gait_phase_class_in_every_cell():
    """Every cell's stopping runs hold each class of STOP_CLASSES in turn (a quarter each, to
    one run), every stop inside its run and before its walk's last step ends."""
    from scenarios.campaign.plans import STOP_CLASSES, _gait_timing

    envelope = load_envelope(WALKING)
    timing = _gait_timing()
    sched = catalog.load("walk").walk
    assert timing == (sched.t_start, sched.t_single, sched.t_double)
    per_cell: dict[str, list[str]] = {}
    for run in expand(calibration_campaign(envelope)):
        sc = run.scenario
        if sc.walk.stop_at is None or sc.walk.stop_at < 0:
            continue
        assert 0.0 <= sc.walk.stop_at < sc.duration
        t_step = sc.walk.t_single + sc.walk.t_double
        assert sc.walk.stop_at < sc.walk.t_start + sc.walk.steps * t_step
        key = envelope.cell(sc.tau, sc.walk.speed)
        per_cell.setdefault(key, []).append(_stop_class(sc.walk.stop_at, timing))
    assert per_cell
    for key, classes in per_cell.items():
        counts = [classes.count(c) for c in STOP_CLASSES]
        assert max(counts) - min(counts) <= 1, (key, counts)


def test_cells_split_by_direction_sample_each_direction_apart():
    """The shipped TALOS envelope splits its cells by direction: a forward cell holds only
    walks of walk.speed >= 0 and a backward one only walks < 0, each at its own corner (+top
    or -top); a run's cell follows its speed's sign; the validation's corners reach both
    directions' fastest certified class."""
    envelope = load_envelope(WALKING)
    assert envelope.speed_signs == (1.0, -1.0)
    assert envelope.cell(0.02, 0.0) == "tau=0.02,speed<=0.1,forward"
    assert envelope.cell(0.02, -0.15) == "tau=0.02,speed<=0.2,backward"
    assert envelope.cells()["tau=0.05,speed<=0.3,backward"] == (0.05, -0.3)
    speeds: dict[str, list[float]] = {}
    for run in expand(calibration_campaign(envelope)):
        sc = run.scenario
        speeds.setdefault(envelope.cell(sc.tau, sc.walk.speed), []).append(sc.walk.speed)
    for key, got in speeds.items():
        top = float(key.split("<=")[1].split(",")[0])
        if key.endswith("backward"):
            assert max(got) < 0 and min(got) == pytest.approx(-top)
        else:
            assert min(got) >= 0 and max(got) == pytest.approx(top)
    runs = expand(validation_campaign(envelope, runs=80))
    assert {-0.2, 0.2} <= {r.scenario.walk.speed for r in runs}


def test_a_forward_cell_keeps_its_budget_under_a_larger_backward_one():
    """Backward walks with large maxima, forward ones with small: the monotone rule raises a
    class to the slower classes of its own direction only."""
    envelope = load_envelope(WALKING)
    rng = np.random.default_rng(5)

    def rows(speed, zoh):
        return [{"status": "ok", "fell": False, "tau": 0.02, "walk.speed": speed,
                 "wbc_error_max_m": zoh * (1 + 0.2 * rng.random()),
                 "between_impulse_max_m_s": 1e-4 * (1 + 0.2 * rng.random()),
                 "w_perp_max_m": 1e-5 * (1 + 0.2 * rng.random()),
                 "between_deviation_max_m": 0.02 * (1 + 0.2 * rng.random())} for _ in range(12)]

    cells = cell_budgets(envelope, rows(0.05, 0.001) + rows(0.15, 0.0012)
                         + rows(-0.05, 0.004) + rows(-0.15, 0.002))
    fwd_slow, fwd_fast, back_slow, back_fast = (
        cells[f"tau=0.02,speed<={v},{d}"] for d in ("forward", "backward") for v in ("0.1", "0.2"))
    assert fwd_fast["zoh"] == fwd_fast["fits"]["zoh"]["budget"] < back_slow["zoh"]
    assert fwd_slow["zoh"] < back_slow["zoh"]
    assert back_fast["zoh"] == back_slow["zoh"] > back_fast["fits"]["zoh"]["budget"]
    assert back_fast["raised_from"]["zoh"] == "tau=0.02,speed<=0.1,backward"


def test_a_walk_takes_the_budget_of_its_own_direction():
    """A certified forward and a backward walk of the same |speed| and tau are judged with their
    direction's calibrated cell (scenarios.budgets.envelope_budget)."""
    from scenarios.budgets import envelope_budget

    envelope = load_envelope(WALKING)
    found = {d: envelope_budget(envelope, walk(**{"walk.speed": v, "tau": 0.02}))
             for d, v in (("forward", 0.2), ("backward", -0.2))}
    for direction, budget in found.items():
        assert budget.provenance.endswith(f"tau=0.02,speed<=0.2,{direction}")
    assert found["forward"].zoh != found["backward"].zoh


@pytest.mark.parametrize(("speed", "split", "message"), [
    ("{low = 0.0, high = 0.3}", "true", r"split_direction: needs certified walk\.speed with "
     r"low < 0 < high"),
    ("{low = -0.3, high = 0.3}", '"yes"', r"split_direction: 'yes'; valid: true or false"),
])
def test_a_split_by_direction_needs_both_directions_certified(tmp_path, speed, split, message):
    text = re.sub(r'^"walk\.speed" = .*$', f'"walk.speed" = {speed}', unsplit_text(False),
                  count=1, flags=re.M)
    text = text.replace("speed_classes = [", f"split_direction = {split}\nspeed_classes = [")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        load_envelope(path)
