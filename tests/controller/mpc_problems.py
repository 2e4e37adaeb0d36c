"""Walking-MPC QPs recorded from MuJoCo walks (TALOS): every axis problem (H, g, C, lo, hi) of
each re-plan, for the tests of the exact solve (test_mpc_exact.py).

    python tests/controller/mpc_problems.py   # rewrite data/mpc_problems.npz

Runs: ``walk`` (10 steps at 0.2 m/s: its end is a stop at the last lift-off, then the final
double support) and ``emergency-stop`` (a stop at 3.3 s), both whole (10 s), no Rerun recording.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data" / "mpc_problems.npz"
RUNS = ("walk", "emergency-stop")
FIELDS = ("H", "g", "C", "lo", "hi")


def record() -> dict[str, np.ndarray]:
    import scenarios
    from controller.walking.mpc import RobustWalkingMPC

    got: list[tuple] = []
    tags: list[str] = []
    original = RobustWalkingMPC._assemble
    current = {"run": ""}

    def capture(self, ax, x_meas, sa, b, frozen):
        problem = original(self, ax, x_meas, sa, b, frozen)
        got.append(tuple(np.array(a, copy=True) for a in problem))
        tags.append(f"{current['run']} ax={ax} b={b} stopped={self.stopped}")
        return problem

    RobustWalkingMPC._assemble = capture
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for name in RUNS:
                current["run"] = name
                sc = scenarios.override(scenarios.load(name), {"record.rerun": False})
                scenarios.run(sc, Path(tmp) / name, quiet=True)
    finally:
        RobustWalkingMPC._assemble = original
    out = {f: np.stack([p[k] for p in got]) for k, f in enumerate(FIELDS)}
    out["tag"] = np.array(tags)
    return out


def load() -> list[tuple[tuple[np.ndarray, ...], str]]:
    """[((H, g, C, lo, hi), tag)] of every recorded axis problem."""
    with np.load(DATA) as d:
        arrays = [d[f] for f in FIELDS]
        tags = list(d["tag"])
    return [(tuple(a[i] for a in arrays), tags[i]) for i in range(len(tags))]


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **record())
    print(f"{DATA}: {DATA.stat().st_size} bytes")
