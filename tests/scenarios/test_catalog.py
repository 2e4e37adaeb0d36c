"""Every scenario file keeps working: today's catalogue, copied as it was before the typed schema
(tests/golden/catalog), loads and runs; every catalogue entry loads; each runs as a script."""

import subprocess
import sys
from pathlib import Path

import pytest

from scenarios import catalog, schema
from scenarios.runner import run

LEGACY = sorted((Path(__file__).parents[1] / "golden" / "catalog").glob("*.toml"))


def test_the_legacy_copies_are_the_whole_catalogue_and_load_to_the_same_scenarios():
    names = {schema.load(p).name: p for p in LEGACY}
    assert set(names) == set(catalog.available())
    for name, path in names.items():
        assert schema.load(path) == catalog.load(name)


@pytest.mark.slow
@pytest.mark.parametrize("path", LEGACY, ids=[p.stem for p in LEGACY])
def test_a_legacy_scenario_file_runs(path, tmp_path):
    short = schema.override(schema.load(path), {"duration": 0.4, "record.rerun": False})
    summary = run(short, tmp_path / path.stem, quiet=True)
    assert not summary.get("error") and not summary.get("fell", False)
    runs = [tmp_path / path.stem / f"tau-{round(t * 1000):03d}ms" for t in short.sweep_tau]
    for run_dir in runs or [tmp_path / path.stem]:
        assert (run_dir / "summary.json").exists() and (run_dir / "data.mcap").exists()


def test_python_dash_m_scenarios_lists_and_refuses_an_unknown_name():
    listed = subprocess.run([sys.executable, "-m", "scenarios"], capture_output=True, text=True)
    assert listed.returncode == 0 and "walk" in listed.stdout and "lip-worst-case" in listed.stdout
    bad = subprocess.run([sys.executable, "-m", "scenarios", "walkk"], capture_output=True,
                         text=True)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines()[-1].startswith("boundwalk: scenario: unknown 'walkk'")
