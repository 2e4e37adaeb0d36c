"""The Rerun recording of a run, derived from its ``data.mcap`` (so both always agree).

Layout (a default blueprint arranges it): ``world/`` in 3D (robot meshes moving when the run was
on MuJoCo, CoM, DCM, commanded and realised cCoP, footsteps, nominal and tightened supports), and
``errors/<var>_<axis>/`` time series of each tracking error with its +- bound, on the ``sim_time``
duration timeline.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

import robots
from controller.certificate import Certificate
from controller.models import dcm, input_key
from scenarios import schema
from scenarios.runlog.mcap import read_mcap
from scenarios.runlog.rundir import final_dir
from scenarios.runlog.ticks import FEEDBACK_TOPIC, FeedbackTick
from scenarios.spec import AXES, Scenario

TIMELINE = "sim_time"


def _series(rec: rr.RecordingStream, path: str, times: np.ndarray, values: np.ndarray) -> None:
    rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                     columns=rr.Scalars.columns(scalars=values))


def _log_errors(rec: rr.RecordingStream, ticks: list[FeedbackTick], cert: dict,
                scenario: Scenario) -> list[str]:
    times = np.array([t.t for t in ticks])
    rows = Certificate.rows_for(scenario.model, scenario.omega)
    key_of_input = input_key(scenario.model)
    names = []
    for axis in AXES:
        x = np.array([t.axes[axis].x for t in ticks])
        x_ref = np.array([t.axes[axis].x_ref for t in ticks])
        errors = {k: (x - x_ref) @ np.array(r) for k, r in rows.items()}
        errors[key_of_input] = np.array([t.axes[axis].u - t.axes[axis].u_ref for t in ticks])
        for key, err in errors.items():
            base = f"errors/{key}_{axis}"
            bound = cert["bounds"][key]
            _series(rec, f"{base}/error", times, err)
            _series(rec, f"{base}/+bound", times, np.full_like(err, bound))
            _series(rec, f"{base}/-bound", times, np.full_like(err, -bound))
            rec.log(f"{base}/+bound", rr.SeriesLines(colors=[220, 40, 40], names="+bound"),
                    static=True)
            rec.log(f"{base}/-bound", rr.SeriesLines(colors=[220, 40, 40], names="-bound"),
                    static=True)
            names.append(base)
    return names


def _dcm(model: str, omega: float, x: list[float]) -> float:
    """The DCM of one axis from the logged state (pcc: c + cdot/omega; px, pdxp: xi)."""
    return dcm(x[0], x[1], omega) if model == "pcc" else x[0]


def _log_points(rec: rr.RecordingStream, ticks: list[FeedbackTick], scenario: Scenario) -> None:
    """CoM (pcc), DCM and the commanded and realised cCoP, projected on the ground (top view)."""
    times = np.array([t.t for t in ticks])
    model, omega = scenario.model, scenario.omega
    series = [("dcm", lambda r: _dcm(model, omega, r.x), [200, 60, 200]),
              ("ccop_commanded", lambda r: r.u_cmd, [240, 160, 30]),
              ("ccop_realised", lambda r: r.u, [30, 180, 60])]
    if model == "pcc":
        series.insert(0, ("com", lambda r: r.x[0], [40, 120, 220]))
    for label, getter, color in series:
        pts = np.array([[getter(t.axes["x"]), getter(t.axes["y"]), 0.0] for t in ticks])
        rec.send_columns(f"world/{label}", indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                         columns=rr.Points3D.columns(positions=pts))
        rec.log(f"world/{label}", rr.Points3D.from_fields(colors=[color], radii=0.01), static=True)


def _log_footsteps(rec: rr.RecordingStream, msgs: dict) -> None:
    """The MPC's planned footsteps at each re-plan (flat crosses on the ground)."""
    for m in msgs.get("/footsteps", []):
        rec.set_time(TIMELINE, duration=m["t"])
        pts = [[x, y, 0.002] for x, y in m["positions"]]
        rec.log("world/footsteps_planned",
                rr.Points3D(pts, radii=0.02, colors=[[60, 60, 220]]) if pts else rr.Clear(
                    recursive=False))


def _log_meshes(rec: rr.RecordingStream, robot_name: str) -> None:
    """Each visual mesh once (static), in its body's frame at its compiled geom pose."""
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


def _log_robot(rec: rr.RecordingStream, msgs: dict, scenario: Scenario) -> None:
    """Meshes (static, per body) and their moving frames from the /tf FrameTransforms."""
    if msgs.get("/tf"):
        _log_meshes(rec, scenario.robot)
    by_body: dict[str, list] = {}
    for tf in msgs.get("/tf", []):
        t = tf["timestamp"]["sec"] + 1e-9 * tf["timestamp"]["nsec"]
        tr, q = tf["translation"], tf["rotation"]
        by_body.setdefault(tf["child_frame_id"], []).append(
            (t, tr["x"], tr["y"], tr["z"], q["x"], q["y"], q["z"], q["w"]))
    for body, rows in by_body.items():  # one column batch per body: fast for long runs
        a = np.array(rows)
        rec.send_columns(f"world/robot/{body}",
                         indexes=[rr.TimeColumn(TIMELINE, duration=a[:, 0])],
                         columns=rr.Transform3D.columns(translation=a[:, 1:4],
                                                        quaternion=a[:, 4:8]))
    for s in msgs.get("/supports", []):
        rec.set_time(TIMELINE, duration=s["t"])
        for name, color in (("nominal", [90, 90, 90]), ("tightened", [220, 40, 40])):
            strips = [np.vstack([p, p[:1]]).tolist() for p in map(np.array, s[name])]
            strips = [[[x, y, 0.001] for x, y in strip] for strip in strips]
            rec.log(f"world/support/{name}", rr.LineStrips3D(strips, colors=[color]))


def blueprint(error_paths: list[str]) -> rrb.Blueprint:
    """3D view on the left, one time-series view per tracking error on the right."""
    series = [rrb.TimeSeriesView(origin=p, name=p.split("/")[-1]) for p in error_paths]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="robot and cCoP"),
            rrb.Grid(*series, name="tracking errors and bounds"),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def write_rrd(run_dir: Path) -> Path:
    """Write ``run_dir/recording.rrd`` from ``run_dir/data.mcap`` and ``scenario.toml``."""
    scenario = schema.load(run_dir / "scenario.toml")
    msgs, _note = read_mcap(run_dir / "data.mcap")
    out = run_dir / "recording.rrd"
    # named after the run, not the staging directory it is built in
    rec = rr.RecordingStream("boundwalk", recording_id=final_dir(run_dir).name)
    rec.save(str(out))
    cert = msgs["/certificate"][0]
    ticks = [FeedbackTick.from_message(m) for m in msgs.get(FEEDBACK_TOPIC, [])]
    if ticks:
        paths = _log_errors(rec, ticks, cert, scenario)
        _log_points(rec, ticks, scenario)
        rec.send_blueprint(blueprint(paths))
    _log_robot(rec, msgs, scenario)
    _log_footsteps(rec, msgs)
    rec.log("world", rr.TextDocument(json.dumps(cert, indent=1, default=float)), static=True)
    rec.flush()
    rec.disconnect()
    return out
