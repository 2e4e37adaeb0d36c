"""The golden runs are unchanged (tests/golden/golden.py says what is compared and how)."""

import sys
import tempfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import golden


@pytest.mark.slow
@pytest.mark.parametrize("name", list(golden.RUNS))
def test_golden_run_unchanged(name):
    with tempfile.TemporaryDirectory() as tmp:
        got = golden.record_run(name, Path(tmp))
    assert got["summary"]["passed"], got["summary"]
    found = golden.first_difference(golden.load(name), got, name, golden.TOLERANCE.get(name, 0.0))
    assert found is None, found


def test_golden_figure_data_unchanged():
    with tempfile.TemporaryDirectory() as tmp:
        got = golden.record_figures(Path(tmp))
    assert len(got) == 13
    assert golden.first_difference(golden.load("figures"), got, "figures") is None


def test_first_difference_finds_a_changed_number():
    a = {"x": [1.0, 2.0], "check": {"stdout": "c_x 1.5 2.0"}}
    b = {"x": [1.0, 2.0 + 1e-12], "check": {"stdout": "c_x 1.5 2.1"}}
    assert golden.first_difference(a, b) == ".x[1]: 2.0 != 2.000000000001"
    assert golden.first_difference(a, b, tol=1e-9).startswith(".check.stdout")
    assert golden.first_difference(a, a) is None
