"""Calibrate an envelope's WBC budget: one cell per certified tau and speed class (and walking
direction, where the envelope splits them).

The calibration campaign (``scenarios.campaign.plans.calibration_campaign``) runs every cell's
sample with a provisional budget; from each run it keeps the per-run maxima of

- ``zoh``: the realised input's error seen by the discrete dynamics (added to u_peak, 3.36);
- ``impulse``: the integral over a period of the realised cCoP's departure from the period's
  input [m s] (the 1 ms check, ``controller.intersample``);
- ``w_perp``: the residual orthogonal to B;
- ``deviation``: the largest 1 ms departure (recorded; half of it is the instantaneous budget).

A cell's budget for each is the larger of its largest per-run maximum and the (1 - exceedance)
quantile of a Gumbel law fitted to the per-run maxima (the law of a maximum), or with a declared
``confidence`` that upper confidence limit of the quantile (parametric bootstrap: a fit to 10-30
maxima is uncertain, and its point estimate falls short of the true quantile about half the
time), fitted to the
corner runs and to the others apart and the larger taken (validated with one fit on the mixed
sample, the fast corners exceeded their zoh budget in 4 of 300 runs): a fresh run of
the cell exceeds it with probability about ``exceedance`` if the fit holds, and validation on
another sample says whether it does. The margin (budget / largest measured) is thus set by
the spread of the per-run maxima, not by a constant.

Within a tau, a faster speed class's budget is never below a slower one's (``_monotone``): the
faster class's walks also stop, slow down and land slowly, so whatever a slower walk's
touch-downs reach they can reach too. (Calibrated on 20 runs per cell, G1's fast class came out
at 3.7 mm, under its slow class's 5.7 mm, and its first validation found 4.6 mm there.)
"""

from __future__ import annotations

import hashlib
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import stats

from scenarios.envelope import Envelope

__all__ = ["MEASURES", "cell_budgets", "corner_check", "gumbel_budget", "write_envelope_budget"]

# budget entry -> the campaign row's per-run maximum
MEASURES = {"zoh": "wbc_error_max_m", "impulse": "between_impulse_max_m_s",
            "w_perp": "w_perp_max_m", "deviation": "between_deviation_max_m"}
MIN_RUNS = 5


def gumbel_budget(maxima: list[float], exceedance: float, confidence: float | None = None,
                  seed: int = 0, samples: int | None = None) -> dict[str, float]:
    """The budget of one measure from its per-run maxima: max(largest, Gumbel quantile).

    The quantile is the (1 - exceedance) one of the Gumbel law fitted to ``maxima`` (maximum
    likelihood). With ``confidence`` it is instead that upper confidence limit of the quantile,
    by a parametric bootstrap (``samples``, default ``BOOTSTRAP``, draws of the fitted law of the
    sample's size, each refitted; ``seed`` makes it reproducible): a fit to 10-30 maxima is
    uncertain, and its point estimate under-states the tail about half the time.
    """
    x = np.asarray([m for m in maxima if math.isfinite(m)], dtype=float)
    if x.size < MIN_RUNS:
        raise ValueError(f"runs: {x.size} usable runs in a cell; valid: at least {MIN_RUNS}")
    largest = float(x.max())
    if np.ptp(x) == 0.0:
        return {"budget": largest, "largest": largest, "loc": largest, "scale": 0.0}
    loc, scale = stats.gumbel_r.fit(x)
    quantile = float(stats.gumbel_r.ppf(1.0 - exceedance, loc, scale))
    fit = {"largest": largest, "loc": float(loc), "scale": float(scale), "quantile": quantile}
    if confidence is not None:
        fit["quantile_point"] = quantile
        quantile = fit["quantile"] = _quantile_ucl(x.size, loc, scale, exceedance, confidence,
                                                   seed, samples or BOOTSTRAP)
        fit["confidence"], fit["seed"] = confidence, seed
    return {"budget": max(largest, quantile), **fit}


BOOTSTRAP = 400


def _quantile_ucl(n: int, loc: float, scale: float, exceedance: float, confidence: float,
                  seed: int, samples: int) -> float:
    """The ``confidence`` upper limit of the Gumbel (1 - exceedance) quantile fitted to n
    maxima drawn from Gumbel(loc, scale): the parametric bootstrap's quantile of the refits."""
    rng = np.random.default_rng(seed)
    draws = stats.gumbel_r.rvs(loc, scale, size=(samples, n), random_state=rng)
    refits = np.array([stats.gumbel_r.fit(d) for d in draws])
    quantiles = stats.gumbel_r.ppf(1.0 - exceedance, refits[:, 0], refits[:, 1])
    return float(np.quantile(quantiles, confidence))


