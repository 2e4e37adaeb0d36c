"""The Rerun recording of a run, derived from its ``data.mcap`` (so both always agree).

Entities, on the ``sim_time`` duration timeline, each series labelled with its unit:

- ``world/``: in 3D the robot meshes moving (MuJoCo runs), CoM, DCM, commanded, realised and
  reference cCoP, planned footsteps, nominal and tightened supports;
- ``errors/<var>_<axis>/``: each tracking error (and the gauge ``Z`` of the error state in Z)
  beside its bound band ``bound_upper``/``bound_lower``;
- ``states/<var>_<axis>/``: the true state beside its reference, and the inputs (realised,
  commanded, reference);
- ``disturbances/<source>/<axis>``: each injected value (actuation a^, model error n^ and its
  rate, estimation error per state component) beside its declared peak;
- ``budget/``: the back-computed disturbance against u^_peak and the WBC's realisation error
  against its budget (the two assumptions of the certificate);
- ``wbc/``, ``mpc/``: the QP's status (fallback, feet in contact, mode changes), solve and tick
  times, the 1 ms commanded and realised cCoP beside the true CoP (their difference: the
  height and angular-momentum terms of eq. 3.9); the MPC's feasibility, status and solve time.

A blueprint arranges them in tabs (:mod:`scenarios.runlog.rerun_layout`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import rerun as rr

import robots
from controller.models import dcm
from scenarios import schema
from scenarios.runlog.frames import world_poses
from scenarios.runlog.mcap import read_mcap
from scenarios.runlog.rerun_layout import blueprint
from scenarios.runlog.rundir import final_dir
from scenarios.runlog.series import (
    Series,
    certificate_from_record,
    error_series,
    u_hat_series,
    wbc_error_series,
)
from scenarios.runlog.ticks import FEEDBACK_TOPIC, FeedbackTick
from scenarios.spec import AXES, Scenario

__all__ = ["APPLICATION", "TIMELINE", "build_recording", "log_run", "write_rrd"]

TIMELINE = "sim_time"
APPLICATION = "boundwalk"  # every run's recording: several open as one application's recordings
BAND = [220, 40, 40]
STATE_UNITS = {"c": "m", "cdot": "m/s", "xi": "m", "pc": "m"}


def _series(rec: rr.RecordingStream, path: str, times, values, label: str,
            color=None) -> None:
    rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(times))],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))
    lines = rr.SeriesLines(names=label) if color is None else rr.SeriesLines(colors=[color],
                                                                            names=label)
    rec.log(path, lines, static=True)


def _band(rec: rr.RecordingStream, base: str, times, bound: float, label: str,
          lower: bool = True) -> None:
    """+- bound as two constant series beside a value (the band it must stay inside)."""
    ones = np.ones(len(times))
    _series(rec, f"{base}/bound_upper", times, bound * ones, f"+{label}", BAND)
    if lower:
        _series(rec, f"{base}/bound_lower", times, -bound * ones, f"-{label}", BAND)


def _log_bounded(rec: rr.RecordingStream, root: str, series: list[Series], what: str,
                 bound_label: str) -> list[tuple[str, str]]:
    """Each series at ``root/<name>/value`` beside its band; the (path, view title) pairs."""
    views = []
    for s in series:
        base = f"{root}/{s.name}"
        _series(rec, f"{base}/{what}", s.t, s.value, f"{s.name} {what} [{s.unit}]")
        if s.bound > 0:
            _band(rec, base, s.t, s.bound, f"{bound_label} [{s.unit}]", not s.one_sided)
        views.append((base, f"{s.name} [{s.unit}]"))
    return views


def _log_states(rec: rr.RecordingStream, ticks: list[FeedbackTick], scenario: Scenario,
                names: tuple[str, ...]) -> list[tuple[str, str]]:
    """Each state component beside its reference, and the inputs of each axis."""
    t = np.array([tick.t for tick in ticks])
    views = []
    for axis in AXES:
        rows = [tick.axes[axis] for tick in ticks]
        for j, name in enumerate(names):
            base, unit = f"states/{name}_{axis}", STATE_UNITS.get(name, "")
            _series(rec, f"{base}/true", t, [r.x[j] for r in rows], f"{name} true [{unit}]")
            _series(rec, f"{base}/reference", t, [r.x_ref[j] for r in rows],
                    f"{name} reference [{unit}]", [120, 120, 120])
            views.append((base, f"{name}_{axis} and reference [{unit}]"))
        base = f"states/input_{axis}"
        for field, label in (("u", "realised"), ("u_cmd", "commanded"),
                             ("u_ref", "reference")):
            _series(rec, f"{base}/{label}", t, [getattr(r, field) for r in rows],
                    f"cCoP {label} [m]")
        views.append((base, f"cCoP {axis}: realised, commanded, reference [m]"))
    return views


def _log_disturbances(rec: rr.RecordingStream, ticks: list[FeedbackTick], scenario: Scenario,
                      names: tuple[str, ...]) -> list[tuple[str, str]]:
    """Each injected source per axis beside its declared peak."""
    t = np.array([tick.t for tick in ticks])
    sources = [("actuation", "a^", "m", scenario.actuation.peak, lambda r: r.injected.a),
               ("model_error", "n^", "m", scenario.model_error.peak, lambda r: r.injected.n)]
    if all(tick.axes["x"].injected.ndot is not None for tick in ticks):
        sources.append(("model_error_rate", "n^'", "m/s", scenario.model_error.rate_peak,
                        lambda r: r.injected.ndot))
    for j, name in enumerate(names):
        sources.append((f"estimation_{name}", f"{name} estimation error",
                        STATE_UNITS.get(name, ""), scenario.estimation.peak(name),
                        lambda r, j=j: r.injected.est[j]))
    views = []
    for source, label, unit, peak, getter in sources:
        for axis in AXES:
            base = f"disturbances/{source}/{axis}"
            _series(rec, f"{base}/value", t, [getter(tick.axes[axis]) for tick in ticks],
                    f"{label} [{unit}]")
            if peak > 0:
                _band(rec, base, t, peak, f"declared peak [{unit}]")
            views.append((base, f"{source} {axis} [{unit}]"))
    return views


def _dcm(model: str, omega: float, x) -> float:
    """The DCM of one axis from a logged state (pcc: c + cdot/omega; px, pdxp: xi)."""
    return dcm(x[0], x[1], omega) if model == "pcc" else x[0]


def _log_points(rec: rr.RecordingStream, ticks: list[FeedbackTick], scenario: Scenario,
                omega: float) -> None:
    """CoM (pcc), DCM and the commanded, realised and reference cCoP on the ground (top view)."""
    times = np.array([t.t for t in ticks])
    model = scenario.model
    series = [("dcm", lambda r: _dcm(model, omega, r.x), [200, 60, 200]),
              ("dcm_reference", lambda r: _dcm(model, omega, r.x_ref), [120, 60, 120]),
              ("ccop_commanded", lambda r: r.u_cmd, [240, 160, 30]),
              ("ccop_realised", lambda r: r.u, [30, 180, 60]),
              ("ccop_reference", lambda r: r.u_ref, [20, 100, 40])]
    if model == "pcc":
        series[:0] = [("com", lambda r: r.x[0], [40, 120, 220]),
                      ("com_reference", lambda r: r.x_ref[0], [30, 70, 140])]
    for label, getter, color in series:
        pts = np.array([[getter(t.axes["x"]), getter(t.axes["y"]), 0.0] for t in ticks])
        rec.send_columns(f"world/{label}", indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                         columns=rr.Points3D.columns(positions=pts))
        rec.log(f"world/{label}", rr.Points3D.from_fields(colors=[color], radii=0.01), static=True)


def _changes(rec: rr.RecordingStream, path: str, times, texts) -> None:
    """A text log entry at each change of ``texts`` (a mode, a status)."""
    last = None
    for t, text in zip(times, texts, strict=True):
        if text != last:
            rec.set_time(TIMELINE, duration=t)
            rec.log(path, rr.TextLog(text))
            last = text


def _log_wbc(rec: rr.RecordingStream, msgs: dict) -> bool:
    """The WBC's per-step status and cCoP from /wbc, the MPC's per re-plan from /mpc."""
    wbc = msgs.get("/wbc", [])
    if wbc:
        t = np.concatenate([m["t"] for m in wbc])
        status = [s for m in wbc for s in m["status"]]
        stance = [s for m in wbc for s in m["stance"]]
        _series(rec, "wbc/qp_solve_time", t, [v for m in wbc for v in m["qp_us"]],
                "QP solve time [us]")
        _series(rec, "wbc/tick_time", t, [v for m in wbc for v in m["tick_us"]],
                "WBC tick time [us]")
        _series(rec, "wbc/fallback", t, [s == "fallback" for s in status],
                "fallback (1: the QP failed, last torques held) [1]", BAND)
        _series(rec, "wbc/feet_in_contact", t, [len(s) for s in stance], "feet in stance [1]")
        _changes(rec, "wbc/mode", t, ["stance: " + (" + ".join(s) or "none") for s in stance])
        cmd = np.array([v for m in wbc for v in m["pc_cmd"]]) - np.array(
            [v for m in wbc for v in m["n"]])
        real = np.array([v for m in wbc for v in m["pc_realised"]])
        cop = np.array([v for m in wbc for v in m["cop"]]) if all("cop" in m for m in wbc) \
            else None  # logs before the true CoP was
        for j, axis in enumerate(AXES):
            _series(rec, f"wbc/ccop_{axis}/asked", t, cmd[:, j], "cCoP asked, p_cmd - n^ [m]")
            _series(rec, f"wbc/ccop_{axis}/realised", t, real[:, j], "cCoP realised [m]")
            if cop is not None:
                _series(rec, f"wbc/ccop_{axis}/true_cop", t, cop[:, j], "true CoP [m]",
                        [120, 120, 120])
    mpc = [m for m in msgs.get("/mpc", []) if "t" in m]  # logs before the field have no time
    if mpc:
        t = [m["t"] for m in mpc]
        _series(rec, "mpc/solve_time", t, [m["solve_us"] for m in mpc], "MPC solve time [us]")
        _series(rec, "mpc/feasible", t, [m["feasible"] for m in mpc], "feasible [1]")
        _changes(rec, "mpc/status", t, [f"{m['status']} {m['cause']}".strip() for m in mpc])
    return bool(wbc)


def _log_footsteps(rec: rr.RecordingStream, msgs: dict) -> None:
    """The MPC's planned footsteps at each re-plan (flat crosses on the ground)."""
    for m in msgs.get("/footsteps", []):
        rec.set_time(TIMELINE, duration=m["t"])
        pts = [[x, y, 0.002] for x, y in m["positions"]]
        rec.log("world/footsteps_planned",
                rr.Points3D(pts, radii=0.02, colors=[[60, 60, 220]]) if pts else rr.Clear(
                    recursive=False))


