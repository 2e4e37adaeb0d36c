"""The envelope at run time: a walk outside it is refused before anything is written, naming
the field and the certified range (exit 2); with --uncertified it runs, and its summary says so;
inside, it runs with its cell's calibrated budget, logged so that the log re-checks alone."""

import json

from scenarios import catalog, schema
from scenarios.budgets import budget_for
from scenarios.cli import main as cli
from scenarios.envelope import envelope_of


def scenario_file(tmp_path, **changes):
    sc = schema.override(catalog.load("walk"), {"duration": 0.3, "record.rerun": False,
                                                **changes})
    path = tmp_path / "walk.toml"
    path.write_text(schema.dumps(sc))
    return path


def test_a_walk_outside_is_refused_before_any_file_and_runs_marked_when_asked(tmp_path,
                                                                              capsys):
    out = tmp_path / "run"
    assert cli(["run", str(scenario_file(tmp_path, tau=0.005)), "--out", str(out),
                "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "tau: 0.005 outside the certified one of 0.01, 0.02, 0.025, 0.05" in err
    assert "--uncertified" in err and not out.exists()
    # a walk outside for a field the budget does not depend on: it runs when asked
    path = scenario_file(tmp_path, **{"walk.t_single": 0.6})
    assert cli(["run", str(path), "--out", str(out), "--quiet"]) == 2
    assert "walk.t_single: 0.6 differs from the calibrated default 0.8" in \
        capsys.readouterr().err
    assert cli(["run", str(path), "--out", str(out), "--quiet", "--uncertified"]) in (0, 1)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["envelope"]["certified"] is False
    assert summary["envelope"]["outside"][0].startswith("walk.t_single: 0.6")
    assert "UNCERTIFIED" in capsys.readouterr().out


def test_a_walk_inside_runs_certified_with_its_cells_budget_logged(tmp_path, capsys):
    path = scenario_file(tmp_path, **{"walk.speed": 0.12, "tau": 0.025})
    out = tmp_path / "run"
    assert cli(["run", str(path), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["envelope"] == {"name": "talos-walking", "certified": True,
                                   "file": "talos_walking.toml", "outside": []}
    budget = budget_for(schema.load(path))
    assert budget.provenance == "talos:envelope talos-walking tau=0.025,speed<=0.2,forward"
    logged = schema.load(out / "scenario.toml").certificate
    assert logged.wbc_budget == budget.zoh and logged.wbc_impulse == budget.impulse
    assert logged.wbc_instantaneous == budget.instantaneous and logged.w_perp == budget.w_perp
    assert envelope_of(schema.load(out / "scenario.toml")).name == "talos-walking"
    capsys.readouterr()
    assert cli(["check", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "between the instants (every 1 ms step, 300 steps): bound violations 0, assumption " \
        "violations 0 (impulse" in printed and "check: passed" in printed
    between = json.loads((out / "between.json").read_text())
    assert between["impulse_m_s"] == budget.impulse and between["passed"]


def test_check_fails_a_run_whose_1ms_states_break_their_bound(tmp_path, monkeypatch, capsys):
    import scenarios.between
    from scenarios.between import BetweenResult

    out = tmp_path / "run"
    assert cli(["run", str(scenario_file(tmp_path, tau=0.025)), "--out", str(out),
                "--quiet"]) == 0
    broken = BetweenResult({"c_x": {"max_error": 2.0, "bound": 1.0, "sampled_bound": 1.0,
                                    "utilisation": 2.0, "violations": 3}}, 1, 0.0, 300, 0.0,
                           1e-4, 2e-4)
    monkeypatch.setattr(scenarios.between, "check_between", lambda run_dir: broken)
    capsys.readouterr()
    assert cli(["check", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "bound violations 3, assumption violations 1" in printed and "check: FAILED" in printed
