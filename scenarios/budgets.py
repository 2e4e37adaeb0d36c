"""The robot's measured WBC budget as the certificate uses it: one typed record per scenario.

The budgets are measured by ``python -m tools.calibrate`` and stored in ``wbc/budgets/<robot>.json``
(``wbc.budget`` reads them); this module picks the calibration that covers a scenario, applies the
safety margin, and refuses a scenario that no calibration covers.
"""

from __future__ import annotations

from typing import Any

from scenarios import schema as scenario_config

# the exact plant leaves only rounding in the residual orthogonal to B
# safety factor on the measured WBC budgets (the largest zoh realisation error and the largest
# residual orthogonal to B over a calibration's runs, tools.calibrate): another trajectory of
# the same kind was seen to exceed a calibration's maximum by up to 20 % (walk, 0.2 m/s)
BUDGET_MARGIN = 1.5


def budget_key(cfg: dict[str, Any]) -> str:
    """Name of the calibration that measured this scenario's budget (tools.calibrate)."""
    key = walking_key(cfg) if cfg["walk"]["enabled"] else "standing"
    if cfg["ground"] == "compliant":
        key += "_compliant"
    if cfg["force_lag"] > 0.0:
        key += f"_force_lag_{cfg['force_lag']:g}"
    return key


def walking_key(cfg: dict[str, Any]) -> str:
    """The walking calibration whose speed range covers walk.speed (tools.calibrate)."""


    speed = abs(cfg["walk"]["speed"])
    for key, fastest in sorted(WALKING_SPEEDS.items(), key=lambda kv: kv[1]):
        if speed <= fastest + 1e-9:
            return key
    raise scenario_config.ScenarioError(
        f"walk.speed: {cfg['walk']['speed']:g} m/s has no measured WBC budget; valid: |speed| <= "
        f"{max(WALKING_SPEEDS.values()):g} m/s (tools.calibrate measures the budgets)")


def wbc_budget(cfg: dict[str, Any]) -> tuple[float, float, float | None]:
    """The robot's measured WBC budgets [m] for this scenario: (zoh, instantaneous, w_perp).

    All come from the calibration ``budget_key(cfg)`` (tools.calibrate; a scenario without
    one is refused): zoh, BUDGET_MARGIN times the largest error of the realised input seen by
    the discrete dynamics over a period (added to u_peak); instantaneous, the largest 1 ms
    realisation error of the WBC's own budget (wbc.budget), times BUDGET_MARGIN; w_perp,
    BUDGET_MARGIN times the largest residual orthogonal to B the calibration measured (None if
    it has none); prepare declares the larger of it and the one derived from the instantaneous
    error at the scenario's tau.
    """
    import wbc

    measured = wbc.budget(cfg["robot"])
    zoh = measured.get("zoh_equivalent", {})
    if cfg["walk"]["enabled"] and cfg["ground"] == "compliant":
        # measured: walking on the pads, every touch-down leaves the first-order lag by 48-56 mm
        # of realised input in one period at the identified gamma, and by 27.6 mm or more at any
        # gamma (tools.gamma_fit on a 0.2 m/s walk): more than the sole's half-width allows,
        # so no budget is declared and no certificate is claimed
        raise scenario_config.ScenarioError(
            "walk.enabled: no measured WBC budget for walking on the compliant ground (its "
            "touch-downs depart from the first-order lag of eq. 3.4 by >= 27 mm at any gamma); "
            "valid: ground = \"stiff\"")
    key = budget_key(cfg)
    if key not in zoh:
        hint = f" --force-lag {cfg['force_lag']:g}" if cfg["force_lag"] > 0.0 else ""
        raise scenario_config.ScenarioError(
            f"{'force_lag' if hint else 'ground'}: no measured WBC budget {key!r} for "
            f"{cfg['robot']}; measure it with `python -m tools.calibrate{hint}`")
    cal = zoh[key]
    inst = (max(measured["single_support"]["max"], measured["double_support"]["max"])
            if cfg["walk"]["enabled"] else measured["standing"]["max"])
    w_perp = cal.get("w_perp_max")
    return (BUDGET_MARGIN * cal["max"], BUDGET_MARGIN * inst,
            None if w_perp is None else BUDGET_MARGIN * w_perp)


# feedback period of every calibration run [s]
CALIBRATION_TAU = 0.01


# the fastest walk each walking calibration covers [m/s]
WALKING_SPEEDS = {"walking": 0.2, "walking_fast": 0.3}
