"""Checks of the command-line inputs that more than one command takes (bounds, gains, figures).

Each refusal is a :class:`controller.models.ModelError` (a ``BoundwalkError``: one line, exit 2)
naming the option and its valid range, raised before any computation.
"""

from __future__ import annotations

import math

from controller.models import ModelError

__all__ = ["OMEGA_RANGE", "TAU_RANGE", "check_count", "check_omega", "check_period", "flag"]

# The periods the commands take [s]: below 0.1 ms the closed loop's poles are 1 to within
# 1e-4 and the series of the bounds needs a million terms; above 1 s e^(omega tau) ~ 30, the
# bounds are tens of times the disturbance and the double precision of the sums goes (at 1e6 s
# the matrices overflow). The catalogue's periods are 1-300 ms.
TAU_RANGE = (1e-4, 1.0)
# natural frequencies sqrt(g / c_z) [1/s]: 100 is a CoM 1 mm high, 0.1 one a kilometre up; beyond,
# omega tau overflows the exponentials of the discretisation (3.27-3.31) into NaN
OMEGA_RANGE = (0.1, 100.0)


def flag(name: str) -> str:
    """The option of an argparse destination: ``a_peak`` -> ``--a-peak``."""
    return "--" + name.replace("_", "-")


def check_period(tau: float, name: str = "tau") -> float:
    """Refuse a period outside :data:`TAU_RANGE`."""
    lo, hi = TAU_RANGE
    if not (math.isfinite(tau) and lo <= tau <= hi):
        raise ModelError(f"{flag(name)}: {tau!r} s outside the valid range [{lo:g}, {hi:g}] s")
    return tau


def check_omega(omega: float) -> float:
    """Refuse a natural frequency outside :data:`OMEGA_RANGE`."""
    lo, hi = OMEGA_RANGE
    if not (math.isfinite(omega) and lo <= omega <= hi):
        raise ModelError(f"--omega: {omega!r} 1/s outside the valid range [{lo:g}, {hi:g}] 1/s")
    return omega


def check_count(value: int, name: str, lo: int, hi: int) -> int:
    """Refuse an integer option outside [lo, hi]."""
    if not lo <= value <= hi:
        raise ModelError(f"{flag(name)}: {value!r} outside the valid range [{lo}, {hi}]")
    return value