def _log_meshes(rec: rr.RecordingStream, robot_name: str) -> set[str]:
    """Each visual mesh once (static), in its body's frame at its compiled geom pose; the
    bodies that carry one."""
    robot = robots.load(robot_name)
    m = robot.mj_model
    for v in robot.visual_meshes:
        va, vn = m.mesh_vertadr[v.mesh_id], m.mesh_vertnum[v.mesh_id]
        fa, fn = m.mesh_faceadr[v.mesh_id], m.mesh_facenum[v.mesh_id]
        path = f"world/robot/{v.body}/geom_{v.geom_id}"
        w, x, y, z = v.quat
        pose = rr.Transform3D(translation=v.pos, quaternion=rr.Quaternion(xyzw=[x, y, z, w]))
        rec.log(path, pose, static=True)
        rec.log(path, rr.Mesh3D(vertex_positions=m.mesh_vert[va:va + vn],
                                triangle_indices=m.mesh_face[fa:fa + fn],
                                albedo_factor=[0.75, 0.75, 0.8]), static=True)
    return {v.body for v in robot.visual_meshes}


def _log_robot(rec: rr.RecordingStream, msgs: dict, scenario: Scenario) -> None:
    """Meshes (static, per body) and their moving frames from the /tf FrameTransforms."""
    if msgs.get("/tf"):
        bodies = _log_meshes(rec, scenario.robot)
        # /tf is the URDF's tree (parent link -> child link) since the log has the URDF; before,
        # every body's pose in world
        poses = world_poses(msgs["/tf"])
        for body in bodies & set(poses):  # one column batch per body: fast for long runs
            t, pos, quat = poses[body]
            rec.send_columns(f"world/robot/{body}",
                             indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                             columns=rr.Transform3D.columns(translation=pos, quaternion=quat))
    for s in msgs.get("/supports", []):
        rec.set_time(TIMELINE, duration=s["t"])
        for name, color in (("nominal", [90, 90, 90]), ("tightened", [220, 40, 40])):
            strips = [np.vstack([p, p[:1]]).tolist() for p in map(np.array, s[name])]
            strips = [[[x, y, 0.001] for x, y in strip] for strip in strips]
            rec.log(f"world/support/{name}", rr.LineStrips3D(strips, colors=[color]))


