"""The MuJoCo closed loop of a scenario: the plant (truth at 1 ms, WBC every step, feedback every
tau), the gaits (standing, walking with the robust MPC) and the injected disturbances.

It receives a :class:`scenarios.sim.context.RunContext` (a resolved :class:`scenarios.Scenario`)
from ``scenarios.runner``; ``run_mujoco`` lives in :mod:`scenarios.sim.plant`, imported on demand
because it loads MuJoCo.
"""

from scenarios.sim.context import RunContext
from scenarios.sim.injection import PROFILES, inject, profile_values

__all__ = ["PROFILES", "RunContext", "inject", "profile_values"]
