"""The JSON schema of every data.mcap channel: every field, its type and unit.

MCAP readers (Foxglove, ``mcap`` tools) show these; the tests validate every message a run writes
against its channel's schema, so a field added to a writer without its schema fails there.
States are in the feedback model's coordinates (3.28 pcc: c [m], c' [m/s]; 3.30 px: xi [m];
3.32 pdxp: xi [m], p_c [m]); every input and cCoP is a horizontal position [m].
"""

from __future__ import annotations

from typing import Any

__all__ = ["FRAME_TRANSFORM_SCHEMA", "schema_for"]


def _num(doc: str) -> dict[str, Any]:
    return {"type": "number", "description": doc}


def _obj(doc: str, props: dict[str, Any], optional: tuple[str, ...] = ()) -> dict[str, Any]:
    return {"type": "object", "description": doc, "properties": props,
            "required": [k for k in props if k not in optional], "additionalProperties": False}


def _arr(doc: str, items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "description": doc, "items": items}


STATE = _arr("state in the model's coordinates [m, m/s] (3.28, 3.30, 3.32)", {"type": "number"})
XY = _arr("horizontal position x, y [m]", {"type": "number"})
POLYGON = _arr("rectangle corners, x, y [m]", XY)

_AXIS = _obj("one horizontal axis of one feedback tick", {
    "x": STATE | {"description": "true state x_i at the tick"},
    "x_ref": STATE | {"description": "reference x_ref_i at the tick"},
    "x_next": STATE | {"description": "true state at the end of the period"},
    "x_ref_next": STATE | {"description": "reference propagated over the period (3.38)"},
    "u_cmd": _num("commanded cCoP (feedback 3.33/3.44) [m]"),
    "u": _num("realised input seen by the discrete dynamics, B.(x+ - A x)/|B|^2 [m]"),
    "u_ref": _num("reference input [m]"),
    "pc_realised": _num("MuJoCo: realised cCoP c - c''/omega^2 at the period's end [m]"),
    "injected": _obj("injected disturbances of the tick", {
        "a": _num("actuation error a^ [m]"),
        "n": _num("model error n^ [m]"),
        "ndot": _num("model error rate n^' [m/s] (linear plant)"),
        "est": STATE | {"description": "estimation error per state component [m, m/s]"},
    }, optional=("ndot",)),
}, optional=("pc_realised",))

_PER_STEP = "one entry per 1 ms step of the period"

_BETWEEN = _obj("the bounds over a whole period of the 1 ms check (controller.intersample, "
                "scenarios.between); null where it does not apply (linear plant, pdxp)", {
    "deviation": _num("allowed departure of the realised cCoP from the held input [m]"),
    "impulse": _num("allowed integral of that departure over a period [m s] (0: not used)"),
    "rtol": _num("relative accuracy of each supremum over a period"),
    "bounds": {"type": "object", "description": "bound over a period per variable (c [m], "
               "cdot [m/s], xi, pc [m])", "additionalProperties": {"type": "number"}},
}) | {"type": ["object", "null"]}

