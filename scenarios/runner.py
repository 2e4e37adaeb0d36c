"""The scenario runner: resolve a scenario, inject its disturbances, run a plant, record, certify.

Every run writes ``<out>/scenario.toml`` first (what is used, defaults and optimal gains resolved),
then streams ``data.mcap`` while it runs (its header: the same scenario, its hash, the software
versions and the certificate), ends it with a ``/status`` message and ``summary.json``, then
builds ``recording.rrd``. It is written in ``<out>.incomplete`` and renamed into place when it
ends (:mod:`scenarios.runlog.rundir`); a run that raises inside its loop, or is interrupted,
ends all the same, with the log of everything up to there and its status. A recording that
fails to build costs nothing else: the run is moved into place, its summary says
``"recording": {"status": "failed", "error": ...}`` and no partial recording.rrd is left.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import platform
import time
import tomllib
from pathlib import Path

import robots
from controller.certificate import Certificate, make_certificate, w_perp_bound
from controller.linear import Injected, simulate
from controller.models import CoMModel, Gains, closed_loop, jury_violations
from controller.optimal import optimal_gains
from controller.uncertainty import SourceBounds
from scenarios import schema
from scenarios.between_bounds import between_record
from scenarios.budgets import WBCBudget, budget_for
from scenarios.envelope import judge, refuse_outside
from scenarios.interrupt import StopRequest
from scenarios.progress import Progress
from scenarios.runlog.mcap import STATUS_TOPIC, McapLog
from scenarios.runlog.rerun import build_recording
from scenarios.runlog.rundir import RunDir
from scenarios.runlog.summary import amend_summary, write_summary
from scenarios.runlog.ticks import FEEDBACK_TOPIC, AxisTick, FeedbackTick, Injection
from scenarios.sim.context import RunContext
from scenarios.sim.injection import inject
from scenarios.spec import AXES, Scenario, ScenarioError

__all__ = ["certificate_record", "certify", "prepare", "resolved_scenario", "run",
           "source_bounds"]

SCENARIO_METADATA = "boundwalk.scenario"  # MCAP metadata: the resolved scenario, its sha256
VERSIONS_METADATA = "boundwalk.versions"
VERSIONED = ("boundwalk", "numpy", "scipy", "mujoco", "pin", "proxsuite", "numba", "mcap",
             "rerun-sdk")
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
        gains = Gains(scenario.gains.k, scenario.gains.lam)
        a, b = model.discretise(scenario.tau)
        violated = jury_violations(closed_loop(a, b, gains.row(model.model)))
        if violated:  # named as the file names them, not by the closed-loop matrix
            raise ScenarioError(
                f"gains.k, gains.lam: {gains.k!r}, {gains.lam!r} do not stabilise model "
                f"{model.model} at tau = {scenario.tau!r} s ({violated[0]})")
        return gains
    return optimal_gains(model, scenario.tau, sources, w_peak=w_peak).gains


def prepare(scenario: Scenario, w_perp_peak: float = LINEAR_W_PERP,
            budget: WBCBudget | None = None) -> RunContext:
    """Resolve model, sources, gains and bounds of a scenario; generate its disturbances.

    ``budget`` replaces the robot's measured WBC budget (tools.calibrate, which measures it).
    """
    if scenario.plant == "mujoco":
        budget = budget or budget_for(scenario)
    model, sources, cert = certify(scenario, w_perp_peak, budget)
    inst, impulse = wbc_variation(scenario, budget)
    return RunContext(scenario, model, sources, cert, inject(scenario, cert, scenario.n_ticks),
                      wbc_instantaneous=inst, wbc_impulse=impulse)


def wbc_variation(scenario: Scenario,
                  budget: WBCBudget | None) -> tuple[float | None, float | None]:
    """The WBC's within-period variation a run allows: (instantaneous error [m], impulse over a
    period [m s]), each the scenario's declared one, else the budget's (None: neither)."""
    inst, impulse = scenario.certificate.wbc_instantaneous, scenario.certificate.wbc_impulse
    if budget is not None:
        inst = budget.instantaneous if inst is None else inst
        impulse = budget.impulse if impulse is None else impulse
    return inst, impulse


def with_wbc_budget(sources: SourceBounds, zoh: float | None, instantaneous: float | None,
                    impulse: float | None) -> SourceBounds:
    """``sources`` with the WBC's budget: its zoh part [m] added to u_peak (extra_u_peak), and
    the within-period variation the 1 ms check allows (2 x the instantaneous error [m], or the
    impulse over a period [m s]), whose miss by the Smith predictor enters u_peak and the MPC's
    initial set (None: none)."""
    return dataclasses.replace(sources, extra_u_peak=zoh,
                               u_deviation=2.0 * (instantaneous or 0.0), u_impulse=impulse or 0.0)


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
    inst, impulse = wbc_variation(scenario, budget if mujoco_plant else None)
    sources = with_wbc_budget(sources, zoh, inst, impulse)
    # the calibrations measure the residual at their own tau only; at another tau the bound
    # derived from the instantaneous error (it grows with tau, and with the gains) is declared
    # if larger
    w_measured = budget.w_perp if mujoco_plant else None
    measured_here = (w_measured is not None and budget.w_perp_tau is not None
                     and abs(scenario.tau - budget.w_perp_tau) < 1e-12)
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
                                        w_perp=float(ctx.cert.w_perp_peak),
                                        wbc_instantaneous=ctx.wbc_instantaneous,
                                        wbc_impulse=ctx.wbc_impulse))


def check_resolved(ctx: RunContext) -> None:
    """Range-check what was resolved at run time (optimal gains, the robot's omega and gamma,
    the budgets) as a scenario file's own fields, before the run: a run must not write a
    scenario.toml that its own check then refuses."""
    try:
        schema.resolve(tomllib.loads(schema.dumps(resolved_scenario(ctx))))
    except ScenarioError as exc:
        raise ScenarioError(f"{exc} (resolved for this scenario: model {ctx.model.model}, "
                            f"omega {ctx.model.omega!r}, gamma {ctx.model.gamma!r}, "
                            f"tau {ctx.tau!r} s)") from None


def _linear_tick(ctx: RunContext, i: int, axis_logs: dict) -> FeedbackTick:
    axes = {}
    for axis, log in axis_logs.items():
        inj = ctx.injected[axis]
        axes[axis] = AxisTick(
            log["x"][i], log["x_ref"][i], log["x"][i + 1], log["x_ref"][i + 1],
            log["u_cmd"][i], log["u"][i], log["u_ref"][i],
            Injection(inj["a"][i], inj["n"][i], inj["est"][i], ndot=inj["ndot"][i]))
    return FeedbackTick(i, i * ctx.tau, axes)


def run_linear(ctx: RunContext, out: Path, mcap: McapLog, progress: Progress,
               stop: StopRequest | None = None) -> dict:
    """The exact linear plant, both axes (controller.linear); ``stop`` ends it at a tick."""
    wall = progress.start()
    axis_logs = {}
    for axis in AXES:
        inj = Injected(**ctx.injected[axis])
        log = simulate(ctx.model, ctx.cert.gains, ctx.tau, ctx.sources.delay, inj)
        axis_logs[axis] = {"x": log.x, "x_ref": log.x_ref, "u_cmd": log.u_cmd,
                           "u": log.u_eff, "u_ref": log.u_ref}
    done, error = 0, ""
    try:
        for i in range(ctx.n_ticks):
            if stop is not None and stop.requested:
                break
            mcap.write(FEEDBACK_TOPIC, i * ctx.tau,
                       _linear_tick(ctx, i, axis_logs).to_message(), raw=True)
            done = i + 1
            # on disk before it is reported, so a kill keeps every tick the bar showed; every
            # 0.1 s simulated, not every tick as on MuJoCo: this loop only writes (the plant
            # was solved above), ~15000 ticks/s, and a chunk per tick cost 10x its time
            if progress.due(done * ctx.tau):
                mcap.sync()
            progress.update(done * ctx.tau)
    except Exception as exc:  # recorded in the summary; the log is kept up to here
        error = f"{type(exc).__name__}: {exc}"
    if done < ctx.n_ticks:  # the summary covers the ticks logged, no more
        axis_logs = {a: {k: v[: done + 1] if k in ("x", "x_ref") else v[:done]
                         for k, v in lg.items()} for a, lg in axis_logs.items()}
    elapsed = time.perf_counter() - wall
    timing = {"real_time_factor": done * ctx.tau / max(elapsed, 1e-9),
              "wbc_solve_us_median": 0.0, "mpc_solve_us_median": 0.0,
              "tick_us_median": 1e6 * elapsed / max(done, 1)}
    status = "crashed" if error else "interrupted" if done < ctx.n_ticks else "complete"
    return write_summary(out, ctx, axis_logs, {"timing": timing, "status": status,
                                               "ticks": done, "error": error})


def sweep_dir(out: Path, tau: float) -> Path:
    """Directory of a sweep's run at period tau [s]."""
    return Path(out) / f"tau-{round(tau * 1000):03d}ms"


