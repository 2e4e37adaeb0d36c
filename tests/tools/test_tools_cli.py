"""Every tool runs as ``python -m tools.<name>`` with a working --help; the library packages
(controller, wbc, robots, scenarios) import no tool, and wbc/ and robots/ keep to their layout."""

import ast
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


def _imports(package: str) -> dict[str, set[str]]:
    """{file: top-level names of what it imports} of every module of `package`."""
    out = {}
    for path in (ROOT / package).rglob("*.py"):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module)
        out[str(path.relative_to(ROOT))] = names
    return out


@pytest.mark.parametrize("package", ["controller", "wbc", "robots", "scenarios"])
def test_library_imports_no_tool(package):
    bad = {f: n for f, n in _imports(package).items()
           if any(m == "tools" or m.startswith("tools.") for m in n)}
    assert not bad


def test_wbc_and_robots_layout():
    ours = ("controller", "wbc", "robots", "scenarios", "tools", "bench")
    for f, names in _imports("wbc").items():
        assert not {m for m in names if m.split(".")[0] in ("scenarios", "tools")}, f
        assert "__main__" not in (ROOT / f).read_text(), f
    for f, names in _imports("robots").items():
        mine = {m for m in names if m.split(".")[0] in ours and m.split(".")[0] != "robots"}
        assert mine <= {"controller.errors"}, f
