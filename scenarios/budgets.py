"""The robot's measured WBC budget as the certificate uses it: one typed record per scenario.

The budgets are measured by ``python -m tools.calibrate`` and stored in ``wbc/budgets/<robot>.json``
(``wbc.budget`` reads them); this module picks the calibration that covers a scenario, applies the
safety margin, and refuses a scenario that no calibration covers. The margin, the calibrations'
feedback period and the walking speed classes are defined here and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass

import wbc
from scenarios.schema import ScenarioError
from scenarios.spec import Scenario

__all__ = ["BUDGET_MARGIN", "CALIBRATION_TAU", "WALKING_SPEEDS", "WBCBudget", "budget_for",
           "envelope_budget"]

# safety factor on the measured WBC budgets (the largest zoh realisation error and the largest
# residual orthogonal to B over a calibration's runs, tools.calibrate): another trajectory of
# the same kind was seen to exceed a calibration's maximum by up to 20 % (walk, 0.2 m/s)
BUDGET_MARGIN = 1.5
# feedback period of every calibration run [s]
CALIBRATION_TAU = 0.01
# the fastest walk each walking calibration covers [m/s]
WALKING_SPEEDS = {"walking": 0.2, "walking_fast": 0.3}


@dataclass(frozen=True)
class WBCBudget:
    """What the WBC's realisation adds to the certificate, margin included [m].

    Attributes:
        zoh: bound of the realised input's error seen by the discrete dynamics over a period,
            added to u_peak (3.36).
        instantaneous: bound of the 1 ms realisation error (the WBC's own figure); it bounds
            the within-period variation, hence a derived residual orthogonal to B.
        w_perp: the largest residual orthogonal to B the calibration measured; None if none.
        provenance: where the numbers come from (``talos:walking`` or a caller's label).
    """

    zoh: float
    instantaneous: float
    w_perp: float | None
    provenance: str
    # the feedback period at which w_perp was measured [s] (elsewhere a derived bound serves)
    w_perp_tau: float | None = CALIBRATION_TAU
    # bound of the integral over a period of the realised cCoP's departure from the period's
    # input [m s] (the 1 ms check); None: the sup bound 2 x instantaneous serves
    impulse: float | None = None


def calibration_key(scenario: Scenario) -> str:
    """Name of the calibration that measured this scenario's budget (tools.calibrate)."""
    key = walking_key(scenario) if scenario.walk.enabled else "standing"
    if scenario.ground == "compliant":
        key += "_compliant"
    if scenario.force_lag is not None:
        key += f"_force_lag_{scenario.force_lag:g}"
    return key


def walking_key(scenario: Scenario) -> str:
    """The walking calibration whose speed range covers walk.speed (tools.calibrate)."""
    speed = abs(scenario.walk.speed)
    for key, fastest in sorted(WALKING_SPEEDS.items(), key=lambda kv: kv[1]):
        if speed <= fastest + 1e-9:
            return key
    raise ScenarioError(
        f"walk.speed: {scenario.walk.speed:g} m/s has no measured WBC budget; valid: |speed| <= "
        f"{max(WALKING_SPEEDS.values()):g} m/s (tools.calibrate measures the budgets)")


def budget_for(scenario: Scenario) -> WBCBudget:
    """The robot's measured WBC budget for this scenario, BUDGET_MARGIN applied.

    zoh and w_perp come from the calibration ``calibration_key(scenario)`` (a scenario without
    one is refused); instantaneous is the largest 1 ms realisation error of the WBC's own
    budget (standing, or the larger of single and double support when walking). The runner
    declares the larger of w_perp and the residual derived from the instantaneous error.
    """
    from scenarios.envelope import envelope_of

    declared = scenario.certificate
    if declared.wbc_budget is not None and declared.wbc_instantaneous is not None:
        # a scenario that declares both budgets (a calibration run, a re-checked log) is
        # judged on them alone; w_perp: the declared one, else derived
        return WBCBudget(declared.wbc_budget, declared.wbc_instantaneous, declared.w_perp,
                         "declared in the scenario", w_perp_tau=scenario.tau,
                         impulse=declared.wbc_impulse)
    envelope = envelope_of(scenario)
    if envelope is not None:
        return envelope_budget(envelope, scenario)
    measured = wbc.budget(scenario.robot)
    zoh = measured.get("zoh_equivalent", {})
    if scenario.walk.enabled and scenario.ground == "compliant":
        # measured: walking on the pads, every touch-down leaves the first-order lag by 48-56 mm
        # of realised input in one period at the identified gamma, and by 27.6 mm or more at any
        # gamma (tools.gamma_fit on a 0.2 m/s walk): more than the sole's half-width allows,
        # so no budget is declared and no certificate is claimed
        raise ScenarioError(
            "walk.enabled: no measured WBC budget for walking on the compliant ground (its "
            "touch-downs depart from the first-order lag of eq. 3.4 by >= 27 mm at any gamma); "
            "valid: ground = \"stiff\"")
    key = calibration_key(scenario)
    if key not in zoh:
        lag = scenario.force_lag
        hint = f" --force-lag {lag:g}" if lag is not None else ""
        raise ScenarioError(
            f"{'force_lag' if hint else 'ground'}: no measured WBC budget {key!r} for "
            f"{scenario.robot}; measure it with `python -m tools.calibrate{hint}`")
    cal = zoh[key]
    inst = (max(measured["single_support"]["max"], measured["double_support"]["max"])
            if scenario.walk.enabled else measured["standing"]["max"])
    w_perp = cal.get("w_perp_max")
    return WBCBudget(BUDGET_MARGIN * cal["max"], BUDGET_MARGIN * inst,
                     None if w_perp is None else BUDGET_MARGIN * w_perp,
                     f"{scenario.robot}:{key}")


def envelope_budget(envelope, scenario: Scenario) -> WBCBudget:
    """The budget of the scenario's cell (tau, speed class) of its envelope's calibration
    (``tools.calibrate --envelope``), its margin already applied; a tau the envelope does not
    certify, or whose cell is excluded and not calibrated, takes the nearest calibrated cell
    (the run is uncertified anyway)."""
    table = wbc.budget(scenario.robot).get("envelopes", {}).get(envelope.name)
    hint = f"`python -m tools.calibrate --envelope {envelope.path.stem}`"
    if table is None:
        raise ScenarioError(f"robot: no calibrated WBC budget for envelope {envelope.name!r} "
                            f"of {scenario.robot}; measure it with {hint}")
    if table.get("calibration_key") != envelope.calibration_key:
        raise ScenarioError(f"robot: the WBC budget of envelope {envelope.name!r} was "
                            f"calibrated for another declaration of it (its family, limits or "
                            f"calibration plan changed since); re-measure it with {hint}")
    speed = scenario.walk.speed if scenario.walk.enabled else 0.0
    own = envelope.cells()
    key = envelope.cell(min(envelope.taus, key=lambda t: (abs(t - scenario.tau), t)), speed)
    calibrated = [k for k in table["cells"] if k in own]
    if key not in table["cells"] and calibrated:
        # an uncertified run (a tau outside, or an excluded cell the calibration skipped) takes
        # the nearest calibrated cell: tau first, then the direction, then the speed class
        key = min(calibrated, key=lambda k: (abs(own[k][0] - scenario.tau),
                                             (own[k][1] < 0) != (speed < 0),
                                             abs(abs(own[k][1]) - abs(speed))))
    tau = own.get(key, (scenario.tau, 0.0))[0]
    cell = table["cells"].get(key)
    if cell is None:
        raise ScenarioError(f"tau: no calibrated cell {key!r} in envelope {envelope.name!r}; "
                            f"calibrated: {', '.join(table['cells'])}; re-run {hint}")
    return WBCBudget(cell["zoh"], cell["instantaneous"], cell["w_perp"],
                     f"{scenario.robot}:envelope {envelope.name} {key}", w_perp_tau=tau,
                     impulse=cell["impulse"])
