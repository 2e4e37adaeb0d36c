"""The layers import one way (DESIGN.md, "Layout"), with no loop, and no module is too long.

The import graph is read from the source with ``ast``, function-local imports included: an import
inside a function is a dependency all the same, only a later one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ("controller", "wbc", "robots", "scenarios")
OURS = (*LIBRARY, "tools", "bench")
# package -> what it may never import (besides tools, which no library code imports)
FORBIDDEN = {
    "controller": ("mujoco", "pinocchio", "wbc", "robots", "scenarios", "tools"),
    "robots": ("wbc", "scenarios", "tools"),
    "wbc": ("scenarios", "tools"),
    "scenarios": ("tools",),
}
MAX_LINES = 500


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _target(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def imports_of(path: Path, root: Path, modules: set[str]) -> set[str]:
    """Every module ``path`` imports (top-level or local); ``from p import m`` counts as p.m
    when p.m is a module of ``modules``."""
    module = module_name(path, root)
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            target = _target(node, module, path.name == "__init__.py")
            subs = {f"{target}.{a.name}" for a in node.names} & modules
            found |= subs or {target}
    return found


def import_graph(root: Path, packages=OURS) -> dict[str, set[str]]:
    """Module -> the modules of ours it imports, for every .py file of ``packages``."""
    files = [p for pkg in packages for p in (root / pkg).rglob("*.py")]
    modules = {module_name(p, root) for p in files}
    return {module_name(p, root): imports_of(p, root, modules) for p in files}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import loop as [m0, m1, ..., m0], or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for start in sorted(graph):
        if state.get(start):
            continue
        path, stack = [start], [iter(sorted(graph[start] & graph.keys()))]
        state[start] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph[nxt] & graph.keys())))
    return None


def forbidden_imports(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for module, deps in graph.items():
        rules = FORBIDDEN.get(module.split(".")[0], ())
        bad += [f"{module} -> {d}" for d in sorted(deps) if d.split(".")[0] in rules]
    return bad


def test_the_library_has_no_import_loop():
    assert find_cycle(import_graph(ROOT)) is None


def test_the_layers_import_one_way_and_nothing_imports_tools():
    assert forbidden_imports(import_graph(ROOT)) == []


def test_the_checks_find_a_loop_and_a_forbidden_import(tmp_path):
    for name, text in {"controller/__init__.py": "", "controller/a.py": "from controller import b",
                       "controller/b.py": "def f():\n    import controller.a\n",
                       "controller/c.py": "import scenarios.runner\n"}.items():
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text(text)
    graph = import_graph(tmp_path, packages=("controller",))
    assert find_cycle(graph) in (["controller.a", "controller.b", "controller.a"],
                                 ["controller.b", "controller.a", "controller.b"])
    assert forbidden_imports(graph) == ["controller.c -> scenarios.runner"]


@pytest.mark.parametrize("package", [*OURS, "tests"])
def test_no_module_is_longer_than_the_limit(package):
    long = {str(p.relative_to(ROOT)): n for p in (ROOT / package).rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}
