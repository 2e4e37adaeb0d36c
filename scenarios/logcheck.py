"""``boundwalk check``: recompute a run's bounds from its log alone and check every tick.

The bounds come from the log's ``scenario.toml`` (the resolved scenario, with the gains and the
declared budgets written out), never from the run's own verdict; that file must be the one the
run wrote (the hash data.mcap carries, and the log's own /certificate record, say so), else the
log is refused (:class:`LogMismatchError`) rather than checked against bounds it never had.
The log's ``/status`` record says how the run ended: a fall is a failure like a violation; an
interrupted, crashed, killed or cut run is incomplete, unless its ticks already violate a bound.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from controller.certificate import Certificate, axis_variables, check_axis, make_certificate
from controller.errors import BoundwalkError
from controller.models import CoMModel, Gains
from scenarios import schema
from scenarios.between_bounds import between_record
from scenarios.runlog.mcap import STATUS_TOPIC, McapContents, read_contents
from scenarios.runlog.rundir import final_dir
from scenarios.runlog.series import unit_of
from scenarios.runlog.ticks import FEEDBACK_TOPIC, FeedbackTick, axis_arrays, read_feedback
from scenarios.runner import SCENARIO_METADATA, source_bounds, with_wbc_budget
from scenarios.spec import AXES

__all__ = ["CheckResult", "DamagedLogError", "IncompleteLogError", "LogMismatchError",
           "certificate_of", "check", "check_ticks", "missing_ticks", "print_table",
           "recomputed_certificate", "refuse_damaged", "resolved_of"]


class IncompleteLogError(BoundwalkError):
    """A log directory that cannot be checked (missing file, truncated data)."""


class LogMismatchError(BoundwalkError):
    """A scenario.toml that is not the one its data.mcap was written with."""


class DamagedLogError(BoundwalkError):
    """A data.mcap with damaged records (a chunk whose CRC or decompression fails): what it
    says cannot be trusted whole, so it is checked by no one."""


def refuse_damaged(path: Path, log: McapContents) -> None:
    """Raise :class:`DamagedLogError` naming the file and the damage, if any."""
    if log.damaged:
        raise DamagedLogError(f"{path}: {'; '.join(log.damaged)} (read around it: "
                              f"{sum(len(v) for v in log.messages.values())} messages of "
                              f"{', '.join(CHECKED_TOPICS)}; a damaged log is not checked)")


CHECKED_TOPICS = [FEEDBACK_TOPIC, "/certificate", STATUS_TOPIC]
CERT_FIELDS = ("u_peak", "k", "lam", "w_perp_peak", "extra_u_peak", "tau", "omega")


@dataclass(frozen=True)
class CheckResult:
    """The verdict of a log: per variable row (``c_x``, ``pc_y``, ``Z_x`` ...) its max error,
    bound, utilisation and violations; the assumption violations; ``fell`` (the robot fell: the
    run ended early, a failure); ``incomplete``: ``""`` or why the log does not cover the whole
    run (interrupted, crashed, killed, truncated, ticks missing). Passed when none of these;
    ``index`` (a cut or damaged summary section: every message read, indexed readers need it
    rebuilt) is said beside the verdict, not in it."""

    variables: dict[str, dict[str, float]]
    assumption_violations: int
    fell: bool = False
    incomplete: str = ""
    index: str = ""  # "" or what is wrong with data.mcap's index (no message lost)

    @property
    def violated(self) -> bool:
        """A bound or an assumption violated in the ticks logged."""
        return bool(self.assumption_violations) or any(
            v["violations"] for v in self.variables.values())

    @property
    def passed(self) -> bool:
        return not self.violated and not self.fell and not self.incomplete


def recomputed_certificate(sc) -> Certificate:
    """The bounds of a resolved scenario (gains and declared budgets written out)."""
    model = CoMModel(sc.model, sc.omega, sc.gamma if sc.model == "pdxp" else None)
    gains = Gains(sc.gains.k, sc.gains.lam)
    declared = sc.certificate
    sources = with_wbc_budget(source_bounds(sc, model), declared.wbc_budget,
                              declared.wbc_instantaneous, declared.wbc_impulse)
    return make_certificate(model, sc.tau, gains, sources, declared.w_perp)


def _same(a: float, b: float) -> bool:
    return a == b or abs(a - b) <= 1e-9 * max(abs(a), abs(b))


def _compare_hash(run_dir: Path, text: str, log: McapContents) -> None:
    """Refuse a scenario.toml other than the log's own, by the hash the log carries (first:
    an edited file may not even make a certificate, e.g. gains unstable at another tau)."""
    header = log.metadata.get(SCENARIO_METADATA)
    if header and header.get("sha256") != hashlib.sha256(text.encode()).hexdigest():
        raise LogMismatchError(
            f"{run_dir / 'scenario.toml'} does not match data.mcap (edited after the run? the "
            f"log's own scenario is its '{SCENARIO_METADATA}' metadata)")


def _compare(run_dir: Path, log: McapContents, cert: Certificate, extra_u_peak: float,
             sc) -> None:
    """Refuse a scenario.toml whose certificate differs from the log's /certificate record
    (what catches an edit in a log written before the hash)."""
    mismatch = f"{run_dir / 'scenario.toml'} does not match data.mcap"
    records = log.messages.get("/certificate")
    if not records:
        raise IncompleteLogError(f"{run_dir / 'data.mcap'}: {log.note or 'no /certificate record'}")
    logged = records[0]
    mine = {"u_peak": cert.u_peak, "k": cert.gains.k, "lam": cert.gains.lam,
            "w_perp_peak": cert.w_perp_peak, "extra_u_peak": extra_u_peak, "tau": cert.tau,
            "omega": cert.model.omega}
    for key in CERT_FIELDS:
        if key in logged and logged[key] is not None and not _same(logged[key], mine[key]):
            raise LogMismatchError(f"{mismatch}: {key} {mine[key]!r} != {logged[key]!r}")
    for key, bound in logged.get("bounds", {}).items():
        if not _same(bound, cert.bounds.get(key, float("nan"))):
            raise LogMismatchError(f"{mismatch}: bound {key} {cert.bounds.get(key)!r} != "
                                   f"{bound!r}")
    if logged.get("between") is not None:  # older logs have none: nothing to compare
        _compare_between(mismatch, logged["between"], between_record(sc, cert))


def _compare_between(mismatch: str, logged: dict, mine: dict | None) -> None:
    """The inter-sample allowance and bounds as the scenario gives them against the log's."""
    if mine is None:
        raise LogMismatchError(f"{mismatch}: the log has inter-sample bounds, the scenario "
                               "has no 1 ms check")
    for key in ("deviation", "impulse"):
        if not _same(logged[key], mine[key]):
            raise LogMismatchError(f"{mismatch}: between.{key} {mine[key]!r} != "
                                   f"{logged[key]!r}")
    for key, bound in logged["bounds"].items():
        if not _same(bound, mine["bounds"].get(key, float("nan"))):
            raise LogMismatchError(f"{mismatch}: between.bounds.{key} "
                                   f"{mine['bounds'].get(key)!r} != {bound!r}")


