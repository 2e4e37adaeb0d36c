"""The check between feedback instants: every 1 ms state of a MuJoCo run against the bound of
its variable over a whole period (``controller.intersample``).

Within period i the reference flows under its held input, x_ref(s) = Phi(s) x_ref_i +
Gamma(s) u_ref_i, and the true state x(t_i + s) is the one logged per simulation step (``/wbc``,
``x``: the state at the step's start). The bound is the held-input one plus the drift of the
realised cCoP's variation p(r) - u_i within the period, delta = 2 x the WBC's instantaneous
budget (the convention of ``controller.certificate.w_perp_bound``); that variation is the
assumption, checked per step too (``assumption_violations``), as |u^| <= u_peak is at the
instants. A run that logs an impulse bound D (``certificate.wbc_impulse``, an envelope's
calibration) is checked on the integral of |p(r) - u_i| over each period instead, the spikes of a
touch-down being short: the drift is then D max |L Phi(r) H|. Models P->CCdot and P->X (whose
state flows under the realised cCoP); Pd->XP's state
holds the realised CoP itself, whose lag the 1 ms log does not separate, and is refused.
``write_between`` writes the verdict as ``between.json`` beside the run's summary (the campaign
worker does, for every MuJoCo run it can check).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.certificate import RTOL
from controller.intersample import intersample_bounds
from scenarios import schema
from scenarios.between_bounds import SUPREMUM_RTOL, allowance, has_between
from scenarios.logcheck import IncompleteLogError, certificate_of
from scenarios.runlog.mcap import read_mcap
from scenarios.runlog.summary import true_cop_summary
from scenarios.spec import AXES, ScenarioError

__all__ = ["BetweenResult", "SupportResult", "check_between", "check_support", "save_between",
           "write_between"]


@dataclass(frozen=True)
class BetweenResult:
    """Per variable row (``c_x``, ``xi_y``, ...) of the 1 ms check: max |error|, the bound over
    the period, the sampled bound, utilisation and violations; the per-step assumption
    violations (|p(r) - u_i| > delta per step, or its integral over a period above the
    impulse bound D); delta [m] and the largest |p(r) - u_i| [m]; the steps checked; D [m s]
    and the largest integral over a period [m s]."""

    variables: dict[str, dict[str, float]]
    assumption_violations: int
    deviation: float
    steps: int
    deviation_max: float = 0.0
    impulse: float = 0.0
    impulse_max: float = 0.0

    @property
    def passed(self) -> bool:
        return not self.assumption_violations and not any(
            v["violations"] for v in self.variables.values())


@dataclass(frozen=True)
class SupportResult:
    """The true CoP of every 1 ms step against the support polygon of the loaded soles: the
    smallest distance inside it [m] (None: a step with no sole loaded), the distance required
    (``certificate.cop_margin``) and the steps below it; the largest gap [m] between the true
    CoP and the realised cCoP (max over the axes)."""

    margin_min: float | None
    required: float
    violations: int
    steps: int
    gap_max: float

    @property
    def passed(self) -> bool:
        return not self.violations


def check_support(run_dir: str | Path) -> SupportResult | None:
    """The true CoP check of a MuJoCo run from its log (``/wbc`` ``cop_margin``, logged per
    step by the plant, ``wbc.measure.FloorForces``); None for a log without it."""
    run_dir = Path(run_dir)
    sc = schema.load(run_dir / "scenario.toml")
    msgs, _ = read_mcap(run_dir / "data.mcap", ["/wbc"])  # a cut log: checked up to the cut
    rows = msgs.get("/wbc", [])
    if not rows or "cop_margin" not in rows[0]:
        return None
    margin = np.array([-np.inf if m is None else m for r in rows for m in r["cop_margin"]])
    cop = np.concatenate([np.asarray(r["cop"], float) for r in rows])
    pc = np.concatenate([np.asarray(r["pc_realised"], float) for r in rows])
    gap = np.abs(cop - pc).max(axis=1)
    required = sc.certificate.cop_margin
    # the run's own rule (summary.json's true_cop); the gap ignores steps with no contact
    tc = true_cop_summary(margin, gap, required)
    return SupportResult(tc["margin_min_m"], required, tc["violations"], int(margin.size),
                         float(np.nanmax(gap, initial=0.0)))


def _steps(run_dir: Path, n_states: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t (M,) of each step's start [s], x (M, 2, n) and the realised cCoP (M, 2)."""
    msgs, note = read_mcap(run_dir / "data.mcap", ["/wbc"])
    rows = msgs.get("/wbc", [])
    if note or not rows or "x" not in rows[0]:
        raise IncompleteLogError(f"{run_dir / 'data.mcap'}: {note or 'no 1 ms states (/wbc x)'}")
    t = np.concatenate([np.asarray(r["t"], float) for r in rows])
    x = np.concatenate([np.asarray(r["x"], float).reshape(-1, 2, n_states) for r in rows])
    pc = np.concatenate([np.asarray(r["pc_realised"], float) for r in rows])
    h = float(t[1] - t[0]) if len(t) > 1 else float(t[0])
    return t - h, x, pc


