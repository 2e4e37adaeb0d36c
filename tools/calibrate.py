"""Measure the WBC realisation budget the certificate uses, in the certificate's own terms.

The certificate sees the realised input through the discrete dynamics: over each feedback period,
u = B.(x+ - A x)/|B|^2 from MuJoCo's true states (the zero-order-hold equivalent of the realised
cCoP). Its error against what the WBC was asked, u - (u_cmd + a^ - n^), is the budget added to
u_peak; the instantaneous realisation error of every 1 ms step (the WBC's own figure) bounds the
within-period variation, hence the residual orthogonal to B. Both are measured here on the robot
and written to ``wbc/budgets/<robot>.json`` under ``"zoh_equivalent"``:

- standing: 5 s under a cCoP command jumping by +-2 cm (random sign per axis) every 10 ms;
- standing_compliant: 5 s on the compliant ground with the Pd->XP model under a +-5 mm
  random-extreme actuation error (its residual orthogonal to B is measured too);
- walking: the largest error over two 10 s MPC walks at 0.2 m/s, one with no injected
  disturbance (a declared 5 mm actuation bound, not injected, gives the MPC realistic margins),
  one under a 4 mm uniform actuation error; it serves walks up to 0.2 m/s. One walk alone leaves
  the budget to the details of one trajectory (measured: 1.89 mm undisturbed, 2.13 mm with the
  actuation error);
- walking_fast: the same at 0.3 m/s, for walks faster than 0.2 and up to 0.3 m/s (touchdowns
  are harder: 6.1 mm measured).

A calibration is one override dict or a list of them (the budget is then the maximum over the
runs, and "runs" records each run's own maximum).

    python -m tools.calibrate [--robot talos] [--force-lag RATE]

An envelope's budget (``scenarios/envelopes/<name>.toml``), one cell per certified tau and speed
class, is calibrated by a campaign over the envelope instead (``tools.envelope_budget``):

    python -m tools.calibrate --envelope talos_walking [--workers N] [--out DIR]
    python -m tools.calibrate --envelope talos_walking --probe 'tau=0.01,speed<=0.1,forward'
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from scenarios import schema
from scenarios.budgets import CALIBRATION_TAU, WBCBudget
from scenarios.campaign.worker import w_perp_max
from scenarios.runlog import ticks
from scenarios.runlog.ticks import read_feedback
from scenarios.runner import run

# the calibrations run with no WBC budget of their own (so they do not assume what they measure);
# the instantaneous standing error bounds the within-period variation meanwhile
NO_BUDGET = WBCBudget(0.0, 0.005, None, "calibration run: no budget of its own")

CALIBRATIONS = {
    "standing": {"duration": 5.0, "actuation": {"peak": 0.02, "profile": "random-extreme"}},
    # a declared (not injected) 5 mm actuation bound keeps the MPC's margins realistic
    # compliant ground, Pd->XP: the contact does not follow the first-order lag (3.4) exactly, and
    # its departure is measured as this budget (the residual orthogonal to B too)
    "standing_compliant": {"duration": 5.0, "ground": "compliant", "model": "pdxp",
                           "gains": {"mode": "fixed", "k": 2.0, "lam": 0.0},
                           "actuation": {"peak": 0.005, "profile": "random-extreme"}},
    "walking": [
        {"duration": 10.0, "walk": {"enabled": True, "speed": 0.2, "steps": 10},
         "actuation": {"peak": 0.005, "profile": "none"}},
        {"duration": 10.0, "walk": {"enabled": True, "speed": 0.2, "steps": 10}, "seed": 1,
         "actuation": {"peak": 0.004, "profile": "uniform"}},
    ],
    "walking_fast": [
        {"duration": 10.0, "walk": {"enabled": True, "speed": 0.3, "steps": 10},
         "actuation": {"peak": 0.005, "profile": "none"}},
        {"duration": 10.0, "walk": {"enabled": True, "speed": 0.3, "steps": 10}, "seed": 1,
         "actuation": {"peak": 0.004, "profile": "uniform"}},
    ],
}


def zoh_error(run_dir: Path) -> np.ndarray:
    """|u - (u_cmd + a^ - n^)| per tick and axis [m] of a logged run, shape (N, 2)."""
    return ticks.zoh_error(read_feedback(run_dir)[0])


def force_lag_calibrations(lag: float) -> dict[str, dict]:
    """Calibrations of a robot whose force loop lags at ``lag`` [1/s] (Pd->XP on stiff ground)."""
    common = {"model": "pdxp", "force_lag": lag, "gains": {"mode": "fixed", "k": 2.0, "lam": 0.0}}
    return {
        f"standing_force_lag_{lag:g}": {
            **common, "duration": 5.0, "actuation": {"peak": 0.005, "profile": "random-extreme"}},
        f"walking_force_lag_{lag:g}": {
            **common, "duration": 10.0, "walk": {"enabled": True, "speed": 0.2, "steps": 10},
            "actuation": {"peak": 0.005, "profile": "none"}},
    }


def calibrate(robot: str, calibrations: dict[str, dict | list[dict]]) -> dict:
    """Run the calibrations; return {name: {"max", "p99", "w_perp_max", ...}} [m]."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, runs in calibrations.items():
            runs = runs if isinstance(runs, list) else [runs]
            measured = [measure_run(robot, f"{name}-{i}", o, Path(tmp)) for i, o in enumerate(runs)]
            e = np.concatenate([m[0] for m in measured])
            out[name] = {"max": float(e.max()), "p99": float(np.percentile(e, 99)),
                         "w_perp_max": max(m[1] for m in measured),
                         "ticks": int(e.shape[0]), "fell": False,
                         "cop_realisation_max_m": max(m[2] for m in measured)}
            if len(runs) > 1:
                out[name]["runs"] = [float(m[0].max()) for m in measured]
    return out


