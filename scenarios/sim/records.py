"""The MuJoCo loop's per-step records, in buffers allocated once: the timings and realisation
figures of every 1 ms step (:class:`StepStats`, summarised when the run ends) and the /wbc
message of each feedback period (:class:`WbcLog`, one JSON message per period).

Both are written every step of a 1 kHz loop: a step fills one row of a preallocated array and
the derived figures (the realisation error, the true CoP's gap) are computed over all rows at
the end, with the same elementwise operations the loop did before (the same bits).
"""

from __future__ import annotations

import math

import numpy as np

from scenarios.runlog.mcap import McapLog


class StepStats:
    """Per-step timings [us] and realisation figures [m], preallocated for the whole run.

    A row per step: the four timings, the true CoP's margin, then the realised cCoP, the cCoP
    the WBC was handed, the model error n^ and the true CoP (2 each); ``cop_err`` is
    max |p_c - (p_wbc - n^)| and ``cop_gap`` max |CoP - p_c| over the axes, both computed on
    demand from those columns.
    """

    TIMES = ("wbc_us", "tick_us", "mj_us", "log_us")
    MARGIN = 4
    PC, P_WBC, N, COP = slice(5, 7), slice(7, 9), slice(9, 11), slice(11, 13)

    def __init__(self, n_steps: int, wall: float):
        self.per_step = np.zeros((n_steps + 1, 13))
        self.steps = 0  # filled rows
        self.mpc_us: list[float] = []  # one per MPC re-plan
        self.fell = False
        self.interrupted = False
        self.wall = wall  # the loop's start, the progress bar's too (the same factor)
        self.sim_time = 0.0
        self.sync_us = 0.0  # ending the chunk and flushing the file, at every tick
        self.syncs = 0

    def record(self, k: int, wbc_us: float, tick_us: float, mj_us: float, log_us: float,
               margin: float, pc: np.ndarray, p_wbc: np.ndarray, n_now: np.ndarray,
               cop: np.ndarray) -> None:
        row = self.per_step[k]
        row[:5] = wbc_us, tick_us, mj_us, log_us, margin
        row[5:7] = pc
        row[7:9] = p_wbc
        row[9:11] = n_now
        row[11:13] = cop
        self.steps = k + 1

    def _rows(self) -> np.ndarray:
        return self.per_step[:max(self.steps, 1)]  # at least one row, so that medians exist

    def column(self, name: str) -> np.ndarray:
        """One recorded series: a timing, ``cop_margin``, ``cop_err`` or ``cop_gap``."""
        rows = self._rows()
        if name in self.TIMES:
            return rows[:, self.TIMES.index(name)]
        if name == "cop_margin":
            return rows[:, self.MARGIN]
        pc = rows[:, self.PC]
        if name == "cop_err":
            return np.abs(pc - (rows[:, self.P_WBC] - rows[:, self.N])).max(axis=1)
        if name == "cop_gap":
            return np.abs(rows[:, self.COP] - pc).max(axis=1)
        raise KeyError(name)


class WbcLog:
    """The WBC's per-step status, times, commanded and realised cCoP, the true CoP, and the true
    state (2, n) at the step's start t - h, written as one /wbc message per feedback period
    (arrays, one entry per 1 ms step, t its end).

    The numbers of a period go to preallocated rows (``rows`` steps at most, then a flush is
    due) and become JSON once, at the flush: the message is the one a list per field gave.
    Write a step's state straight into :meth:`next_x` before :meth:`add`.
    """

    FIELDS = ("t", "status", "qp_us", "tick_us", "pc_cmd", "n", "pc_realised", "cop",
              "cop_margin", "stance", "x")

    def __init__(self, rows: int, state_dim: int):
        # t, qp_us, tick_us, cop_margin, then pc_cmd, n, pc_realised, cop (2 each)
        self.num = np.zeros((rows, 12))
        self.x = np.zeros((rows, 2, state_dim))
        self.status: list[str] = []
        self.stance: list[tuple[str, ...]] = []

    @property
    def n(self) -> int:
        """Steps held since the last flush."""
        return len(self.status)

    def next_x(self) -> np.ndarray:
        """The (2, n) row the next :meth:`add` logs as the step's state."""
        return self.x[self.n]

    def add(self, t, out, p_cmd, n_now, pc, cop, margin, stance) -> None:
        row = self.num[self.n]
        row[:4] = t, out.qp_solve_us, out.tick_us, margin
        row[4:6] = p_cmd
        row[6:8] = n_now
        row[8:10] = pc
        row[10:12] = cop
        self.status.append(out.status)
        self.stance.append(stance)

    def message(self) -> dict:
        """The period's /wbc message (plain JSON types)."""
        n = self.n
        num = self.num[:n]
        cols = num[:, :4].T.tolist()
        return {"t": cols[0], "status": self.status, "qp_us": cols[1], "tick_us": cols[2],
                "pc_cmd": num[:, 4:6].tolist(), "n": num[:, 6:8].tolist(),
                "pc_realised": num[:, 8:10].tolist(), "cop": num[:, 10:12].tolist(),
                # strict JSON: no sole loaded (a fall) has no margin
                "cop_margin": [m if math.isfinite(m) else None for m in cols[3]],
                "stance": self.stance, "x": self.x[:n].tolist()}

    def flush(self, mcap: McapLog) -> None:
        if self.status:
            num, x = self.num[:self.n], self.x[:self.n]
            # the margin (column 3) is made strict by message() itself (no sole loaded: None)
            finite = bool(np.isfinite(num[:, :3]).all() and np.isfinite(num[:, 4:]).all()
                          and np.isfinite(x).all())
            msg = self.message()
            mcap.write("/wbc", msg["t"][0], msg, raw=True, finite=finite)
            self.status, self.stance = [], []

