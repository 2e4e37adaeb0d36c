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
