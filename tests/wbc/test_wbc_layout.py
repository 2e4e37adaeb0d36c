"""The package rules of wbc/ and robots/ that tests/layout does not check: wbc holds no tool (no
``__main__``); robots imports nothing of ours but its own modules and controller.errors."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OURS = ("controller", "wbc", "robots", "scenarios", "tools", "bench")


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
    return names


def test_wbc_holds_no_tool():
    assert [p.name for p in (ROOT / "wbc").rglob("*.py") if "__main__" in p.read_text()] == []


def test_robots_imports_only_itself_and_controller_errors():
    for path in (ROOT / "robots").rglob("*.py"):
        ours = {m for m in _imports(path) if m.split(".")[0] in OURS}
        assert {m for m in ours if m.split(".")[0] != "robots"} <= {"controller.errors"}, path
