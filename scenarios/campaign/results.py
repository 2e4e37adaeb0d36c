"""A campaign's results: one flat row per run (Parquet and CSV), campaign.json, the worst runs.

Columns: ``run_id``, ``key`` (the resume key), ``status`` (ok, refused, error, timeout,
crashed),
``error``, each axis by its dotted key, ``passed``, ``fell``, ``assumption_violations``,
``bound_violations``, ``violations.<var>`` and ``utilisation.<var>`` per logged variable
(``c_x``, ``pc_y``, ``Z_x`` ...), ``utilisation_max`` and ``worst_variable``, the largest
realised WBC error ``wbc_error_max_m`` (at ``wbc_error_t_s``) against ``wbc_budget_m`` and their
ratio, ``steps``, ``wall_s`` (the run, in its process), ``cpu_s`` (its CPU time) and
``real_time_factor``; for MuJoCo runs the check of every 1 ms state against the bound over a
whole period (``scenarios.between``): ``between_violations``,
``between_assumption_violations`` and ``between.<var>`` (utilisation).
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from pathlib import Path
from typing import Any

from scenarios.campaign.worker import COMPLETE, STATUSES

__all__ = ["flatten", "rank", "reproduce_command", "summarise", "write_table"]

FIXED = ("passed", "fell", "assumption_violations", "bound_violations", "utilisation_max",
         "worst_variable", "between_violations", "between_assumption_violations",
         "between_deviation_max_m", "between_deviation_m", "between_impulse_max_m_s",
         "between_impulse_m_s", "w_perp_max_m", "w_perp_peak_m", "envelope_certified",
         "wbc_error_max_m", "wbc_error_t_s", "wbc_budget_m", "wbc_error_ratio", "steps",
         "cop_margin_min_m", "cop_violations", "cop_edge_steps", "cop_gap_max_m",
         "wall_s", "cpu_s", "real_time_factor")


def flatten(row: dict[str, Any], axes: list[str]) -> dict[str, Any]:
    """The table row of a run row (execute's nested form)."""
    flat: dict[str, Any] = {k: row[k] for k in ("run_id", "key", "status", "error")}
    flat.update({k: row["params"].get(k) for k in axes})
    variables = row.get("variables", {})
    utils = {k: v["utilisation"] for k, v in variables.items()}
    finite = {k: u for k, u in utils.items() if math.isfinite(u)}
    worst = max(finite, key=finite.get) if finite else ""
    flat.update({k: row.get(k) for k in FIXED if k in row})
    flat["utilisation_max"] = finite[worst] if worst else math.nan
    flat["worst_variable"] = worst
    for key in sorted(variables):
        flat[f"violations.{key}"] = variables[key]["violations"]
    for key in sorted(variables):
        flat[f"utilisation.{key}"] = utils[key]
    for key, util in sorted(row.get("between", {}).items()):
        flat[f"between.{key}"] = util
    return flat


def _columns(rows: list[dict]) -> list[str]:
    cols: list[str] = []
    for row in rows:
        cols += [c for c in row if c not in cols]
    return cols


def write_table(rows: list[dict], out: Path) -> list[str]:
    """``results.parquet`` and ``results.csv`` in ``out``; returns the column names."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = _columns(rows)
    arrays = {}
    for col in cols:
        values = [r.get(col) for r in rows]
        try:
            arrays[col] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # an axis of mixed kinds: as text
            arrays[col] = pa.array([None if v is None else str(v) for v in values])
    pq.write_table(pa.table(arrays), out / "results.parquet")
    with open(out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols)
        writer.writeheader()
        writer.writerows(rows)
    return cols


def rank(rows: list[dict]) -> list[dict]:
    """Worst first: runs that did not finish, then falls, then by violations (at the instants
    and between them), then by the largest utilisation of any bound."""
    def badness(r: dict) -> tuple:
        util = r.get("utilisation_max")
        return (r["status"] not in COMPLETE, r["status"] != "ok", bool(r.get("fell")),
                (r.get("bound_violations") or 0) + (r.get("assumption_violations") or 0)
                + _count(r, "between_violations") + _count(r, "between_assumption_violations"),
                util if util is not None and math.isfinite(util) else math.inf)
    return sorted(rows, key=badness, reverse=True)


def reproduce_command(run_dir: Path) -> str:
    """The command that re-runs a campaign run alone, exactly (its input scenario)."""
    return f"boundwalk run {run_dir / 'input.toml'} --out {run_dir.parent.parent / 'repro'}" \
           f"/{run_dir.name}"


def _finite(value) -> bool:
    return value is not None and math.isfinite(value)


def _count(row: dict, key: str) -> int:
    value = row.get(key)
    return int(value) if _finite(value) else 0


def _stats(values: list[float]) -> dict[str, float]:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return {"median": math.nan, "max": math.nan}
    return {"median": statistics.median(finite), "max": max(finite)}


def summarise(rows: list[dict], info: dict[str, Any], out: Path, worst: int) -> dict:
    """campaign.json: counts, utilisation per variable (median, max), the WBC error against
    its budget, the worst runs with their commands; written to ``out`` and returned."""
    statuses = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    util_cols = sorted({c for r in rows for c in r if c.startswith("utilisation.")})
    ranked = rank(rows)
    top = []
    for r in ranked[:worst]:
        run_dir = out / "runs" / r["run_id"]
        top.append({k: r.get(k) for k in ("run_id", "status", "error", "passed", "fell",
                                          "bound_violations", "assumption_violations",
                                          "utilisation_max", "worst_variable")}
                   | {"params": {a: r.get(a) for a in info["axes"]},
                      "command": reproduce_command(run_dir),
                      "check": f"boundwalk check {run_dir}"})
    between = [r for r in rows if _count(r, "between_violations")
               + _count(r, "between_assumption_violations")]
    summary = {
        **info,
        "runs": len(rows),
        "status": statuses,
        "passed": sum(bool(r.get("passed")) for r in rows),
        "failed": sum(not r.get("passed") for r in rows),
        "fell": sum(bool(r.get("fell")) for r in rows),
        "bound_violations": sum(r.get("bound_violations") or 0 for r in rows),
        "assumption_violations": sum(r.get("assumption_violations") or 0 for r in rows),
        "runs_with_violations": sum(bool((r.get("bound_violations") or 0)
                                         + (r.get("assumption_violations") or 0)) for r in rows),
        "between_checked": sum(_finite(r.get("between_violations")) for r in rows),
        "between_violations": sum(_count(r, "between_violations") for r in rows),
        "between_assumption_violations": sum(_count(r, "between_assumption_violations")
                                             for r in rows),
        "utilisation": {c.split(".", 1)[1]: _stats([r.get(c) for r in rows]) for c in util_cols},
        "between_utilisation": {c.split(".", 1)[1]: _stats([r.get(c) for r in rows])
                                for c in sorted({c for r in rows for c in r
                                                 if c.startswith("between.")})},
        "wbc_error": {"max_m": _stats([r.get("wbc_error_max_m") for r in rows])["max"],
                      "max_ratio_to_budget": _stats([r.get("wbc_error_ratio")
                                                     for r in rows])["max"]},
        "true_cop": {"violations": sum(_count(r, "cop_violations") for r in rows),
                     "runs_at_edge": sum(_count(r, "cop_edge_steps") > 0 for r in rows),
                     "margin_min_m": min((r["cop_margin_min_m"] for r in rows
                                          if r.get("cop_margin_min_m") is not None
                                          and not math.isnan(r["cop_margin_min_m"])),
                                         default=math.nan),
                     "gap_max_m": _stats([r.get("cop_gap_max_m") for r in rows])["max"]},
        "worst": top,
    }
    summary["all_passed"] = summary["failed"] == 0 and not between
    (out / "campaign.json").write_text(json.dumps(_clean(summary), indent=2))
    return summary


def _clean(value: Any) -> Any:
    """NaN (a measure a run did not give) as JSON null."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
