"""Each package's public names (``__all__``) are what they say, whatever was imported before:
a submodule imported under the same name as a public function would shadow it."""

import importlib
import inspect
import pkgutil

import pytest

PACKAGES = ("controller", "controller.walking", "robots", "wbc", "scenarios", "scenarios.runlog",
            "scenarios.sim", "scenarios.figures", "scenarios.catalog", "scenarios.campaign")


def import_every_submodule(package: str) -> None:
    pkg = importlib.import_module(package)
    for info in pkgutil.walk_packages(pkg.__path__, prefix=f"{package}."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves_and_none_is_shadowed_by_a_submodule(package):
    for top in ("controller", "robots", "wbc", "scenarios"):
        import_every_submodule(top)
    pkg = importlib.import_module(package)
    assert pkg.__doc__ and pkg.__all__
    documented_modules = {"measure"}  # wbc.measure is public as a module
    for name in pkg.__all__:
        value = getattr(pkg, name)
        assert name in documented_modules or not inspect.ismodule(value), f"{package}.{name}"


def test_building_the_cli_loads_no_simulation_or_drawing_stack():
    import subprocess
    import sys

    code = ("import sys, scenarios.cli as c; c.build_parser(); import robots, scenarios; "
            "print(' '.join(m for m in ('mujoco', 'pinocchio', 'numba', 'rerun', 'matplotlib') "
            "if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.split()
    assert loaded == []