def certificate_of(run_dir: Path) -> tuple[Certificate, list[FeedbackTick]]:
    """The bounds recomputed from a complete log's scenario.toml, and its feedback ticks
    (for the tools that measure a run; :func:`check` is the verdict)."""
    run_dir = Path(run_dir)
    sc = resolved_of(run_dir)
    ticks, note = read_feedback(run_dir)
    if note or len(ticks) < sc.n_ticks:
        raise IncompleteLogError(f"{run_dir / 'data.mcap'}: {note or 'the run ended early'}")
    return recomputed_certificate(sc), ticks


def resolved_of(run_dir: Path):
    """A log's scenario.toml, refused unless it has the values a run writes out."""
    sc = schema.load(run_dir / "scenario.toml")
    if sc.omega is None or sc.certificate.wbc_budget is None or sc.certificate.w_perp is None:
        raise IncompleteLogError(
            f"{run_dir / 'scenario.toml'}: omega, certificate.wbc_budget and certificate.w_perp "
            "must be written out (a run's resolved scenario has them)")
    return sc


def _incomplete(log: McapContents, ticks: list, sc, run_dir: Path) -> tuple[str, bool]:
    """Why the log does not cover the run (or ""), and whether the robot fell."""
    status = (log.messages.get(STATUS_TOPIC) or [None])[-1]
    if status is None:
        if len(ticks) == sc.n_ticks and log.data_complete:  # a log from before /status
            return "", False
        cut = f", {log.note}" if log.note else ""
        what = f"{run_dir / 'data.mcap'}: no end record after {len(ticks)} of {sc.n_ticks} " \
               f"ticks{cut}"
        if run_dir != final_dir(run_dir):  # a staging directory: the run never ended
            return (f"{what}: the run was killed or is still running (`boundwalk recover "
                    f"{final_dir(run_dir)}` rebuilds its index, summary and recording)"), False
        # a run only moves into place once its end is logged: this file was cut since
        return f"{what} (cut or damaged after the run ended)", False
    if log.note:
        return f"{run_dir / 'data.mcap'}: {log.note}", False
    if status["status"] != "complete":
        detail = f": {status['error']}" if status.get("error") else ""
        return (f"the run was {status['status']} after {len(ticks)} of {sc.n_ticks} "
                f"ticks{detail}"), False
    if status.get("fell"):
        return "", True
    if len(ticks) < sc.n_ticks:
        return f"{len(ticks)} of {sc.n_ticks} feedback ticks, and no reason logged", False
    return "", False