def measure_run(robot: str, name: str, overrides: dict, tmp: Path
                ) -> tuple[np.ndarray, float, float]:
    """One calibration run: (zoh errors (N, 2) m, w_perp max m, instantaneous cop error max m)."""
    raw = {"name": f"calibrate-{name}", "plant": "mujoco", "robot": robot,
           "tau": CALIBRATION_TAU, "seed": 0, "record": {"rerun": False}, **overrides}
    summary = run(schema.resolve(raw), tmp / name, quiet=True, budget=NO_BUDGET)
    if summary["fell"] or summary.get("error"):
        raise RuntimeError(f"calibration {name}: the robot fell or the run failed "
                           f"({summary.get('error') or 'fell'}); budget not written")
    return (zoh_error(tmp / name), w_perp_max(tmp / name),
            summary["cop_realisation"]["max_m"])


def write_zoh(robot: str, calibrations: dict[str, dict | list[dict]], measured: dict) -> Path:
    """Merge `measured` (calibrate's result) and the calibrations' overrides into the robot's
    zoh_equivalent and zoh_conditions tables, keeping their other entries and every other key of
    the budget file (wbc.update_budget); returns the file's path."""
    from wbc.budget import budget_path, update_budget

    path = budget_path(robot)
    old = json.loads(path.read_text()) if path.exists() else {}
    return update_budget(robot, {
        "zoh_equivalent": {**old.get("zoh_equivalent", {}), **measured},
        "zoh_conditions": {**old.get("zoh_conditions", {}),
                           **{k: json.dumps(v) for k, v in calibrations.items()}}})


def calibrate_envelope(name: str, workers: int | None, out: Path | None) -> int:
    """Run the envelope's calibration campaign and write its cells; print them."""
    from scenarios.campaign import run_campaign
    from scenarios.campaign.plans import calibration_campaign
    from scenarios.envelope import ENVELOPE_DIR, load_envelope
    from tools.envelope_budget import write_envelope_budget

    envelope = load_envelope(ENVELOPE_DIR / f"{name}.toml")
    campaign = calibration_campaign(envelope)
    out = out or Path("logs") / campaign.name
    result = run_campaign(campaign, out, workers=workers, figures=False)
    table = write_envelope_budget(envelope, envelope.applies["robot"], result.rows, out)
    print(f"envelope {envelope.name}: {table['sample']['runs']} runs "
          f"({table['sample']['statuses']}), {table['sample']['fell']} fell")
    print(f"{'cell':34s} {'runs':>4s} {'zoh mm':>8s} {'impulse mm s':>13s} {'w_perp mm':>10s} "
          f"{'inst mm':>8s}  margins (budget / largest)")
    for key, cell in table["cells"].items():
        margins = " ".join(f"{k} {v:.2f}" for k, v in cell["margin"].items())
        print(f"{key:34s} {cell['runs']:4d} {cell['zoh'] * 1e3:8.3f} "
              f"{cell['impulse'] * 1e3:13.4f} {cell['w_perp'] * 1e3:10.4f} "
              f"{cell['instantaneous'] * 1e3:8.2f}  {margins}")
    return 0


