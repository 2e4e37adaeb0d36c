"""``make bench``: every benchmark of the project, then the closed-loop real-time factor.

Benchmarks report times; they assert nothing (timed unit tests would be flaky on shared CI).
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import sys
import tempfile
from pathlib import Path

BENCHES = ("bench.bench_bounds", "bench.bench_robots", "bench.bench_wbc", "bench.bench_mpc")


def closed_loop(repeats: int = 3) -> None:
    """The walk scenario with recording on, `repeats` times: RTF each time (it varies with the
    machine's load, printed beside it) and where the time goes in the median run."""
    from scenarios import catalog
    from scenarios.runner import run

    timings = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            load = os.getloadavg()[0]
            summary = run(catalog.load("walk"), Path(tmp) / f"walk-{i}", quiet=True)
            timings.append(summary["timing"])
            print(f"run {i}: real-time factor {summary['timing']['real_time_factor']:.2f} "
                  f"(load average before: {load:.2f})", flush=True)
    timings.sort(key=lambda t: t["real_time_factor"])
    print("closed loop (walk, 10 s, recording on), median run:")
    print(json.dumps(timings[len(timings) // 2], indent=2))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.run",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3,
                        help="closed-loop walks to time (default 3)")
    args = parser.parse_args(argv)
    for name in BENCHES:
        print(f"== {name}", flush=True)
        sys.argv = [name]  # each benchmark parses its own (empty) command line
        runpy.run_module(name, run_name="__main__")
    print("== closed loop", flush=True)
    closed_loop(args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
