"""The scenario runner: resolve a scenario, inject its disturbances, run a plant, record, certify.

Every run writes ``<out>/scenario.toml`` first (what is used, defaults and optimal gains resolved),
then streams ``data.mcap`` (and ``recording.rrd``) while it runs, and ends with ``summary.json``.
A run that dies leaves the log of everything up to the failure.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import time
from pathlib import Path

import robots
from controller.certificate import Certificate, make_certificate, w_perp_bound
from controller.linear import Injected, simulate
from controller.models import CoMModel, Gains
from controller.optimal import optimal_gains
from controller.uncertainty import SourceBounds
from scenarios import schema
from scenarios.budgets import CALIBRATION_TAU, WBCBudget, budget_for
from scenarios.progress import Progress
from scenarios.runlog.mcap import McapLog
from scenarios.runlog.rerun import write_rrd
from scenarios.runlog.summary import write_summary
from scenarios.runlog.ticks import FEEDBACK_TOPIC, AxisTick, FeedbackTick, Injection
from scenarios.sim.context import RunContext
from scenarios.sim.injection import inject
from scenarios.spec import AXES, Scenario, ScenarioError

__all__ = ["certify", "prepare", "resolved_scenario", "run", "source_bounds"]

LINEAR_W_PERP = 1e-13  # m; rounding of mm-scale states is ~1e-17 (and the bounds carry it)


@functools.cache
def robot_constants(robot_name: str, ground: str) -> tuple[float, float | None]:
    """The robot's omega [1/s] (sqrt(g / c_z) at its standing posture) and its ground's
    identified cCoP lag gamma [1/s] (None on stiff ground); compiled once per process."""
    robot = robots.load(robot_name, ground=ground)
    return robot.omega, robot.ground_gamma


def _robot_omega_gamma(scenario: Scenario) -> tuple[float, float | None]:
    omega, gamma = scenario.omega, scenario.gamma or scenario.force_lag
    if omega is None or (scenario.model == "pdxp" and gamma is None):
        robot_omega, robot_gamma = robot_constants(scenario.robot, scenario.ground)
        omega = omega or robot_omega
        gamma = gamma or robot_gamma
    if scenario.model == "pdxp" and gamma is None:
        raise ScenarioError(
            f"gamma: model pdxp needs gamma > 0, and ground {scenario.ground!r} has none")
    return omega, gamma


def source_bounds(scenario: Scenario, model: CoMModel) -> SourceBounds:
    """The declared source bounds of eqs. 3.63-3.67 (no WBC budget yet)."""
    est_spec = scenario.estimation
    est = {k: est_spec.peak(k) for k in model.state_names if est_spec.peak(k) > 0.0}
    extra = [k for k in ("c", "cdot", "xi", "pc") if k not in model.state_names
             and est_spec.peak(k) > 0.0]
    if extra:
        raise ScenarioError(
            f"estimation.{extra[0]}: model {model.model} has no such state; "
            f"valid components: {', '.join(model.state_names)}")
    return SourceBounds(
        a_peak=scenario.actuation.peak, n_peak=scenario.model_error.peak,
        ndot_peak=scenario.model_error.rate_peak, est_peak=est, delay=scenario.delay.seconds)


def resolve_gains(scenario: Scenario, model: CoMModel, sources: SourceBounds,
                  w_peak: float = 0.0) -> Gains:
    """The scenario's fixed gains, or those minimising the cCoP bound (with the declared
    residual orthogonal to B, w_peak [m], when it is known before the gains)."""
    if scenario.gains.mode == "fixed":
        return Gains(scenario.gains.k, scenario.gains.lam)
    return optimal_gains(model, scenario.tau, sources, w_peak=w_peak).gains


def prepare(scenario: Scenario, w_perp_peak: float = LINEAR_W_PERP,
            budget: WBCBudget | None = None) -> RunContext:
    """Resolve model, sources, gains and bounds of a scenario; generate its disturbances.

    ``budget`` replaces the robot's measured WBC budget (tools.calibrate, which measures it).
    """
    model, sources, cert = certify(scenario, w_perp_peak, budget)
    return RunContext(scenario, model, sources, cert, inject(scenario, cert, scenario.n_ticks))


def certify(scenario: Scenario, w_perp_peak: float = LINEAR_W_PERP,
            budget: WBCBudget | None = None) -> tuple[CoMModel, SourceBounds, Certificate]:
    """The model, the declared sources (the WBC budget in ``extra_u_peak``) and the certificate
    (gains, u_peak 3.36, bounds 4.9-4.14) a run of ``scenario`` would use."""
    omega, gamma = _robot_omega_gamma(scenario)
    model = CoMModel(scenario.model, omega, gamma if scenario.model == "pdxp" else None)
    sources = source_bounds(scenario, model)
    mujoco_plant = scenario.plant == "mujoco"
    if mujoco_plant:
        budget = budget or budget_for(scenario)
    declared = scenario.certificate  # a declared value (re-checking a log) overrides
    zoh = budget.zoh if mujoco_plant else 0.0
    if declared.wbc_budget is not None:
        zoh = declared.wbc_budget
    sources = dataclasses.replace(sources, extra_u_peak=zoh)
    # the calibrations measure the residual at their own tau only; at another tau the bound
    # derived from the instantaneous error (it grows with tau, and with the gains) is declared
    # if larger
    w_measured = budget.w_perp if mujoco_plant else None
    measured_here = w_measured is not None and abs(scenario.tau - CALIBRATION_TAU) < 1e-12
    gains = resolve_gains(scenario, model, sources, w_measured if measured_here else 0.0)
    cert = make_certificate(model, scenario.tau, gains, sources, w_perp_peak)
    w_perp = w_perp_peak
    if mujoco_plant:
        w_perp = w_measured if measured_here else max(
            w_perp_bound(cert, budget.instantaneous), w_measured or 0.0)
    if declared.w_perp is not None:
        w_perp = declared.w_perp
    if w_perp != w_perp_peak:  # the bounds cover the declared residual (make_certificate)
        cert = make_certificate(model, scenario.tau, gains, sources, w_perp)
    return model, sources, cert


def resolved_scenario(ctx: RunContext) -> Scenario:
    """The scenario as used: omega, gamma, the gains and the budgets written out, so that a log
    re-checks alone."""
    sc = ctx.scenario
    return sc.replace(
        omega=ctx.model.omega, gamma=ctx.model.gamma,
        gains=dataclasses.replace(sc.gains, mode="fixed", k=float(ctx.cert.gains.k),
                                  lam=float(ctx.cert.gains.lam)),
        certificate=dataclasses.replace(sc.certificate,
                                        wbc_budget=float(ctx.sources.extra_u_peak),
                                        w_perp=float(ctx.cert.w_perp_peak)))


def _linear_tick(ctx: RunContext, i: int, axis_logs: dict) -> FeedbackTick:
    axes = {}
    for axis, log in axis_logs.items():
        inj = ctx.injected[axis]
        axes[axis] = AxisTick(
            log["x"][i], log["x_ref"][i], log["x"][i + 1], log["x_ref"][i + 1],
            log["u_cmd"][i], log["u"][i], log["u_ref"][i],
            Injection(inj["a"][i], inj["n"][i], inj["est"][i], ndot=inj["ndot"][i]))
    return FeedbackTick(i, i * ctx.tau, axes)


def run_linear(ctx: RunContext, out: Path, mcap: McapLog, progress: Progress) -> dict:
    """The exact linear plant, both axes (controller.linear)."""
    wall = time.perf_counter()
    axis_logs = {}
    for axis in AXES:
        inj = Injected(**ctx.injected[axis])
        log = simulate(ctx.model, ctx.cert.gains, ctx.tau, ctx.sources.delay, inj)
        axis_logs[axis] = {"x": log.x, "x_ref": log.x_ref, "u_cmd": log.u_cmd,
                           "u": log.u_eff, "u_ref": log.u_ref}
    for i in range(ctx.n_ticks):
        mcap.write(FEEDBACK_TOPIC, i * ctx.tau, _linear_tick(ctx, i, axis_logs).to_message(),
                   raw=True)
        progress.update((i + 1) * ctx.tau)
    elapsed = time.perf_counter() - wall
    timing = {"real_time_factor": ctx.scenario.duration / max(elapsed, 1e-9),
              "wbc_solve_us_median": 0.0, "mpc_solve_us_median": 0.0,
              "tick_us_median": 1e6 * elapsed / ctx.n_ticks}
    return write_summary(out, ctx, axis_logs, {"timing": timing})


def sweep_dir(out: Path, tau: float) -> Path:
    """Directory of a sweep's run at period tau [s]."""
    return Path(out) / f"tau-{round(tau * 1000):03d}ms"


