"""Bad inputs of every command: one line naming the option, field or path and what is valid,
exit 2, no traceback, nothing written; the exit codes stated in every --help."""

import argparse

import pytest

from scenarios import catalog
from scenarios.cli import build_parser
from scenarios.cli import main as cli

BOUNDS = ["bounds", "--model", "pcc", "--omega", "3.35", "--k", "2", "--lam", "0.3"]
GAINS = ["gains", "--model", "pcc", "--omega", "3.35"]


def refused(capsys, argv, message: str) -> str:
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize("tau", ["0", "-0.01", "1e6", "nan", "inf"])
def test_a_period_outside_its_range_is_refused_by_every_command(capsys, tmp_path, tau):
    message = f"--tau: {float(tau)!r} s outside the valid range [0.0001, 1] s"
    refused(capsys, [*BOUNDS, "--tau", tau, "--u-peak", "0.01"], message)
    refused(capsys, [*GAINS, "--tau", tau, "--a-peak", "0.01"], message)
    refused(capsys, ["figures", "--out", str(tmp_path / "f"), "--tau", tau], message)
    assert not (tmp_path / "f").exists()


def test_figures_refuse_a_grid_without_two_points(capsys, tmp_path):
    refused(capsys, ["figures", "--out", str(tmp_path / "f"), "--grid", "0"],
            "--grid: 0 outside the valid range [2, 2000]")


def test_gains_without_a_source_is_refused(capsys):
    refused(capsys, [*GAINS, "--tau", "0.01"], "gains: no disturbance source given")


def test_bounds_refuses_sources_it_would_ignore(capsys):
    refused(capsys, [*BOUNDS, "--tau", "0.01", "--u-peak", "0.01", "--a-peak", "0.005"],
            "--u-peak: replaces the source bounds, so --a-peak would be ignored")
    refused(capsys, [*BOUNDS, "--tau", "0.01", "--u-peak", "0.01", "--gamma", "3"],
            "--gamma: model pcc has no CoP lag")
    assert cli([*BOUNDS, "--tau", "0.01", "--u-peak", "0.01"]) == 0


def _toml(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return str(path)


LINEAR = 'name = "t"\nplant = "linear"\nduration = 0.5\n[record]\nrerun = false\n'


def test_a_scenario_file_without_a_name_is_refused(capsys, tmp_path):
    out = tmp_path / "o"
    refused(capsys, ["run", _toml(tmp_path, ""), "--out", str(out)], "name: required")
    refused(capsys, ["run", _toml(tmp_path, "[tool.poetry]\nx = 1\n"), "--out", str(out)],
            "name: required")
    assert not out.exists()


def test_walking_on_the_linear_plant_is_refused(capsys, tmp_path):
    refused(capsys, ["run", _toml(tmp_path, LINEAR + "[walk]\nenabled = true\n")],
            'walk.enabled: true needs plant = "mujoco"')


def test_unstable_fixed_gains_are_named_as_the_file_names_them(capsys, tmp_path):
    text = LINEAR + '[gains]\nmode = "fixed"\nk = 0.5\nlam = 0.0\n'
    err = refused(capsys, ["run", _toml(tmp_path, text), "--out", str(tmp_path / "o")],
                  "gains.k, gains.lam: 0.5, 0.0 do not stabilise model pcc at tau = 0.01 s")
    assert "a_k" not in err and not (tmp_path / "o").exists()


def test_resolved_gains_out_of_range_are_refused_before_the_run(capsys, tmp_path):
    text = LINEAR.replace('plant = "linear"', 'plant = "linear"\nmodel = "pdxp"\ngamma = 1e-9')
    text += "[actuation]\npeak = 0.01\nprofile = \"random-extreme\"\n"
    refused(capsys, ["run", _toml(tmp_path, text), "--out", str(tmp_path / "o")],
            "gains.k: ")
    assert not (tmp_path / "o").exists()


def test_os_errors_are_one_line_naming_the_path(capsys, tmp_path):
    (tmp_path / "file").write_text("x")
    path = _toml(tmp_path, LINEAR)
    refused(capsys, ["run", path, "--out", str(tmp_path / "file" / "run")],
            f"{tmp_path / 'file'}: ")
    refused(capsys, ["check", str(tmp_path / "file")], "no such run directory")
    refused(capsys, ["check", str(tmp_path / "nothing")], "no such run directory")
    refused(capsys, ["run", str(tmp_path)], "scenario: ")


def test_an_interrupt_outside_a_run_is_one_line_and_130(capsys, monkeypatch):
    def interrupted(name):
        raise KeyboardInterrupt

    monkeypatch.setattr(catalog, "load", interrupted)
    assert cli(["run", "stand"]) == 130
    assert capsys.readouterr().err == "boundwalk: interrupted\n"


def test_every_command_states_its_exit_codes():
    parser = build_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert {"bounds", "gains", "list", "run", "check", "recover", "view", "figures",
            "report"} <= set(subs.choices)
    for name, sub in subs.choices.items():
        text = " ".join(sub.format_help().split())
        assert "exit codes: 0 pass; 1 a bound or assumption violated, or the robot fell " \
               "(FELL); 2 bad input" in text, name
        assert "130 interrupted" in text, name


@pytest.mark.parametrize("omega", ["1e300", "0.01", "nan"])
def test_a_natural_frequency_outside_its_range_is_refused(capsys, tmp_path, omega):
    message = f"--omega: {float(omega)!r} 1/s outside the valid range [0.1, 100] 1/s"
    refused(capsys, [*GAINS[:3], "--omega", omega, "--tau", "0.01", "--a-peak", "0.01"],
            message)
    refused(capsys, ["figures", "--out", str(tmp_path / "f"), "--omega", omega], message)


def test_a_numeric_failure_is_one_line_and_exit_2(capsys, monkeypatch):
    import numpy as np

    import controller.optimal

    def singular(*a, **kw):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(controller.optimal, "optimal_gains", singular)
    refused(capsys, [*GAINS, "--tau", "0.01", "--a-peak", "0.01"],
            "numeric failure (LinAlgError: Singular matrix)")


def test_zero_steps_is_refused_standing_is_walk_enabled_false():
    from scenarios import schema

    with pytest.raises(schema.ScenarioError, match=r"walk.steps: 0 outside the valid range \[1, "):
        schema.override(catalog.load("walk"), {"walk.steps": 0})


def test_px_walking_is_refused_before_a_directory_exists(capsys, tmp_path):
    text = 'name = "px-walk"\nmodel = "px"\nduration = 1.0\n[walk]\nenabled = true\n'
    refused(capsys, ["run", _toml(tmp_path, text), "--out", str(tmp_path / "o")],
            'walk.enabled: the walking MPC plans with model "pcc" or "pdxp"')
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
