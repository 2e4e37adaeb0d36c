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
    """The 1 ms check's impulse and the residual orthogonal to B stay within their calibrated
    budgets (ratio <= 1; the check counts an excess as an assumption violation); the zoh part of
    the WBC budget is measured and reported (on the 300-run validation it was exceeded in 4 runs,
    up to 1.64x, while |u^| <= u_peak held: README, issue 14), and every bound has figures."""
    result, _ = ci_sample
    for ratio in ("impulse_max_ratio", "w_perp_max_ratio"):
        assert 0.0 < result[ratio] <= 1.0, (ratio, result[ratio])
    assert result["wbc_error_max_ratio"] > 0.0
    assert {"pc_x", "pc_y", "xi_x", "xi_y"} <= set(result["utilisation"])
