"""The feasible region of two sources, and the MuJoCo verification of an answer.

:func:`feasible_map` evaluates the certificate on a grid of two sources' bounds (each from 0 to
1.5 times its own answer); :func:`write_map` writes the data (JSON) and the figure (PNG, iso-lines
of the cCoP bound over the feasible region). :func:`verify` runs the robot at 0.98 times the answer
under the solved source's worst-case sequence and under random extremes: every run must pass, and
at 1.02 times the answer the certificate must no longer fit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from scenarios import schema
from scenarios.requirements import Answer, assess, printed, solve, source, support_of, with_value
from scenarios.runlog.mcap import jsonable
from scenarios.spec import Scenario, ScenarioError

__all__ = ["PROFILE_FIELD", "feasible_map", "verify", "write_map"]

# the injection profile that drives each source (the delay and tau have none)
PROFILE_FIELD = {"a": "actuation.profile", "n": "model_error.profile", "c": "estimation.profile",
                 "cdot": "estimation.profile", "xi": "estimation.profile",
                 "pc": "estimation.profile"}


def _axis_values(base: Scenario, key: str, grid: int) -> np.ndarray:
    src = source(key)
    top = solve(base, key, rtol=1e-3).value
    top = src.hi / 1.5 if top is None or top == src.hi else top
    values = np.linspace(0.0, 1.5 * top, grid)
    return np.unique(np.round(values * 1e3) / 1e3) if src.whole_ms else values


def feasible_map(base: Scenario, key_a: str, key_b: str, grid: int = 12) -> dict:
    """cCoP bound [m] and feasibility on a grid of two sources' bounds (SI units)."""
    if key_a == key_b:
        raise ScenarioError(f"--map: two different sources are needed, got {key_a!r} twice")
    src_a, src_b = source(key_a), source(key_b)
    a_values, b_values = _axis_values(base, key_a, grid), _axis_values(base, key_b, grid)
    support = support_of(base.robot)
    pc = np.full((len(b_values), len(a_values)), np.nan)
    ok = np.zeros_like(pc, dtype=bool)
    for i, vb in enumerate(b_values):
        for j, va in enumerate(a_values):
            sc = with_value(with_value(base, src_a, float(va)), src_b, float(vb))
            result = assess(sc, support)
            pc[i, j], ok[i, j] = result.bounds["pc"], result.feasible
    return {"robot": base.robot, "walking": base.walk.enabled, "tau": base.tau,
            "source_a": key_a, "source_b": key_b, "unit_a": src_a.unit, "unit_b": src_b.unit,
            "a": a_values, "b": b_values, "pc_bound_m": pc, "feasible": ok}


def write_map(data: dict, out: Path) -> Path:
    """``out/map-A-B.json`` (the data) and ``.png`` (the figure); the JSON's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"map-{data['source_a']}-{data['source_b']}"
    stem.with_suffix(".json").write_text(json.dumps(jsonable(data, finite=True), indent=1))
    sa, sb = source(data["source_a"]), source(data["source_b"])
    x, y = sa.scale * data["a"], sb.scale * data["b"]
    fig, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    ax.contourf(x, y, data["feasible"].astype(float), levels=[-0.5, 0.5, 1.5],
                colors=["#f2d0d0", "#d4ecd4"])
    lines = ax.contour(x, y, 1e3 * data["pc_bound_m"], levels=8, colors="k", linewidths=0.8)
    ax.clabel(lines, fmt="%.0f mm", fontsize=8)
    ax.set_xlabel(f"{sa.field} [{sa.printed_unit}]")
    ax.set_ylabel(f"{sb.field} [{sb.printed_unit}]")
    mode = "walking" if data["walking"] else "standing"
    ax.set_title(f"{data['robot']}, {mode}, tau = {1e3 * data['tau']:g} ms: certified (green), "
                 "cCoP bound iso-lines", fontsize=9)
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    plt.close(fig)
    return stem.with_suffix(".json")


def _verification_runs(answer: Answer, base: Scenario) -> list[tuple[str, Scenario]]:
    src = answer.source
    value = answer.value if src.whole_ms else 0.98 * answer.value
    near = with_value(base, src, value)
    duration = 6.0 if base.walk.enabled else 4.0
    common = {"duration": duration, "record.rerun": False, "worst_case.target": "pc",
              "worst_case.axis": "x"}
    runs = []
    for profile, seed in (("wcs", 1), ("random-extreme", 2), ("random-extreme", 3)):
        changes = {**common, "seed": seed}
        if src.key in PROFILE_FIELD:
            changes[PROFILE_FIELD[src.key]] = profile
        elif profile == "wcs":
            continue  # the delay and tau have no sequence of their own
        runs.append((f"{src.key}-{profile}-{seed}", schema.override(near, changes)))
    return runs


def verify(answer: Answer, base: Scenario, out: Path) -> dict:
    """MuJoCo runs at 0.98x the answer (the whole-ms answer itself for the delay and tau) must
    pass; at 1.02x (the next whole ms) the certificate must not fit."""
    from scenarios.runner import run

    src, lines, rows = answer.source, [], []
    for name, sc in _verification_runs(answer, base):
        summary = run(sc, out / "verify" / name, quiet=True, force=True)  # our own output
        pc = summary["variables"].get("pc_x", {})
        rows.append({"run": name, "passed": summary["passed"], "fell": summary["fell"],
                     "pc_utilisation": pc.get("utilisation"), "log": str(out / "verify" / name)})
        lines.append(f"  verify {name}: {'passed' if summary['passed'] else 'FAILED'}, "
                     f"pc_x utilisation {pc.get('utilisation', float('nan')):.3f}"
                     f"{', FELL' if summary['fell'] else ''}")
    above = answer.above if src.whole_ms else 1.02 * answer.value
    refused = not assess(with_value(base, src, above)).feasible if above is not None else False
    lines.append(f"  at {printed(src, above)} the certificate "
                 f"{'no longer fits: refused' if refused else 'STILL FITS'}")
    passed = bool(rows) and all(r["passed"] for r in rows) and refused
    return {"passed": passed, "runs": rows, "refused_above": refused, "above": above,
            "lines": lines}
