"""The scenario runner: resolve a scenario, inject its disturbances, run a plant, record, certify.

Every run writes ``<out>/scenario.toml`` first (what is used, defaults and optimal gains resolved),
then streams ``data.mcap`` (and ``recording.rrd``) while it runs, and ends with ``summary.json``.
A run that dies leaves the log of everything up to the failure.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller.certificate import Certificate, make_certificate
from controller.linear import Injected
from controller.models import CoMModel, Gains
from controller.optimal import optimal_gains
from controller.uncertainty import SourceBounds
from scenarios import schema as scenario_config
from scenarios.budgets import wbc_budget
from scenarios.progress import Progress
from scenarios.runlog.mcap import McapLog
from scenarios.runlog.summary import write_summary
from scenarios.sim.injection import profile_values

AXES = ("x", "y")
LINEAR_W_PERP = 1e-13  # m; rounding of mm-scale states is ~1e-17 (and the bounds carry it)


@dataclass
class RunContext:
    """Everything a plant needs to run a resolved scenario."""

    cfg: dict[str, Any]
    model: CoMModel
    sources: SourceBounds
    cert: Certificate
    n_ticks: int
    injected: dict[str, dict[str, np.ndarray]]  # axis -> source -> values


def _robot_omega_gamma(cfg: dict[str, Any]) -> tuple[float, float | None]:
    omega, gamma = cfg["omega"], cfg["gamma"] or cfg["force_lag"] or None
    if omega == 0.0 or (cfg["model"] == "pdxp" and gamma is None):
        import robots  # only when the scenario leaves them to the robot

        robot = robots.load(cfg["robot"], ground=cfg["ground"])
        omega = omega or robot.omega
        gamma = gamma or robot.ground_gamma
    if cfg["model"] == "pdxp" and gamma is None:
        raise scenario_config.ScenarioError(
            f"gamma: model pdxp needs gamma > 0, and ground {cfg['ground']!r} has none")
    return omega, gamma


def source_bounds(cfg: dict[str, Any], model: CoMModel) -> SourceBounds:
    est = {k: cfg["estimation"][k] for k in model.state_names if cfg["estimation"][k] > 0.0}
    extra = [k for k in ("c", "cdot", "xi", "pc") if k not in model.state_names
             and cfg["estimation"][k] > 0.0]
    if extra:
        raise scenario_config.ScenarioError(
            f"estimation.{extra[0]}: model {model.model} has no such state; "
            f"valid components: {', '.join(model.state_names)}")
    return SourceBounds(
        a_peak=cfg["actuation"]["peak"], n_peak=cfg["model_error"]["peak"],
        ndot_peak=cfg["model_error"]["rate_peak"], est_peak=est, delay=cfg["delay"]["seconds"])


def resolve_gains(cfg: dict[str, Any], model: CoMModel, sources: SourceBounds,
                  w_peak: float = 0.0) -> Gains:
    """The scenario's fixed gains, or those minimising the cCoP bound (with the declared
    residual orthogonal to B, w_peak [m], when it is known before the gains)."""
    if cfg["gains"]["mode"] == "fixed":
        return Gains(cfg["gains"]["k"], cfg["gains"]["lam"])
    return optimal_gains(model, cfg["tau"], sources, w_peak=w_peak).gains


def _worst_case(cfg: dict[str, Any], cert: Certificate, n_ticks: int):
    """The exact worst case (on the linear loop) of the sources whose profile is ``wcs``."""
    from controller.linear import worst_case_injection

    model = cert.model

    def peak(section: str, value: float) -> float:
        return value if cfg[section]["profile"] == "wcs" else 0.0

    n_peak = peak("model_error", cfg["model_error"]["peak"])
    peaks = {"a": peak("actuation", cfg["actuation"]["peak"]), "n": n_peak,
             "n_sensed": n_peak, "ndot": peak("model_error", cfg["model_error"]["rate_peak"]),
             "est": [peak("estimation", cfg["estimation"][s]) for s in model.state_names]}
    target, rows = cfg["worst_case"]["target"], cert.rows()
    if target == "pc" and model.model != "pdxp":
        row = None  # the cCoP tracking error is the input error u~ (4.10)
    elif target in rows:
        row = rows[target]
    else:
        raise scenario_config.ScenarioError(
            f"worst_case.target: {target!r} is not a variable of model {model.model}; valid: "
            f"{', '.join(sorted({*rows, 'pc'}))}")
    return worst_case_injection(model, cert.gains, cfg["tau"], cfg["delay"]["seconds"],
                                n_ticks, peaks, row)


def _axis_sources(cfg: dict[str, Any], model: CoMModel, n_ticks: int,
                  rng: np.random.Generator, worst) -> dict[str, np.ndarray]:
    """One axis's injected values; ``worst`` (an Injected, or None for an axis the worst case
    does not target) supplies every source whose profile is ``wcs``."""

    def values(section: str, peak: float, worst_values) -> np.ndarray:
        prof = cfg[section]["profile"]
        if prof == "wcs" and worst is not None:
            return worst_values
        if prof == "wcs":
            prof = "uniform"  # an axis the worst case does not target gets random sources
        return profile_values(prof, peak, n_ticks, cfg["tau"], rng, cfg[section]["period"])

    w = worst if worst is not None else Injected.zeros(n_ticks, model.n_states)
    est = np.column_stack([values("estimation", cfg["estimation"][s], w.est[:, j])
                           for j, s in enumerate(model.state_names)])
    n_vals = values("model_error", cfg["model_error"]["peak"], w.n)
    # with a delay the sensor saw the model error of an earlier period
    lag = int(np.ceil(cfg["delay"]["seconds"] / cfg["tau"] - 1e-9))
    n_sensed = np.concatenate([np.full(lag, n_vals[0]), n_vals[:len(n_vals) - lag]])
    if worst is not None and cfg["model_error"]["profile"] == "wcs":
        n_sensed = w.n_sensed
    return {"a": values("actuation", cfg["actuation"]["peak"], w.a), "n": n_vals,
            "ndot": values("model_error", cfg["model_error"]["rate_peak"], w.ndot),
            "est": est, "n_sensed": n_sensed}


def _inject(cfg: dict[str, Any], cert: Certificate, n_ticks: int) -> dict[str, dict]:
    """Per axis and source, the injected values of the whole run (each within its peak)."""
    rng = np.random.default_rng(cfg["seed"])
    wcs_axes = cfg["worst_case"]["axis"]
    return {axis: _axis_sources(cfg, cert.model, n_ticks, rng,
                                _worst_case(cfg, cert, n_ticks) if wcs_axes in (axis, "both")
                                else None)
            for axis in AXES}








def prepare(cfg: dict[str, Any], w_perp_peak: float = LINEAR_W_PERP,
            budget: tuple[float, float, float | None] | None = None) -> RunContext:
    """Resolve model, sources, gains and bounds of a scenario; generate its disturbances.

    ``budget`` replaces the robot's measured WBC budget (tools.calibrate, which measures it).
    """
    omega, gamma = _robot_omega_gamma(cfg)
    model = CoMModel(cfg["model"], omega, gamma if cfg["model"] == "pdxp" else None)
    sources = source_bounds(cfg, model)
    zoh_m = inst_m = 0.0
    w_perp_measured = None
    if cfg["plant"] == "mujoco":
        zoh_m, inst_m, w_perp_measured = budget or wbc_budget(cfg)
    declared = cfg["certificate"]  # a declared value (re-checking a log) overrides
    if declared["wbc_budget"] >= 0.0:
        zoh_m = declared["wbc_budget"]
    sources = dataclasses.replace(sources, extra_u_peak=zoh_m)
    # the calibrations measure the residual at their own tau only; at another tau the bound
    # derived from the instantaneous error (it grows with tau, and with the gains) is declared
    # if larger
    from scenarios.budgets import CALIBRATION_TAU

    measured_here = w_perp_measured is not None and abs(cfg["tau"] - CALIBRATION_TAU) < 1e-12
    gains = resolve_gains(cfg, model, sources, w_perp_measured if measured_here else 0.0)
    cert = make_certificate(model, cfg["tau"], gains, sources, w_perp_peak)
    w_perp = w_perp_peak
    if cfg["plant"] == "mujoco":
        from controller.certificate import w_perp_bound

        if measured_here:
            w_perp = w_perp_measured
        else:
            w_perp = max(w_perp_bound(cert, inst_m), w_perp_measured or 0.0)
    if declared["w_perp"] >= 0.0:
        w_perp = declared["w_perp"]
    if w_perp != w_perp_peak:  # the bounds cover the declared residual (make_certificate)
        cert = make_certificate(model, cfg["tau"], gains, sources, w_perp)
    n_ticks = max(1, round(cfg["duration"] / cfg["tau"]))
    return RunContext(cfg, model, sources, cert, n_ticks, _inject(cfg, cert, n_ticks))


def resolved_scenario(ctx: RunContext) -> dict[str, Any]:
    """The scenario as used: omega, gamma and the gains written out, so a log re-checks alone."""
    cfg = json.loads(json.dumps(ctx.cfg))
    cfg["omega"] = ctx.model.omega
    cfg["gamma"] = ctx.model.gamma or 0.0
    cfg["gains"].update(mode="fixed", k=float(ctx.cert.gains.k), lam=float(ctx.cert.gains.lam))
    cfg["certificate"].update(wbc_budget=float(ctx.sources.extra_u_peak),
                              w_perp=float(ctx.cert.w_perp_peak))
    return cfg


def _feedback_message(ctx: RunContext, i: int, axis_logs: dict) -> dict[str, Any]:
    msg: dict[str, Any] = {"tick": i, "t": i * ctx.cfg["tau"]}
    for axis, log in axis_logs.items():
        inj = ctx.injected[axis]
        msg[axis] = {
            "x": log["x"][i], "x_ref": log["x_ref"][i], "x_next": log["x"][i + 1],
            "x_ref_next": log["x_ref"][i + 1], "u_cmd": log["u_cmd"][i],
            "u": log["u"][i], "u_ref": log["u_ref"][i],
            "injected": {"a": inj["a"][i], "n": inj["n"][i], "ndot": inj["ndot"][i],
                         "est": inj["est"][i]},
        }
    return msg




def run_linear(ctx: RunContext, out: Path, mcap: McapLog, progress: Progress) -> dict:
    """The exact linear plant, both axes (controller.linear)."""
    from controller.linear import Injected, simulate

    wall = time.perf_counter()
    axis_logs = {}
    for axis in AXES:
        inj = Injected(**ctx.injected[axis])
        log = simulate(ctx.model, ctx.cert.gains, ctx.cfg["tau"], ctx.sources.delay, inj)
        axis_logs[axis] = {"x": log.x, "x_ref": log.x_ref, "u_cmd": log.u_cmd,
                           "u": log.u_eff, "u_ref": log.u_ref}
    for i in range(ctx.n_ticks):
        mcap.write("/feedback", i * ctx.cfg["tau"], _feedback_message(ctx, i, axis_logs))
        progress.update((i + 1) * ctx.cfg["tau"])
    elapsed = time.perf_counter() - wall
    timing = {"real_time_factor": ctx.cfg["duration"] / max(elapsed, 1e-9),
              "wbc_solve_us_median": 0.0, "mpc_solve_us_median": 0.0,
              "tick_us_median": 1e6 * elapsed / ctx.n_ticks}
    return write_summary(out, ctx, axis_logs, {"timing": timing})


def run_sweep(cfg: dict[str, Any], out: Path, quiet: bool = False) -> dict:
    """One run per period of ``sweep_tau`` into ``out/tau-<ms>ms``; a combined summary."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(scenario_config.dumps(cfg))
    rows = []
    for tau in cfg["sweep_tau"]:
        sub = {**cfg, "tau": tau, "sweep_tau": []}
        summary = run(sub, out / f"tau-{round(tau * 1000):03d}ms", quiet)
        rows.append({"tau": tau, "passed": summary["passed"], "fell": summary["fell"],
                     "assumption_violations": summary["assumption_violations"],
                     "variables": summary["variables"], "gains": summary["gains"],
                     "u_peak": summary["u_peak"], "timing": summary["timing"]})
    combined = {"passed": all(r["passed"] for r in rows), "sweep": rows,
                "variables": {},
                "assumption_violations": sum(r["assumption_violations"] for r in rows),
                "timing": {"real_time_factor": min(r["timing"]["real_time_factor"] for r in rows)}}
    for r in rows:
        for key, v in r["variables"].items():
            combined["variables"][f"{key}@{round(r['tau'] * 1000)}ms"] = v
    (out / "summary.json").write_text(json.dumps(combined, indent=2, default=float))
    return combined


