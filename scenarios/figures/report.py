"""The report of one recorded run: ``boundwalk report logs/<run> [--out DIR]``.

From ``scenario.toml`` and ``data.mcap`` alone (written by ``scenarios.runner``), into
``logs/<run>/report/`` by default, each PNG with its numbers beside it (same stem, CSV or JSON):

- ``errors_vs_time``: every tracking error L x~ (and the input error u - u_ref) of each axis over
  time, inside its +- bound band (the certificate's bounds, eqs. 4.9-4.14); the state errors
  include the state after the last tick (``x_next``), as ``boundwalk check`` does, so the CSV's
  last row has no input error;
- ``fig5.10_cumulated_time``: the cumulated time spent at each error size relative to its bound
  (thesis Fig. 5.10): for each variable, the fraction of the run with |error| / bound >= s, for
  s in [0, 1] (1 at s = 0; 0 beyond the largest utilisation; a run within its certificate never
  exceeds s = 1);
- ``top_view``: a top view of the CoM, DCM and cCoP paths (realised, commanded and reference),
  with the footsteps and the nominal and tightened support polygons when the log has them
  (``/footsteps``, ``/supports`` topics of a MuJoCo run).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from controller.certificate import Certificate
from controller.errors import BoundwalkError
from scenarios.runlog.mcap import jsonable, read_mcap

AXES = ("x", "y")
DPI = 110
LEVELS = np.linspace(0.0, 1.0, 101)  # s of Fig. 5.10
UNITS = {"c": "m", "cdot": "m/s", "xi": "m", "pc": "m", "pc_des": "m"}
LABELS = {"c": r"$\tilde c$", "cdot": r"$\dot{\tilde c}$", "xi": r"$\tilde\xi$",
          "pc": r"$\tilde p_c$", "pc_des": r"$\tilde p_{c,des}$"}


class ReportError(BoundwalkError):
    """A run directory that cannot be reported (missing file, no feedback data)."""


def load_run(run_dir: str | Path) -> dict:
    """Scenario, certificate, per-axis arrays and the optional topics of a run directory."""
    run_dir = Path(run_dir)
    for name in ("scenario.toml", "data.mcap"):
        if not (run_dir / name).exists():
            raise ReportError(f"{run_dir}: missing {name}")
    cfg = tomllib.loads((run_dir / "scenario.toml").read_text())
    msgs, note = read_mcap(run_dir / "data.mcap")
    fb = msgs.get("/feedback", [])
    if not fb:
        raise ReportError(f"{run_dir / 'data.mcap'}: no /feedback messages ({note or 'empty'})")
    if not msgs.get("/certificate"):
        raise ReportError(f"{run_dir / 'data.mcap'}: no /certificate message")
    model, omega = cfg["model"], float(cfg["omega"])
    rows = Certificate.rows_for(model, omega)
    input_key = "pc_des" if model == "pdxp" else "pc"
    axes = [a for a in AXES if a in fb[0]]
    t = np.array([m["t"] for m in fb], dtype=float)
    t_state = np.append(t, t[-1] + float(cfg["tau"]))  # states: every tick and the last next
    per_axis = {}
    for a in axes:
        x = np.array([m[a]["x"] for m in fb], dtype=float)
        x_ref = np.array([m[a]["x_ref"] for m in fb], dtype=float)
        u = np.array([m[a]["u"] for m in fb], dtype=float)
        u_ref = np.array([m[a]["u_ref"] for m in fb], dtype=float)
        u_cmd = np.array([m[a].get("u_cmd", np.nan) for m in fb], dtype=float)
        # the state after the last tick is checked too (controller.certificate.check_axis)
        x_all = np.vstack((x, [fb[-1][a]["x_next"]]))
        x_ref_all = np.vstack((x_ref, [fb[-1][a]["x_ref_next"]]))
        errors = {k: (x_all - x_ref_all) @ np.array(r) for k, r in rows.items()}
        errors[input_key] = u - u_ref
        per_axis[a] = {"x": x, "x_ref": x_ref, "u": u, "u_ref": u_ref, "u_cmd": u_cmd,
                       "errors": errors}
        if "pc_realised" in fb[0][a]:
            per_axis[a]["pc_realised"] = np.array([m[a]["pc_realised"] for m in fb], dtype=float)
    return {"run_dir": run_dir, "cfg": cfg, "model": model, "omega": omega, "note": note,
            "certificate": msgs["/certificate"][0], "t": t, "t_state": t_state, "axes": axes,
            "per_axis": per_axis, "keys": [*rows, input_key], "input_key": input_key,
            "supports": msgs.get("/supports", []), "footsteps": msgs.get("/footsteps", [])}


def _title(run: dict) -> str:
    cfg = run["cfg"]
    return (f"{cfg.get('name', run['run_dir'].name)}: model {run['model']}, "
            f"tau = {1e3 * float(cfg['tau']):g} ms, k = {run['certificate']['k']:.4g}, "
            f"lam = {run['certificate']['lam']:.4g}, u_peak = "
            f"{1e3 * run['certificate']['u_peak']:.4g} mm")


def errors_vs_time(run: dict, out: Path) -> list[Path]:
    """Each tracking error over time with its +- bound band; CSV of the series."""
    keys, axes = run["keys"], run["axes"]
    bounds = run["certificate"]["bounds"]
    fig, grid = plt.subplots(len(keys), len(axes), figsize=(6.5 * len(axes), 2.3 * len(keys)),
                             sharex=True, squeeze=False, layout="constrained")
    for i, key in enumerate(keys):
        b = float(bounds[key])
        for j, a in enumerate(axes):
            ax = grid[i][j]
            e = run["per_axis"][a]["errors"][key]
            t = run["t"] if key == run["input_key"] else run["t_state"]
            ax.fill_between(t, -b, b, color="tab:red", alpha=0.12, lw=0, label="$\\pm$ bound")
            ax.axhline(b, color="tab:red", lw=0.8)
            ax.axhline(-b, color="tab:red", lw=0.8)
            ax.plot(t, e, color="tab:blue", lw=0.9, label="error")
            util = float(np.max(np.abs(e)) / b) if b > 0 else float("nan")
            ax.set_title(f"{LABELS.get(key, key)} ({a}): max |error| / bound = {util:.3f}",
                         fontsize=9)
            ax.set_ylabel(f"[{UNITS.get(key, '')}]")
            ax.set_ylim(-1.15 * b, 1.15 * b) if b > 0 else None
            ax.grid(alpha=0.3)
            if i == len(keys) - 1:
                ax.set_xlabel("time [s]")
    grid[0][0].legend(fontsize=8, loc="upper right")
    fig.suptitle("Tracking errors and their bounds\n" + _title(run), fontsize=10)
    png, csv_path = out / "errors_vs_time.png", out / "errors_vs_time.csv"
    fig.savefig(png, dpi=DPI)
    plt.close(fig)
    cols = [f"{k}_{a}" for a in axes for k in keys]
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *cols, *(f"bound_{k}" for k in keys)])
        series = [run["per_axis"][a]["errors"][k] for a in axes for k in keys]
        for i, ti in enumerate(run["t_state"]):  # the input error has no value at the end
            w.writerow([repr(float(ti)), *(repr(float(s[i])) if i < len(s) else "" for s in series),
                        *(repr(float(bounds[k])) for k in keys)])
    return [png, csv_path]


def cumulated_time(run: dict, levels: np.ndarray = LEVELS) -> dict:
    """Fraction of the feedback ticks with |error| / bound >= s, per variable ``key_axis``."""
    bounds = run["certificate"]["bounds"]
    out = {}
    for a in run["axes"]:
        for key in run["keys"]:
            b = float(bounds[key])
            rel = np.abs(run["per_axis"][a]["errors"][key]) / b if b > 0 else np.zeros(0)
            frac = (rel[None, :] >= levels[:, None]).mean(axis=1) if rel.size else \
                np.zeros_like(levels)
            out[f"{key}_{a}"] = {"fraction": frac, "max_utilisation": float(rel.max(initial=0.0)),
                                 "bound": b, "above_bound": int(np.sum(rel > 1.0))}
    return out


def fig_5_10(run: dict, out: Path) -> list[Path]:
    """Cumulated time of each tracking error size relative to its bound (thesis Fig. 5.10)."""
    data = cumulated_time(run)
    fig, axes = plt.subplots(1, len(run["axes"]), figsize=(6.2 * len(run["axes"]), 4.6),
                             squeeze=False, layout="constrained")
    colours = plt.get_cmap("tab10")
    duration = float(run["t"][-1] - run["t"][0]) if len(run["t"]) > 1 else 0.0
    for j, a in enumerate(run["axes"]):
        ax = axes[0][j]
        for i, key in enumerate(run["keys"]):
            d = data[f"{key}_{a}"]
            ax.plot(LEVELS, 100.0 * d["fraction"], color=colours(i), lw=1.6,
                    label=f"{LABELS.get(key, key)} (max {d['max_utilisation']:.3f})")
        ax.set_xlabel("error size relative to its bound, $s$ = |error| / bound")
        ax.set_ylabel("time with |error| / bound $\\geq s$ [% of the run]")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"axis {a}", fontsize=10)
    fig.suptitle(f"Figure 5.10: cumulated time of each tracking error size "
                 f"({duration:.3g} s, {len(run['t'])} feedback ticks)\n" + _title(run),
                 fontsize=10)
    png, js = out / "fig5.10_cumulated_time.png", out / "fig5.10_cumulated_time.json"
    fig.savefig(png, dpi=DPI)
    plt.close(fig)
    js.write_text(json.dumps(jsonable({"figure": "5.10", "s": LEVELS, "variables": data,
                                        "ticks": len(run["t"]), "duration_s": duration},
                                       finite=True), indent=1, allow_nan=False))
    return [png, js]


def paths(run: dict) -> dict:
    """Top-view paths (N, 2) [m]: CoM (pcc), DCM, cCoP realised / commanded, and references."""
    pa, model, omega = run["per_axis"], run["model"], run["omega"]
    if not all(a in pa for a in AXES):
        return {}

    def stack(fn):
        return np.column_stack([fn(pa[a]) for a in AXES])

    out = {}
    if model == "pcc":
        out["CoM"] = stack(lambda d: d["x"][:, 0])
        out["CoM reference"] = stack(lambda d: d["x_ref"][:, 0])
        out["DCM"] = stack(lambda d: d["x"][:, 0] + d["x"][:, 1] / omega)
        out["DCM reference"] = stack(lambda d: d["x_ref"][:, 0] + d["x_ref"][:, 1] / omega)
    else:
        out["DCM"] = stack(lambda d: d["x"][:, 0])
        out["DCM reference"] = stack(lambda d: d["x_ref"][:, 0])
    if model == "pdxp":
        out["cCoP realised"] = stack(lambda d: d["x"][:, 1])
        out["cCoP reference"] = stack(lambda d: d["x_ref"][:, 1])
        out["cCoP desired (input)"] = stack(lambda d: d["u"])
    else:
        realised = "pc_realised" in pa["x"] and "pc_realised" in pa["y"]
        out["cCoP realised"] = stack(lambda d: d["pc_realised"] if realised else d["u"])
        out["cCoP reference"] = stack(lambda d: d["u_ref"])
    if np.all(np.isfinite(pa["x"]["u_cmd"])):
        out["cCoP commanded"] = stack(lambda d: d["u_cmd"])
    return out


PATH_STYLE = {
    "CoM": ("tab:blue", "-", 1.4), "CoM reference": ("tab:blue", ":", 1.0),
    "DCM": ("tab:purple", "-", 1.4), "DCM reference": ("tab:purple", ":", 1.0),
    "cCoP realised": ("tab:green", "-", 1.0), "cCoP reference": ("tab:green", ":", 1.0),
    "cCoP commanded": ("tab:orange", "-", 0.6), "cCoP desired (input)": ("tab:orange", "-", 0.6),
}


def _unique_polygons(messages: list[dict], key: str) -> list[np.ndarray]:
    seen, out = set(), []
    for m in messages:
        for poly in m.get(key, []):
            p = np.asarray(poly, dtype=float)
            if p.ndim != 2 or len(p) < 2:
                continue
            tag = tuple(np.round(p, 4).ravel().tolist())
            if tag not in seen:
                seen.add(tag)
                out.append(p)
    return out


def _unique_points(messages: list[dict]) -> np.ndarray:
    pts = [p for m in messages for p in m.get("positions", [])]
    if not pts:
        return np.zeros((0, 2))
    return np.unique(np.round(np.asarray(pts, dtype=float)[:, :2], 5), axis=0)


def _zoom_com(ax, pths: dict) -> None:
    """Inset on the CoM and DCM paths when they are much smaller than the whole view."""
    small = [p for n, p in pths.items() if n.startswith(("CoM", "DCM"))]
    if not small or not pths:
        return
    every = np.vstack(list(pths.values()))
    sm = np.vstack(small)
    span_all, span_small = np.ptp(every, axis=0).max(), np.ptp(sm, axis=0).max()
    if not span_all > 0 or span_small > 0.2 * span_all:
        return
    mid, half = 0.5 * (sm.min(axis=0) + sm.max(axis=0)), 0.6 * max(span_small, 1e-9)
    axi = ax.inset_axes([0.03, 0.03, 0.36, 0.36])
    for name in pths:
        if name.startswith(("CoM", "DCM")):
            col, ls, lw = PATH_STYLE.get(name, ("k", "-", 1.0))
            axi.plot(pths[name][:, 0], pths[name][:, 1], color=col, ls=ls, lw=lw)
    axi.set_xlim(mid[0] - half, mid[0] + half)
    axi.set_ylim(mid[1] - half, mid[1] + half)
    axi.set_aspect("equal")
    axi.tick_params(labelsize=6)
    axi.set_title("CoM and DCM (zoom)", fontsize=7)
    axi.ticklabel_format(style="sci", scilimits=(-2, 2))


def top_view(run: dict, out: Path) -> list[Path]:
    """Footsteps, support polygons (nominal, tightened), CoM, DCM and cCoP paths from above."""
    fig, ax = plt.subplots(figsize=(8, 7), layout="constrained")
    nominal = _unique_polygons(run["supports"], "nominal")
    tightened = _unique_polygons(run["supports"], "tightened")
    for polys, style, label in ((nominal, {"color": "0.4", "ls": "-", "lw": 1.0},
                                 "support polygon (nominal)"),
                                (tightened, {"color": "tab:red", "ls": "--", "lw": 1.0},
                                 "support polygon (tightened by the cCoP bound)")):
        for i, p in enumerate(polys):
            closed = np.vstack((p, p[:1]))
            ax.plot(closed[:, 0], closed[:, 1], **style, label=label if i == 0 else None)
    steps = _unique_points(run["footsteps"])
    if len(steps):
        ax.plot(steps[:, 0], steps[:, 1], "ks", ms=7, mfc="none", label="footsteps")
        for i, s in enumerate(steps):
            ax.annotate(str(i), s, textcoords="offset points", xytext=(5, 5), fontsize=7)
    pths = paths(run)
    for name, p in pths.items():
        col, ls, lw = PATH_STYLE.get(name, ("k", "-", 1.0))
        z = 3 if name.startswith(("CoM", "DCM")) else 2
        ax.plot(p[:, 0], p[:, 1], color=col, ls=ls, lw=lw, label=name, zorder=z)
        if ls == "-":
            ax.plot(*p[0], "o", color=col, ms=4, zorder=z)
    _zoom_com(ax, pths)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    present = []
    if not run["footsteps"]:
        present.append("no footsteps in the log")
    if not run["supports"]:
        present.append("no supports in the log")
    extra = f" ({'; '.join(present)})" if present else ""
    ax.set_title("Top view: CoM, DCM and cCoP paths" + extra + "\n" + _title(run), fontsize=9)
    png, js = out / "top_view.png", out / "top_view.json"
    fig.savefig(png, dpi=DPI)
    plt.close(fig)
    data = {"t": run["t"], "paths": pths, "supports": {"nominal": nominal,
                                                      "tightened": tightened},
            "footsteps": steps}
    js.write_text(json.dumps(jsonable(data, finite=True), allow_nan=False))
    return [png, js]


def make_report(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Write the report of ``run_dir`` into ``out_dir`` (default ``run_dir/report``); return
    the files written."""
    run = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "report"
    out.mkdir(parents=True, exist_ok=True)
    files = errors_vs_time(run, out) + fig_5_10(run, out) + top_view(run, out)
    summary = {
        "run_dir": str(run["run_dir"]), "note": run["note"], "model": run["model"],
        "bounds": run["certificate"]["bounds"], "u_peak": run["certificate"]["u_peak"],
        "max_utilisation": {k: v["max_utilisation"] for k, v in cumulated_time(run).items()},
        "files": [p.name for p in files],
    }
    path = out / "report.json"
    path.write_text(json.dumps(jsonable(summary, finite=True), indent=1, allow_nan=False))
    return [*files, path]


def _cmd_report(args: argparse.Namespace) -> int:
    try:
        files = make_report(args.run_dir, args.out)
    except ReportError as exc:
        print(f"boundwalk: cannot report: {exc}", file=sys.stderr)
        return 2
    note = json.loads(files[-1].read_text())["note"]
    if note:
        print(f"boundwalk: warning: {note}", file=sys.stderr)
    for p in files:
        print(p)
    return 0


def add_commands(sub) -> None:
    """Register ``boundwalk report`` on an argparse subparsers object."""
    p = sub.add_parser("report", help="plots of one recorded run: errors vs bounds (Fig. 5.10), "
                                      "top view")
    p.add_argument("run_dir", type=Path, help="a run directory (logs/<run>)")
    p.add_argument("--out", type=Path, help="output directory (default <run_dir>/report)")
    p.set_defaults(func=_cmd_report)


if __name__ == "__main__":
    from scenarios.cli import main

    sys.exit(main(["report", *sys.argv[1:]]))
