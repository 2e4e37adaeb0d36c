"""wbc.budget: the measured budget files load, a missing one names its command, and
wbc.update_budget replaces only the keys it is given."""

import importlib
import json
import shutil

import pytest

import wbc

# the module (wbc.budget, the attribute, is its function `budget`)
budget_module = importlib.import_module("wbc.budget")


def test_budget_file_loads():
    b = wbc.budget("talos")
    for key in ("double_support", "single_support", "standing"):
        assert 0.0 < b[key]["p99"] <= b[key]["max"] < 0.05
    assert {"standing", "walking"} <= set(b["zoh_equivalent"])
    with pytest.raises(wbc.BudgetError, match=r"python -m tools\.wbc_experiments nonexistent"):
        wbc.budget("nonexistent")


@pytest.fixture
def budget_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(budget_module, "BUDGET_DIR", tmp_path)
    return tmp_path


def test_update_budget_keeps_the_other_keys_and_leaves_no_temporary_file(budget_dir):
    path = budget_dir / "robo.json"
    path.write_text(json.dumps({"zoh_equivalent": {"standing": {"max": 1e-3}}, "units": "m"}))
    assert wbc.update_budget("robo", {"standing": {"max": 2e-3}, "units": "m"}) == path
    assert json.loads(path.read_text()) == {"zoh_equivalent": {"standing": {"max": 1e-3}},
                                            "units": "m", "standing": {"max": 2e-3}}
    assert path.read_text().endswith("}\n")
    assert [p.name for p in budget_dir.iterdir()] == ["robo.json"]
    # no file yet: created with the given keys only
    wbc.update_budget("new", {"units": "m"})
    assert json.loads((budget_dir / "new.json").read_text()) == {"units": "m"}


def test_incomplete_or_unreadable_budget_names_the_command(budget_dir):
    (budget_dir / "robo.json").write_text(json.dumps({"zoh_equivalent": {}}))
    with pytest.raises(wbc.BudgetError, match=r"lacks double_support.*tools\.wbc_experiments robo"):
        wbc.budget("robo")
    (budget_dir / "robo.json").write_text("{not json")
    with pytest.raises(wbc.BudgetError, match="not valid JSON"):
        wbc.budget("robo")
    with pytest.raises(wbc.BudgetError, match="not valid JSON"):
        wbc.update_budget("robo", {"units": "m"})
    assert (budget_dir / "robo.json").read_text() == "{not json"  # left as it was


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_rewriting_a_stored_budget_with_its_own_entries_changes_no_byte(robot, tmp_path,
                                                                        monkeypatch):
    stored = budget_module.budget_path(robot)
    shutil.copy(stored, tmp_path / stored.name)
    monkeypatch.setattr(budget_module, "BUDGET_DIR", tmp_path)
    data = json.loads(stored.read_text())
    wbc.update_budget(robot, {k: data[k] for k in ("standing", "zoh_equivalent", "robot")})
    assert (tmp_path / stored.name).read_bytes() == stored.read_bytes()
