"""Seeded, bounded disturbance profiles for the injected uncertainty sources.

Every profile returns values in [-peak, peak]; the peak is the declared bound of the source.

- ``none``: zero;
- ``uniform``: independent uniform samples in [-peak, peak];
- ``extreme``: a constant +peak;
- ``square``: +-peak alternating every half ``period_s``;
- ``random-extreme``: independent +-peak samples (reaches every sign combination eventually);
- ``wcs``: the exact worst case of the loop for a chosen tracking error (the scenario runner
  computes it with controller.linear.worst_case_injection; with no delay it is the sequence
  (4.19) pushed through each source's sign in u^).
"""

from __future__ import annotations

import numpy as np

PROFILES = ("none", "uniform", "extreme", "square", "random-extreme", "wcs")


def profile_values(
    profile: str,
    peak: float,
    n_ticks: int,
    tau: float,
    rng: np.random.Generator,
    period_s: float = 1.0,
) -> np.ndarray:
    """Per-tick values of one source, shape (n_ticks,), each in [-peak, peak].

    Args:
        profile: one of ``PROFILES`` but ``wcs`` (which needs the loop, see the module doc).
        peak: declared bound of the source (its unit).
        n_ticks: number of feedback periods.
        tau: feedback period [s] (sets the square wave's timing).
        rng: the run's seeded generator.
        period_s: square-wave period [s].
    """
    if profile not in PROFILES:
        raise ValueError(f"profile: unknown {profile!r}; valid choices: {', '.join(PROFILES)}")
    if profile == "wcs":
        raise ValueError("profile: wcs is computed from the loop by the scenario runner")
    if profile == "none" or peak == 0.0:
        return np.zeros(n_ticks)
    if profile == "uniform":
        return rng.uniform(-peak, peak, n_ticks)
    if profile == "extreme":
        return np.full(n_ticks, peak)
    if profile == "random-extreme":
        return peak * rng.choice([-1.0, 1.0], n_ticks)
    half = max(1, round(0.5 * period_s / tau))
    return peak * np.where((np.arange(n_ticks) // half) % 2 == 0, 1.0, -1.0)
