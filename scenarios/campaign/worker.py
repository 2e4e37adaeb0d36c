"""One run of a campaign, isolated: a forked child runs it, the caller records what happened.

:func:`execute` is what every engine calls (a process-pool worker, a Ray task): it forks a
child that runs the scenario into its run directory and derives the run's result row, and waits
at most the timeout. A scenario the certificate refuses (a ``BoundwalkError``: no gains, a
tube wider than the foot) is recorded as ``refused``, a child that raises anything else as
``error``, one that dies (a signal, a segfault) as ``crashed``, one that overruns as
``timeout`` (killed); none of these stops the other runs. The row is written beside the run as
``campaign-row.json``: it marks the run complete (for resuming) when its status is ``ok`` or
``refused``.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import shutil
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller.errors import BoundwalkError
from scenarios import schema

__all__ = ["COMPLETE", "INPUT_FILE", "ROW_FILE", "STATUSES", "RunTask", "execute", "failure_row",
           "read_row", "result_row"]

ROW_FILE = "campaign-row.json"
INPUT_FILE = "input.toml"  # the scenario the campaign asked for (runner writes scenario.toml)
STATUSES = ("ok", "refused", "error", "timeout", "crashed")
COMPLETE = ("ok", "refused")  # what a re-run keeps (the others are redone)


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run: picklable, independent of the driver's memory."""

    run_id: str
    key: str  # sha256 of ``text``
    text: str  # the scenario's TOML
    params: dict[str, Any]
    run_dir: str
    timeout: float | None = None
    uncertified: bool = False  # run it outside its envelope, marked (scenarios.envelope)


def _base_row(task: RunTask, status: str, error: str = "") -> dict[str, Any]:
    return {"run_id": task.run_id, "key": task.key, "status": status, "error": error,
            "params": dict(task.params)}


def failure_row(task: RunTask, status: str, error: str, wall_s: float = math.nan) -> dict:
    """The row of a run that did not finish: not passed, every measure NaN."""
    row = _base_row(task, status, error)
    row.update({"passed": False, "fell": False, "assumption_violations": 0,
                "bound_violations": 0, "variables": {}, "wbc_error_max_m": math.nan,
                "wbc_error_t_s": math.nan, "wbc_budget_m": math.nan,
                "wbc_error_ratio": math.nan, "w_perp_max_m": math.nan,
                "w_perp_peak_m": math.nan, "envelope_certified": False, "steps": 0,
                "wall_s": wall_s,
                "cpu_s": math.nan, "real_time_factor": math.nan, "between_violations": math.nan,
                "between_assumption_violations": math.nan, "between_deviation_max_m": math.nan,
                "between_deviation_m": math.nan, "between_impulse_max_m_s": math.nan,
                "between_impulse_m_s": math.nan, "between": {}})
    return row


def wbc_error(run_dir: Path) -> tuple[float, float]:
    """The largest realised WBC error |u - (u_cmd + a^ - n^)| over ticks and axes [m] of a
    run's log, and the time of its tick [s] (``scenarios.runlog.ticks.zoh_error``)."""
    from scenarios.runlog.ticks import read_feedback, zoh_error

    ticks, _ = read_feedback(run_dir)
    if not ticks:
        return math.nan, math.nan
    err = zoh_error(ticks)
    i = int(np.nanargmax(err.max(axis=1)))
    return float(err[i].max()), float(ticks[i].t)


def w_perp_max(run_dir: Path) -> float:
    """The largest component of the residual orthogonal to B over a run's ticks and axes [m]
    (``controller.certificate.check_axis``); NaN for a run without a closed period."""
    from controller.certificate import check_axis
    from scenarios.logcheck import certificate_of
    from scenarios.runlog.ticks import axis_arrays
    from scenarios.spec import AXES

    cert, fb = certificate_of(run_dir)
    if not fb:
        return math.nan
    a, b = cert.model.discretise(cert.tau)
    checks = [check_axis(cert, *axis_arrays(fb, axis, a, b)) for axis in AXES]
    return max(float(np.abs(c.w_perp).max(initial=0.0)) for c in checks)


def result_row(task: RunTask, summary: dict, wall_s: float) -> dict[str, Any]:
    """The row of a finished run from its summary and its log."""
    run_dir = Path(task.run_dir)
    resolved = schema.load(run_dir / "scenario.toml")
    budget = resolved.certificate.wbc_budget
    err, t_err = wbc_error(run_dir)
    row = _base_row(task, "ok")
    variables = {k: {"utilisation": float(v["utilisation"]), "violations": int(v["violations"])}
                 for k, v in summary.get("variables", {}).items()}
    row.update(_between(run_dir, resolved))
    row.update({
        "passed": bool(summary["passed"]), "fell": bool(summary.get("fell", False)),
        "assumption_violations": int(summary.get("assumption_violations", 0)),
        "bound_violations": int(summary.get("bound_violations", 0)),
        "variables": variables, "wbc_error_max_m": err, "wbc_error_t_s": t_err,
        "wbc_budget_m": float(budget) if budget is not None else math.nan,
        "wbc_error_ratio": err / budget if budget else math.nan,
        "w_perp_max_m": _or_nan(w_perp_max, run_dir),
        "w_perp_peak_m": float(resolved.certificate.w_perp or 0.0),
        "envelope_certified": bool((summary.get("envelope") or {}).get("certified", False)),
        "steps": int(summary.get("steps", 0)), "wall_s": wall_s,
        **_true_cop(summary),
        "real_time_factor": float(summary.get("timing", {}).get("real_time_factor", math.nan)),
    })
    if summary.get("error"):
        row["error"] = str(summary["error"])
    return row


