"""Every tool runs as ``python -m tools.<name>`` with a --help that says something (that no
library module imports tools is tests/layout's)."""

import contextlib
import importlib
import io
import pkgutil
import sys
from pathlib import Path

import pytest

import tools

ROOT = Path(__file__).resolve().parents[2]
TOOLS = sorted(m.name for m in pkgutil.iter_modules(tools.__path__))


@pytest.mark.parametrize("name", TOOLS)
def test_tool_help(name, monkeypatch):
    module = importlib.import_module(f"tools.{name}")
    monkeypatch.setattr(sys, "argv", [f"{name}.py", "--help"])
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exc:
        module.main()
    assert exc.value.code == 0
    assert out.getvalue().startswith("usage:") and len(out.getvalue().splitlines()) > 3
    assert 'if __name__ == "__main__":' in Path(module.__file__).read_text()
