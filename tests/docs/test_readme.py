"""The README's Python example runs as written and prints a passing verdict."""

import contextlib
import io
import re
from pathlib import Path

import pytest

README = Path(__file__).parents[2] / "README.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.slow
def test_the_readme_example_runs_and_passes(tmp_path, monkeypatch):
    blocks = python_blocks(README.read_text())
    assert blocks, "the README has no Python example"
    monkeypatch.chdir(tmp_path)  # the example writes logs/my-walk relative to where it runs
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(blocks[0], str(README), "exec"), {})
    passed, checked, utilisation = printed.getvalue().split()
    assert (passed, checked) == ("True", "True")
    assert 0.0 < float(utilisation) <= 1.0
    assert (tmp_path / "logs" / "my-walk" / "data.mcap").exists()


def test_the_readme_campaign_expands_to_checked_runs(tmp_path):
    from scenarios.campaign import expand, load_campaign

    block = re.findall(r"```toml\n(.*?)```", README.read_text(), flags=re.S)[0]
    (tmp_path / "c.toml").write_text(block)
    runs = expand(load_campaign(tmp_path / "c.toml"))
    assert len(runs) == 3 * 3 * 2 * 2 == len({r.run_id for r in runs})
    assert {r.scenario.tau for r in runs} <= {0.01, 0.02, 0.03, 0.04, 0.05}
    assert all(r.scenario.duration == 2.0 and r.scenario.name == "stand" for r in runs)
