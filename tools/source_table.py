"""Each disturbance source alone, then all together, driven by the worst-case sequence (4.19).

For each case the declared bound is large enough that the certified cCoP bound is at least half
the sole's half-width (25 mm for TALOS), so the check is not trivially loose. The worst-case
sequence targets one row (``worst_case.target``: c, cdot, xi or the cCoP pc); the table prints
that row's certified bound, measured maximum and utilisation (tightness), and the violations.

A delay is not a disturbance by itself (the Smith predictor bridges it exactly): it is paired
with a source. With an estimation error it maps that error through A_delta, one sample per
period, and the bound (3.43)/(3.63) is reached on every row. With an actuation error a^ it adds
the predictor's mismatch -K B_delta a^ of the inputs of the last delta, so consecutive u^ share
a^ samples that (3.63) composes as independent. On the CoM rows (c, xi) both paths of a sample
push the same way (the offset drives the CoM, the predictor under-corrects in the same
direction): a steady a^ reaches the bound. On the cCoP row they cancel: the feedback has not seen
the last delta of actuation errors, so they do not move the current cCoP error at all, while the
bound counts them twice; its excess is 2 |K B_delta| a^ and, with the optimal gains on the exact
linear plant, the worst case reaches 0.80 of the bound at 30 ms (0.96 at 1 ms, 0.76 at 50 ms).
That row is kept, marked conservative (``CONSERVATIVE``).

    python -m tools.source_table [--duration 10] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from scenarios import schema
from scenarios.runner import run

BASE = {"plant": "mujoco", "robot": "talos", "model": "pcc", "tau": 0.01, "seed": 21,
        "worst_case": {"target": "pc", "axis": "x"}}
CASES = {
    "actuation a^ = 12 mm": {"actuation": {"peak": 0.012, "profile": "wcs"}},
    "model error n^ = 12 mm (12 N)": {"model_error": {"peak": 0.012, "profile": "wcs"}},
    "estimation c^ = 4 mm": {"estimation": {"c": 0.004, "profile": "wcs"}},
    "delay 30 ms + a^ = 8 mm": {"actuation": {"peak": 0.008, "profile": "wcs"},
                                "delay": {"seconds": 0.03},
                                "worst_case": {"target": "c", "axis": "x"}},
    "delay 30 ms + c^ = 4 mm": {"estimation": {"c": 0.004, "profile": "wcs"},
                                "delay": {"seconds": 0.03}},
    "delay 30 ms + a^ = 8 mm, conservative on pc": {"actuation": {"peak": 0.008, "profile": "wcs"},
                                                    "delay": {"seconds": 0.03}},
    "all but delay: a^ 4 mm, n^ 4 mm, c^ 1 mm, cdot^ 2 mm/s": {
        "actuation": {"peak": 0.004, "profile": "wcs"},
        "model_error": {"peak": 0.004, "profile": "wcs"},
        "estimation": {"c": 0.001, "cdot": 0.002, "profile": "wcs"}},
    "all: a^ 4 mm, n^ 4 mm, c^ 1 mm, cdot^ 2 mm/s, 20 ms": {
        "actuation": {"peak": 0.004, "profile": "wcs"},
        "model_error": {"peak": 0.004, "profile": "wcs"},
        "estimation": {"c": 0.001, "cdot": 0.002, "profile": "wcs"},
        "delay": {"seconds": 0.02}},
}
# cases whose targeted row is known not to reach 80 % of its bound even on the exact linear plant
CONSERVATIVE = ("delay 30 ms + a^ = 8 mm, conservative on pc",)


def scenario(label: str, duration: float = 10.0, **fields) -> dict:
    """The raw scenario table of case ``label`` (``fields`` override, e.g. ``plant``)."""
    return {**BASE, "name": f"source-{list(CASES).index(label)}", "duration": duration,
            **CASES[label], **fields}


def target_row(raw: dict) -> str:
    """Key of the targeted row in a run's summary ``variables`` (e.g. ``c_x``)."""
    wc = raw["worst_case"]
    return f"{wc['target']}_{'x' if wc['axis'] == 'both' else wc['axis']}"


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.source_table",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated time of each case [s] (default 10)")
    parser.add_argument("--out", type=Path, help="directory of the case logs (default: a new "
                        "temporary one, printed at the end)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="source-table-"))
    print("| case | target | pc bound [mm] | target bound [mm, mm/s] | target max [mm, mm/s] |"
          " tightness | bound viol. | assumption viol. | fell |")
    print("|---|---|---|---|---|---|---|---|---|")
    for i, label in enumerate(CASES):
        raw = scenario(label, args.duration)
        s = run(schema.resolve(raw), out / f"case-{i}", quiet=True)
        key = target_row(raw)
        row = s["variables"][key]
        print(f"| {label} | {key} | {1e3 * s['variables']['pc_x']['bound']:.2f} | "
              f"{1e3 * row['bound']:.2f} | {1e3 * row['max_error']:.2f} | "
              f"{row['utilisation']:.3f} | {s['bound_violations']} | "
              f"{s['assumption_violations']} | {s['fell']} |", flush=True)
    print(f"logs: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