def _sweep_into(scenario: Scenario, ctxs: list[RunContext], rd: RunDir, quiet: bool,
                stop: StopRequest) -> dict:
    """The sweep's runs into ``rd.path/tau-<ms>ms`` (already prepared); a combined summary.
    An interruption ends the sweep with the run it stopped."""
    out = rd.path
    (out / "scenario.toml").write_text(schema.dumps(scenario))
    rows = []
    for ctx in ctxs:
        sub = sweep_dir(out, ctx.tau)
        sub.mkdir()
        summary = _run_into(ctx, sub, quiet, stop, rd)
        rows.append({"tau": ctx.tau, "passed": summary["passed"], "fell": summary["fell"],
                     "status": summary["status"], "ticks": summary["ticks"],
                     "error": summary.get("error", ""),
                     "assumption_violations": summary["assumption_violations"],
                     "variables": summary["variables"], "gains": summary["gains"],
                     "u_peak": summary["u_peak"], "timing": summary["timing"]}
                    | ({"recording": summary["recording"]} if "recording" in summary else {}))
        if summary["status"] != "complete":
            break
    statuses = [r["status"] for r in rows]
    status = next((s for s in statuses if s != "complete"), "complete")
    combined = {"passed": status == "complete" and all(r["passed"] for r in rows),
                "status": status, "sweep": rows, "variables": {},
                "assumption_violations": sum(r["assumption_violations"] for r in rows),
                "fell": any(r["fell"] for r in rows),
                "timing": {"real_time_factor": min(r["timing"]["real_time_factor"] for r in rows)}}
    for r in rows:
        for key, v in r["variables"].items():
            combined["variables"][f"{key}@{round(r['tau'] * 1000)}ms"] = v
    (out / "summary.json").write_text(json.dumps(combined, indent=2, default=float))
    return combined


