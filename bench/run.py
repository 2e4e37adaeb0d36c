"""``make bench``: the speed figures of issue 15, each with its ratio to the floor measured in the
same run and the machine's load, written to bench/results/latest.json (the previous file kept as
previous.json, and the change printed); then, unless --figures-only, every other benchmark.

Figures: WBC tick median / p99 standing and in the single-support manoeuvre (bench.bench_wbc),
MPC solve median / p99 (bench.bench_mpc: walking with a stop), and the closed-loop walk's
real-time factor with and without the Rerun recording (data.mcap is always written), the process
pinned to one core (os.sched_setaffinity). Floor: Pinocchio's computeAllTerms, frame placements
and both sole Jacobians at the WBC's own states (bench.bench_wbc.floor_us). A loop's ratio is its
wall time per 1 ms step over the floor. Benchmarks report times; they assert nothing (timed unit
tests would be flaky on shared CI).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import runpy
import sys
import tempfile
import time
from pathlib import Path

BENCHES = ("bench.bench_bounds", "bench.bench_robots")
RESULTS = Path(__file__).parent / "results"


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def closed_loop(rerun: bool, repeats: int) -> dict:
    """The walk scenario (10 s) `repeats` times; the median run's timing and its load."""
    from scenarios import catalog, schema
    from scenarios.runner import run

    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            load = _load()
            sc = schema.override(catalog.load("walk"), {"record.rerun": rerun})
            t0 = time.perf_counter()
            summary = run(sc, Path(tmp) / f"walk-{i}", quiet=True)
            # the loop's RTF leaves out what comes after it (the .rrd, the checks): this not
            end_to_end = sc.duration / (time.perf_counter() - t0)
            runs.append({"load": load, "end_to_end_rtf": end_to_end, **summary["timing"]})
    runs.sort(key=lambda t: t["real_time_factor"])
    return runs[len(runs) // 2]


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def figures(repeats: int) -> dict:
    from bench import bench_mpc, bench_wbc

    out: dict = {"machine": {"cpu": _cpu_name(),
                             "cpus": os.cpu_count(), "pinned_core": None}}
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})  # single-core figures are the headline
    out["machine"]["pinned_core"] = core
    load = _load()
    wbc = bench_wbc.run()
    floor = min(w["floor_us"] for w in wbc.values())
    out["floor_us"] = floor
    for name, w in wbc.items():
        out[f"wbc_{name}"] = {"load": load, **w}
    load = _load()
    mpc = bench_mpc.run()
    out["mpc"] = {"load": load, "median_us": mpc["median_us"], "p99_us": mpc["p99_us"],
                  "cpu_median_us": mpc["cpu_median_us"], "cpu_p99_us": mpc["cpu_p99_us"],
                  "ratio": mpc["median_us"] / floor, "cycles": mpc["cycles"],
                  "proxqp_fallbacks": mpc["proxqp_fallbacks"]}
    for rerun in (True, False):
        t = closed_loop(rerun, repeats)
        step_us = 1e3 / max(t["real_time_factor"], 1e-9)
        out[f"closed_loop_{'recording' if rerun else 'no_recording'}"] = {
            "load": t["load"], "real_time_factor": t["real_time_factor"],
            "end_to_end_rtf": t["end_to_end_rtf"], "step_us": step_us,
            "ratio": step_us / floor, "wbc_tick_median_us": t["tick_us_median"],
            "wbc_solves": t["wbc_solves"], "share": t["share"]}
    out["load_after"] = _load()
    out["time"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    return out


def _lines(res: dict, prev: dict | None) -> list[str]:
    """One printed line per figure: value, ratio to the floor, load, change since `prev`."""
    def change(key: str, field: str) -> str:
        old = (prev or {}).get(key, {}).get(field)
        new = res[key][field]
        return f" (was {old:.4g}, {100 * (new / old - 1):+.0f}%)" if old else ""

    lines = [f"floor (Pinocchio terms + sole Jacobians): {res['floor_us']:.1f} us"]
    for key in ("wbc_standing", "wbc_single_support"):
        w = res[key]
        lines.append(f"{key}: tick median {w['median_us']:.1f} us{change(key, 'median_us')}, p99 "
                     f"{w['p99_us']:.1f} us (CPU median {w['cpu_median_us']:.1f}, p99 "
                     f"{w['cpu_p99_us']:.1f}), ratio {w['ratio']:.2f} (p99: {w['p99_ratio']:.2f} "
                     f"of the floor's p99 {w['floor_p99_us']:.1f} us), fast path "
                     f"{100 * w['fast_path_rate']:.1f}% of ticks (active set "
                     f"{w['counts']['active_set']}, ProxQP {w['counts']['fallback']}), "
                     f"load {w['load']}")
    m = res["mpc"]
    lines.append(f"mpc: solve median {m['median_us']:.0f} us{change('mpc', 'median_us')}, p99 "
                 f"{m['p99_us']:.0f} us (CPU median {m['cpu_median_us']:.0f}, p99 "
                 f"{m['cpu_p99_us']:.0f}), ratio {m['ratio']:.1f}, ProxQP fallbacks "
                 f"{m['proxqp_fallbacks']}, load {m['load']}")
    for key in ("closed_loop_recording", "closed_loop_no_recording"):
        c = res[key]
        s = c["wbc_solves"]
        lines.append(f"{key} (one core): real-time factor {c['real_time_factor']:.2f}"
                     f"{change(key, 'real_time_factor')} (whole run, checks and .rrd "
                     f"included: {c['end_to_end_rtf']:.2f}), {c['step_us']:.0f} us per 1 ms step, "
                     f"ratio {c['ratio']:.1f}, WBC fast path {s['fast_path']} + active set "
                     f"{s['active_set']} of {s['ticks']} ticks; shares: WBC "
                     f"{100 * c['share']['wbc']:.0f}%, MuJoCo {100 * c['share']['mujoco']:.0f}%, "
                     f"MCAP logging {100 * c['share']['logging']:.0f}%; load {c['load']}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.run",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1,
                        help="closed-loop walks timed per recording setting (default 1)")
    parser.add_argument("--figures-only", action="store_true",
                        help="skip the other benchmarks")
    args = parser.parse_args(argv)
    res = figures(args.repeats)
    RESULTS.mkdir(exist_ok=True)
    latest, previous = RESULTS / "latest.json", RESULTS / "previous.json"
    prev = json.loads(latest.read_text()) if latest.exists() else None
    if prev is not None:
        latest.replace(previous)
    latest.write_text(json.dumps(res, indent=1) + "\n")
    print("\n".join(_lines(res, prev)))
    print(f"written to {latest}" + (f" (previous: {previous})" if prev else ""), flush=True)
    if not args.figures_only:
        for name in BENCHES:
            print(f"== {name}", flush=True)
            sys.argv = [name]  # each benchmark parses its own (empty) command line
            runpy.run_module(name, run_name="__main__")
    return 0


if __name__ == "__main__":
    sys.exit(main())
