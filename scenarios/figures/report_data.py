"""The numbers of a run's report (``boundwalk report``), without drawing: pure numpy.

``load_run`` reads ``scenario.toml`` and ``data.mcap``; the other functions give exactly what the
report's data files hold: the error series of ``errors_vs_time.csv``, the cumulated time of thesis
Fig. 5.10, and the top-view paths, supports and footsteps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controller.certificate import Certificate
from controller.errors import BoundwalkError
from controller.models import dcm, input_key
from scenarios import schema
from scenarios.runlog.mcap import read_mcap
from scenarios.runlog.ticks import FEEDBACK_TOPIC, FeedbackTick
from scenarios.spec import AXES, Scenario

LEVELS = np.linspace(0.0, 1.0, 101)  # s of Fig. 5.10


class ReportError(BoundwalkError):
    """A run directory that cannot be reported (missing file, no feedback data)."""


def _read(run_dir: Path) -> tuple[Scenario, list[FeedbackTick], dict, str]:
    """Scenario, feedback ticks, messages of the other topics and the reader's note;
    ReportError if unusable."""
    for name in ("scenario.toml", "data.mcap"):
        if not (run_dir / name).exists():
            raise ReportError(f"{run_dir}: missing {name}")
    scenario = schema.load(run_dir / "scenario.toml")
    msgs, note = read_mcap(run_dir / "data.mcap")
    ticks = [FeedbackTick.from_message(m) for m in msgs.pop(FEEDBACK_TOPIC, [])]
    if not ticks:
        raise ReportError(f"{run_dir / 'data.mcap'}: no /feedback messages ({note or 'empty'})")
    if not msgs.get("/certificate"):
        raise ReportError(f"{run_dir / 'data.mcap'}: no /certificate message")
    return scenario, ticks, msgs, note


def _axis(ticks: list[FeedbackTick], a: str, rows: dict, input_key: str) -> dict:
    """Arrays of one axis and its tracking errors L x~ (eqs. 4.9-4.14) and u - u_ref."""
    fb = [t.axes[a] for t in ticks]
    x = np.array([r.x for r in fb], dtype=float)
    x_ref = np.array([r.x_ref for r in fb], dtype=float)
    u = np.array([r.u for r in fb], dtype=float)
    u_ref = np.array([r.u_ref for r in fb], dtype=float)
    u_cmd = np.array([r.u_cmd for r in fb], dtype=float)
    # the state after the last tick is checked too (controller.certificate.check_axis)
    x_all = np.vstack((x, [fb[-1].x_next]))
    x_ref_all = np.vstack((x_ref, [fb[-1].x_ref_next]))
    errors = {k: (x_all - x_ref_all) @ np.array(r) for k, r in rows.items()}
    errors[input_key] = u - u_ref
    out = {"x": x, "x_ref": x_ref, "u": u, "u_ref": u_ref, "u_cmd": u_cmd, "errors": errors}
    if fb[0].pc_realised is not None:
        out["pc_realised"] = np.array([r.pc_realised for r in fb], dtype=float)
    return out


def load_run(run_dir: str | Path) -> dict:
    """Scenario, certificate, per-axis arrays and the optional topics of a run directory."""
    run_dir = Path(run_dir)
    scenario, ticks, msgs, note = _read(run_dir)
    model, omega = scenario.model, float(scenario.omega)
    rows = Certificate.rows_for(model, omega)
    key_of_input = input_key(model)
    axes = list(AXES)
    t = np.array([tick.t for tick in ticks], dtype=float)
    t_state = np.append(t, t[-1] + scenario.tau)  # states: every tick and the last next
    per_axis = {a: _axis(ticks, a, rows, key_of_input) for a in axes}
    return {"run_dir": run_dir, "scenario": scenario, "model": model, "omega": omega, "note": note,
            "certificate": msgs["/certificate"][0], "t": t, "t_state": t_state, "axes": axes,
            "per_axis": per_axis, "keys": [*rows, key_of_input], "input_key": key_of_input,
            "supports": msgs.get("/supports", []), "footsteps": msgs.get("/footsteps", [])}


def error_table(run: dict) -> tuple[list[str], list[list[str]]]:
    """Header and rows of ``errors_vs_time.csv``: t, every error, every bound (repr, exact)."""
    keys, axes = run["keys"], run["axes"]
    bounds = run["certificate"]["bounds"]
    cols = [f"{k}_{a}" for a in axes for k in keys]
    header = ["t", *cols, *(f"bound_{k}" for k in keys)]
    series = [run["per_axis"][a]["errors"][k] for a in axes for k in keys]
    rows = []
    for i, ti in enumerate(run["t_state"]):  # the input error has no value at the end
        rows.append([repr(float(ti)), *(repr(float(s[i])) if i < len(s) else "" for s in series),
                     *(repr(float(bounds[k])) for k in keys)])
    return header, rows


def cumulated_time(run: dict, levels: np.ndarray = LEVELS) -> dict:
    """Fraction of the feedback ticks with |error| / bound >= s, per variable ``key_axis``
    (thesis Fig. 5.10)."""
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


def fig_5_10_data(run: dict) -> dict:
    """The data file of Fig. 5.10: the cumulated time of every variable and the run's extent."""
    duration = float(run["t"][-1] - run["t"][0]) if len(run["t"]) > 1 else 0.0
    return {"figure": "5.10", "s": LEVELS, "variables": cumulated_time(run),
            "ticks": len(run["t"]), "duration_s": duration}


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
        out["DCM"] = stack(lambda d: dcm(d["x"][:, 0], d["x"][:, 1], omega))
        out["DCM reference"] = stack(lambda d: dcm(d["x_ref"][:, 0], d["x_ref"][:, 1], omega))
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


