"""``boundwalk recover``: finish the log of a run that was killed (SIGKILL, power loss).

Such a run leaves ``<out>.incomplete`` with a data.mcap that has no summary section (no index,
no statistics) and no summary.json. Everything the sequential reader finds is kept: the MCAP is
rewritten with an index and a ``/status`` record ``killed``, summary.json is computed from its
ticks by the same checks as a run's, the recording rebuilt, and the directory moved to ``<out>``.
``boundwalk check`` then still calls it incomplete: recovery restores a log, not a verdict.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from scenarios.logcheck import IncompleteLogError, recomputed_certificate, resolved_of
from scenarios.runlog.mcap import reindex
from scenarios.runlog.rerun import write_rrd
from scenarios.runlog.rundir import (
    RunDirError,
    RunLock,
    final_dir,
    move_into_place,
    staging_dir,
)
from scenarios.runlog.summary import write_summary
from scenarios.runlog.ticks import axis_arrays, read_feedback
from scenarios.spec import AXES

__all__ = ["recover"]

KILLED = "killed before it ended (no end record); recovered by `boundwalk recover`"


def recover(path: str | Path, force: bool = False) -> tuple[dict, Path]:
    """Recover the killed run of ``path`` (its ``--out`` or its ``.incomplete`` directory);
    return its new summary and the run directory."""
    out = final_dir(Path(path))
    staging = staging_dir(out)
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
        ticks, _note = read_feedback(staging)
        if not ticks:
            raise IncompleteLogError(f"{staging / 'data.mcap'}: no feedback tick was logged")
        a, b = cert.model.discretise(cert.tau)
        names = ("x", "x_ref", "u", "u_ref", "x_ref_next")
        axis_logs = {axis: dict(zip(names, axis_arrays(ticks, axis, a, b), strict=True))
                     for axis in AXES}
        status = {"status": "killed", "ticks": len(ticks), "n_ticks": sc.n_ticks,
                  "fell": False, "error": KILLED, "signal": "", "t": len(ticks) * sc.tau}
        reindex(staging / "data.mcap", status)
        summary = write_summary(staging, SimpleNamespace(cert=cert), axis_logs, {
            "status": "killed", "ticks": len(ticks), "error": KILLED, "recovered": True})
        if sc.record.rerun:
            write_rrd(staging)
        return summary, move_into_place(staging, out)
