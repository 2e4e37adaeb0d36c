"""The per-feedback-tick record of a run: one type, written as the ``/feedback`` MCAP message.

Every writer builds a :class:`FeedbackTick` and calls :meth:`FeedbackTick.to_message`; every reader
calls :func:`read_feedback` and gets them back, so the message layout is defined here only.

Per axis (``x``, ``y``) and tick i: the true state x_i and the reference x_ref_i (model coordinates,
eqs. 3.28, 3.30, 3.32), the true state and propagated reference at the end of the period, the
commanded input, the realised input seen by the discrete dynamics (u = B.(x+ - A x)/|B|^2), the
reference input, on MuJoCo the realised cCoP c - c''/omega^2 [m], and every injected value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scenarios.runlog.mcap import jsonable, read_mcap
from scenarios.spec import AXES

__all__ = ["FEEDBACK_TOPIC", "AxisTick", "FeedbackTick", "Injection", "axis_arrays",
           "read_feedback", "zoh_error"]

FEEDBACK_TOPIC = "/feedback"


@dataclass(frozen=True)
class Injection:
    """Injected values of one tick and axis: a^ [m], n^ [m], n^' [m/s] (or None where a plant
    does not log it), and the estimation error per state component."""

    a: float
    n: float
    est: list[float]
    ndot: float | None = None

    def to_message(self) -> dict:
        msg = {"a": self.a, "n": self.n}
        if self.ndot is not None:
            msg["ndot"] = self.ndot
        msg["est"] = self.est
        return msg


@dataclass(frozen=True)
class AxisTick:
    """One axis of one tick (states shape (n,), inputs scalar) [m, m/s]."""

    x: np.ndarray
    x_ref: np.ndarray
    x_next: np.ndarray
    x_ref_next: np.ndarray
    u_cmd: float
    u: float
    u_ref: float
    injected: Injection
    pc_realised: float | None = None

    def to_message(self) -> dict:
        msg = {"x": self.x, "x_ref": self.x_ref, "x_next": self.x_next,
               "x_ref_next": self.x_ref_next, "u_cmd": self.u_cmd, "u": self.u,
               "u_ref": self.u_ref}
        if self.pc_realised is not None:
            msg["pc_realised"] = self.pc_realised
        msg["injected"] = self.injected.to_message()
        return msg

    @staticmethod
    def from_message(msg: dict) -> AxisTick:
        inj = msg["injected"]
        return AxisTick(
            np.asarray(msg["x"]), np.asarray(msg["x_ref"]), np.asarray(msg["x_next"]),
            np.asarray(msg["x_ref_next"]), msg["u_cmd"], msg["u"], msg["u_ref"],
            Injection(inj["a"], inj["n"], inj["est"], inj.get("ndot")), msg.get("pc_realised"))


@dataclass(frozen=True)
class FeedbackTick:
    """Feedback tick ``tick`` at simulated time t = tick tau [s], both axes."""

    tick: int
    t: float
    axes: dict[str, AxisTick]

    def to_message(self) -> dict:
        msg = {"tick": self.tick, "t": self.t}
        msg.update({axis: self.axes[axis].to_message() for axis in AXES})
        return jsonable(msg)

    @staticmethod
    def from_message(msg: dict) -> FeedbackTick:
        return FeedbackTick(msg["tick"], msg["t"],
                            {axis: AxisTick.from_message(msg[axis]) for axis in AXES})


def read_feedback(run_dir: Path) -> tuple[list[FeedbackTick], str]:
    """Every feedback tick of a run's data.mcap, and ``""`` or where the file ended early."""
    msgs, note = read_mcap(Path(run_dir) / "data.mcap", [FEEDBACK_TOPIC])
    return [FeedbackTick.from_message(m) for m in msgs.get(FEEDBACK_TOPIC, [])], note


def axis_arrays(ticks: list[FeedbackTick], axis: str, a: np.ndarray, b: np.ndarray
                ) -> tuple[np.ndarray, ...]:
    """x, x_ref (N + 1, n), u, u_ref (N,) of one axis, and x_ref propagated over each period
    by (3.38) with the discrete model (a, b), recomputed here rather than read back."""
    rows = [t.axes[axis] for t in ticks]
    x = np.array([r.x for r in rows] + [rows[-1].x_next])
    u = np.array([r.u for r in rows])
    u_ref = np.array([r.u_ref for r in rows])
    x_ref_logged = np.array([r.x_ref for r in rows])
    x_ref_next = x_ref_logged @ a.T + np.outer(u_ref, b)
    x_ref = np.vstack([x_ref_logged, x_ref_next[-1:]])
    return x, x_ref, u, u_ref, x_ref_next


def zoh_error(ticks: list[FeedbackTick]) -> np.ndarray:
    """|u - (u_cmd + a^ - n^)| per tick and axis [m], shape (N, 2): the WBC's realisation error
    of the input seen by the discrete dynamics (tools.calibrate's budget)."""
    return np.array([[abs(r.u - (r.u_cmd + r.injected.a - r.injected.n))
                      for r in (t.axes[axis] for axis in AXES)] for t in ticks])
