"""The scenario schema: refused fields name themselves, optional values are None, round trips."""

import tomllib

import pytest

from scenarios import schema


def test_unknown_key_wrong_type_and_range_are_refused_with_the_field():
    with pytest.raises(schema.ScenarioError, match=r"^taux: unknown key; valid keys: .*tau"):
        schema.resolve({"taux": 0.01})
    with pytest.raises(schema.ScenarioError, match=r"^tau: expected float, got 'fast'"):
        schema.resolve({"tau": "fast"})
    with pytest.raises(schema.ScenarioError, match=r"^tau: 0\.5 outside the valid range"):
        schema.resolve({"tau": 0.5})
    with pytest.raises(schema.ScenarioError, match=r"^actuation.profile: 'sine' is not one of"):
        schema.resolve({"actuation": {"profile": "sine"}})
    with pytest.raises(schema.ScenarioError, match=r"^force_lag: 20.0 needs model = \"pdxp\""):
        schema.resolve({"force_lag": 20.0, "model": "pcc"})
    with pytest.raises(schema.ScenarioError, match=r"multiple of 0.001"):
        schema.resolve({"tau": 0.0105})


def test_resolved_scenario_round_trips_through_toml():
    cfg = schema.resolve({"name": "x", "tau": 0.02, "actuation": {"peak": 0.01}})
    assert schema.resolve(__import__("tomllib").loads(schema.dumps(cfg))) == cfg


def test_optional_values_are_none_and_the_older_sentinels_still_load():
    absent = schema.resolve({})
    assert absent.omega is None and absent.gamma is None and absent.force_lag is None
    assert absent.walk.stop_at is None
    assert absent.certificate.wbc_budget is None and absent.certificate.w_perp is None
    older = schema.resolve({"omega": 0.0, "gamma": 0.0, "force_lag": 0.0,
                            "walk": {"stop_at": -1.0},
                            "certificate": {"wbc_budget": -1.0, "w_perp": -1.0}})
    assert older == absent
    # zero is a declared budget and a stop at t = 0, not "none"
    declared = schema.resolve({"walk": {"stop_at": 0.0},
                               "certificate": {"wbc_budget": 0.0, "w_perp": 0.0}})
    assert declared.walk.stop_at == 0.0
    assert (declared.certificate.wbc_budget, declared.certificate.w_perp) == (0.0, 0.0)


def test_the_gait_timing_is_declared_with_todays_values_as_defaults():
    walk = schema.resolve({}).walk
    assert (walk.t_mpc, walk.t_single, walk.t_double, walk.t_start) == (0.1, 0.8, 0.1, 0.5)
    assert walk.step_width == (0.8, 1.6)
    with pytest.raises(schema.ScenarioError, match=r"^walk\.t_single: 0\.75 must be a multiple"):
        schema.resolve({"walk": {"t_single": 0.75}})
    with pytest.raises(schema.ScenarioError, match=r"^walk\.step_width: expected a list of 2"):
        schema.resolve({"walk": {"step_width": [0.8]}})


def test_tau_must_divide_the_mpc_period_and_is_refused_before_a_log_exists(tmp_path, capsys):
    from scenarios.cli import main

    with pytest.raises(schema.ScenarioError, match=r"^walk\.t_mpc: 0\.1 must be a multiple of tau"):
        schema.resolve({"tau": 0.03, "walk": {"enabled": True}})
    schema.resolve({"tau": 0.03})  # standing never re-plans: no MPC period to divide
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\ntau = 0.03\n[walk]\nenabled = true\n')
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert "walk.t_mpc" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_override_checks_dotted_fields_like_a_file():
    walk = schema.resolve({"walk": {"enabled": True}})
    slow = schema.override(walk, {"walk.speed": 0.1, "duration": 2.0})
    assert (slow.walk.speed, slow.duration, slow.walk.enabled) == (0.1, 2.0, True)
    assert walk.walk.speed == 0.2  # the original is unchanged (frozen)
    with pytest.raises(schema.ScenarioError, match=r"^walk\.speed: 0\.9 outside the valid range"):
        schema.override(walk, {"walk.speed": 0.9})


def test_choice_lists_come_from_the_registries():
    import robots
    from controller.models import MODELS

    assert schema.SCHEMA["robot"].choices == tuple(robots.available())
    assert schema.SCHEMA["model"].choices == MODELS
    with pytest.raises(schema.ScenarioError, match=r"^robot: 'atlas' is not one of talos, g1"):
        schema.resolve({"robot": "atlas"})


def test_dumps_writes_every_field_that_has_a_value():
    sc = schema.resolve({"walk": {"stop_at": 3.3}, "sweep_tau": [0.01, 0.02]})
    table = tomllib.loads(schema.dumps(sc))
    assert table["walk"]["stop_at"] == 3.3 and table["sweep_tau"] == [0.01, 0.02]
    assert "omega" not in table and "wbc_budget" not in table["certificate"]


def test_out_of_range_values_are_refused_not_read_as_none():
    with pytest.raises(schema.ScenarioError, match=r"^omega: -3\.0 outside the valid range"):
        schema.resolve({"omega": -3.0})
    with pytest.raises(schema.ScenarioError, match=r"^walk\.stop_at: -5\.0 outside the valid"):
        schema.resolve({"walk": {"stop_at": -5.0}})
    with pytest.raises(schema.ScenarioError, match=r"^walk\.t_start: 0\.55 must be a multiple"):
        schema.resolve({"walk": {"t_start": 0.55}})
    assert schema.resolve({"walk": {"t_start": 0.0}}).walk.t_start == 0.0
    with pytest.raises(schema.ScenarioError, match=r"^duration: not a section; valid sections"):
        schema.override(schema.resolve({}), {"duration.x": 1.0})
