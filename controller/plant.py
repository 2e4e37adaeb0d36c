"""An exact linear CoM plant: the continuous LIP integrated in closed form under a ZOH input.

The only errors in a run on this plant are the ones injected, so the certificate of chapter 4 can
be exercised end to end in milliseconds. The plant integrates between the sampling instants t_i and
the sensing instants t_i - delta exactly, with the matrices of (3.27), (3.29), (3.31).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from controller.models import CoMModel, ModelError


class LinearCoMPlant:
    """One horizontal axis of the linear CoM dynamics with a delayed sensor.

    Args:
        model: the CoM system (its state is the plant's true state).
        tau: sampling period [s].
        delay: sensing delay [s], >= 0.
        x0: initial state, shape (n,); the past is taken to have been at rest there.
    """

    def __init__(self, model: CoMModel, tau: float, delay: float, x0: np.ndarray):
        if delay < 0.0:
            raise ModelError(f"delay: must be >= 0 s, got {delay!r}")
        periods = int(np.floor(delay / tau + 1e-9))
        rest = max(0.0, delay - periods * tau)
        self.model = model
        self.tau = tau
        self._a_to_sense, self._b_to_sense = model.discretise(tau - rest)
        self._a_from_sense, self._b_from_sense = model.discretise(rest)
        self.x = np.array(x0, dtype=float)
        self._sensed = deque([self.x.copy()] * (periods + 1), maxlen=periods + 1)
        self._senses_at_period_end = rest == 0.0
        self.t = 0.0

    def sensed_state(self) -> np.ndarray:
        """The true state at t - delta (what a delayed sensor returns, before its own error)."""
        return self._sensed[0]

    def step(self, u: float) -> np.ndarray:
        """Hold input ``u`` [m] for one period; return the new true state."""
        at_sense = self._a_to_sense @ self.x + self._b_to_sense * u
        self._sensed.append(at_sense)
        self.x = self._a_from_sense @ at_sense + self._b_from_sense * u
        self.t += self.tau
        return self.x

    def add_residual(self, w: np.ndarray) -> np.ndarray:
        """Add w (n,) to the true state at the end of the period just stepped (a disturbance
        the ZOH model does not have); return the new true state. A sensor whose instant is that
        period end (the delay a multiple of tau) sees it."""
        self.x = self.x + w
        if self._senses_at_period_end:
            self._sensed[-1] = self._sensed[-1] + w
        return self.x
