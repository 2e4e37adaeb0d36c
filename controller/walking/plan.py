"""The plan of one MPC cycle and the reference it gives between MPC samples (thesis ch. 6)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.models import capture_point, dcm
from controller.walking.config import Footstep, MPCError

__all__ = ["Plan"]


@dataclass
class Plan:
    """One MPC solution (or the previous one kept after a failure).

    Attributes:
        t0: time of x_ref(0) [s].
        status: ``"solved"``, ``"solved (max_iter, feasible)"`` (ProxQP's iteration limit, every
            constraint met), or ``"infeasible"`` / ``"max_iter"`` for a failure, which returns
            the previous plan's trajectory (shifted by the absolute time) with its own status.
        feasible: True when this cycle's QP was solved with every constraint satisfied.
        cause: for a failure, the violated constraint families and their violations.
        solve_us: wall time of the cycle (build + both QPs) [us].
        u_ref: cCoP references, shape (2, N) [m] (rows x, y).
        x_ref0: initial reference states, shape (2, n).
        footsteps: planned footsteps landing within the horizon.
        t_mpc, tau: MPC and feedback periods [s].
        a_tau, b_tau: exact ZOH matrices at tau (3.27), shapes (n, n), (n,).
        hold: after the horizon u_ref holds the capture point: ``"dcm"`` c + cdot/omega (pcc),
            ``"capture"`` xi + omega/gamma (xi - p_c) (pdxp).
        omega, gamma: model parameters [1/s].
    """

    t0: float
    status: str
    feasible: bool
    cause: str | None
    solve_us: float
    u_ref: np.ndarray
    x_ref0: np.ndarray
    footsteps: tuple[Footstep, ...]
    t_mpc: float
    tau: float
    a_tau: np.ndarray
    b_tau: np.ndarray
    hold: str  # how the reference continues after the horizon: "dcm" (pcc) or "capture" (pdxp)
    omega: float
    gamma: float | None
    _xs: list[np.ndarray] = field(default_factory=list, repr=False)
    _us: list[np.ndarray] = field(default_factory=list, repr=False)
    _hold_u: np.ndarray | None = field(default=None, repr=False)

    @property
    def ticks_per_sample(self) -> int:
        return round(self.t_mpc / self.tau)

    @property
    def t_end(self) -> float:
        """End of the planned horizon [s]; after it u_ref holds the capture point."""
        return self.t0 + self.u_ref.shape[1] * self.t_mpc

    def _tick(self, t: float) -> int:
        k = (t - self.t0) / self.tau
        kr = round(k)
        if kr < 0 or abs(k - kr) > 1e-6:
            raise MPCError(
                f"reference_at: t = {t!r} s is not on the feedback grid t0 + k tau "
                f"(t0 = {self.t0} s, tau = {self.tau} s, k >= 0)"
            )
        return kr

    def _u_at_tick(self, k: int, x: np.ndarray) -> np.ndarray:
        j = k // self.ticks_per_sample
        if j < self.u_ref.shape[1]:
            return self.u_ref[:, j]
        if self._hold_u is None:  # first tick after the horizon: x is x_ref at its end
            if self.hold == "dcm":
                self._hold_u = dcm(x[:, 0], x[:, 1], self.omega)
            else:
                self._hold_u = capture_point(x[:, 0], x[:, 1], self.omega, float(self.gamma))
        return self._hold_u

    def reference_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference at a feedback tick t = t0 + k tau: (x_ref (2, n), u_ref (2,)) [SI], rows x, y.

        x_ref is propagated tick by tick with the exact ZOH of period tau, x_ref(k+1) =
        A_tau x_ref(k) + B_tau u_ref(k) (eq. 3.38), u_ref being constant over each MPC sample; after
        the horizon u_ref holds the capture point of the horizon's end (terminal constraint).
        """
        k = self._tick(t)
        if not self._xs:
            self._xs.append(self.x_ref0.copy())
        while len(self._xs) <= k:
            i = len(self._xs) - 1
            x = self._xs[i]
            if len(self._us) <= i:
                self._us.append(self._u_at_tick(i, x).copy())
            u = self._us[i]
            self._xs.append(x @ self.a_tau.T + u[:, None] * self.b_tau[None, :])
        x = self._xs[k]
        if len(self._us) <= k:
            self._us.append(self._u_at_tick(k, x).copy())
        return x.copy(), self._us[k].copy()