def probe_cell(name: str, cell: str, workers: int | None, out: Path | None) -> int:
    """Run one cell's calibration sample (an excluded cell too) and print its budgets and its
    verdict at the envelope's corner; the budget file is not touched."""
    from scenarios.campaign import run_campaign
    from scenarios.campaign.plans import calibration_campaign
    from scenarios.envelope import ENVELOPE_DIR, load_envelope
    from tools.envelope_budget import cell_budgets, corner_check

    envelope = load_envelope(ENVELOPE_DIR / f"{name}.toml")
    campaign = calibration_campaign(envelope, f"probe-{name}", only=cell)
    out = out or Path("logs") / f"probe-{name}-{cell.replace(',', '-').replace('<=', '')}"
    result = run_campaign(campaign, out, workers=workers, figures=False)
    budgets = cell_budgets(envelope, result.rows).get(cell)
    if budgets is None:
        print(f"probe {cell}: no usable run of {len(result.rows)}")
        return 2
    corner = corner_check(envelope, cell, budgets)
    largest = budgets["fits"]["zoh"]["largest"]
    print(f"probe {cell} of {envelope.name} ({budgets['runs']} runs, {out}): zoh budget "
          f"{budgets['zoh'] * 1e3:.2f} mm (largest {largest * 1e3:.2f}), impulse "
          f"{budgets['impulse'] * 1e3:.4f} mm s, w_perp {budgets['w_perp'] * 1e3:.4f} mm; at "
          f"the corner the {corner['binding']} bound is {corner['pc_bound_m'] * 1e3:.1f} mm: "
          + ("certifiable" if corner["certifiable"] else "NOT certifiable"))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tools.calibrate", description=__doc__.splitlines()[0]
        + " Runs the MuJoCo calibrations (minutes) and updates the zoh_equivalent and "
        "zoh_conditions tables of wbc/budgets/<robot>.json, keeping its other entries.")
    parser.add_argument("--robot", default="talos", choices=("talos", "g1"),
                        help="robot to calibrate (default talos)")
    parser.add_argument("--force-lag", type=float, default=0.0, metavar="RATE",
                        help="calibrate a force loop lagging at RATE [1/s] (Pd->XP on stiff "
                        "ground) instead of the default calibrations")
    parser.add_argument("--envelope", metavar="NAME",
                        help="calibrate the budget cells of scenarios/envelopes/NAME.toml by a "
                        "campaign over it (minutes to tens of minutes)")
    parser.add_argument("--probe", metavar="CELL",
                        help="with --envelope: run only CELL's sample (an excluded one too, e.g. "
                        "'tau=0.01,speed<=0.1') and print its budgets and corner verdict; the "
                        "budget file is not touched")
    parser.add_argument("--workers", type=int, help="local processes for --envelope (default: "
                        "all cores)")
    parser.add_argument("--out", type=Path, help="campaign directory for --envelope (default "
                        "logs/calibrate-NAME)")
    args = parser.parse_args(argv)
    if args.probe and not args.envelope:
        parser.error("--probe needs --envelope NAME")
    if args.probe:
        return probe_cell(args.envelope, args.probe, args.workers, args.out)
    if args.envelope:
        return calibrate_envelope(args.envelope, args.workers, args.out)

    calibrations = force_lag_calibrations(args.force_lag) if args.force_lag else CALIBRATIONS
    measured = calibrate(args.robot, calibrations)
    write_zoh(args.robot, calibrations, measured)
    print(json.dumps(measured, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
