"""The scenario harness on the exact linear plant: config checking, logs, check exit codes."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import wbc
from scenarios import catalog, schema
from scenarios.cli import main as cli
from scenarios.runlog.mcap import read_mcap
from scenarios.runner import run

RERUN = Path(sys.executable).parent / "rerun"


@pytest.fixture(scope="module")
def lip_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lip") / "run"
    lip = schema.override(catalog.load("lip-worst-case"), {"duration": 5.0})
    summary = run(lip, out, quiet=True)
    return out, summary






def test_worst_case_run_reaches_its_bound_and_passes(lip_run):
    out, summary = lip_run
    assert summary["passed"] and summary["bound_violations"] == 0
    assert summary["assumption_violations"] == 0
    assert summary["variables"]["pc_x"]["utilisation"] >= 1 - 1e-6
    for name in ("scenario.toml", "data.mcap", "recording.rrd", "summary.json"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(summary))


def test_logs_read_back(lip_run):
    out, _ = lip_run
    msgs, note = read_mcap(out / "data.mcap")
    assert note == ""
    assert len(msgs["/feedback"]) == 500
    verify = subprocess.run([str(RERUN), "rrd", "verify", str(out / "recording.rrd")],
                            capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr


def test_check_passes_fails_and_refuses(lip_run, tmp_path, capsys):
    out, _ = lip_run
    assert cli(["check", str(out)]) == 0
    # a smaller declared actuation bound than the one injected: not the log's scenario, refused
    # as a mismatch (never checked against bounds the run did not have)
    tampered = tmp_path / "tampered"
    shutil.copytree(out, tampered)
    text = (tampered / "scenario.toml").read_text().replace("peak = 0.01", "peak = 0.008")
    (tampered / "scenario.toml").write_text(text)
    capsys.readouterr()
    assert cli(["check", str(tampered)]) == 2
    assert "scenario.toml does not match data.mcap" in capsys.readouterr().err
    # a log cut short (a run that died): unreadable tail is reported, exit 2
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    data = (cut / "data.mcap").read_bytes()
    (cut / "data.mcap").write_bytes(data[: len(data) // 2])
    assert cli(["check", str(cut)]) == 2
    assert "truncated" in capsys.readouterr().err
    (cut / "scenario.toml").unlink()
    assert cli(["check", str(cut)]) == 2


def test_cli_bounds_json_and_unstable_exit(capsys):
    assert cli(["bounds", "--model", "pcc", "--omega", "3.35", "--tau", "0.01", "--k", "2",
                "--lam", "0.3", "--a-peak", "0.005", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["stable"] and set(rep["bounds"]) == {"c", "cdot", "xi", "pc"}
    assert rep["bounds"]["pc"] == pytest.approx(3.0 * 0.005, rel=1e-9)
    assert cli(["bounds", "--model", "pcc", "--omega", "3.35", "--tau", "0.01", "--k", "0.5",
                "--u-peak", "0.005"]) == 2
    assert "eq. 3.4" in capsys.readouterr().err


def test_cli_gains_json(capsys):
    assert cli(["gains", "--model", "px", "--omega", "3.35", "--tau", "0.1",
                "--xi-est-peak", "0.005", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    lo, hi = rep["region_vertices"]
    assert lo < rep["k"] < hi
    assert rep["bounds"]["pc"] == pytest.approx((1 + 2**0.5) ** 2 * 0.005, rel=1e-6)


def test_non_finite_values_are_violations():
    import numpy as np

    from controller.certificate import check_axis, make_certificate
    from controller.models import CoMModel, Gains
    from controller.uncertainty import SourceBounds

    cert = make_certificate(CoMModel("pcc", 3.35), 0.01, Gains(2.0, 0.3),
                            SourceBounds(a_peak=0.01), 1e-9)
    x = np.zeros((5, 2))
    x[3, 0] = np.nan
    chk = check_axis(cert, x, np.zeros((5, 2)), np.zeros(4), np.zeros(4))
    assert chk.violations["c"] == 1 and chk.assumption_violations >= 1


def test_unknown_scenario_lists_the_valid_ones(capsys):
    assert cli(["run", "no-such-scenario", "--quiet"]) == 2
    assert "valid choices: " in capsys.readouterr().err






def test_walking_budget_is_chosen_by_speed_and_refused_past_the_measured_range(monkeypatch):
    """Outside any envelope's family, a walk uses the example calibration measured at or above
    its speed; faster has no budget."""
    import scenarios.envelope
    from scenarios.budgets import BUDGET_MARGIN, WALKING_SPEEDS, budget_for
    from tools.calibrate import CALIBRATIONS

    monkeypatch.setattr(scenarios.envelope, "envelope_of", lambda scenario: None)

    def cfg(speed):
        return schema.resolve({"name": "w", "plant": "mujoco", "walk": {"enabled": True,
                                                                          "speed": speed}})

    assert set(WALKING_SPEEDS) <= set(CALIBRATIONS)
    budgets = wbc.budget("talos")["zoh_equivalent"]
    for speed, key in ((0.1, "walking"), (-0.2, "walking"), (0.25, "walking_fast")):
        budget = budget_for(cfg(speed))
        assert budget.zoh == BUDGET_MARGIN * budgets[key]["max"]
        assert budget.w_perp == BUDGET_MARGIN * budgets[key]["w_perp_max"]
        assert budget.provenance == f"talos:{key}"
    with pytest.raises(schema.ScenarioError, match=r"walk.speed: 0.35 .*<= 0.3"):
        budget_for(cfg(0.35))
