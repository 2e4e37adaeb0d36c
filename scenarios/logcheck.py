"""``boundwalk check``: recompute a run's bounds from its log alone and check every tick.

The bounds come from the log's ``scenario.toml`` (the resolved scenario, with the gains and the
declared budgets written out), never from the run's own verdict.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from controller.certificate import Certificate, axis_variables, check_axis, make_certificate
from controller.errors import BoundwalkError
from controller.models import CoMModel, Gains
from scenarios import schema
from scenarios.runlog.ticks import FeedbackTick, axis_arrays, read_feedback
from scenarios.runner import source_bounds
from scenarios.spec import AXES

__all__ = ["CheckResult", "IncompleteLogError", "certificate_of", "check", "print_table"]


class IncompleteLogError(BoundwalkError):
    """A log directory that cannot be checked (missing file, truncated data)."""


@dataclass(frozen=True)
class CheckResult:
    """The verdict of a log: per variable row (``c_x``, ``pc_y``, ``Z_x`` ...) its max error,
    bound, utilisation and violations; the assumption violations; passed when none of either."""

    variables: dict[str, dict[str, float]]
    assumption_violations: int

    @property
    def passed(self) -> bool:
        return not self.assumption_violations and not any(
            v["violations"] for v in self.variables.values())


def certificate_of(run_dir: Path) -> tuple[Certificate, list[FeedbackTick]]:
    """The bounds recomputed from a log's scenario.toml (and the robot's declared budgets that
    the log recorded), and its feedback ticks."""
    sc = schema.load(run_dir / "scenario.toml")
    ticks, note = read_feedback(run_dir)
    if note or not ticks:
        raise IncompleteLogError(f"{run_dir / 'data.mcap'}: {note or 'no /feedback messages'}")
    if len(ticks) < sc.n_ticks:
        raise IncompleteLogError(
            f"{run_dir / 'data.mcap'}: {len(ticks)} of {sc.n_ticks} feedback ticks (the run "
            "ended early: the robot fell or the run failed; see summary.json)")
    if sc.omega is None or sc.certificate.wbc_budget is None or sc.certificate.w_perp is None:
        raise IncompleteLogError(
            f"{run_dir / 'scenario.toml'}: omega, certificate.wbc_budget and certificate.w_perp "
            "must be written out (a run's resolved scenario has them)")
    model = CoMModel(sc.model, sc.omega, sc.gamma if sc.model == "pdxp" else None)
    gains = Gains(sc.gains.k, sc.gains.lam)
    sources = dataclasses.replace(source_bounds(sc, model),
                                  extra_u_peak=sc.certificate.wbc_budget)
    return make_certificate(model, sc.tau, gains, sources, sc.certificate.w_perp), ticks


def check_run(run_dir: Path) -> CheckResult:
    """Check one run directory (scenario.toml and data.mcap)."""
    for name in ("scenario.toml", "data.mcap"):
        if not (run_dir / name).exists():
            raise IncompleteLogError(f"{run_dir}: missing {name}")
    cert, ticks = certificate_of(run_dir)
    a, b = cert.model.discretise(cert.tau)
    variables, assumption = {}, 0
    for axis in AXES:
        chk = check_axis(cert, *axis_arrays(ticks, axis, a, b))
        assumption += chk.assumption_violations
        variables.update(axis_variables(chk, axis))
    return CheckResult(variables, assumption)


def check(run_dir: str | Path) -> dict[str, CheckResult]:
    """Check a run directory, or each run of a sweep directory (sub-runs ``tau-*ms``):
    {run name: result}."""
    run_dir = Path(run_dir)
    subs = sorted(p for p in run_dir.glob("tau-*ms") if p.is_dir())
    if subs and not (run_dir / "data.mcap").exists():
        return {sub.name: check_run(sub) for sub in subs}
    return {run_dir.name: check_run(run_dir)}


def print_table(variables: dict, assumption_violations: int) -> None:
    """The variables table of ``boundwalk run`` and ``boundwalk check``."""
    print(f"{'variable':<10}{'max error':>13}{'bound':>13}{'utilisation':>13}{'violations':>12}")
    for key, v in variables.items():
        print(f"{key:<10}{v['max_error']:>13.6g}{v['bound']:>13.6g}"
              f"{v['utilisation']:>13.3f}{v['violations']:>12d}")
    print(f"assumption violations: {assumption_violations}")
