"""``boundwalk compare RUN_A RUN_B [...]``: runs side by side, each re-checked from its own log.

Per variable and run: the max error, the bound, the utilisation and the violations (the verdict of
:func:`scenarios.logcheck.check_run`, never a summary's); per run: the verdict, a fall, the
assumption violations, the WBC's largest realisation error against its budget and the loop's
real-time factor. One figure draws every error over time against each run's bound. With a
campaign (``boundwalk sweep``'s directory) each run's utilisations are placed in the campaign's
distribution. ``--rrd`` writes one Rerun file holding each run as a recording of the same
application, so the viewer scrubs them together.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.errors import BoundwalkError
from scenarios import exits

__all__ = ["CompareError", "RunView", "add_commands", "campaign_percentiles", "cmd_compare",
           "load_runs", "percentile_of"]


class CompareError(BoundwalkError):
    """A run or campaign directory that cannot be compared."""


@dataclass
class RunView:
    """One run as compared: ``label`` (A, B, ...), its directory, the check's verdict, its
    summary.json (``{}`` if absent), its error series and its WBC error against the budget."""

    label: str
    path: Path
    result: object  # scenarios.logcheck.CheckResult
    summary: dict
    series: list  # scenarios.runlog.series.Series
    wbc_error_max: float
    wbc_budget: float

    @property
    def real_time_factor(self) -> float:
        return float(self.summary.get("timing", {}).get("real_time_factor", math.nan))


LABEL = 22  # width of the table's first column


def _label(i: int) -> str:
    return chr(ord("A") + i) if i < 26 else f"R{i}"


def _run_dirs(paths: list[Path]) -> list[Path]:
    """Each path a run directory; a sweep directory stands for its ``tau-*ms`` runs."""
    out = []
    for path in map(Path, paths):
        if not path.is_dir():
            raise CompareError(f"{path}: no such run directory")
        subs = sorted(p for p in path.glob("tau-*ms") if p.is_dir())
        if (path / "results.csv").exists() and not (path / "data.mcap").exists():
            raise CompareError(f"{path}: a campaign directory, not a run; give it as "
                               f"--campaign, or name its runs ({path / 'runs'}/<id>)")
        out += subs if subs and not (path / "data.mcap").exists() else [path]
    return out


def load_runs(paths: list[Path]) -> list[RunView]:
    """Check each run and derive what the table and the figure show."""
    from scenarios.logcheck import check_run, recomputed_certificate, resolved_of
    from scenarios.runlog.series import error_series
    from scenarios.runlog.ticks import read_feedback, zoh_error

    runs = []
    for i, path in enumerate(_run_dirs(paths)):
        result = check_run(path)
        resolved = resolved_of(path)
        cert = recomputed_certificate(resolved)
        ticks, _ = read_feedback(path)
        summary_path = path / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
        budget = float(resolved.certificate.wbc_budget)
        err = float(zoh_error(ticks).max()) if ticks else math.nan
        runs.append(RunView(_label(i), path, result, summary, error_series(cert, ticks), err,
                            budget))
    return runs


def _num(value: float, fmt: str = ".4g") -> str:
    return "nan" if value is None or not math.isfinite(value) else format(value, fmt)


def _verdict(result) -> str:
    if result.passed:
        return "passed"
    return "FAILED" if result.violated or result.fell else "INCOMPLETE"


def print_table(runs: list[RunView]) -> None:
    """The variables of every run side by side, then each run's verdict, WBC error and RTF."""
    from scenarios.logcheck import LEGEND
    from scenarios.runlog.series import unit_of

    for run in runs:
        print(f"{run.label}: {run.path}")
    keys = []
    for run in runs:
        keys += [k for k in run.result.variables if k not in keys]
    head = f"{'variable':<{LABEL}}{'unit':>5}"
    for run in runs:
        head += f" |{'max error ' + run.label:>12}{'bound ' + run.label:>11}" \
                f"{'util ' + run.label:>8}{'viol ' + run.label:>7}"
    print(head)
    for key in keys:
        line = f"{key:<{LABEL}}{unit_of(key):>5}"
        for run in runs:
            v = run.result.variables.get(key)
            line += " |" + (f"{_num(v['max_error']):>12}{_num(v['bound']):>11}"
                            f"{_num(v['utilisation'], '.3f'):>8}{v['violations']:>7d}"
                            if v else f"{'-':>12}{'-':>11}{'-':>8}{'-':>7}")
        print(line)
    rows = [("verdict", "", lambda r: _verdict(r.result)),
            ("fell", "", lambda r: "yes" if r.result.fell else "no"),
            ("assumption violations", "", lambda r: str(r.result.assumption_violations)),
            ("WBC error max", "m", lambda r: _num(r.wbc_error_max)),
            ("WBC budget", "m", lambda r: _num(r.wbc_budget)),
            ("WBC error / budget", "1", lambda r: _num(r.wbc_error_max / r.wbc_budget, ".3f")
             if r.wbc_budget > 0 else "-"),
            ("real-time factor", "1", lambda r: _num(r.real_time_factor, ".2f"))]
    for name, unit, value in rows:
        print((f"{name:<{LABEL}}{unit:>5}"
               + "".join(f" |{value(r):>12}{'':26}" for r in runs)).rstrip())
    print(LEGEND + "; WBC error: max |u - (u_cmd + a^ - n^)| over the ticks (its budget is in "
          "u_peak); real-time factor of the loop (summary.json)")


