"""The exact linear CoM plant and the closed loop of Fig. 3.1 on it, every source injected.

The plant is the continuous LIP integrated in closed form under a ZOH input, between the sampling
instants t_i and the sensing instants t_i - delta, with the matrices of (3.27), (3.29), (3.31). The
only errors in a run on it are the ones injected, so the certificate of chapter 4 can be exercised
end to end in milliseconds. The loop takes one axis per call: the injected sequences are given as
arrays (each already bounded by its declared peak), and it wires plant, Smith-predicted feedback
and reference together.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from controller.feedback import SmithFeedback
from controller.models import CoMModel, Gains, ModelError
from controller.mrpi import orthogonal_direction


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


@dataclass
class Injected:
    """Per-tick source values, shape (N,) each except ``est`` (N, n).

    a: actuation error [m]; n: model error [m]; ndot: its rate [m/s] (Pd->XP only);
    est: estimation error of each state component at the sensing instant;
    n_sensed: the model error at the sensing instant [m], which the Pd->XP p_c estimate misses
    (3.20); with no delay it must equal ``n`` (one instant), with a delay it is another sample.
    w: a residual s d added to the true state at the end of each period, d the unit vector
    orthogonal to B (``controller.mrpi.orthogonal_direction``) [m]; None: none. It stands for
    the part of a realisation error that B u^ cannot express (controller.certificate).
    """

    a: np.ndarray
    n: np.ndarray
    ndot: np.ndarray
    est: np.ndarray
    n_sensed: np.ndarray
    w: np.ndarray | None = None

    @classmethod
    def zeros(cls, n_ticks: int, n_states: int) -> Injected:
        z = np.zeros(n_ticks)
        return cls(z, z.copy(), z.copy(), np.zeros((n_ticks, n_states)), z.copy())


@dataclass
class LoopLog:
    """Per-tick log: true state x (N+1, n), reference x_ref (N+1, n), commanded u_cmd (N,),
    realised input u_eff (N,), reference input u_ref (N,), and u_hat = u_eff - u_ref - K x~ (N,),
    the disturbance of (3.39)."""

    x: np.ndarray
    x_ref: np.ndarray
    u_cmd: np.ndarray
    u_eff: np.ndarray
    u_ref: np.ndarray
    u_hat: np.ndarray

    @property
    def x_err(self) -> np.ndarray:
        return self.x - self.x_ref

    @property
    def u_err(self) -> np.ndarray:
        return self.u_eff - self.u_ref


def simulate(
    model: CoMModel,
    gains: Gains,
    tau: float,
    delay: float,
    injected: Injected,
    u_ref: np.ndarray | None = None,
    x0: np.ndarray | None = None,
) -> LoopLog:
    """Run the loop for len(injected.a) periods of ``tau`` [s] with the given sources."""
    n_ticks, n = len(injected.a), model.n_states
    u_ref = np.zeros(n_ticks) if u_ref is None else np.asarray(u_ref, dtype=float)
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    a_mat, b_vec = model.discretise(tau)
    k_row = gains.row(model.model)
    plant = LinearCoMPlant(model, tau, delay, x0)
    feedback = SmithFeedback(model, gains, tau, delay)
    feedback.reset(float(u_ref[0]))
    w_dir = orthogonal_direction(b_vec) if injected.w is not None else None
    x, x_ref = np.empty((n_ticks + 1, n)), np.empty((n_ticks + 1, n))
    x[0], x_ref[0] = x0, x0
    u_cmd, u_eff = np.empty(n_ticks), np.empty(n_ticks)
    for i in range(n_ticks):
        sensed = plant.sensed_state() + injected.est[i]
        if model.model == "pdxp":  # the p_c estimate misses the model error (3.20)
            sensed[1] += injected.n[i] if delay == 0.0 else injected.n_sensed[i]
        u_cmd[i] = feedback.command(sensed, x_ref[i], u_ref[i])
        u_eff[i] = u_cmd[i] + injected.a[i] - injected.n[i]
        if model.model == "pdxp":
            u_eff[i] -= injected.ndot[i] / float(model.gamma)
        x[i + 1] = plant.step(u_eff[i])
        if injected.w is not None:
            x[i + 1] = plant.add_residual(injected.w[i] * w_dir)
        x_ref[i + 1] = a_mat @ x_ref[i] + b_vec * u_ref[i]
    u_hat = u_eff - u_ref - (x[:-1] - x_ref[:-1]) @ k_row

    return LoopLog(x, x_ref, u_cmd, u_eff, u_ref, u_hat)


SOURCES = ("a", "n", "ndot", "n_sensed")


def _impulse(model: CoMModel, gains: Gains, tau: float, delay: float, n_ticks: int,
             source: str, component: int = 0) -> LoopLog:
    inj = Injected.zeros(n_ticks, model.n_states)
    if source == "est":
        inj.est[0, component] = 1.0
    else:
        getattr(inj, source)[0] = 1.0
        if source == "n" and delay == 0.0:
            inj.n_sensed[0] = 1.0  # one instant: the same n^ (3.20)
    return simulate(model, gains, tau, delay, inj)


def worst_case_injection(model: CoMModel, gains: Gains, tau: float, delay: float,
                         n_ticks: int, peaks: dict, target: np.ndarray | None) -> Injected:
    """The source sequences, each within its peak, that maximise one tracking error at the last
    tick: the exact worst case of the loop with its delay and Smith predictor.

    The loop is linear, so the target at the end is sum_i h_s[N - i] v_s[i] over every source s
    with h_s its impulse response; v_s[i] = peak_s sign(h_s[N - i]) maximises each term. With no
    delay this is the sequence (4.19) pushed through each source's sign in u^; with a delay the
    same source enters u^ at several ticks (3.43), which the u^-based sequence cannot align.

    Args:
        peaks: ``{"a", "n", "ndot", "n_sensed": float, "est": (n,)}`` peaks of each source.
        target: state row L (n,) for L x~[N], or None for the input error u~[N - 1] (4.8).
    """
    out = Injected.zeros(n_ticks, model.n_states)

    def signs(log: LoopLog) -> np.ndarray:
        if target is None:
            h = log.u_err  # h[m]: u~ at tick m after an impulse at tick 0
            return np.sign(h[::-1])
        h = log.x_err[1:] @ target  # x~[m + 1] after an impulse at tick 0
        return np.sign(h[::-1])

    for source in SOURCES:
        peak = peaks.get(source, 0.0)
        if peak > 0.0 and not (source == "n_sensed" and delay == 0.0):
            getattr(out, source)[:] = peak * signs(_impulse(model, gains, tau, delay,
                                                            n_ticks, source))
    if delay == 0.0:
        out.n_sensed[:] = out.n
    for j, peak in enumerate(peaks.get("est", ())):
        if peak > 0.0:
            out.est[:, j] = peak * signs(_impulse(model, gains, tau, delay, n_ticks, "est", j))
    return out
