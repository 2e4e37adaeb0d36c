"""The robust walking MPC in closed loop on the exact linear LIP, both axes (tests, benchmark).

Per feedback period tau: x+ = A x + B (u_ref + K (x - x_ref) + u^) with u^ uniform in
[-u_peak, u_peak] per axis, re-planned every t_mpc from the true state (no estimation error).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from controller.walking.mpc import RobustWalkingMPC
from controller.walking.plan import Plan


@dataclass(frozen=True)
class LoopTick:
    """One feedback period: time t [s]; state x, reference x_ref (2 axes, n) and applied input u
    (2,) at its start [m, m/s]; plan: the plan solved at this tick, None between MPC samples."""

    t: float
    x: np.ndarray
    x_ref: np.ndarray
    u: np.ndarray
    plan: Plan | None


def mpc_closed_loop(mpc: RobustWalkingMPC, t_end: float, u_peak: float, seed: int = 0,
                    stop_at: float | None = None,
                    x0: np.ndarray | None = None) -> Iterator[LoopTick]:
    """Run ``mpc``'s loop from t = 0 to t_end [s] (inclusive) with a seeded bounded u^ [m];
    an emergency stop at ``stop_at`` [s] (a feedback tick) if given; x0 (2, n), default rest."""
    model, tau, k_row = mpc.model, mpc.tau, mpc.gains.row(mpc.model.model)
    a, b = model.discretise(tau)
    rng = np.random.default_rng(seed)
    every = round(mpc.config.t_mpc / tau)
    x = np.zeros((2, model.n_states)) if x0 is None else np.array(x0, dtype=float)
    plan = None
    for k in range(round(t_end / tau) + 1):
        t = k * tau
        if stop_at is not None and abs(t - stop_at) < 1e-9:
            mpc.stop(t)
        new = None
        if k % every == 0:
            plan = new = mpc.solve(t, x)
        x_ref, u_ref = plan.reference_at(t)
        u = u_ref + (x - x_ref) @ k_row + rng.uniform(-u_peak, u_peak, 2)
        yield LoopTick(t, x.copy(), np.array(x_ref), u, new)
        x = x @ a.T + u[:, None] * b[None, :]
