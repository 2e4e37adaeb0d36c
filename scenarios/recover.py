"""``boundwalk recover``: finish the log of a run that was killed (SIGKILL, power loss).

Such a run leaves ``<out>.incomplete`` with a data.mcap that has no summary section (no index,
no statistics) and no summary.json. Everything the sequential reader finds is kept: the MCAP is
rewritten with an index and a ``/status`` record ``killed``, summary.json is computed from its
ticks by the same checks as a run's, the recording rebuilt, and the directory moved to ``<out>``.
``boundwalk check`` then still calls it incomplete: recovery restores a log, not a verdict.
A damaged chunk loses its own messages only: the intact ones after it are kept, and the summary
names the damage. A finished run gets what it may lack made again: its recording if it failed to
build, its MCAP index if only that was cut or damaged.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

from scenarios.logcheck import (
    IncompleteLogError,
    check_ticks,
    recomputed_certificate,
    resolved_of,
)
from scenarios.runlog.mcap import read_contents, reindex
from scenarios.runlog.rerun import build_recording
from scenarios.runlog.rundir import (
    RunDirError,
    RunLock,
    final_dir,
    move_into_place,
    staging_dir,
)
from scenarios.runlog.summary import amend_summary, write_summary
from scenarios.runlog.ticks import FEEDBACK_TOPIC, FeedbackTick

__all__ = ["recover"]

KILLED = "killed before it ended (no end record); recovered by `boundwalk recover`"


def recover(path: str | Path, force: bool = False) -> tuple[dict, Path]:
    """Recover the killed run of ``path`` (its ``--out`` or its ``.incomplete`` directory);
    return its new summary and the run directory."""
    out = final_dir(Path(path))
    staging = staging_dir(out)
    if not staging.is_dir() and (out / "summary.json").is_file():
        with RunLock(out):
            finished = _finish(out)
        if finished is not None:
            return finished, out
    if not staging.is_dir() and not out.exists():
        raise RunDirError(f"{out}: no such run directory (and no {staging.name} of a killed run)")
    if not staging.is_dir():
        raise RunDirError(f"{staging}: no killed run to recover there (a run that ended, even "
                          "interrupted or crashed, needs no recovery)")
    with RunLock(out):  # refused while the run is alive: it is not killed, only running
        if out.exists() and (not out.is_dir() or any(out.iterdir())) and not force:
            raise RunDirError(f"{out}: exists and is not empty; --force to replace it with "
                              f"the recovered {staging.name}")
        if any(staging.glob("tau-*ms")):
            raise RunDirError(f"{staging}: a sweep; recovery takes one run (rerun the sweep)")
        for name in ("scenario.toml", "data.mcap"):
            if not (staging / name).exists():
                raise IncompleteLogError(f"{staging}: missing {name}, nothing to recover")
        sc = resolved_of(staging)
        cert = recomputed_certificate(sc)
        log = read_contents(staging / "data.mcap", [FEEDBACK_TOPIC])
        ticks = [FeedbackTick.from_message(m) for m in log.messages.get(FEEDBACK_TOPIC, [])]
        if not ticks:
            raise IncompleteLogError(f"{staging / 'data.mcap'}: no feedback tick was logged")
        error = KILLED + (f"; damaged records skipped: {'; '.join(log.damaged)}"
                          if log.damaged else "")
        status = {"status": "killed", "ticks": len(ticks), "n_ticks": sc.n_ticks,
                  "fell": False, "error": error, "signal": "",
                  "t": (ticks[-1].tick + 1) * sc.tau}
        reindex(staging / "data.mcap", status)
        summary = write_summary(staging, SimpleNamespace(cert=cert), {}, {
            "status": "killed", "ticks": len(ticks), "error": error, "recovered": True,
            "damaged": log.damaged}, checked=check_ticks(cert, ticks))
        if sc.record.rerun:
            summary = amend_summary(staging, summary, recording=build_recording(staging))
        return summary, move_into_place(staging, out)


def _finish(out: Path) -> dict | None:
    """What a finished run may lack, made again: the index of a data.mcap whose summary section
    was cut or damaged (only if its data section is whole: rewriting it around a damaged chunk
    would hide the damage from ``check``), a recording that failed to build. Its summary, or
    None if there was nothing to do."""
    try:
        summary = json.loads((out / "summary.json").read_text())
    except ValueError:
        return None
    if not isinstance(summary, dict):
        return None
    done = None
    mcap = out / "data.mcap"
    if mcap.is_file():
        log = read_contents(mcap, [])
        if log.index and log.data_complete and not log.damaged:
            reindex(mcap)
            done = summary
    if summary.get("recording", {}).get("status") == "failed":
        done = amend_summary(out, summary, recording=build_recording(out))
    return done
