"""tools.gamma_fit against runs whose lag is known exactly (the linear Pd->XP plant)."""

import numpy as np
import pytest

from scenarios import schema
from scenarios.runner import run
from tools import gamma_fit

GAMMA = 80.0


@pytest.fixture(scope="module")
def pdxp_run(tmp_path_factory):
    """2 s of the exact linear Pd->XP plant at gamma = 80 1/s under a uniform actuation error."""
    out = tmp_path_factory.mktemp("gfit") / "run"
    raw = {"name": "gfit", "plant": "linear", "robot": "talos", "model": "pdxp", "gamma": GAMMA,
           "tau": 0.01, "duration": 2.0, "seed": 3, "record": {"rerun": False},
           "gains": {"mode": "fixed", "k": 2.0, "lam": 0.0},
           "actuation": {"peak": 0.004, "profile": "uniform"}}
    run(schema.resolve(raw), out, quiet=True)
    return out


def test_the_true_gamma_has_no_realisation_error_and_is_the_best(pdxp_run):
    """On the exact plant the realised input is what was asked (to rounding, 1e-12 m) only at
    the plant's own gamma; a 10 % different gamma leaves a clear error (> 1e-5 m)."""
    logged = gamma_fit.load_run(pdxp_run)
    assert gamma_fit.realisation_error(logged, GAMMA).max() < 1e-12
    assert gamma_fit.realisation_error(logged, 1.1 * GAMMA).max() > 1e-5
    result = gamma_fit.fit([logged], np.geomspace(20.0, 320.0, 5))  # 20, 40, 80, 160, 320
    assert result.best == pytest.approx(GAMMA)
    assert result.max_error[2] == result.max_error.min() < 1e-12


def test_cli_prints_the_table_and_refuses_a_non_pdxp_log(pdxp_run, tmp_path, capsys):
    assert gamma_fit.main([str(pdxp_run), "--points", "5", "--gamma-min", "20",
                           "--gamma-max", "320"]) == 0
    out = capsys.readouterr().out
    assert "best gamma 80.0 1/s" in out and out.count("\n") == 7
    other = tmp_path / "pcc"
    run(schema.resolve({"name": "p", "plant": "linear", "duration": 0.1,
                        "record": {"rerun": False}}), other, quiet=True)
    assert gamma_fit.main([str(other)]) == 2
    assert "model is 'pcc'; the fit needs a \"pdxp\" log" in capsys.readouterr().err
    assert gamma_fit.main([str(pdxp_run), "--gamma-min", "0"]) == 2
