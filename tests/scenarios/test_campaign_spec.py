"""Campaign files and --set: lists, ranges and seeded samples, expanded into checked runs."""

import pytest

from scenarios.campaign.spec import (
    Campaign,
    CampaignError,
    axis_values,
    expand,
    load_campaign,
    parse_set,
)
from scenarios.spec import ScenarioError


def write(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_range_includes_its_stop_without_binary_noise():
    assert axis_values("walk.speed", {"start": 0.0, "stop": 0.3, "step": 0.1}) == \
        [0.0, 0.1, 0.2, 0.3]
    assert axis_values("seed", {"start": 1, "stop": 7, "step": 3}) == [1, 4, 7]
    with pytest.raises(CampaignError, match=r"axes\.tau: a range needs step > 0"):
        axis_values("tau", {"start": 0.1, "stop": 0.0, "step": 0.01})


def test_random_samples_are_reproducible_in_range_and_rounded_to_their_quantum():
    spec = {"random": "uniform", "low": 0.01, "high": 0.2, "count": 50, "seed": 3,
            "round": 0.001}
    values = axis_values("tau", spec)
    assert values == axis_values("tau", dict(spec))
    assert values != axis_values("tau", {**spec, "seed": 4})
    assert all(0.01 <= v <= 0.2 and abs(v * 1000 - round(v * 1000)) < 1e-9 for v in values)
    seeds = axis_values("seed", {"random": "integers", "low": 5, "high": 6, "count": 40,
                                 "seed": 1})
    assert set(seeds) == {5, 6}  # high included
    profiles = axis_values("p", {"random": "choice", "values": ["uniform", "extreme"],
                                 "count": 30, "seed": 2})
    assert set(profiles) == {"uniform", "extreme"}
    with pytest.raises(CampaignError, match=r"axes\.p\.random: 'normal' is not one of"):
        axis_values("p", {"random": "normal", "count": 3, "seed": 1})
    with pytest.raises(CampaignError, match=r"axes\.p\.count: expected an integer"):
        axis_values("p", {"random": "uniform", "low": 0, "high": 1, "count": 0, "seed": 1})


def test_set_items_parse_lists_ranges_and_types():
    assert parse_set("walk.speed=0.1,0.2") == ("walk.speed", [0.1, 0.2])
    assert parse_set("seed=1,2") == ("seed", [1, 2])
    assert parse_set("record.rerun=true") == ("record.rerun", [True])
    assert parse_set("actuation.profile=uniform,extreme") == \
        ("actuation.profile", ["uniform", "extreme"])
    assert parse_set("tau=0.01:0.03:0.01") == ("tau", [0.01, 0.02, 0.03])
    with pytest.raises(CampaignError, match="--set: 'seed' must be KEY=V1,V2"):
        parse_set("seed")


def test_a_campaign_file_expands_to_the_product_of_its_axes(tmp_path):
    path = write(tmp_path, """
name = "c1"
base = "lip-worst-case"
[set]
duration = 0.2
[axes]
seed = [1, 2, 3]
"actuation.peak" = {start = 0.002, stop = 0.004, step = 0.002}
[axes.walk]
speed = [0.1]
""")
    campaign = load_campaign(path, ["seed=4,5"])  # --set replaces the file's axis
    assert campaign.axes["seed"] == [4, 5] and campaign.axes["walk.speed"] == [0.1]
    runs = expand(campaign)
    assert len(runs) == 4
    assert {(r.params["seed"], r.params["actuation.peak"]) for r in runs} == \
        {(4, 0.002), (4, 0.004), (5, 0.002), (5, 0.004)}
    for r in runs:
        assert r.scenario.duration == 0.2 and r.scenario.seed == r.params["seed"]
        assert r.scenario.actuation.peak == r.params["actuation.peak"]
        assert not r.scenario.record.rerun  # campaigns record data.mcap only, unless set
    # the id is the scenario's hash: the same run keeps it when the axes are reordered
    swapped = Campaign("c1", "lip-worst-case", {"duration": 0.2},
                       {"actuation.peak": [0.004, 0.002], "seed": [5, 4], "walk.speed": [0.1]})
    assert {r.run_id for r in expand(swapped)} == {r.run_id for r in runs}


def test_zip_pairs_axes_and_needs_equal_lengths(tmp_path):
    camp = Campaign("z", "lip-worst-case", {"duration": 0.2},
                    {"seed": [1, 2], "actuation.peak": [0.001, 0.003]}, combine="zip")
    assert [(r.params["seed"], r.params["actuation.peak"]) for r in expand(camp)] == \
        [(1, 0.001), (2, 0.003)]
    camp.axes["seed"] = [1, 2, 3]
    with pytest.raises(CampaignError, match="zip needs axes of one length, got seed: 3"):
        expand(camp)


def test_a_bad_axis_value_is_refused_naming_the_field_and_its_range():
    camp = load_campaign("lip-worst-case", ["walk.speed=0.1,0.9"])
    with pytest.raises(ScenarioError, match=r"walk\.speed: 0\.9 outside the valid range"):
        expand(camp)
    with pytest.raises(ScenarioError, match="robot: 'atlas' is not one of"):
        expand(load_campaign("lip-worst-case", ["robot=atlas"]))


def test_bad_campaign_files_are_refused(tmp_path):
    with pytest.raises(CampaignError, match="colour: unknown key of a campaign file"):
        load_campaign(write(tmp_path, 'base = "stand"\ncolour = 1\n'))
    with pytest.raises(CampaignError, match="combine: 'cross' is not one of product, zip"):
        load_campaign(write(tmp_path, 'base = "stand"\ncombine = "cross"\n'))
    with pytest.raises(CampaignError, match="no such file"):
        load_campaign(tmp_path / "missing.toml")


def test_a_base_with_sweep_tau_becomes_an_axis_on_tau():
    runs = expand(load_campaign("long-period", ["duration=0.5"]))
    taus = sorted(r.scenario.tau for r in runs)
    assert taus == [0.01, 0.05, 0.1, 0.2]
    assert all(r.scenario.sweep_tau == () for r in runs)


def test_the_shipped_example_campaign_expands_to_valid_runs():
    from pathlib import Path

    import scenarios.campaign

    path = Path(scenarios.campaign.__file__).parent / "examples" / "walk_envelope.toml"
    runs = expand(load_campaign(path))
    assert len(runs) == 5 * 4 * 2 * 3 * 2 == len({r.run_id for r in runs})
    assert all(r.scenario.walk.enabled and r.scenario.duration == 6.0 for r in runs)


def test_a_base_file_is_found_beside_the_campaign_file(tmp_path):
    from scenarios import catalog, schema

    sub = tmp_path / "campaigns"
    sub.mkdir()
    (sub / "mine.toml").write_text(schema.dumps(schema.override(
        catalog.load("lip-worst-case"), {"name": "mine", "duration": 0.2})))
    camp = load_campaign(write(sub, 'base = "mine.toml"\n[axes]\nseed = [1, 2]\n'))
    runs = expand(camp)
    assert camp.name == "c" and [r.scenario.name for r in runs] == ["mine", "mine"]