def log_run(rec: rr.RecordingStream, run_dir: Path) -> None:
    """Log everything of ``run_dir`` (its data.mcap and scenario.toml) into ``rec``, with the
    blueprint."""
    scenario = schema.load(run_dir / "scenario.toml")
    msgs, _note = read_mcap(run_dir / "data.mcap")
    record = msgs["/certificate"][0]
    cert = certificate_from_record(record)
    names = cert.model.state_names
    ticks = [FeedbackTick.from_message(m) for m in msgs.get(FEEDBACK_TOPIC, [])]
    views: dict[str, list[tuple[str, str]]] = {}
    if ticks:
        views["errors"] = _log_bounded(rec, "errors", error_series(cert, ticks), "error",
                                       "bound")
        views["states"] = _log_states(rec, ticks, scenario, names)
        views["disturbances"] = _log_disturbances(rec, ticks, scenario, names)
        views["budget"] = _log_bounded(rec, "budget", u_hat_series(cert, ticks), "value",
                                       "u_peak")
        if record.get("extra_u_peak"):
            views["budget"] += _log_bounded(rec, "budget", wbc_error_series(
                ticks, record["extra_u_peak"]), "value", "WBC budget")
        _log_points(rec, ticks, scenario, cert.model.omega)
    walking = scenario.walk.enabled
    if _log_wbc(rec, msgs):
        views["wbc"] = [("wbc/qp_solve_time", "QP solve time [us]"),
                        ("wbc/tick_time", "WBC tick time [us]"),
                        ("wbc/fallback", "fallback [1]"),
                        ("wbc/feet_in_contact", "feet in stance [1]")]
        views["wbc"] += [(f"wbc/ccop_{a}", f"1 ms cCoP {a}: asked, realised, true CoP [m]")
                         for a in AXES]
        views["text"] = [("wbc/mode", "WBC mode changes")]
    if walking and any("t" in m for m in msgs.get("/mpc", [])):
        views["mpc"] = [("mpc/solve_time", "MPC solve time [us]"),
                        ("mpc/feasible", "MPC feasible [1]")]
        views.setdefault("text", []).append(("mpc/status", "MPC status changes"))
    _log_robot(rec, msgs, scenario)
    _log_footsteps(rec, msgs)
    rec.log("certificate", rr.TextDocument(json.dumps(record, indent=1, default=float)),
            static=True)
    rec.send_blueprint(blueprint(views))


def write_rrd(run_dir: Path) -> Path:
    """Write ``run_dir/recording.rrd`` from ``run_dir/data.mcap`` and ``scenario.toml``."""
    out = run_dir / "recording.rrd"
    # named after the run, not the staging directory it is built in
    rec = rr.RecordingStream(APPLICATION, recording_id=final_dir(run_dir).name)
    rec.save(str(out))
    try:
        log_run(rec, run_dir)
    finally:  # on a failure too: the file sink is closed before anyone removes its file
        rec.flush()
        rec.disconnect()
    return out


def build_recording(run_dir: Path) -> dict[str, str]:
    """Write the recording of ``run_dir``; what the summary says of it: ``{"status":
    "written"}``, or ``{"status": "failed", "error": ...}`` with no partial recording.rrd left.

    Any exception is caught (and named): the recording is derived from data.mcap, so its failure
    must not cost the run, whose log and verdict are complete without it.
    """
    try:
        write_rrd(run_dir)
    except Exception as exc:
        (run_dir / "recording.rrd").unlink(missing_ok=True)
        return {"status": "failed", "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
    return {"status": "written"}