def run(cfg: dict[str, Any], out: Path, quiet: bool = False,
        budget: tuple[float, float, float | None] | None = None) -> dict:
    """Run a resolved scenario into directory ``out``; return its summary.

    ``budget``: (zoh, instantaneous, w_perp) WBC budgets [m] instead of the measured ones.
    """
    if cfg["sweep_tau"]:
        return run_sweep(cfg, out, quiet)
    out.mkdir(parents=True, exist_ok=True)
    ctx = prepare(cfg, budget=budget)
    (out / "scenario.toml").write_text(scenario_config.dumps(resolved_scenario(ctx)))
    mcap = McapLog(out / "data.mcap")
    mcap.write("/certificate", 0.0, {
        "u_peak": ctx.cert.u_peak, "bounds": ctx.cert.bounds, "k": ctx.cert.gains.k,
        "lam": ctx.cert.gains.lam, "w_perp_peak": ctx.cert.w_perp_peak,
        "extra_u_peak": ctx.sources.extra_u_peak})
    progress = Progress(cfg["duration"], quiet)
    try:
        if cfg["plant"] == "linear":
            summary = run_linear(ctx, out, mcap, progress)
        else:
            from scenarios.sim.plant import run_mujoco

            summary = run_mujoco(ctx, out, mcap, progress)
    finally:
        progress.close()
        mcap.close()
    from scenarios.runlog.rerun import write_rrd

    if cfg["record"]["rerun"]:
        write_rrd(out)
    return summary