def percentile_of(value: float, population: list[float]) -> float:
    """Share of ``population`` (finite values) at or below ``value``, in percent."""
    finite = [p for p in population if p is not None and math.isfinite(p)]
    if not finite or value is None or not math.isfinite(value):
        return math.nan
    return 100.0 * sum(p <= value for p in finite) / len(finite)


def _campaign_rows(campaign: Path) -> list[dict]:
    """The campaign's table (results.csv), only the runs that finished (status ok)."""
    table = Path(campaign) / "results.csv"
    if not Path(campaign).is_dir():
        raise CompareError(f"{campaign}: no such campaign directory")
    if not table.exists():
        raise CompareError(f"{campaign}: not a campaign directory (no results.csv; "
                           "`boundwalk sweep` writes it)")
    with open(table, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r.get("status") == "ok"]
    if not rows:
        raise CompareError(f"{table}: no finished run (status ok) to compare with")
    return rows


def _float(text: str | None) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def campaign_percentiles(runs: list[RunView], campaign: Path) -> dict[str, dict]:
    """Per variable (and ``utilisation_max``): the campaign's median and max utilisation and
    each run's percentile in it ({key: {"median", "max", label: percentile}})."""
    rows = _campaign_rows(campaign)
    keys = sorted({c.split(".", 1)[1] for c in rows[0] if c.startswith("utilisation.")})
    out = {}
    for key in [*keys, "utilisation_max"]:
        column = "utilisation_max" if key == "utilisation_max" else f"utilisation.{key}"
        population = [_float(r.get(column)) for r in rows]
        finite = [p for p in population if math.isfinite(p)]
        entry = {"median": float(np.median(finite)) if finite else math.nan,
                 "max": max(finite) if finite else math.nan}
        for run in runs:
            utils = {k: v["utilisation"] for k, v in run.result.variables.items()}
            mine = max(utils.values(), default=math.nan) if key == "utilisation_max" \
                else utils.get(key, math.nan)
            entry[run.label] = percentile_of(mine, population)
        out[key] = entry
    return out


def print_campaign(runs: list[RunView], campaign: Path, table: dict[str, dict]) -> None:
    n = len(_campaign_rows(campaign))
    print(f"in campaign {campaign} ({n} finished runs): percentile of each utilisation "
          "(share of the campaign's runs at or below it)")
    print(f"{'variable':<16}{'median':>9}{'max':>9}" + "".join(f"{'pct ' + r.label:>9}"
                                                                for r in runs))
    for key, e in table.items():
        print(f"{key:<16}{_num(e['median'], '.3f'):>9}{_num(e['max'], '.3f'):>9}"
              + "".join(f"{_num(e[r.label], '.0f'):>9}" for r in runs))


def write_rrd(runs: list[RunView], out: Path) -> Path:
    """One .rrd with every run as a recording of application ``boundwalk`` (recording id: the
    label and the run's name), merged by Rerun's own ``rrd merge``."""
    import subprocess
    import tempfile

    import rerun as rr

    from scenarios.runlog.rerun import APPLICATION, log_run

    with tempfile.TemporaryDirectory() as tmp:
        parts = []
        for run in runs:
            part = Path(tmp) / f"{run.label}.rrd"
            rec = rr.RecordingStream(APPLICATION, recording_id=f"{run.label}-{run.path.name}")
            rec.save(str(part))
            log_run(rec, run.path)
            rec.flush()
            rec.disconnect()
            parts.append(str(part))
        done = subprocess.run([str(Path(sys.executable).parent / "rerun"), "rrd", "merge",
                               *parts, "-o", str(out)], capture_output=True, text=True)
        if done.returncode:
            last = (done.stderr.strip().splitlines() or ["no message"])[-1]
            raise CompareError(f"rerun rrd merge failed (exit {done.returncode}): {last}")
    return out


def cmd_compare(args) -> int:
    """Table, figure, optional campaign placement and .rrd; exit as ``boundwalk check``."""
    from scenarios.figures.compare import draw_compare

    if args.campaign is not None:
        _campaign_rows(args.campaign)  # refused before anything is printed
    runs = load_runs(args.runs)
    print_table(runs)
    if args.campaign is not None:
        print_campaign(runs, args.campaign, campaign_percentiles(runs, args.campaign))
    out = Path(args.out) if args.out else Path("logs") / f"compare-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    print(f"figure: {draw_compare(runs, out / 'compare.png')}")
    if args.rrd:
        rrd = write_rrd(runs, out / "compare.rrd")
        print(f"recording: {rrd}  (open: rerun {rrd})")
    if any(r.result.violated or r.result.fell for r in runs):
        return exits.FAILED
    for run in runs:
        if run.result.incomplete:
            print(f"boundwalk: incomplete log: {run.path}: {run.result.incomplete}",
                  file=sys.stderr)
            return exits.BAD_INPUT
    return exits.OK


def add_commands(sub) -> None:
    """Register ``compare`` on an argparse subparsers object."""
    p = sub.add_parser(
        "compare", help="runs side by side: every variable, the WBC error, RTF; one figure",
        epilog=f"{exits.EPILOG} (in any of the runs). Example: boundwalk compare logs/stand-a "
               "logs/stand-b --campaign logs/my-campaign --rrd")
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                   help="run directories (a sweep's directory stands for its tau-* runs)")
    p.add_argument("--campaign", type=Path, metavar="DIR",
                   help="a `boundwalk sweep` directory: place each run in its distribution")
    p.add_argument("--out", help="where compare.png (and compare.rrd) go (default "
                   "logs/compare-<timestamp>)")
    p.add_argument("--rrd", action="store_true",
                   help="also write compare.rrd: each run a recording of one application")
    p.set_defaults(func=cmd_compare)
