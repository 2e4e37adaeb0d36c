"""Campaigns run end to end: tiny ones on the exact linear plant, two short MuJoCo runs."""

import csv
import json
import math
import os
import shutil
import signal
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

import scenarios.runner
from controller.models import ModelError
from scenarios.campaign import load_campaign, run_campaign
from scenarios.campaign.results import rank, summarise
from scenarios.cli import main as cli

TIMING = {"wall_s", "cpu_s", "real_time_factor"}


def lin_campaign(tmp_path, axes="seed = [1, 2]\n\"actuation.peak\" = [0.002, 0.004]\n"):
    path = tmp_path / "lin.toml"
    path.write_text(f'name = "lin"\nbase = "lip-worst-case"\n[set]\nduration = 0.3\n'
                    f"[axes]\n{axes}")
    return path


def same(a: dict, b: dict) -> bool:
    """Rows equal but for the timing columns (NaN equal to NaN)."""
    keys = (set(a) | set(b)) - TIMING
    return all(a.get(k) == b.get(k) or (isinstance(a.get(k), float) and math.isnan(a[k])
                                        and math.isnan(b[k])) for k in keys)


@pytest.fixture(scope="module")
def lin_local(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("camp")
    out = tmp / "out"
    code = cli(["sweep", str(lin_campaign(tmp)), "--out", str(out), "--workers", "2",
                "--quiet", "--worst", "2"])
    return out, code


def test_a_linear_campaign_writes_every_run_and_the_table(lin_local, capsys):
    out, code = lin_local
    assert code == 0
    table = pq.read_table(out / "results.parquet").to_pylist()
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(table) == len(rows) == 4
    assert [r["run_id"] for r in rows] == [r["run_id"] for r in table]
    summary = json.loads((out / "campaign.json").read_text())
    assert summary["runs"] == 4 and summary["passed"] == 4 and summary["all_passed"]
    for row in table:
        assert row["status"] == "ok" and row["passed"]
        # the worst-case sequence on the exact plant reaches the cCoP bound
        assert row["utilisation.pc_x"] >= 1 - 1e-6 and row["worst_variable"] in ("pc_x", "Z_x",
                                                                                 "xi_x")
        assert row["wbc_budget_m"] == 0.0 and row["wbc_error_max_m"] < 1e-12  # no WBC
        run_dir = out / "runs" / row["run_id"]
        assert cli(["check", str(run_dir)]) == 0  # each run re-checks alone
    for name in ("utilisation.png", "worst_runs.png"):
        assert (out / "figures" / name).stat().st_size > 0
    assert len(summary["worst"]) == 2
    # the printed command of a worst run reproduces it exactly
    worst = summary["worst"][0]
    args = worst["command"].split()[1:]
    assert cli([*args, "--quiet"]) == 0
    repro = json.loads((out / "repro" / worst["run_id"] / "summary.json").read_text())
    orig = json.loads((out / "runs" / worst["run_id"] / "summary.json").read_text())
    assert repro["variables"] == orig["variables"]


def test_resuming_skips_complete_runs(lin_local):
    out, _ = lin_local
    before = {p.name: (p / "summary.json").stat().st_mtime_ns for p in (out / "runs").iterdir()}
    result = run_campaign(load_campaign(out / "campaign.toml"), out, workers=1, quiet=True)
    assert result.summary["ran"] == 0 and result.summary["skipped"] == 4
    assert {p.name: (p / "summary.json").stat().st_mtime_ns
            for p in (out / "runs").iterdir()} == before


def test_crashes_errors_and_timeouts_are_recorded_and_redone(tmp_path, monkeypatch):
    real_run = scenarios.runner.run

    def flaky(scenario, out, quiet=False, budget=None, force=False, uncertified=False):
        if scenario.seed == 2:
            os.kill(os.getpid(), signal.SIGKILL)  # the run's process dies
        if scenario.seed == 3:
            raise RuntimeError("solver exploded")
        if scenario.seed == 4:
            time.sleep(60)
        if scenario.seed == 5:
            raise ModelError("gains: no stable gains for this tau")
        return real_run(scenario, out, quiet, budget, force, uncertified)

    # the pool's workers are forked from this process: they run the patched runner
    monkeypatch.setattr(scenarios.runner, "run", flaky)
    campaign = load_campaign(lin_campaign(tmp_path, "seed = [1, 2, 3, 4, 5]\n"))
    out = tmp_path / "out"
    result = run_campaign(campaign, out, workers=2, timeout=8.0, quiet=True)
    by_seed = {r["seed"]: r for r in result.rows}
    assert by_seed[1]["status"] == "ok" and by_seed[1]["passed"]
    assert by_seed[2]["status"] == "crashed" and "signal 9" in by_seed[2]["error"]
    assert by_seed[3]["status"] == "error" and "solver exploded" in by_seed[3]["error"]
    assert by_seed[4]["status"] == "timeout"
    # a scenario the certificate refuses is a result (a BoundwalkError), not a fault
    assert by_seed[5]["status"] == "refused" and "no stable gains" in by_seed[5]["error"]
    assert result.summary["status"] == {"ok": 1, "refused": 1, "error": 1, "timeout": 1,
                                        "crashed": 1}
    assert not result.summary["all_passed"]
    assert [r["seed"] for r in rank(result.rows)][-2:] == [5, 1]  # the finished runs last
    monkeypatch.setattr(scenarios.runner, "run", real_run)
    again = run_campaign(campaign, out, workers=2, quiet=True)
    # the ok and the refused runs are complete; the crashed, failed and timed-out ones redone
    assert again.summary["ran"] == 3 and again.summary["skipped"] == 2
    assert again.summary["status"]["ok"] == 4 and again.summary["status"]["refused"] == 1
    assert not again.summary["all_passed"]


def test_violations_and_falls_fail_the_campaign(tmp_path):
    rows = [{"run_id": "a", "status": "ok", "passed": True, "utilisation_max": 0.5},
            {"run_id": "b", "status": "ok", "passed": False, "bound_violations": 3,
             "utilisation_max": 1.2},
            {"run_id": "c", "status": "ok", "passed": False, "fell": True,
             "utilisation_max": 0.1}]
    summary = summarise(rows, {"axes": []}, tmp_path, worst=3)
    assert not summary["all_passed"] and summary["failed"] == 2 and summary["fell"] == 1
    assert [w["run_id"] for w in summary["worst"]] == ["c", "b", "a"]


def test_bad_input_exits_2_before_any_run(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli(["sweep", "lip-worst-case", "--set", "tau=0.0105", "--out", str(out)]) == 2
    assert "tau: 0.0105 must be a multiple of 0.001 s" in capsys.readouterr().err
    assert not out.exists()


def test_ray_gives_the_same_results_as_the_local_pool(lin_local, tmp_path):
    pytest.importorskip("ray")
    out, _ = lin_local
    ray_out = tmp_path / "ray"
    result = run_campaign(load_campaign(out / "campaign.toml"), ray_out, engine="ray",
                          workers=2, quiet=True, figures=False)
    local = pq.read_table(out / "results.parquet").to_pylist()
    assert result.summary["ran"] == 4 and result.summary["engine"] == "ray"
    assert len(result.rows) == len(local)
    assert all(same(a, b) for a, b in zip(result.rows, local, strict=True))


@pytest.fixture(scope="module")
def mj_campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("mj") / "mj"
    campaign = load_campaign("stand-worst-case", ["seed=1,2", "duration=0.5"])
    return out, run_campaign(campaign, out, workers=2, quiet=True)


@pytest.mark.slow
def test_a_mujoco_campaign_measures_the_wbc_error_against_its_budget(mj_campaign):
    out, result = mj_campaign
    assert len(result.rows) == 2
    for row in result.rows:
        assert row["status"] == "ok", row["error"]
        assert row["wbc_error_max_m"] > 0.0 and row["wbc_budget_m"] > 0.0
        assert row["wbc_error_ratio"] == pytest.approx(row["wbc_error_max_m"]
                                                       / row["wbc_budget_m"])
        assert cli(["check", str(out / "runs" / row["run_id"])]) == (0 if row["passed"] else 1)
        # the true CoP, standing on both soles: far inside, never at an edge
        assert row["cop_margin_min_m"] > 0.05 and row["cop_violations"] == 0
        assert row["cop_edge_steps"] == 0 and 0 <= row["cop_gap_max_m"] < 0.01
    assert (out / "figures" / "wbc_error.png").stat().st_size > 0
    tc = json.loads((out / "campaign.json").read_text())["true_cop"]
    assert tc["violations"] == 0 and tc["runs_at_edge"] == 0 and tc["margin_min_m"] > 0.05


@pytest.mark.slow
def test_every_1ms_state_is_checked_against_the_bound_over_the_period(mj_campaign, lin_local):
    out, result = mj_campaign
    for row in result.rows:
        run_dir = out / "runs" / row["run_id"]
        between = json.loads((run_dir / "between.json").read_text())
        sampled = json.loads((run_dir / "summary.json").read_text())["variables"]
        assert between["steps"] == 500 and between["passed"]
        assert row["between_violations"] == 0 == row["between_assumption_violations"]
        for key, v in between["variables"].items():
            assert v["bound"] >= v["sampled_bound"] == pytest.approx(sampled[key]["bound"])
            # the steps include the instants themselves: never less than the sampled maximum
            assert v["max_error"] >= sampled[key]["max_error"] * (1 - 1e-9)
            assert row[f"between.{key}"] == pytest.approx(v["utilisation"])
        # the 1 ms log's state at each instant is the feedback tick's own
        from scenarios.runlog.mcap import read_mcap
        from scenarios.runlog.ticks import read_feedback

        ticks, _ = read_feedback(run_dir)
        first = read_mcap(run_dir / "data.mcap", ["/wbc"])[0]["/wbc"][3]["x"][0]
        np.testing.assert_allclose(first, [ticks[3].axes[a].x for a in ("x", "y")],
                                   rtol=0, atol=1e-12)
    # a declared actuation bound below the injected one fails the 1 ms check too
    from scenarios.between import check_between

    tampered = out / "tampered"
    shutil.copytree(out / "runs" / result.rows[0]["run_id"], tampered)
    toml = tampered / "scenario.toml"
    text = toml.read_text()
    assert "peak = 0.012" in text
    toml.write_text(text.replace("peak = 0.012", "peak = 0.004"))
    assert not check_between(tampered).passed
    with pytest.raises(ValueError, match="the 1 ms check needs a MuJoCo run of model pcc or px"):
        check_between(lin_local[0] / "runs" / next((lin_local[0] / "runs").iterdir()).name)
