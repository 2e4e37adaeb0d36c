"""How firm must sprung pads be for the rigid-contact WBC to walk certified with Pd->XP?

An experiment, not a test (about 25 s per pad setting). For each setting of the compliant
ground's pads (``robots.config.PadConfig``: stiffness N/m per sole, damping rate 1/s, pad_omega
rad/s) it identifies gamma (``tools.identify_gamma``), runs the two walking calibration
walks (0.2 m/s; tools.calibrate) on that ground with the Pd->XP model at that gamma and the
optimal gains, measures the realisation error of the realised input (zoh) and the residual
orthogonal to B, and composes the cCoP bound a certificate would declare from them
(``BUDGET_MARGIN`` on both, no other source), to compare with the sole's half-width (0.05 m):
the MPC refuses to start above it.

    python -m tools.pad_frontier [--pads 1e6,50,60 3e6,50,150 1e7,50,150]
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

import robots
from controller.certificate import make_certificate
from controller.models import CoMModel
from controller.optimal import optimal_gains
from controller.uncertainty import SourceBounds
from robots.config import GROUNDS
from scenarios.budgets import BUDGET_MARGIN, CALIBRATION_TAU
from tools.calibrate import CALIBRATIONS, measure_run
from tools.identify_gamma import identify_gamma

DEFAULT_PADS = ("1e6,50,60", "3e6,50,150", "1e7,50,150")


def _set_pads(stiffness: float, rate: float, pad_omega: float, gamma: float | None) -> None:
    """Replace the compliant ground's pads (and its gamma) for this process."""
    g = GROUNDS["compliant"]
    pads = replace(g.pads, stiffness_z=stiffness, rate=rate, pad_omega=pad_omega)
    GROUNDS["compliant"] = replace(g, pads=pads,
                                   gamma=g.gamma if gamma is None else {"talos": gamma})


def frontier_point(stiffness: float, rate: float, pad_omega: float) -> dict:
    """gamma, its fit residual, the two walks' zoh and w_perp maxima [m], the optimal k and the
    composed cCoP bound [m] of one pad setting."""
    _set_pads(stiffness, rate, pad_omega, None)
    fit = identify_gamma(robots.load("talos", "compliant"))
    _set_pads(stiffness, rate, pad_omega, fit.gamma)
    with tempfile.TemporaryDirectory() as tmp:
        try:  # the walking calibration's walks, on these pads with Pd->XP at their gamma
            walks = [measure_run("talos", f"pad-frontier-{i}",
                                 {"ground": "compliant", "model": "pdxp", **overrides}, Path(tmp))
                     for i, overrides in enumerate(CALIBRATIONS["walking"])]
        except RuntimeError:  # a walk fell
            return {"gamma": fit.gamma, "rel_rms": fit.rel_rms, "fell": True}
    zoh = [float(w[0].max()) for w in walks]
    w_perp = [w[1] for w in walks]
    model = CoMModel("pdxp", robots.load("talos").omega, fit.gamma)
    sources = SourceBounds(extra_u_peak=BUDGET_MARGIN * max(zoh))
    w_peak = BUDGET_MARGIN * max(w_perp)
    gains = optimal_gains(model, CALIBRATION_TAU, sources, w_peak=w_peak).gains
    cert = make_certificate(model, CALIBRATION_TAU, gains, sources, w_peak)
    return {"gamma": fit.gamma, "rel_rms": fit.rel_rms, "fell": False, "zoh": zoh,
            "w_perp": w_perp, "k": gains.k, "pc_bound": cert.bounds["pc"]}


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.pad_frontier",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--pads", nargs="+", default=list(DEFAULT_PADS),
                        help="stiffness,rate,pad_omega per setting (default: %(default)s)")
    args = parser.parse_args()
    print("pads (N/m, 1/s, rad/s)   gamma 1/s (fit rms)   zoh per walk mm   w_perp mm   k"
          "      pc bound mm")
    for spec in args.pads:
        stiffness, rate, pad_omega = (float(v) for v in spec.split(","))
        p = frontier_point(stiffness, rate, pad_omega)
        head = f"{spec:24s} {p['gamma']:8.1f} ({p['rel_rms']:.3f})"
        if p["fell"]:
            print(f"{head}   fell")
            continue
        zoh = "/".join(f"{1e3 * z:.1f}" for z in p["zoh"])
        print(f"{head}   {zoh:>15s}   {1e3 * max(p['w_perp']):9.3f}   {p['k']:5.1f}"
              f"   {1e3 * p['pc_bound']:8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