def cell_budgets(envelope: Envelope, rows: list[dict]) -> dict[str, dict]:
    """Each cell's budgets from the calibration campaign's rows (``results.parquet`` form)."""
    exceedance = float(envelope.calibration["exceedance"])
    confidence = envelope.calibration.get("confidence")
    by_cell: dict[str, list[dict]] = defaultdict(list)
    for row in rows:
        if row["status"] != "ok" or row.get("fell"):
            continue
        by_cell[envelope.cell(float(row["tau"]), float(row["walk.speed"]))].append(row)
    cells = {}
    for key, members in sorted(by_cell.items()):
        fits = {name: _stratified(envelope, members, col, exceedance, confidence,
                                  _seed(envelope, key, name))
                for name, col in MEASURES.items()}
        cells[key] = {
            "zoh": fits["zoh"]["budget"], "impulse": fits["impulse"]["budget"],
            "w_perp": fits["w_perp"]["budget"],
            "instantaneous": 0.5 * fits["deviation"]["budget"],
            "runs": len(members), "fits": fits,
            "margin": {k: f["budget"] / f["largest"] if f["largest"] > 0 else 1.0
                       for k, f in fits.items()}}
    return _monotone(envelope, cells)


BUDGETS = ("zoh", "impulse", "w_perp", "instantaneous")


def _monotone(envelope: Envelope, cells: dict[str, dict]) -> dict[str, dict]:
    """Raise each cell's budgets to the slower classes' of its tau and direction (the fits
    kept as they were; ``raised_from`` names the cell a budget now comes from). Directions are
    not ordered: a forward cell keeps its own budget under a larger backward one."""
    for tau in envelope.taus:
        for sign in envelope.speed_signs:
            _raise_to_slower(cells, [envelope.cell(tau, sign * top)
                                     for top in envelope.speed_classes])
    return cells


def _raise_to_slower(cells: dict[str, dict], keys: list[str]) -> None:
    """Within ``keys`` (slowest first), raise each present cell's budgets to the largest of
    the slower ones'."""
    floor: dict[str, tuple[float, str]] = {}
    for key in keys:
        cell = cells.get(key)
        if cell is None:
            continue
        for name in BUDGETS:
            if name in floor and floor[name][0] > cell[name]:
                cell[name] = floor[name][0]
                cell.setdefault("raised_from", {})[name] = floor[name][1]
            else:
                floor[name] = (cell[name], key)


def is_corner(envelope: Envelope, row: dict) -> bool:
    """Every magnitude of the run at the top of its certified range (a corner run)."""
    from scenarios.campaign.plans import NOT_MAGNITUDES

    tops = [(k, lim.high) for k, lim in envelope.certified.items()
            if lim.low is not None and k not in NOT_MAGNITUDES and k != "walk.speed"]
    return all(row.get(k) is not None and abs(float(row[k]) - top) < 1e-12 for k, top in tops)


def _seed(envelope: Envelope, key: str, measure: str) -> int:
    """A bootstrap seed of its own for each cell and measure, from the calibration's seed."""
    from scenarios.campaign.plans import text_seed

    return text_seed(f"{envelope.calibration.get('seed', 0)}/{key}/{measure}")


def _stratified(envelope: Envelope, members: list[dict], col: str, exceedance: float,
                confidence: float | None = None, seed: int = 0) -> dict:
    """The Gumbel budget of the corner runs and of the others, each fitted alone (the corners'
    maxima are another law: mixing them under-states its tail), the larger kept."""
    strata = [[r for r in members if is_corner(envelope, r)],
              [r for r in members if not is_corner(envelope, r)]]
    fits = [gumbel_budget([float(r[col]) for r in rows], exceedance, confidence, seed + i)
            for i, rows in enumerate(strata) if len(rows) >= MIN_RUNS]
    if not fits:
        return gumbel_budget([float(r[col]) for r in members], exceedance, confidence, seed)
    best = max(fits, key=lambda f: f["budget"])
    return {**best, "largest": max(f["largest"] for f in fits),
            "strata": [len(rows) for rows in strata]}


