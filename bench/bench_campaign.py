"""Campaign throughput: a small MuJoCo campaign on 1 and N workers, local pool and Ray.

    python -m bench.bench_campaign [--runs 8] [--duration 1.0] [--workers 1,2] [--engines local,ray]

Each configuration runs the same campaign (``stand``, ``--runs`` seeds of ``--duration`` s) into a
fresh directory and prints runs per minute, measured from the engine ready to the last run (a
local Ray's start-up printed apart), and the ratio to the same engine's single worker (ideal: N).
Beside it: the workers' occupancy (the share of their time spent in runs: 1 when the engine
adds no idle time), the mean run's wall and CPU seconds (a run slowed by other jobs on the
machine takes more wall time for the same CPU time) and the load average before. It reports;
it asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

from scenarios.campaign import load_campaign, run_campaign


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=8)
    p.add_argument("--duration", type=float, default=1.0)
    p.add_argument("--workers", default="1,2")
    p.add_argument("--engines", default="local,ray")
    args = p.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]
    sets = [f"seed=1:{args.runs}:1", f"duration={args.duration}"]
    print(f"stand, {args.runs} runs of {args.duration:g} s; cores: {os.cpu_count()}")
    print(f"{'engine':<7}{'workers':>8}{'runs/min':>10}{'x 1 worker':>12}{'occupancy':>11}"
          f"{'run s':>7}{'cpu s':>7}{'start s':>9}{'load':>7}")
    with tempfile.TemporaryDirectory() as tmp:
        for engine in args.engines.split(","):
            single = None
            for n in counts:
                load = os.getloadavg()[0]
                result = run_campaign(load_campaign("stand", sets), Path(tmp) / f"{engine}-{n}",
                                      engine=engine, workers=n, quiet=True, figures=False)
                s = result.summary
                if s["status"]["ok"] != args.runs:
                    print(f"{engine}: not every run finished: {s['status']}", file=sys.stderr)
                    return 1
                rate = s["runs_per_minute"]
                single = single or (rate if n == 1 else None)
                ratio = f"{rate / single:.2f}" if single else "-"
                run_s = statistics.mean(r["wall_s"] for r in result.rows)
                cpu_s = statistics.mean(r["cpu_s"] for r in result.rows)
                print(f"{engine:<7}{n:>8}{rate:>10.1f}{ratio:>12}{s['worker_occupancy']:>11.2f}"
                      f"{run_s:>7.2f}{cpu_s:>7.2f}{s['engine_start_s']:>9.1f}{load:>7.2f}",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
