"""Run a campaign: expand it, skip the runs already complete, run the rest on an engine, and
write the table, campaign.json and the figures.

Layout of ``out`` (default ``logs/<campaign>``)::

    campaign.toml            the campaign as run: base, fixed changes, each axis's value per run
                             (combine = "zip"; `boundwalk sweep` re-runs it)
    runs/<id>/               a normal run directory (``boundwalk check`` re-checks it alone),
                             plus input.toml (the scenario asked for) and campaign-row.json
    results.parquet, results.csv, campaign.json, figures/*.png

A run is complete when its campaign-row.json has the key (the hash of its scenario) of this
campaign and status ``ok`` (with its summary.json) or ``refused`` (the certificate refused the
scenario); a re-run skips it, and re-does every other (an interrupted, crashed, failed or
timed-out run) from an empty directory.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenarios.campaign import engines
from scenarios.campaign.results import flatten, summarise, write_table
from scenarios.campaign.spec import Campaign, CampaignError, RunSpec, expand, scenario_hash
from scenarios.campaign.worker import RunTask, read_row

__all__ = ["CampaignResult", "run_campaign"]


@dataclass
class CampaignResult:
    """Rows (table form, in the campaign's order) and the campaign.json content."""

    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    figures: list[Path] = field(default_factory=list)


def _toml_value(value: Any) -> str:
    """A TOML value of a scalar or a list of them (their JSON text is valid TOML)."""
    return json.dumps(value)


def _campaign_toml(campaign: Campaign, axes: dict[str, list]) -> str:
    base = str(Path(campaign.base).resolve()) if campaign.base.endswith(".toml") else campaign.base
    lines = [f"name = {_toml_value(campaign.name)}", f"base = {_toml_value(base)}",
             'combine = "zip"  # one value per run, in order',
             f"uncertified = {_toml_value(campaign.uncertified)}", "", "[set]"]
    lines += [f"{_toml_value(k)} = {_toml_value(v)}" for k, v in campaign.fixed.items()]
    lines += ["", "[axes]"] + [f"{_toml_value(k)} = {_toml_value(v)}" for k, v in axes.items()]
    return "\n".join(lines) + "\n"


def _complete(run: RunSpec, run_dir: Path) -> dict | None:
    row = read_row(run_dir)
    if row and row.get("key") == scenario_hash(run.text) and (
            row.get("status") == "refused"
            or (row.get("status") == "ok" and (run_dir / "summary.json").exists())):
        return row
    return None


class _Bar:
    """Runs done, failures and the ETA (tqdm); silent when quiet."""

    def __init__(self, total: int, done: int, failures: int, quiet: bool):
        from tqdm import tqdm

        self.failures = failures
        self.bar = None if quiet else tqdm(total=total, initial=done, unit="run",
                                           file=sys.stderr, dynamic_ncols=True)
        self._show()

    def _show(self) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"failures {self.failures}")

    def update(self, row: dict) -> None:
        self.failures += not row.get("passed")
        if self.bar is not None:
            self.bar.update(1)
            self._show()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _occupancy(rows: dict, tasks: list[RunTask], workers: int, wall: float) -> float | None:
    spent = [rows[t.run_id].get("wall_s") for t in tasks if t.run_id in rows]
    spent = [w for w in spent if w is not None and w == w]
    slots = min(workers, len(tasks)) * wall
    return sum(spent) / slots if spent and slots > 0 else None


def run_campaign(campaign: Campaign, out: str | Path | None = None, engine: str = "local",
                 workers: int | None = None, address: str | None = None,
                 timeout: float | None = None, quiet: bool = False, worst: int = 5,
                 figures: bool = True) -> CampaignResult:
    """Run every run of ``campaign`` not already complete in ``out``; the results of all."""
    if engine not in engines.ENGINES:
        raise CampaignError(f"engine: {engine!r} is not one of {', '.join(engines.ENGINES)}")
    if workers is not None and workers < 1:
        raise CampaignError(f"workers: {workers!r}; valid: an integer >= 1")
    if timeout is not None and not timeout > 0:
        raise CampaignError(f"timeout: {timeout!r}; valid: seconds > 0")
    runs = expand(campaign)
    if not runs:
        raise CampaignError("axes: the campaign has no run")
    out = Path(out) if out else Path("logs") / campaign.name
    (out / "runs").mkdir(parents=True, exist_ok=True)
    axes = list(campaign.axes)
    if "tau" not in axes and runs[0].params.get("tau") is not None:
        axes.append("tau")
    (out / "campaign.toml").write_text(_campaign_toml(campaign, {
        a: [r.params.get(a) for r in runs] for a in axes}))
    rows: dict[str, dict] = {}
    tasks = []
    for run in runs:
        run_dir = out / "runs" / run.run_id
        done = _complete(run, run_dir)
        if done is not None:
            rows[run.run_id] = done
        else:
            tasks.append(RunTask(run.run_id, scenario_hash(run.text), run.text, run.params,
                                 str(run_dir), timeout, campaign.uncertified))
    n_workers = workers or engines.default_workers()
    bar = _Bar(len(runs), len(rows), sum(not r.get("passed") for r in rows.values()), quiet)

    def on_done(row: dict) -> None:
        rows[row["run_id"]] = row
        bar.update(row)

    start = time.perf_counter()
    try:
        if engine == "ray":
            ready = engines.run_ray(tasks, workers, address, on_done)
        else:
            ready = engines.run_local(tasks, n_workers, on_done)
    finally:
        bar.close()
    end = time.perf_counter()
    wall, runs_wall = end - start, end - ready
    table = [flatten(rows[r.run_id], axes) for r in runs if r.run_id in rows]
    write_table(table, out)
    info = {"name": campaign.name, "base": campaign.base, "axes": axes, "engine": engine,
            "workers": n_workers if engine == "local" or not address else None,
            "address": address, "ran": len(tasks), "skipped": len(runs) - len(tasks),
            "wall_s": wall, "engine_start_s": ready - start, "runs_wall_s": runs_wall,
            # throughput of the runs: from the engine ready (a local Ray's start excluded)
            "runs_per_minute": 60.0 * len(tasks) / runs_wall if tasks else None,
            # the share of the workers' time spent in runs (1: the engine adds no idle time)
            "worker_occupancy": _occupancy(rows, tasks, n_workers, runs_wall),
            "out": str(out)}
    summary = summarise(table, info, out, worst)
    drawn = []
    if figures:
        from scenarios.campaign.figures import draw_all

        drawn = draw_all(table, axes, out)
    return CampaignResult(table, summary, drawn)

