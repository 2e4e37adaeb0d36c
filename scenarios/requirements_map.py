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

__all__ = ["PROFILE_FIELD", "feasible_map", "verification_campaign", "verify", "write_map"]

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


def verification_campaign(answer: Answer, base: Scenario, out: Path):
    """The verification as a campaign: the scenario at 0.98x the answer (the whole-ms answer
    itself for the delay and tau), under the solved source's worst-case sequence (seed 1) and
    random extremes (seeds 2, 3)."""
    from scenarios.campaign import Campaign

    src = answer.source
    value = answer.value if src.whole_ms else 0.98 * answer.value
    near = schema.override(with_value(base, src, value), {
        "duration": 6.0 if base.walk.enabled else 4.0, "record.rerun": False,
        "worst_case.target": "pc", "worst_case.axis": "x"})
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"verify-{src.key}.toml"
    path.write_text(schema.dumps(near))
    axes = {"seed": [1, 2, 3]}
    if src.key in PROFILE_FIELD:
        axes[PROFILE_FIELD[src.key]] = ["wcs", "random-extreme", "random-extreme"]
    else:  # the delay and tau have no sequence of their own
        axes = {"seed": [2, 3]}
    return Campaign(name=f"verify-{src.key}", base=str(path), axes=axes, combine="zip")


def verify(answer: Answer, base: Scenario, out: Path, workers: int | None = None) -> dict:
    """MuJoCo runs at 0.98x the answer must pass (a campaign on the local pool); at 1.02x (the
    next whole ms) the certificate must not fit."""
    from scenarios.campaign import run_campaign

    src = answer.source
    campaign = verification_campaign(answer, base, out)
    result = run_campaign(campaign, out / campaign.name, workers=workers, quiet=True,
                          figures=False)
    rows, lines = [], []
    for row in result.rows:  # flat table rows: the axes' values, "utilisation.<var>", ...
        pc = row.get("utilisation.pc_x", float("nan"))
        name = "-".join(str(row.get(axis)) for axis in campaign.axes)
        ok = row.get("status") == "ok" and bool(row.get("passed"))
        rows.append({"run": name, "passed": ok, "fell": bool(row.get("fell")),
                     "pc_utilisation": pc, "status": row.get("status")})
        lines.append(f"  verify {src.key} {name}: {'passed' if ok else 'FAILED'}, pc_x "
                     f"utilisation {pc:.3f}{', FELL' if row.get('fell') else ''}")
    above = answer.above if src.whole_ms else 1.02 * answer.value
    refused = not assess(with_value(base, src, above)).feasible if above is not None else False
    lines.append(f"  at {printed(src, above)} the certificate "
                 f"{'no longer fits: refused' if refused else 'STILL FITS'}")
    passed = bool(rows) and all(r["passed"] for r in rows) and refused
    return {"passed": passed, "runs": rows, "refused_above": refused, "above": above,
            "campaign": str(out / campaign.name), "lines": lines}