def _unique_polygons(messages: list[dict], key: str) -> list[np.ndarray]:
    """Every distinct polygon once: the supports are re-sent at every tick."""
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


def _inside_convex(p: np.ndarray, poly: np.ndarray, tol: float) -> bool:
    """Whether ``p`` lies in the convex polygon ``poly`` (either orientation) up to ``tol`` [m]."""
    edges = np.roll(poly, -1, axis=0) - poly
    cross = edges[:, 0] * (p[1] - poly[:, 1]) - edges[:, 1] * (p[0] - poly[:, 0])
    dist = cross / np.maximum(np.linalg.norm(edges, axis=1), 1e-12)
    return bool(np.all(dist >= -tol) or np.all(dist <= tol))


def _taken_steps(messages: list[dict], supports: list[np.ndarray],
                 same: float = 0.05) -> np.ndarray:
    """The footsteps the walk took, one point per step.

    A step is the last plan of a next footstep (``positions[0]``) before the next one differs by
    more than ``same`` [m] or the plan empties: the plans re-sent at every tick move by
    millimetres, and the steps planned further ahead are never next. A next footstep re-planned
    away before it was stood on (the walk stopping) is dropped when supports are logged: a taken
    step lies in one of the nominal support polygons (``supports``)."""
    steps: list[np.ndarray] = []
    current = None
    for m in messages:
        pos = m.get("positions", [])
        nxt = np.asarray(pos[0], dtype=float)[:2] if pos else None
        if current is not None and (nxt is None or np.linalg.norm(nxt - current) > same):
            steps.append(current)
        current = nxt
    if current is not None:
        steps.append(current)
    if supports:
        steps = [s for s in steps if any(_inside_convex(s, p[:, :2], 0.01) for p in supports)]
    return np.round(np.asarray(steps), 5) if steps else np.zeros((0, 2))


def top_view_data(run: dict) -> dict:
    """The data file of the top view: paths, distinct supports and footsteps."""
    nominal = _unique_polygons(run["supports"], "nominal")
    return {"t": run["t"], "paths": paths(run),
            "supports": {"nominal": nominal,
                         "tightened": _unique_polygons(run["supports"], "tightened")},
            "footsteps": _taken_steps(run["footsteps"], nominal)}