SCHEMAS: dict[str, dict[str, Any]] = {
    "/feedback": _obj("one feedback tick, both axes", {
        "tick": {"type": "integer", "description": "feedback tick i"},
        "t": _num("simulated time i tau [s]"), "x": _AXIS, "y": _AXIS}),
    "/wbc": _obj(f"the whole-body QP over one feedback period, {_PER_STEP}", {
        "t": _arr("simulated time [s]", {"type": "number"}),
        "status": _arr("ProxQP status", {"type": "string"}),
        "qp_us": _arr("QP solve time [us]", {"type": "number"}),
        "tick_us": _arr("whole WBC tick time [us]", {"type": "number"}),
        "pc_cmd": _arr("cCoP handed to the WBC, incl. a^ [m]", XY),
        "n": _arr("model error n^ applied [m]", XY),
        "pc_realised": _arr("realised cCoP [m]", XY),
        "cop": _arr("true CoP of the floor's normal forces [m] (NaN: no contact)", XY),
        "cop_margin": _arr("distance of the true CoP inside the support polygon of the soles "
                           "carrying load [m] (< 0 outside; null: no sole loaded)",
                           {"type": ["number", "null"]}),
        "stance": _arr("feet in contact", {"type": "array", "items": {"type": "string"}}),
        "x": _arr("true state of both axes at the step's start, model coordinates "
                  "[m, m/s] (the 1 ms check between samples, scenarios.between)",
                  _arr("one step: x, y", _arr("one axis's state", {"type": "number"}))),
    }, optional=("x", "cop", "cop_margin")),
    "/contact": _obj("walking's contact events since the last message", {
        "t": _num("simulated time [s]"),
        "touch_downs": _arr("soles detected landing from their contact force", _obj(
            "one touch-down", {
                "event": {"type": "string", "description": "touch_down"},
                "side": {"type": "string", "description": "left or right"},
                "t": _num("detection time [s]"),
                "fz": _num("the sole's normal force at detection [N]"),
                "t_schedule": _num("the schedule's touch-down time [s]"),
                "time_error": _num("detection minus schedule [s]; < 0: early")})),
        "lift_offs": _arr("soles leaving the floor", _obj("one lift-off", {
            "event": {"type": "string", "description": "lift_off"},
            "side": {"type": "string", "description": "left or right"},
            "t": _num("lift-off time [s]"),
            "fz": _num("the sole's normal force as it lifts [N]")})),
        "swing_force_max": _num("largest normal force on a sole the WBC modelled as swing [N]"),
    }),
    "/mpc": _obj("one re-plan of the walking MPC", {
        "t": _num("simulated time of the re-plan [s]"),
        "status": {"type": "string", "description": "QP status"},
        "feasible": {"type": "boolean", "description": "a plan within the tightened supports"},
        "cause": {"type": "string", "description": "why not feasible, or empty"},
        "solve_us": _num("solve time [us]")}, optional=("t",)),
    "/supports": _obj("support rectangles of the stance feet at a re-plan", {
        "t": _num("simulated time [s]"),
        "nominal": _arr("the soles [m]", POLYGON),
        "tightened": _arr("the soles shrunk by the cCoP bound [m]", POLYGON)}),
    "/footsteps": _obj("the MPC's planned footsteps at a re-plan", {
        "t": _num("simulated time [s]"),
        "positions": _arr("planned footstep positions [m]", XY)}),
    "/certificate": _obj("the run's certificate: what its bounds were made of", {
        "u_peak": _num("disturbance bound u^_peak (3.63-3.67 plus the WBC budget) [m]"),
        "bounds": {"type": "object", "description": "bound per variable (c [m], cdot [m/s], "
                   "xi, pc, pc_des [m])", "additionalProperties": {"type": "number"}},
        "k": _num("gain k (3.34)"), "lam": _num("gain lambda (3.34)"),
        "w_perp_peak": _num("declared residual orthogonal to B [m]"),
        "extra_u_peak": _num("WBC budget in u_peak [m]"),
        "tau": _num("feedback period [s]"),
        "model": {"type": "string", "description": "CoM model: pcc, px or pdxp"},
        "omega": _num("natural frequency [1/s]"),
        "gamma": {"type": ["number", "null"], "description": "CoP lag (pdxp) [1/s]"},
        "between": _BETWEEN}),
    "/robot_description": _obj("the URDF the models were built from (std_msgs/String's "
                               "layout, what Foxglove's 3D panel reads; frame ids of /tf are "
                               "its link names)", {
        "data": {"type": "string", "description": "URDF XML, meshes as file:// URIs"}}),
    "/status": _obj("how the run ended (its last message)", {
        "status": {"enum": ["complete", "interrupted", "crashed", "killed"]},
        "ticks": {"type": "integer", "description": "feedback ticks logged"},
        "n_ticks": {"type": "integer", "description": "feedback ticks of the whole run"},
        "fell": {"type": "boolean", "description": "the robot fell (the run ended there)"},
        "error": {"type": "string", "description": "the exception, or empty"},
        "signal": {"type": "string", "description": "SIGINT or SIGTERM, or empty"},
        "t": _num("simulated time of the end [s] (written by recover)")},
        optional=("t",)),
}

FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
        },
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": {
            "type": "object",
            "properties": {k: {"type": "number"} for k in "xyz"},
        },
        "rotation": {
            "type": "object",
            "properties": {k: {"type": "number"} for k in "xyzw"},
        },
    },
}


def schema_for(topic: str) -> dict[str, Any]:
    """The JSON schema of ``topic`` with its title (an unknown topic: any object, so that a
    new channel still logs; the tests name it)."""
    if topic == "/tf":
        return FRAME_TRANSFORM_SCHEMA
    # Foxglove's URDF layer matches a description topic by this schema name
    title = "std_msgs/String" if topic == "/robot_description" else \
        f"boundwalk{topic.replace('/', '.')}"
    return {"title": title, **SCHEMAS.get(topic, {"type": "object"})}
