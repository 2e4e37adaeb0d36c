"""The WBC's realisation error around contact events, from logged MuJoCo runs.

Per run directory: the instantaneous realised-vs-commanded cCoP error of every 1 ms step
(|pc_realised - (pc_cmd - n)|, the /wbc topic, max over the axes) split into the steps near a
touch-down (the stance the WBC is given goes from one sole to both), near a lift-off (both to
one) and the rest, the zero-order-hold error per feedback tick (``scenarios.runlog.ticks.
zoh_error``, the certificate's WBC budget) likewise, and, where the run logged a /contact topic,
the touch-down time errors (detected minus scheduled) and the largest normal force ever found on
a sole the WBC modelled as swing. The summary's violations and fall are shown beside.

    python -m tools.contact_events RUN_DIR [RUN_DIR ...] [--window 0.03] [--json]
    python -m tools.contact_events --make OUT_DIR [--duration 5]   # run the standard set first

``--make`` runs the standard variants of the ``walk`` scenario (seeds, tau 2-50 ms, a 10 N
square trunk force, emergency stops) into OUT_DIR and prints their table, so that a before/after
comparison is one command on each branch.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from controller.errors import BoundwalkError
from scenarios.runlog.mcap import read_mcap
from scenarios.runlog.ticks import read_feedback, zoh_error

BOTH = ("left", "right")
TRUNK_FORCE_N = 10.0


def events(t: np.ndarray, stance: list) -> tuple[np.ndarray, np.ndarray]:
    """(touch-down times, lift-off times) [s]: the steps whose stance goes one -> both soles
    and both -> one."""
    n_soles = np.array([len(s) for s in stance])
    change = np.flatnonzero(np.diff(n_soles) != 0) + 1
    down = t[change[n_soles[change] == 2]]
    up = t[change[n_soles[change] == 1]]
    return down, up


def near(t: np.ndarray, at: np.ndarray, window: float) -> np.ndarray:
    """Mask (len(t),): within `window` s of any instant of `at`."""
    if at.size == 0:
        return np.zeros(t.shape, bool)
    return np.min(np.abs(t[:, None] - at[None, :]), axis=1) <= window


def worst_tick_offset(tick_t: np.ndarray, zoh: np.ndarray, down: np.ndarray) -> float | None:
    """Start of the tick [s] with the largest zoh error (zoh (N,), tick_t (N,) its starts),
    minus the nearest touch-down's time (down): negative when the worst period starts before
    the touch-down (the touch-down inside it); None without ticks or touch-downs."""
    if zoh.size == 0 or down.size == 0:
        return None
    t0 = float(tick_t[int(np.argmax(zoh))])
    return t0 - float(down[int(np.argmin(np.abs(down - t0)))])


def _max(a: np.ndarray) -> float:
    return float(a.max()) if a.size else 0.0


def analyse(run_dir: Path, window: float = 0.03) -> dict:
    """The contact-event figures of one run [m, s, N] (see the module docstring)."""
    run_dir = Path(run_dir)
    msgs, _ = read_mcap(run_dir / "data.mcap", ["/wbc", "/contact"])
    rows = msgs.get("/wbc", [])
    t = np.concatenate([m["t"] for m in rows])
    stance = [s for m in rows for s in m["stance"]]
    cmd = np.concatenate([m["pc_cmd"] for m in rows])
    n = np.concatenate([m["n"] for m in rows])
    pc = np.concatenate([m["pc_realised"] for m in rows])
    inst = np.abs(pc - (cmd - n)).max(axis=1)
    down, up = events(t, stance)
    at_down, at_up = near(t, down, window), near(t, up, window)
    ticks, _ = read_feedback(run_dir)
    zoh = zoh_error(ticks).max(axis=1) if ticks else np.zeros(0)
    tt = np.array([tk.t for tk in ticks])
    # a tick [t, t + tau) is near an event when its period comes within the window of it
    tau = float(tt[1] - tt[0]) if tt.size > 1 else 0.0
    mid = tt + 0.5 * tau
    z_down, z_up = near(mid, down, window + 0.5 * tau), near(mid, up, window + 0.5 * tau)
    summary = json.loads((run_dir / "summary.json").read_text())
    out = {
        "run": run_dir.name,
        "fell": bool(summary.get("fell")),
        "violations": int(summary.get("bound_violations", 0)),
        "assumption_violations": int(summary.get("assumption_violations", 0)),
        "touch_downs": int(down.size), "lift_offs": int(up.size),
        "inst_max": _max(inst), "inst_p99": float(np.percentile(inst, 99)),
        "inst_touch_down": _max(inst[at_down]), "inst_lift_off": _max(inst[at_up]),
        "inst_other": _max(inst[~(at_down | at_up)]),
        "zoh_max": _max(zoh), "zoh_p99": float(np.percentile(zoh, 99)) if zoh.size else 0.0,
        "zoh_touch_down": _max(zoh[z_down]), "zoh_lift_off": _max(zoh[z_up]),
        "zoh_other": _max(zoh[~(z_down | z_up)]),
        "zoh_max_from_td": worst_tick_offset(tt, zoh, down),
    }
    contact = msgs.get("/contact", [])
    if contact:
        dt = [e["time_error"] for m in contact for e in m.get("touch_downs", [])]
        f_swing = [m.get("swing_force_max", 0.0) for m in contact]
        f_lift = [e["fz"] for m in contact for e in m.get("lift_offs", [])]
        out["td_time_error_max"] = float(np.max(np.abs(dt))) if dt else 0.0
        out["td_time_error_mean"] = float(np.mean(dt)) if dt else 0.0
        out["swing_force_max"] = float(max(f_swing))
        out["lift_off_fz_max"] = float(max(f_lift)) if f_lift else 0.0
    return out


# (key, header, scale, decimals): errors shown in mm, times in ms, forces in N
COLUMNS = (("fell", "fell", None, None), ("violations", "viol", None, 0),
           ("assumption_violations", "asmp", None, 0), ("inst_max", "inst", 1e3, 1),
           ("inst_touch_down", "i_td", 1e3, 1), ("inst_lift_off", "i_lo", 1e3, 1),
           ("inst_other", "i_oth", 1e3, 1), ("zoh_max", "zoh", 1e3, 2),
           ("zoh_p99", "z_p99", 1e3, 2), ("zoh_touch_down", "z_td", 1e3, 2),
           ("zoh_lift_off", "z_lo", 1e3, 2), ("zoh_other", "z_oth", 1e3, 2),
           ("zoh_max_from_td", "zt_td", 1e3, 0),
           ("td_time_error_max", "td_ms", 1e3, 1), ("swing_force_max", "Fsw_N", 1.0, 1),
           ("lift_off_fz_max", "Flo_N", 1.0, 1))


def _cell(r: dict, key: str, scale, decimals) -> str:
    if r.get(key) is None:
        return "-"
    if scale is None and decimals is None:
        return str(r[key])
    v = r[key] * (scale or 1.0)
    return f"{v:.{decimals}f}" if decimals else str(round(v))


def table(results: list[dict]) -> str:
    """The results as a fixed-width table: errors in mm, the touch-down time error in ms,
    forces in N, '-' where a run has no such figure."""
    w0 = max([len("run")] + [len(r["run"]) for r in results])
    lines = [" ".join(["run".ljust(w0)] + [h.rjust(7) for _, h, _, _ in COLUMNS])]
    for r in results:
        cells = [_cell(r, k, s, d).rjust(7) for k, _, s, d in COLUMNS]
        lines.append(" ".join([r["run"].ljust(w0), *cells]))
    lines.append("inst/i_*: instantaneous cCoP error mm (max: all steps, near touch-down, near "
                 "lift-off, other); zoh/z_*: per-tick zoh error mm; zt_td: start of the worst "
                 "zoh tick minus the nearest touch-down, ms; td_ms: max |touch-down time "
                 "error|; Fsw_N: max normal force on a sole modelled as swing; Flo_N: max normal "
                 "force of a sole as it lifts")
    return "\n".join(lines)


def standard_set(robot_mass_omega2: float, duration: float) -> dict[str, dict]:
    """The standard variants of the `walk` scenario (overrides), by run name."""
    walk = {"duration": duration, "record": {"rerun": False}}
    trunk = TRUNK_FORCE_N / robot_mass_omega2
    out = {
        "walk-s11": {**walk},
        "walk-s1-a4": {**walk, "seed": 1, "actuation.peak": 0.004},
        "walk-s2": {**walk, "seed": 2},
        "walk-noinj": {**walk, "actuation.profile": "none", "model_error.profile": "none",
                       "estimation.profile": "none"},
        "walk-trunk10-square": {**walk, "model_error.peak": trunk,
                                "model_error.profile": "square"},
    }
    for tau in (0.002, 0.005, 0.02, 0.05):
        out[f"walk-tau{1e3 * tau:g}ms"] = {**walk, "tau": tau}
    return out


def stop_set(duration: float, n: int = 20, t0: float = 0.5, span: float = 1.8) -> dict:
    """`walk` with an emergency stop at n instants spread over the first two steps."""
    out = {}
    for i in range(n):
        t = round(t0 + i * span / n, 3)
        out[f"stop-{t:.3f}"] = {"duration": duration, "record": {"rerun": False},
                                "walk.stop_at": t}
    return out


def make(out_dir: Path, duration: float, stops: int) -> list[Path]:
    """Run the standard set (and `stops` emergency stops) into out_dir; return the run dirs."""
    import robots
    import scenarios

    r = robots.load("talos")
    runs = standard_set(r.mass * r.omega**2, duration)
    if stops:
        runs.update(stop_set(max(duration, 4.0), stops))
    base = scenarios.load("walk")
    dirs = []
    for name, fields in runs.items():
        sc = scenarios.override(base, {"name": name, **fields})
        d = out_dir / name
        # its variants leave the envelope on purpose; a re-run replaces its own output
        try:
            scenarios.run(sc, d, quiet=True, uncertified=True, force=True)
        except BoundwalkError as exc:  # a variant the certificate cannot take: say so, go on
            print(f"{name}: refused: {exc}", file=sys.stderr)
            continue
        dirs.append(d)
    return dirs


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.contact_events", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="*", type=Path, help="run directories (logs/<run>)")
    p.add_argument("--window", type=float, default=0.03,
                   help="s either side of an event counted as 'near' it (default 0.03)")
    p.add_argument("--make", type=Path, metavar="OUT_DIR",
                   help="first run the standard variants of `walk` into OUT_DIR")
    p.add_argument("--duration", type=float, default=5.0, help="s per --make run (default 5)")
    p.add_argument("--stops", type=int, default=0,
                   help="with --make: also N emergency stops over the first two steps")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    a = p.parse_args(argv)
    dirs = list(a.runs)
    if a.make is not None:
        dirs += make(a.make, a.duration, a.stops)
    if not dirs:
        p.error("give run directories or --make OUT_DIR")
    results = [analyse(d, a.window) for d in dirs]
    print(json.dumps(results, indent=1) if a.json else table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