def run_sweep(scenario: Scenario, out: Path, quiet: bool = False) -> dict:
    """One run per period of ``sweep_tau`` into ``out/tau-<ms>ms``; a combined summary."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(schema.dumps(scenario))
    rows = []
    for tau in scenario.sweep_tau:
        summary = run(scenario.replace(tau=tau, sweep_tau=()), sweep_dir(out, tau), quiet)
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


def run(scenario: Scenario, out: str | Path, quiet: bool = False,
        budget: WBCBudget | None = None) -> dict:
    """Run a scenario into directory ``out``; return its summary (summary.json's content).

    ``budget``: the WBC budget to use instead of the robot's measured one.
    """
    out = Path(out)
    if scenario.sweep_tau:
        return run_sweep(scenario, out, quiet)
    out.mkdir(parents=True, exist_ok=True)
    ctx = prepare(scenario, budget=budget)
    (out / "scenario.toml").write_text(schema.dumps(resolved_scenario(ctx)))
    mcap = McapLog(out / "data.mcap")
    mcap.write("/certificate", 0.0, {
        "u_peak": ctx.cert.u_peak, "bounds": ctx.cert.bounds, "k": ctx.cert.gains.k,
        "lam": ctx.cert.gains.lam, "w_perp_peak": ctx.cert.w_perp_peak,
        "extra_u_peak": ctx.sources.extra_u_peak})
    progress = Progress(scenario.duration, quiet)
    try:
        if scenario.plant == "linear":
            summary = run_linear(ctx, out, mcap, progress)
        else:
            from scenarios.sim.plant import run_mujoco  # MuJoCo loads only for MuJoCo runs

            summary = run_mujoco(ctx, out, mcap, progress)
    finally:
        progress.close()
        mcap.close()
    if scenario.record.rerun:
        write_rrd(out)
    return summary
