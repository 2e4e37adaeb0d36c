"""Short MuJoCo scenarios, each re-checked from its log alone (the CI suite of issue 6)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

import robots
from scenarios import catalog, schema
from scenarios.cli import main as cli
from scenarios.runlog.mcap import read_mcap
from scenarios.runner import run

RERUN = Path(sys.executable).parent / "rerun"
pytestmark = pytest.mark.slow  # MuJoCo closed loops


def short(name: str, duration: float, **overrides):
    """A catalogue scenario shortened to ``duration`` [s], fields overridden (dotted keys)."""
    return schema.override(catalog.load(name), {"duration": duration, **overrides})


@pytest.fixture(scope="module")
def worst_case_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mj") / "stand-worst-case"
    return out, run(short("stand-worst-case", 3.0), out, quiet=True)


@pytest.fixture(scope="module")
def walk_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mj") / "walk"
    return out, run(short("walk", 5.0), out, quiet=True)


def test_worst_case_standing_is_certified_and_tight(worst_case_run):
    out, summary = worst_case_run
    assert summary["passed"], summary
    assert not summary["fell"]
    pc = summary["variables"]["pc_x"]
    assert pc["bound"] >= 0.5 * 0.05  # at least half the sole's half-width: not trivially loose
    assert pc["utilisation"] >= 0.8  # the worst case reaches the certified bound
    assert cli(["check", str(out)]) == 0


def test_walk_steps_forward_with_every_bound_holding(walk_run):
    out, summary = walk_run
    assert summary["passed"], summary
    assert not summary["fell"] and summary["steps"] >= 4
    assert summary["distance_m"] > 0.4
    assert summary["solver_failures"]["mpc"] == 0
    assert cli(["check", str(out)]) == 0


def test_logs_read_back_with_foxglove_transforms(walk_run):
    out, _ = walk_run
    msgs, note = read_mcap(out / "data.mcap")
    assert note == ""
    assert {"/feedback", "/wbc", "/mpc", "/tf", "/supports", "/certificate"} <= set(msgs)
    assert all(m["feasible"] for m in msgs["/mpc"])
    tf = msgs["/tf"][0]
    assert set(tf) == {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
    verify = subprocess.run([str(RERUN), "rrd", "verify", str(out / "recording.rrd")],
                            capture_output=True, text=True, timeout=300)
    assert verify.returncode == 0, verify.stderr
    scenario = (out / "scenario.toml").read_text()
    assert 'mode = "fixed"' in scenario  # the optimal gains are written out for re-checking


def test_every_message_of_a_walk_has_a_real_schema(walk_run):
    from channel_check import validate_channels

    topics = validate_channels(walk_run[0] / "data.mcap", limit=300)
    assert {"/feedback", "/wbc", "/mpc", "/supports", "/footsteps", "/tf", "/certificate",
            "/status"} <= topics


def test_emergency_stop_comes_to_rest_inside_the_support(tmp_path):
    out = tmp_path / "estop"
    summary = run(short("emergency-stop", 6.0, **{"walk.stop_at": 2.3}), out, quiet=True)
    assert summary["passed"] and not summary["fell"]
    assert 1 <= summary["steps"] <= 3
    assert summary["at_rest"]["dcm_in_support"]
    assert summary["at_rest"]["com_speed_mps"] < 0.01


def test_slow_force_loop_is_certified_with_the_pdxp_model(tmp_path):
    out = tmp_path / "force-lag"
    summary = run(short("force-lag", 3.0), out, quiet=True)
    assert summary["passed"] and not summary["fell"], summary
    assert set(summary["variables"]) >= {"xi_x", "pc_x", "pc_des_x"}
    assert cli(["check", str(out)]) == 0


def test_compliant_ground_stands_certified_with_a_non_trivial_bound(tmp_path):
    """Pd->XP on the sprung pads with the identified gamma: bound holds, and it is below the
    sole's half-width (a loose bound would certify nothing); walking there is refused."""
    out = tmp_path / "compliant"
    summary = run(short("compliant-ground", 3.0), out, quiet=True)
    assert summary["passed"] and not summary["fell"], summary
    half_width = min(robots.load("talos").sole_rectangles["left"].half_size)  # 0.05 m
    assert summary["variables"]["pc_x"]["bound"] < half_width
    assert cli(["check", str(out)]) == 0
    with pytest.raises(schema.ScenarioError, match=r"walk\.enabled: no measured WBC budget"):
        run(short("compliant-ground", 1.0, **{"walk.enabled": True}), tmp_path / "w", quiet=True)