def check_ticks(cert: Certificate, ticks: list[FeedbackTick]) -> tuple[dict, int]:
    """The variables table and the assumption violations of ``ticks``, each run of consecutive
    ticks checked alone: across a gap (ticks lost to a damaged chunk) no period links the two
    states either side, so checking them as one would report violations that never were."""
    a, b = cert.model.discretise(cert.tau)
    variables: dict[str, dict[str, float]] = {}
    assumption = 0
    starts = [n for n in range(1, len(ticks)) if ticks[n].tick != ticks[n - 1].tick + 1]
    for lo, hi in zip([0, *starts], [*starts, len(ticks)], strict=True):
        for axis in AXES:
            chk = check_axis(cert, *axis_arrays(ticks[lo:hi], axis, a, b))
            assumption += chk.assumption_violations
            for key, row in axis_variables(chk, axis).items():
                seen = variables.setdefault(key, row)
                if seen is not row:  # a later run of ticks: the worst of both
                    variables[key] = {"max_error": max(seen["max_error"], row["max_error"]),
                                      "bound": row["bound"],
                                      "utilisation": max(seen["utilisation"], row["utilisation"]),
                                      "violations": seen["violations"] + row["violations"]}
    return variables, assumption


def missing_ticks(ticks: list[FeedbackTick]) -> str:
    """``""`` if the ticks are 0, 1, ... without a gap, else which are missing (a log recovered
    around a damaged chunk keeps the ticks on either side of it)."""
    for n, tick in enumerate(ticks):
        if tick.tick != n:
            return f"feedback ticks {n} to {tick.tick - 1} are missing (lost to damage)"
    return ""


def check_run(run_dir: Path) -> CheckResult:
    """Check one run directory (scenario.toml and data.mcap)."""
    for name in ("scenario.toml", "data.mcap"):
        if not (run_dir / name).exists():
            raise IncompleteLogError(f"{run_dir}: missing {name}")
    log = read_contents(run_dir / "data.mcap", CHECKED_TOPICS)
    refuse_damaged(run_dir / "data.mcap", log)
    _compare_hash(run_dir, (run_dir / "scenario.toml").read_text(), log)
    sc = resolved_of(run_dir)
    cert = recomputed_certificate(sc)
    _compare(run_dir, log, cert, sc.certificate.wbc_budget, sc)
    ticks = [FeedbackTick.from_message(m) for m in log.messages.get(FEEDBACK_TOPIC, [])]
    if not ticks:
        raise IncompleteLogError(f"{run_dir / 'data.mcap'}: {log.note or 'no /feedback messages'}")
    incomplete, fell = _incomplete(log, ticks, sc, run_dir)
    gap = missing_ticks(ticks)
    if gap and not incomplete:
        incomplete = gap
    variables, assumption = check_ticks(cert, ticks)
    return CheckResult(variables, assumption, fell, incomplete, log.index)


def check(run_dir: str | Path) -> dict[str, CheckResult]:
    """Check a run directory, or each run of a sweep directory (sub-runs ``tau-*ms``):
    {run name: result}."""
    run_dir = Path(run_dir)
    subs = sorted(p for p in run_dir.glob("tau-*ms") if p.is_dir())
    if subs and not (run_dir / "data.mcap").exists():
        return {sub.name: check_run(sub) for sub in subs}
    return {run_dir.name: check_run(run_dir)}


LEGEND = ("max error and bound in the unit shown; utilisation = max error / bound; Z: gauge of "
          "the error state in Z (<= 1 inside, eqs. 4.45-4.67)")


def print_table(variables: dict, assumption_violations: int) -> None:
    """The variables table of ``boundwalk run`` and ``boundwalk check``."""
    print(f"{'variable':<10}{'unit':>5}{'max error':>13}{'bound':>13}{'utilisation':>13}"
          f"{'violations':>12}")
    for key, v in variables.items():
        unit = unit_of(key)
        print(f"{key:<10}{unit:>5}{v['max_error']:>13.6g}{v['bound']:>13.6g}"
              f"{v['utilisation']:>13.3f}{v['violations']:>12d}")
    print(f"assumption violations: {assumption_violations}")
    print(LEGEND)
