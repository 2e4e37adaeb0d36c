"""The inter-sample bounds of a run (``controller.intersample``), as its log carries them.

Shared by the runner, which writes them into data.mcap's ``/certificate`` record (``between``),
by ``boundwalk check``, which recomputes and compares them like every other bound, and by the
1 ms check (:mod:`scenarios.between`), which checks the 1 ms states against them. Its own module
because the runner cannot import the check (which imports the runner).
"""

from __future__ import annotations

from controller.intersample import intersample_bounds
from scenarios.budgets import budget_for

__all__ = ["SUPREMUM_RTOL", "allowance", "between_record", "has_between"]

SUPREMUM_RTOL = 1e-7  # relative accuracy of each supremum over a period


def has_between(sc) -> bool:
    """Whether the 1 ms check applies: MuJoCo, a model whose state flows under the realised
    cCoP (P->CCdot, P->X; Pd->XP's holds the lagged CoP the 1 ms log does not separate)."""
    return sc.plant == "mujoco" and sc.model != "pdxp"


def allowance(sc) -> tuple[float, float]:
    """(deviation [m], impulse [m s]) the check allows: the logged impulse bound if the run
    declares one (an envelope's calibration), else twice the instantaneous budget as a sup."""
    declared = sc.certificate
    if declared.wbc_impulse is not None:
        return 0.0, declared.wbc_impulse
    inst = declared.wbc_instantaneous  # logged by the run (older logs: the budget file)
    return 2.0 * (inst if inst is not None else budget_for(sc).instantaneous), 0.0


def between_record(sc, cert, rtol: float = SUPREMUM_RTOL) -> dict | None:
    """The ``between`` entry of a /certificate record: the allowance and the bound over a whole
    period per variable (keys as the sampled bounds'); None where the 1 ms check does not apply
    (the linear plant flows exactly under its held input; Pd->XP)."""
    if not has_between(sc):
        return None
    deviation, impulse = allowance(sc)
    bounds = intersample_bounds(cert, rtol=rtol, deviation=deviation, impulse=impulse)
    return {"deviation": deviation, "impulse": impulse, "rtol": rtol,
            "bounds": {key: float(b.bound) for key, b in bounds.items()}}
