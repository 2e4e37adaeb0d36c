"""Validate an envelope's certificate on a sample it was never calibrated on.

Samples the envelope afresh (``scenarios.campaign.plans.validation_campaign``: the validation's
seed, never the calibration's; every run certified, i.e. inside the envelope with the calibrated
budget), runs the campaign on a local pool, and prints one table: runs by status, falls, the
violations at the feedback instants (bounds, the assumption |u^| <= u_peak, the residual
orthogonal to B) and between them (the 1 ms check), the largest realised WBC error, impulse and
residual against their budgets, and the median and maximum utilisation of every bound. Exit 0
only if every run finished inside the envelope with 0 violations of any kind and 0 falls.

    python -m tools.validate [--envelope talos_walking] [--runs N] [--duration S]
                             [--seed K] [--workers N] [--out DIR] [--ci]

``--ci``: the envelope's fixed CI sample (``ci_runs`` runs of ``ci_duration`` s).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["main", "validate", "verdict"]


def _max(rows: list[dict], key: str) -> float:
    values = [r.get(key) for r in rows]
    finite = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return max(finite) if finite else math.nan


# a run whose realised zoh WBC error passes its calibrated budget by more than this (relative)
# contradicts the calibration's claim (exceeded once in 10^4 runs) even where |u^| <= u_peak held
BUDGET_RTOL = 1e-9


def _ratios(rows: list[dict], num: str, den: str) -> list[float]:
    """Each run's ``num`` over its own ``den`` (a calibrated budget), where both are known."""
    return [float(r[num]) / float(r[den]) for r in rows
            if r.get(num) is not None and r.get(den) and math.isfinite(float(r[num]))]


def _ratio(rows: list[dict], num: str, den: str) -> float:
    ratios = _ratios(rows, num, den)
    return max(ratios) if ratios else math.nan


def verdict(summary: dict, rows: list[dict]) -> dict[str, Any]:
    """The validation's figures from a campaign's summary and rows, and ``passed``."""
    status = summary["status"]
    out = {
        "runs": summary["runs"], "status": status, "fell": summary["fell"],
        "uncertified": sum(not r.get("envelope_certified") for r in rows if r["status"] == "ok"),
        "bound_violations": summary["bound_violations"],
        "assumption_violations": summary["assumption_violations"],
        "between_checked": summary["between_checked"],
        "between_violations": summary["between_violations"],
        "between_assumption_violations": summary["between_assumption_violations"],
        "wbc_error_max_m": _max(rows, "wbc_error_max_m"),
        "wbc_error_max_ratio": _ratio(rows, "wbc_error_max_m", "wbc_budget_m"),
        "impulse_max_ratio": _ratio(rows, "between_impulse_max_m_s", "between_impulse_m_s"),
        "w_perp_max_ratio": _ratio(rows, "w_perp_max_m", "w_perp_peak_m"),
        "zoh_budget_excesses": sum(ratio > 1.0 + BUDGET_RTOL for ratio in _ratios(
            rows, "wbc_error_max_m", "wbc_budget_m")),
        "utilisation": summary["utilisation"],
        "between_utilisation": summary["between_utilisation"],
    }
    not_ok = sum(n for s, n in status.items() if s != "ok")
    # the impulse and orthogonal-residual budgets are the check's own assumptions (an excess is
    # an assumption violation); the zoh budget is one part of u_peak, so it is counted here
    out["passed"] = (not_ok == 0 and out["fell"] == 0 and out["uncertified"] == 0
                     and out["between_checked"] == out["runs"]
                     and not any(out[k] for k in ("bound_violations", "assumption_violations",
                                                  "between_violations",
                                                  "between_assumption_violations",
                                                  "zoh_budget_excesses")))
    return out


def _print(result: dict, name: str) -> None:
    print(f"validation of envelope {name}: {result['runs']} runs, status "
          + ", ".join(f"{k} {v}" for k, v in result["status"].items() if v))
    print(f"  fell {result['fell']}, uncertified {result['uncertified']}")
    print(f"  at the feedback instants: bound violations {result['bound_violations']}, "
          f"assumption violations {result['assumption_violations']}")
    print(f"  between them (1 ms, {result['between_checked']} runs): bound violations "
          f"{result['between_violations']}, assumption violations "
          f"{result['between_assumption_violations']}")
    print(f"  largest realised WBC error {result['wbc_error_max_m'] * 1e3:.2f} mm; largest "
          f"ratio to budget: zoh {result['wbc_error_max_ratio']:.2f}, impulse "
          f"{result['impulse_max_ratio']:.2f}, w_perp {result['w_perp_max_ratio']:.2f}; runs "
          f"past their zoh budget {result['zoh_budget_excesses']}")
    print(f"  {'variable':10s} {'median':>8s} {'max':>8s} {'between median':>15s} "
          f"{'between max':>12s}   (utilisation: |error| / bound)")
    for key, stats in result["utilisation"].items():
        btw = result["between_utilisation"].get(key, {"median": math.nan, "max": math.nan})
        print(f"  {key:10s} {stats['median']:8.3f} {stats['max']:8.3f} "
              f"{_num(btw['median']):>15s} {_num(btw['max']):>12s}")
    print("PASSED" if result["passed"] else "FAILED")


def _num(value) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.3f}"


def validate(envelope_name: str, runs: int | None = None, duration: float | None = None,
             seed: int | None = None, workers: int | None = None, out: Path | None = None,
             quiet: bool = False) -> dict:
    """Run the validation campaign; its verdict (also written as ``validation.json``)."""
    from scenarios.campaign import run_campaign
    from scenarios.campaign.plans import validation_campaign
    from scenarios.envelope import ENVELOPE_DIR, load_envelope

    envelope = load_envelope(ENVELOPE_DIR / f"{envelope_name}.toml")
    campaign = validation_campaign(envelope, runs, duration, seed)
    out = Path(out) if out else Path("logs") / campaign.name
    result = run_campaign(campaign, out, workers=workers, quiet=quiet, figures=not quiet)
    found = verdict(result.summary, result.rows) | {"envelope": envelope.name,
                                                     "campaign": str(out)}
    (out / "validation.json").write_text(json.dumps(found, indent=2, default=_json))
    return found


def _json(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.validate",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--envelope", default="talos_walking", metavar="NAME",
                        help="scenarios/envelopes/NAME.toml (default talos_walking)")
    parser.add_argument("--runs", type=int, help="runs (default: the envelope's, >= 300)")
    parser.add_argument("--duration", type=float, help="seconds per run (default: the "
                        "envelope's)")
    parser.add_argument("--seed", type=int, help="sample seed (default: the envelope's "
                        "validation seed; never the calibration's)")
    parser.add_argument("--workers", type=int, help="local processes (default: all cores)")
    parser.add_argument("--out", type=Path, help="campaign directory (default "
                        "logs/validate-NAME)")
    parser.add_argument("--ci", action="store_true", help="the fixed CI sample (ci_runs runs "
                        "of ci_duration s)")
    args = parser.parse_args(argv)
    from controller.errors import BoundwalkError
    from scenarios.envelope import ENVELOPE_DIR, load_envelope

    try:
        runs, duration = args.runs, args.duration
        if args.ci:
            plan = load_envelope(ENVELOPE_DIR / f"{args.envelope}.toml").validation
            runs, duration = plan["ci_runs"], plan["ci_duration"]
        result = validate(args.envelope, runs, duration, args.seed, args.workers, args.out)
    except BoundwalkError as exc:
        print(f"validate: {exc}", file=sys.stderr)
        return 2
    _print(result, result["envelope"])
    return 0 if result["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
