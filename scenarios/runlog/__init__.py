"""The run log: the only code that knows its layout.

``logs/<run>/`` holds ``scenario.toml`` (the resolved scenario, ``scenarios.schema``),
``data.mcap`` (:mod:`scenarios.runlog.mcap`: per feedback tick a :class:`FeedbackTick`, per 1 ms
the WBC status, MPC plans, supports, the URDF and its frame tree, :mod:`scenarios.runlog.frames`),
``recording.rrd`` (:mod:`scenarios.runlog.rerun`, derived from data.mcap) and ``summary.json``
(:mod:`scenarios.runlog.summary`).
"""

from scenarios.runlog.mcap import McapLog, jsonable, read_mcap
from scenarios.runlog.ticks import (
    FEEDBACK_TOPIC,
    AxisTick,
    FeedbackTick,
    Injection,
    axis_arrays,
    read_feedback,
    zoh_error,
)

__all__ = [
    "FEEDBACK_TOPIC",
    "AxisTick",
    "FeedbackTick",
    "Injection",
    "McapLog",
    "axis_arrays",
    "jsonable",
    "read_feedback",
    "read_mcap",
    "zoh_error",
]
