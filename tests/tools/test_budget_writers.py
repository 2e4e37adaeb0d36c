"""The budget tools update only their own keys of wbc/budgets/<robot>.json: writing the
instantaneous budget (tools.wbc_experiments) keeps the zoh tables of tools.calibrate, and
writing those keeps the rest (tools.wbc_experiments once rewrote the file without the zoh
tables, after which every MuJoCo scenario was refused)."""

import importlib
import json

import pytest

from tools import calibrate, wbc_experiments

ZOH = {"zoh_equivalent": {"standing": {"max": 7e-4, "p99": 6e-4, "w_perp_max": 2e-6},
                          "walking": {"max": 2e-3, "p99": 1e-3, "runs": [1.9e-3, 2e-3]}},
       "zoh_conditions": {"standing": '{"duration": 5.0}', "walking": "[]"}}

# the module (wbc.budget, the attribute, is its function `budget`)
budget_module = importlib.import_module("wbc.budget")


@pytest.fixture
def budget_file(tmp_path, monkeypatch):
    monkeypatch.setattr(budget_module, "BUDGET_DIR", tmp_path)
    path = tmp_path / "talos.json"
    path.write_text(json.dumps({"robot": "talos", "units": "m",
                                "standing": {"max": 9.0, "p99": 9.0, "p50": 9.0, "steps": 1},
                                **ZOH}, indent=2) + "\n")
    return path


def _stats(x: float) -> dict:
    return {"max": x, "p99": x / 2, "p50": x / 4, "steps": 10}


def test_wbc_experiments_keeps_the_zoh_tables(budget_file):
    measured = {"robot": "talos", "units": "m", "double_support": _stats(8e-3),
                "single_support": _stats(3e-3), "conditions": "fake",
                "standing": _stats(2e-3), "standing_conditions": "fake too"}
    assert wbc_experiments.write_budget("talos", measured) == budget_file
    data = json.loads(budget_file.read_text())
    assert {k: data[k] for k in ZOH} == ZOH
    assert {k: data[k] for k in measured} == measured
    assert set(data) == {*measured, *ZOH}
    assert budget_module.budget("talos") == data


def test_calibrate_merges_into_the_zoh_tables_and_keeps_the_rest(budget_file):
    before = json.loads(budget_file.read_text())
    calibrations = {"walking": {"duration": 1.0}, "standing_force_lag_20": {"duration": 2.0}}
    measured = {"walking": {"max": 3e-3}, "standing_force_lag_20": {"max": 4e-3}}
    calibrate.write_zoh("talos", calibrations, measured)
    data = json.loads(budget_file.read_text())
    assert data["zoh_equivalent"] == {"standing": ZOH["zoh_equivalent"]["standing"], **measured}
    assert data["zoh_conditions"] == {"standing": ZOH["zoh_conditions"]["standing"],
                                      "walking": '{"duration": 1.0}',
                                      "standing_force_lag_20": '{"duration": 2.0}'}
    assert {k: v for k, v in data.items() if not k.startswith("zoh_")} == \
        {k: v for k, v in before.items() if not k.startswith("zoh_")}
