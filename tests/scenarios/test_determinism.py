"""The same scenario and seed give bit-identical /feedback data in two separate processes (issue
16): every message's bytes, on a walk with every disturbance source and the walking MPC active.

What made it fail before: ProxQP's AVX2/AVX512 builds (controller.qp_backend says why the generic
build is loaded instead). Run through the CLI, as a user would, in fresh interpreters.
"""

import subprocess
import sys

import pytest
from mcap.reader import make_reader

from scenarios import catalog, schema

pytestmark = pytest.mark.slow  # two MuJoCo closed loops


def _feedback_bytes(mcap_path) -> list[bytes]:
    with open(mcap_path, "rb") as f:
        return [m.data for _, ch, m in make_reader(f).iter_messages() if ch.topic == "/feedback"]


def test_two_processes_give_bit_identical_feedback(tmp_path):
    sc = schema.override(catalog.load("walk-all-disturbances"),
                         {"duration": 2.0, "record.rerun": False})
    path = tmp_path / "walk.toml"
    path.write_text(schema.dumps(sc))
    runs = []
    for name in ("a", "b"):
        out = tmp_path / name
        done = subprocess.run([sys.executable, "-m", "scenarios.cli", "run", str(path), "--out",
                               str(out), "--quiet"], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        runs.append(_feedback_bytes(out / "data.mcap"))
    assert len(runs[0]) == round(sc.duration / sc.tau)
    for i, (a, b) in enumerate(zip(*runs, strict=True)):
        assert a == b, f"/feedback message {i} differs"


def test_proxqp_is_the_generic_build():
    """Without it the test above fails (by 1e-11 to 5e-8 m within the first ticks)."""
    from controller import qp_backend

    assert qp_backend.GENERIC