def check_between(run_dir: str | Path, rtol: float = SUPREMUM_RTOL) -> BetweenResult:
    """Check every 1 ms state of a MuJoCo run against the inter-sample bounds."""
    run_dir = Path(run_dir)
    sc = schema.load(run_dir / "scenario.toml")
    if not has_between(sc):
        raise ScenarioError(f"model: the 1 ms check needs a MuJoCo run of model pcc or px, got "
                            f"{sc.plant} / {sc.model}")
    cert, ticks = certificate_of(run_dir)
    delta, impulse = allowance(sc)
    bounds = intersample_bounds(cert, rtol=rtol, deviation=delta, impulse=impulse)
    t, x, pc = _steps(run_dir, cert.model.n_states)
    tau = cert.tau
    step = float(t[1] - t[0]) if len(t) > 1 else 0.001
    period = np.floor(t / tau + 1e-9).astype(int)
    keep = period < len(ticks)  # the steps of closed periods
    t, x, pc, period = t[keep], x[keep], pc[keep], period[keep]
    s = t - period * tau
    # Phi(s), Gamma(s) once per step offset (s takes tau / h values)
    offsets, inverse = np.unique(np.round(s, 9), return_inverse=True)
    mats = [cert.model.discretise(float(o)) for o in offsets]
    phi = np.array([m[0] for m in mats])[inverse]
    gam = np.array([m[1] for m in mats])[inverse]
    variables: dict[str, dict[str, float]] = {}
    assumption, worst, worst_impulse = 0, 0.0, 0.0
    for j, axis in enumerate(AXES):
        x_ref = np.array([tk.axes[axis].x_ref for tk in ticks])[period]
        u_ref = np.array([tk.axes[axis].u_ref for tk in ticks])[period]
        u = np.array([tk.axes[axis].u for tk in ticks])[period]
        ref = np.einsum("mij,mj->mi", phi, x_ref) + gam * u_ref[:, None]
        err = x[:, j, :] - ref
        dev = np.abs(pc[:, j] - u)
        worst = max(worst, float(np.nanmax(dev, initial=0.0)))
        # the departure's integral over each period (1 ms steps, the input held over each)
        per_period = np.bincount(period, weights=np.nan_to_num(dev, nan=np.inf)) * step
        worst_impulse = max(worst_impulse, float(np.max(per_period, initial=0.0)))
        if impulse > 0.0:
            assumption += int(np.sum(~(per_period <= impulse * (1 + RTOL) + 1e-18)))
        else:
            assumption += int(np.sum(~(dev <= delta * (1 + RTOL) + 1e-15)))
        for key, row in cert.rows().items():
            values = np.abs(err @ row)
            b = bounds[key]
            top = float(np.nanmax(values)) if values.size else 0.0
            viol = int(np.sum(~(values <= b.bound * (1 + RTOL) + 1e-15)))
            variables[f"{key}_{axis}"] = {
                "max_error": top, "bound": float(b.bound), "sampled_bound": float(b.sampled),
                "utilisation": top / float(b.bound) if b.bound > 0 else 0.0, "violations": viol}
    return BetweenResult(variables, assumption, delta, len(t), worst, impulse, worst_impulse)


def write_between(run_dir: str | Path) -> BetweenResult:
    """Check a run between its instants and write ``between.json`` beside its summary (with the
    true CoP's check, :func:`check_support`, when the log has it)."""
    result = check_between(run_dir)
    save_between(run_dir, result)
    return result


def save_between(run_dir: str | Path, result: BetweenResult,
                 support: SupportResult | None = None) -> None:
    """Write ``result`` as ``run_dir/between.json``, with the true CoP's check (``support``,
    else :func:`check_support`'s) when the log has it."""
    support = support if support is not None else check_support(run_dir)
    extra = {} if support is None else {"true_cop": {
        "passed": support.passed, "margin_min_m": support.margin_min,
        "required_m": support.required, "violations": support.violations,
        "gap_max_m": support.gap_max}}
    (Path(run_dir) / "between.json").write_text(json.dumps({**extra,
        "passed": result.passed, "assumption_violations": result.assumption_violations,
        "deviation_m": result.deviation, "deviation_max_m": result.deviation_max,
        "impulse_m_s": result.impulse, "impulse_max_m_s": result.impulse_max,
        "steps": result.steps,
        "variables": result.variables}, indent=2))
