"""boundwalk's controller: linear CoM models, certified tube bounds and the robust walking MPC.

Pure numpy / scipy (thesis Villa 2019, chs. 3-6); nothing here imports MuJoCo, the WBC, the
scenarios or the tools. Usage, the cCoP bound (4.10) of a P->CCdot loop with optimal gains (ch. 5):

    from controller import CoMModel, SourceBounds, closed_loop, optimal_gains, tube_bounds

    model, tau = CoMModel("pcc", omega=3.35), 0.01
    best = optimal_gains(model, tau, SourceBounds(a_peak=1e-3))
    a, b = model.discretise(tau)
    k = best.gains.row("pcc")
    print(tube_bounds("pcc", closed_loop(a, b, k), b, k, best.u_peak, model.omega).bounds)

The names below are loaded on first use (PEP 562), so ``import controller`` or importing one
submodule does not pull in SciPy's optimisers or ProxSuite; the walking MPC lives in
``controller.walking``.
"""

from __future__ import annotations

import importlib

# public name -> submodule defining it
_WHERE = {
    "BoundwalkError": "errors",
    "CoMModel": "models",
    "Gains": "models",
    "ModelError": "models",
    "MODELS": "models",
    "SERIES_TERMS": "models",
    "STATE_NAMES": "models",
    "capture_point": "models",
    "closed_loop": "models",
    "dcm": "models",
    "dcm_row": "models",
    "input_key": "models",
    "jury_coefficients": "models",
    "jury_violations": "models",
    "GainRegion": "regions",
    "stable_region": "regions",
    "TubeBounds": "mrpi",
    "orthogonal_bounds": "mrpi",
    "ratio": "mrpi",
    "state_rows": "mrpi",
    "support": "mrpi",
    "tube_bounds": "mrpi",
    "vertices": "mrpi",
    "worst_case_sequence": "mrpi",
    "SourceBounds": "uncertainty",
    "u_peak": "uncertainty",
    "OptimalGains": "optimal",
    "optimal_gains": "optimal",
    "pc_bound": "optimal",
    "SmithFeedback": "feedback",
    "Injected": "linear",
    "LinearCoMPlant": "linear",
    "simulate": "linear",
    "worst_case_injection": "linear",
    "outer_mrpi": "rakovic",
    "InterSampleBound": "intersample",
    "intersample_bounds": "intersample",
    "Certificate": "certificate",
    "check_axis": "certificate",
    "make_certificate": "certificate",
    "tightening": "certificate",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"controller.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'controller' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