def corner_check(envelope: Envelope, key: str, cell: dict) -> dict:
    """Is the cell certifiable at the envelope's corner (every magnitude at its top, the
    fastest speed of the class) with its calibrated budget? The certificate's binding
    constraint and its slack [m] (``scenarios.requirements.assess``)."""
    from scenarios.campaign.plans import corner_scenario
    from scenarios.requirements import assess

    tau, speed = envelope.cells()[key]
    from scenarios.spec import ScenarioError

    try:
        scenario = corner_scenario(envelope, tau, speed, {
            "wbc_budget": cell["zoh"], "wbc_instantaneous": cell["instantaneous"],
            "w_perp": cell["w_perp"], "wbc_impulse": cell["impulse"]})
    except ScenarioError as exc:  # a budget past its field's range: a run broke down
        return {"certifiable": False, "binding": f"budget out of range ({exc})", "axis": "",
                "slack": float("-inf"), "limit": 0.0, "pc_bound_m": float("inf")}
    found = assess(scenario)
    binding = found.binding
    return {"certifiable": bool(binding.slack > 0.0), "binding": binding.what,
            "axis": binding.axis, "slack": float(binding.slack), "limit": float(binding.limit),
            "pc_bound_m": float(found.bounds["pc"])}


def write_envelope_budget(envelope: Envelope, robot: str, rows: list[dict],
                          campaign_dir: Path) -> dict:
    """Write the envelope's cells into ``wbc/budgets/<robot>.json`` (``envelopes``), with the
    envelope's hash, the sample (size, seed, refused, fell) and the campaign's directory."""
    from wbc.budget import budget, update_budget

    cells = cell_budgets(envelope, rows)
    for key, cell in cells.items():
        cell["corner"] = corner_check(envelope, key, cell)
    statuses = defaultdict(int)
    for row in rows:
        statuses[row["status"]] += 1
    table = {
        "envelope_file": envelope.path.name,
        "envelope_sha256": hashlib.sha256(envelope.path.read_bytes()).hexdigest(),
        "calibration_key": envelope.calibration_key,
        "sample": {"runs": len(rows), "seed": envelope.calibration["seed"],
                   "runs_per_cell": envelope.calibration["runs_per_cell"],
                   "duration_s": envelope.calibration["duration"],
                   "provisional_wbc_budget_m": envelope.calibration["provisional_wbc_budget"],
                   "exceedance": envelope.calibration["exceedance"],
                   "statuses": dict(statuses), "fell": sum(bool(r.get("fell")) for r in rows),
                   "campaign": str(campaign_dir)},
        "cells": cells}
    old = budget(robot).get("envelopes", {})
    update_budget(robot, {"envelopes": {**old, envelope.name: table}})
    return table


def main(argv: list[str] | None = None) -> int:
    """Print an envelope's calibrated cells (``python -m tools.envelope_budget NAME``)."""
    import argparse

    from scenarios.envelope import ENVELOPE_DIR, load_envelope
    from wbc.budget import budget

    parser = argparse.ArgumentParser(
        prog="python -m tools.envelope_budget",
        description="Print the calibrated WBC budget cells of an envelope (written by "
        "python -m tools.calibrate --envelope NAME), with their corner verdicts.")
    parser.add_argument("envelope", nargs="?", default="talos_walking",
                        help="scenarios/envelopes/NAME.toml (default talos_walking)")
    args = parser.parse_args(argv)
    envelope = load_envelope(ENVELOPE_DIR / f"{args.envelope}.toml")
    table = budget(envelope.applies["robot"]).get("envelopes", {}).get(envelope.name)
    if table is None:
        print(f"envelope {envelope.name}: not calibrated (python -m tools.calibrate "
              f"--envelope {args.envelope})")
        return 2
    print(f"{'cell':34s} {'runs':>4s} {'zoh mm':>7s} {'impulse mm s':>12s} {'w_perp mm':>9s} "
          f"{'corner bound mm':>15s}  verdict")
    for key, cell in table["cells"].items():
        verdict = "excluded" if key in envelope.excluded else (
            "certified" if cell["corner"]["certifiable"] else "NOT certifiable")
        print(f"{key:34s} {cell['runs']:4d} {cell['zoh'] * 1e3:7.2f} "
              f"{cell['impulse'] * 1e3:12.4f} {cell['w_perp'] * 1e3:9.4f} "
              f"{cell['corner']['pc_bound_m'] * 1e3:15.1f}  {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
