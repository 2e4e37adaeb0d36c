"""tools.source_table: each disturbance source alone and together, on the exact linear plant."""

import pytest

from scenarios import schema
from scenarios.runner import run
from tools import source_table

DELAY_CASES = [label for label, overrides in source_table.CASES.items()
               if overrides.get("delay", {}).get("seconds", 0.0) > 0.0]


@pytest.mark.parametrize("label", DELAY_CASES)
def test_source_table_delay_cases_are_tight_on_the_linear_plant(label, tmp_path):
    """Each delay case of the source table, on the exact linear plant: certified, its cCoP bound
    at least half the sole's half-width, and its targeted row reaches >= 0.9 of its bound.

    On MuJoCo the WBC's measured realisation budget is added to u_peak but not injected (8-10 %
    of these bounds for TALOS standing), so 0.9 here keeps the issue's 0.8 there. The case
    marked conservative is the known exception (tools.source_table): < 0.8 even here.
    """
    raw = source_table.scenario(label, plant="linear", record={"rerun": False})
    s = run(schema.resolve(raw), tmp_path / "run", quiet=True)
    assert s["bound_violations"] == 0 and s["assumption_violations"] == 0
    assert s["variables"]["pc_x"]["bound"] >= 0.5 * 0.05
    tightness = s["variables"][source_table.target_row(raw)]["utilisation"]
    if label in source_table.CONSERVATIVE:
        assert tightness < 0.8, "the bound got tighter: drop the case from CONSERVATIVE"
    else:
        assert tightness >= 0.9