def test_a_run_that_dies_keeps_a_readable_log(tmp_path, monkeypatch):
    import wbc

    calls = {"n": 0}
    step = wbc.WholeBodyController.step

    def failing(self, cmd, *a, **kw):
        calls["n"] += 1
        if calls["n"] > 1200:  # 0.5 s settle, then 0.7 s of the run
            raise RuntimeError("injected failure")
        return step(self, cmd, *a, **kw)

    monkeypatch.setattr(wbc.WholeBodyController, "step", failing)
    out = tmp_path / "dies"
    summary = run(short("stand", 2.0), out, quiet=True)
    assert not summary["passed"] and "injected failure" in summary["error"]
    assert summary["status"] == "crashed"
    msgs, note = read_mcap(out / "data.mcap")
    assert note == "" and len(msgs["/feedback"]) >= 60
    assert len(msgs["/feedback"]) == summary["ticks"] == msgs["/status"][0]["ticks"]
    assert json.loads((out / "summary.json").read_text())["error"]
    assert cli(["check", str(out)]) == 2  # readable, but incomplete: check says so


def test_sigint_stops_the_mujoco_loop_at_a_tick_boundary(tmp_path, monkeypatch, capsys):
    import os
    import signal

    import wbc

    calls = {"n": 0}
    step = wbc.WholeBodyController.step

    def interrupting(self, cmd, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 500 + 333:  # 0.5 s settle, then inside the 34th period
            os.kill(os.getpid(), signal.SIGINT)
        return step(self, cmd, *a, **kw)

    monkeypatch.setattr(wbc.WholeBodyController, "step", interrupting)
    out = tmp_path / "int"
    path = tmp_path / "stand.toml"
    path.write_text(schema.dumps(short("stand", 2.0)))
    assert cli(["run", str(path), "--out", str(out), "--quiet"]) == 130
    assert "interrupted after 34 feedback ticks" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["ticks"] == 34
    msgs, note = read_mcap(out / "data.mcap")
    assert note == "" and [m["tick"] for m in msgs["/feedback"]] == list(range(34))
    assert msgs["/status"][0]["signal"] == "SIGINT"
    assert msgs["/wbc"][-1]["t"][-1] == pytest.approx(0.34)  # the WBC log ends at the tick too
    assert (out / "recording.rrd").stat().st_size > 0
    assert cli(["check", str(out)]) == 2


def test_a_fallen_robots_log_fails_its_check_with_fell(tmp_path, monkeypatch, capsys):
    from scenarios.sim import plant

    fell = plant.MujocoRun.fell
    monkeypatch.setattr(plant.MujocoRun, "fell", lambda self: self.robot.mj_data.time > 0.8
                        or fell(self))
    out = tmp_path / "fell"
    summary = run(short("stand", 2.0), out, quiet=True)
    assert summary["fell"] and summary["status"] == "complete" and not summary["passed"]
    assert 0 < summary["ticks"] < 200
    capsys.readouterr()
    assert cli(["check", str(out)]) == 1  # a failure of the controller, not a bad log
    printed = capsys.readouterr().out
    assert "FELL" in printed and "check: FAILED" in printed


def test_g1_stands_through_the_same_harness(tmp_path):
    out = tmp_path / "g1"
    summary = run(short("stand", 2.0, robot="g1"), out, quiet=True)
    assert summary["passed"] and not summary["fell"], summary
    assert cli(["check", str(out)]) == 0


def test_view_without_a_recording_is_refused(tmp_path, capsys):
    assert cli(["view", str(tmp_path)]) == 2
    assert "no recording" in capsys.readouterr().err


def test_walk_steps_n_takes_n_steps(tmp_path):
    """One step declared: the walk stops after it (it used to take a second one)."""
    out = tmp_path / "one-step"
    summary = run(short("walk", 3.5, **{"walk.steps": 1, "record.rerun": False}), out,
                  quiet=True)
    assert not summary["fell"] and summary["status"] == "complete"
    assert summary["steps"] == 1
    stances = {tuple(s) for m in read_mcap(out / "data.mcap", ["/wbc"])[0]["/wbc"]
               for s in m["stance"]}
    assert len([s for s in stances if len(s) == 1]) == 1  # one single support: one foot swung


def test_touch_down_is_detected_from_the_contact_and_no_swing_sole_carries_load(tmp_path):
    """Two steps: each touch-down is the contact's, within a few ms of the schedule (the swing
    ends at rest on the floor), and a sole the WBC modelled as swing never carried more than one
    step's growth of the detection threshold."""
    from scenarios.sim import gaits

    out = tmp_path / "walk"
    summary = run(short("walk", 2.4, **{"record.rerun": False}), out, quiet=True)
    assert not summary["fell"]
    msgs, _ = read_mcap(out / "data.mcap", ["/contact"])
    downs = [e for m in msgs["/contact"] for e in m["touch_downs"]]
    assert len(downs) == 2
    for e in downs:
        assert e["fz"] > gaits.TOUCH_N  # detected from the force, not the clock
        assert -0.03 < e["time_error"] < gaits.LATE_MAX
    # the lifting sole's first swing step included: what the WBC did not model stays small
    assert max(m["swing_force_max"] for m in msgs["/contact"]) < 60.0


def test_an_emergency_stop_late_in_the_walks_last_step_comes_to_rest(tmp_path):
    """A one-step walk stopped at 0.9 of its single support: before the fix the stop added a
    step the walk never took, and the MPC went infeasible (errors 10-60x their bounds)."""
    out = tmp_path / "late-stop"
    summary = run(short("walk", 3.0, **{"walk.steps": 1, "walk.stop_at": 1.22,
                                         "delay.seconds": 0.01, "record.rerun": False}),
                  out, quiet=True)
    assert summary["solver_failures"] == {"wbc": 0, "mpc": 0}, summary["solver_failures"]
    assert summary["passed"] and not summary["fell"] and summary["at_rest"]["dcm_in_support"]
    assert summary["steps"] == 1


def test_the_true_cop_keeps_its_margin_inside_the_support_every_step(walk_run, capsys):
    """The walk's true CoP (MuJoCo's contact forces) stays well inside the soles that carry
    load, at every 1 ms step; the check prints it from the log."""
    out, summary = walk_run
    tc = summary["true_cop"]
    assert tc["violations"] == 0 and tc["margin_min_m"] > 0.005, tc
    # what the WBC does not cancel (eq. 3.9's height and angular-momentum terms) is measured
    assert 0.0 < tc["gap_max_m"] < 0.1
    assert cli(["check", str(out)]) == 0
    assert "true CoP (every 1 ms step" in capsys.readouterr().out


def test_a_true_cop_closer_to_the_edge_than_declared_fails_the_run_and_its_check(tmp_path,
                                                                               capsys):
    """On one sole the true CoP is at most the half-width, 50 mm, from the sole's side edges: a
    declared 60 mm margin cannot hold through the first step, and both the run and its check
    say so (every bound of the certificate holding)."""
    out = tmp_path / "walk"
    summary = run(short("walk", 1.5, **{"certificate.cop_margin": 0.06,
                                        "record.rerun": False}), out, quiet=True)
    assert summary["bound_violations"] == 0 and summary["assumption_violations"] == 0
    assert summary["true_cop"]["violations"] > 0 and not summary["passed"]
    assert summary["true_cop"]["margin_min_m"] < 0.05
    capsys.readouterr()
    assert cli(["check", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "required 60.0 mm" in printed and "check: FAILED" in printed
