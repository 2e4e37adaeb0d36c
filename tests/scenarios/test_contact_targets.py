"""Issue 13's targets, each shown by a catalogue scenario or campaign in a short form: G1 walks
certified inside its own envelope; an emergency stop over the first steps comes to rest."""

from pathlib import Path

import pytest

from scenarios import catalog, schema
from scenarios.campaign import load_campaign, run_campaign
from scenarios.cli import main as cli
from scenarios.runner import run
from scenarios.spec import ScenarioError

EXAMPLES = Path(__file__).parents[2] / "scenarios" / "campaign" / "examples"
pytestmark = pytest.mark.slow  # MuJoCo closed loops


def test_g1_walks_certified_inside_its_envelope(tmp_path, capsys):
    out = tmp_path / "walk-g1"
    sc = schema.override(catalog.load("walk-g1"), {"duration": 3.0, "record.rerun": False})
    summary = run(sc, out, quiet=True)
    assert summary["envelope"] == {**summary["envelope"], "name": "g1-walking",
                                   "certified": True}
    assert summary["passed"] and not summary["fell"] and summary["steps"] >= 2, summary
    assert summary["solver_failures"] == {"wbc": 0, "mpc": 0}
    # G1's own budget: its sole's 30 mm half-width holds the cCoP bound
    assert summary["variables"]["pc_y"]["bound"] < 0.03
    capsys.readouterr()
    assert cli(["check", str(out)]) == 0
    assert "check: passed" in capsys.readouterr().out


def test_g1_walks_certified_at_10_ms_and_is_refused_faster(tmp_path):
    """10 ms feedback is certified up to 0.1 m/s since G1's eleventh calibration; at 0.15 m/s
    (the 0.2 m/s class) the run is refused with the excluded cell's reason."""
    sc = schema.override(catalog.load("walk-g1"), {"tau": 0.01, "duration": 1.5,
                                                   "record.rerun": False})
    summary = run(sc, tmp_path / "ten", quiet=True)
    assert summary["envelope"]["certified"] and summary["passed"] and not summary["fell"]
    fast = schema.override(sc, {"walk.speed": 0.15})
    with pytest.raises(ScenarioError, match=r"tau=0\.01,speed<=0\.2 excluded .* 30 mm half-width"):
        run(fast, tmp_path / "fast", quiet=True)
    assert not (tmp_path / "fast").exists()


def test_emergency_stops_over_the_first_steps_come_to_rest(tmp_path):
    """Four of the sweep's 50 instants (first double support, mid-swing, just before a
    touch-down, the second step); the whole sweep is the campaign file."""
    campaign = load_campaign(EXAMPLES / "emergency_stop_sweep.toml",
                             ["walk.stop_at=0.536,1.004,1.256,1.868", "duration=3.0"])
    result = run_campaign(campaign, tmp_path / "stops", workers=2, quiet=True)
    assert len(result.rows) == 4
    for row in result.rows:
        assert row["status"] == "ok", row["error"]
        assert row["passed"] and not row["fell"], row
        assert row["between_violations"] == 0 == row["between_assumption_violations"]
