"""The envelope's fixed CI sample (``python -m tools.validate --ci``): short runs drawn afresh
over the declared envelope, every one certified with the calibrated budget, must give 0 bound and
0 assumption violations at the feedback instants and between them (1 ms), and 0 falls."""

import json

import pytest

from scenarios.envelope import ENVELOPE_DIR, load_envelope
from tools import validate


@pytest.fixture(scope="module")
def ci_sample(tmp_path_factory):
    plan = load_envelope(ENVELOPE_DIR / "talos_walking.toml").validation
    out = tmp_path_factory.mktemp("validate")
    return validate.validate("talos_walking", plan["ci_runs"], plan["ci_duration"], workers=2,
                             out=out, quiet=True), plan


def test_the_ci_sample_of_the_envelope_has_no_violation_and_no_fall(ci_sample):
    result, plan = ci_sample
    figures = json.dumps({k: v for k, v in result.items()
                          if k not in ("utilisation", "between_utilisation")}, default=str)
    assert result["runs"] == plan["ci_runs"] >= 40
    assert result["status"]["ok"] == result["runs"], figures
    assert result["uncertified"] == 0 and result["fell"] == 0, figures
    assert result["between_checked"] == result["runs"], figures
    for kind in ("bound_violations", "assumption_violations", "between_violations",
                 "between_assumption_violations"):
        assert result[kind] == 0, f"{kind}: {figures}"
    assert result["passed"]


def test_the_ci_sample_measures_what_the_budgets_cover(ci_sample):
    """The 1 ms check's impulse, the residual orthogonal to B and the zoh part of the WBC budget
    stay within their calibrated budgets (ratio <= 1: the check counts the first two's excess as
    an assumption violation, the validation the third's), and every bound has figures."""
    result, _ = ci_sample
    for ratio in ("impulse_max_ratio", "w_perp_max_ratio", "wbc_error_max_ratio"):
        assert 0.0 < result[ratio] <= 1.0, (ratio, result[ratio])
    assert result["zoh_budget_excesses"] == 0
    assert {"pc_x", "pc_y", "xi_x", "xi_y"} <= set(result["utilisation"])


def test_a_run_past_its_zoh_budget_fails_the_validation_though_u_peak_held():
    """Seed 7038 had one run at 1.03x its cell's zoh budget with |u^| <= u_peak: the
    calibration's claim failed, so the validation must."""
    summary = {"runs": 2, "status": {"ok": 2}, "fell": 0, "bound_violations": 0,
               "assumption_violations": 0, "between_checked": 2, "between_violations": 0,
               "between_assumption_violations": 0, "utilisation": {}, "between_utilisation": {}}
    row = {"status": "ok", "envelope_certified": True, "wbc_error_max_m": 0.002,
           "wbc_budget_m": 0.00266, "between_impulse_max_m_s": 1e-4, "between_impulse_m_s": 2e-4,
           "w_perp_max_m": 1e-5, "w_perp_peak_m": 2e-5}
    assert validate.verdict(summary, [row, row])["passed"]
    past = {**row, "wbc_error_max_m": 0.00274}
    result = validate.verdict(summary, [row, past])
    assert result["zoh_budget_excesses"] == 1 and not result["passed"]
    assert result["wbc_error_max_ratio"] == pytest.approx(0.00274 / 0.00266)