def software_versions() -> dict[str, str]:
    """The versions a log was written with (package metadata: nothing is imported)."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in VERSIONED:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "absent"
    return out


def _write_header(mcap: McapLog, ctx: RunContext, toml_text: str) -> None:
    """What makes data.mcap self-contained: the resolved scenario and its hash, the versions,
    the certificate (``logcheck`` compares each with what scenario.toml gives)."""
    mcap.metadata(SCENARIO_METADATA, {
        "toml": toml_text, "sha256": hashlib.sha256(toml_text.encode()).hexdigest()})
    mcap.metadata(VERSIONS_METADATA, software_versions())
    mcap.write("/certificate", 0.0, certificate_record(ctx))


def certificate_record(ctx: RunContext) -> dict:
    """The /certificate message of a run: every number its bounds were made of, and the bounds
    over a whole period the 1 ms check uses (``between``: None where it does not apply)."""
    return {"u_peak": ctx.cert.u_peak, "bounds": ctx.cert.bounds, "k": ctx.cert.gains.k,
            "lam": ctx.cert.gains.lam, "w_perp_peak": ctx.cert.w_perp_peak,
            "extra_u_peak": ctx.sources.extra_u_peak, "tau": ctx.tau,
            "model": ctx.model.model, "omega": ctx.model.omega, "gamma": ctx.model.gamma,
            "between": between_record(resolved_scenario(ctx), ctx.cert)}


def _run_into(ctx: RunContext, out: Path, quiet: bool, stop: StopRequest,
              rd: RunDir | None = None) -> dict:
    """One prepared run into the existing directory ``out``; its summary. ``rd`` is told to
    keep the directory on an error once the plant's loop has ended (it has a log then)."""
    toml_text = schema.dumps(resolved_scenario(ctx))
    (out / "scenario.toml").write_text(toml_text)
    mcap = McapLog(out / "data.mcap")
    _write_header(mcap, ctx, toml_text)
    progress = Progress(ctx.scenario.duration, quiet)
    try:
        if ctx.scenario.plant == "linear":
            summary = run_linear(ctx, out, mcap, progress, stop)
        else:
            from scenarios.sim.plant import run_mujoco  # MuJoCo loads only for MuJoCo runs

            summary = run_mujoco(ctx, out, mcap, progress, stop)
        if rd is not None:
            rd.keep = True
        mcap.write(STATUS_TOPIC, summary["ticks"] * ctx.tau, {
            "status": summary["status"], "ticks": summary["ticks"], "n_ticks": ctx.n_ticks,
            "fell": summary["fell"], "error": summary.get("error", ""),
            "signal": stop.signal})
    finally:
        progress.close()
        mcap.close()
    if ctx.scenario.record.rerun:
        summary = amend_summary(out, summary, recording=build_recording(out))
    return summary


def run(scenario: Scenario, out: str | Path, quiet: bool = False,
        budget: WBCBudget | None = None, force: bool = False,
        uncertified: bool = False) -> dict:
    """Run a scenario into directory ``out``; return its summary (summary.json's content).

    ``budget``: the WBC budget to use instead of the robot's measured one. ``out`` must not
    hold anything yet unless ``force`` (then it is replaced whole when the run ends); the run is
    written beside it (:class:`RunDir`) and moved into place when it ends. SIGINT and SIGTERM
    end it at the next feedback tick with ``"status": "interrupted"``. A scenario outside its
    family's declared envelope (``scenarios.envelope``) is refused unless ``uncertified``; the
    summary's ``envelope`` entry says whether it ran certified.
    """
    out = Path(out)
    # everything that can be refused is, before a directory exists
    subs = [scenario.replace(tau=t, sweep_tau=()) for t in scenario.sweep_tau] or [scenario]
    verdicts = [judge(sc) for sc in subs]
    if not uncertified:
        for verdict in verdicts:
            refuse_outside(verdict)
    ctxs = [dataclasses.replace(prepare(sc, budget=budget), envelope=v.summary())
            for sc, v in zip(subs, verdicts, strict=True)]
    for ctx in ctxs:
        check_resolved(ctx)
    with RunDir(out, force) as rd, StopRequest() as stop:
        if scenario.sweep_tau:
            summary = _sweep_into(scenario, ctxs, rd, quiet, stop)
        else:
            summary = _run_into(ctxs[0], rd.path, quiet, stop, rd)
        rd.commit()
    return summary
