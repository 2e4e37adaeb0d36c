"""The report of one recorded run: ``boundwalk report logs/<run> [--out DIR]``.

From ``scenario.toml`` and ``data.mcap`` alone (written by ``scenarios.runner``), into
``logs/<run>/report/`` by default, each PNG with its numbers beside it (same stem, CSV or JSON):

- ``errors_vs_time``: every tracking error L x~ (and the input error u - u_ref) of each axis over
  time, inside its +- bound band (the certificate's bounds, eqs. 4.9-4.14); the state errors
  include the state after the last tick (``x_next``), as ``boundwalk check`` does, so the CSV's
  last row has no input error;
- ``fig5.10_cumulated_time``: the cumulated time spent at each error size relative to its bound
  (thesis Fig. 5.10): for each variable, the fraction of the run with |error| / bound >= s, for
  s in [0, 1] (1 at s = 0; 0 beyond the largest utilisation; a run within its certificate never
  exceeds s = 1);
- ``top_view``: a top view of the CoM, DCM and cCoP paths (realised, commanded and reference),
  with the footsteps and the nominal and tightened support polygons when the log has them
  (``/footsteps``, ``/supports`` topics of a MuJoCo run).

This module writes the files and offers the command; the numbers are computed in
``scenarios.figures.report_data``, drawn in ``scenarios.figures.report_draw``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from scenarios import exits
from scenarios.figures.report_data import (
    ReportError,
    cumulated_time,
    error_table,
    fig_5_10_data,
    load_run,
    top_view_data,
)
from scenarios.runlog.mcap import jsonable

__all__ = ["ReportError", "add_commands", "make_report"]


def _draw():
    """The drawing module, imported on first use: registering the command (every ``boundwalk``
    start-up) need not import matplotlib."""
    from scenarios.figures import report_draw

    return report_draw


def _write_json(path: Path, data: dict, indent: int | None = None) -> None:
    path.write_text(json.dumps(jsonable(data, finite=True), indent=indent, allow_nan=False))


def _errors_vs_time(run: dict, out: Path) -> list[Path]:
    png, csv_path = out / "errors_vs_time.png", out / "errors_vs_time.csv"
    draw = _draw()
    draw.save_png(draw.errors_vs_time(run), png)
    header, rows = error_table(run)
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return [png, csv_path]


def _figure_and_data(run: dict, out: Path, stem: str, data: dict, drawing: str,
                     indent: int | None) -> list[Path]:
    """``stem.png`` drawn by ``report_draw.<drawing>(run, data)`` and ``stem.json`` the data."""
    png, js = out / f"{stem}.png", out / f"{stem}.json"
    draw = _draw()
    draw.save_png(getattr(draw, drawing)(run, data), png)
    _write_json(js, data, indent=indent)
    return [png, js]


def make_report(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Write the report of ``run_dir`` into ``out_dir`` (default ``run_dir/report``); return
    the files written."""
    run = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "report"
    out.mkdir(parents=True, exist_ok=True)
    files = (_errors_vs_time(run, out)
             + _figure_and_data(run, out, "fig5.10_cumulated_time", fig_5_10_data(run),
                                "fig_5_10", indent=1)
             # the top view's paths are long: no indent
             + _figure_and_data(run, out, "top_view", top_view_data(run), "top_view", None))
    summary = {
        "run_dir": str(run["run_dir"]), "note": run["note"], "model": run["model"],
        "bounds": run["certificate"]["bounds"], "u_peak": run["certificate"]["u_peak"],
        "max_utilisation": {k: v["max_utilisation"] for k, v in cumulated_time(run).items()},
        "files": [p.name for p in files],
    }
    path = out / "report.json"
    _write_json(path, summary, indent=1)
    return [*files, path]


def _cmd_report(args: argparse.Namespace) -> int:
    try:
        files = make_report(args.run_dir, args.out)
    except ReportError as exc:
        print(f"boundwalk: cannot report: {exc}", file=sys.stderr)
        return 2
    note = json.loads(files[-1].read_text())["note"]
    if note:
        print(f"boundwalk: warning: {note}", file=sys.stderr)
    for p in files:
        print(p)
    return 0


def add_commands(sub) -> None:
    """Register ``boundwalk report`` on an argparse subparsers object."""
    p = sub.add_parser("report", help="plots of one recorded run: errors vs bounds (Fig. 5.10), "
                                      "top view", epilog=exits.EPILOG)
    p.add_argument("run_dir", type=Path, help="a run directory (logs/<run>)")
    p.add_argument("--out", type=Path, help="output directory (default <run_dir>/report)")
    p.set_defaults(func=_cmd_report)