def _true_cop(summary: dict) -> dict[str, float]:
    """The true CoP's figures of a MuJoCo run's summary (NaN for runs without them)."""
    tc = summary.get("true_cop") or {}
    low = tc.get("margin_min_m")
    return {"cop_margin_min_m": float(low) if low is not None else
            (-math.inf if tc else math.nan),
            "cop_violations": float(tc.get("violations", math.nan)),
            "cop_edge_steps": float(tc.get("edge_steps", math.nan)),
            "cop_gap_max_m": float(tc.get("gap_max_m", math.nan))}


def _or_nan(measure, run_dir: Path) -> float:
    from scenarios.logcheck import IncompleteLogError

    try:
        return measure(run_dir)
    except IncompleteLogError:
        return math.nan


def _between(run_dir: Path, resolved) -> dict[str, Any]:
    """The 1 ms check of a MuJoCo run (``scenarios.between``): its violations, assumption
    violations and utilisation per variable; NaN where it does not apply (the linear plant,
    Pd->XP) or the run ended early."""
    from scenarios.between import write_between
    from scenarios.logcheck import IncompleteLogError

    none = {"between_violations": math.nan, "between_assumption_violations": math.nan,
            "between_deviation_max_m": math.nan, "between_deviation_m": math.nan,
            "between_impulse_max_m_s": math.nan, "between_impulse_m_s": math.nan,
            "between": {}}
    if resolved.plant != "mujoco" or resolved.model == "pdxp":
        return none
    try:
        result = write_between(run_dir)
    except IncompleteLogError:
        return none
    return {"between_violations": sum(v["violations"] for v in result.variables.values()),
            "between_assumption_violations": result.assumption_violations,
            "between_deviation_max_m": result.deviation_max,
            "between_deviation_m": result.deviation,
            "between_impulse_max_m_s": result.impulse_max,
            "between_impulse_m_s": result.impulse,
            "between": {k: v["utilisation"] for k, v in result.variables.items()}}


def _write_row(run_dir: Path, row: dict) -> None:
    tmp = run_dir / (ROW_FILE + ".tmp")
    tmp.write_text(json.dumps(row, indent=1, default=float))
    tmp.replace(run_dir / ROW_FILE)


def read_row(run_dir: Path) -> dict | None:
    """A run directory's row, or None when there is none (or it is unreadable)."""
    try:
        return json.loads((Path(run_dir) / ROW_FILE).read_text())
    except (OSError, ValueError):
        return None


def _child(task: RunTask) -> None:
    """Run the scenario (in the forked child) and write its row; an exception is a row too."""
    run_dir = Path(task.run_dir)
    start, cpu = time.perf_counter(), time.process_time()
    try:
        from scenarios.runner import run

        scenario = schema.resolve(tomllib.loads(task.text))
        # the campaign owns its run directories: an earlier attempt's (even a killed one's
        # staging directory) is replaced
        summary = run(scenario, run_dir, quiet=True, force=True,
                      uncertified=task.uncertified)
        row = result_row(task, summary, time.perf_counter() - start)
    except Exception as exc:  # recorded as the run's result; the campaign goes on
        message = " ".join(f"{type(exc).__name__}: {exc}".split())
        # a scenario the certificate refuses (BoundwalkError) is a result, not a fault
        status = "refused" if isinstance(exc, BoundwalkError) else "error"
        row = failure_row(task, status, message, time.perf_counter() - start)
    row["cpu_s"] = time.process_time() - cpu
    run_dir.mkdir(parents=True, exist_ok=True)  # a run refused at set-up leaves none
    _write_row(run_dir, row)


def warm(plant: str) -> None:
    """Import the stack once per worker, so that each forked run starts at once."""
    import scenarios.runner

    if plant == "mujoco":
        import scenarios.sim.plant  # noqa: F401  (MuJoCo, Pinocchio, the WBC)


def execute(task: RunTask) -> dict[str, Any]:
    """Run one task in a forked child within ``task.timeout`` seconds; its row, whatever
    happened. An incomplete run directory left by an earlier attempt is cleared first."""
    run_dir = Path(task.run_dir)
    if run_dir.exists():
        shutil.rmtree(run_dir)
    warm(tomllib.loads(task.text).get("plant", "mujoco"))
    proc = multiprocessing.get_context("fork").Process(target=_child, args=(task,),
                                                        name=f"run-{task.run_id}")
    start = time.perf_counter()
    proc.start()
    proc.join(task.timeout)
    wall = time.perf_counter() - start
    if proc.is_alive():
        proc.kill()
        proc.join()
        row = failure_row(task, "timeout", f"killed after {task.timeout:g} s", wall)
    elif proc.exitcode != 0:
        how = f"signal {-proc.exitcode}" if proc.exitcode < 0 else f"exit code {proc.exitcode}"
        row = failure_row(task, "crashed", f"the run's process died ({how})", wall)
    else:
        row = read_row(run_dir) or failure_row(task, "crashed", "no result row", wall)
    run_dir.mkdir(parents=True, exist_ok=True)  # a child that died may have left none
    (run_dir / INPUT_FILE).write_text(task.text)  # the scenario asked for, whatever happened
    if row["status"] != "ok" or not (run_dir / ROW_FILE).exists():
        _write_row(run_dir, row)
    return row
