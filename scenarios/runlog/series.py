"""Time series of a run's log for people (the Rerun recording, ``boundwalk compare``'s figure).

Each tracking error at the feedback ticks beside its bound, the gauge of the error state in Z,
and the WBC's realisation error against its budget. The verdict is :mod:`scenarios.logcheck`'s;
these are the same quantities laid out over time, computed from the same rows and the same
certificate, so a plot never shows a bound other than the one checked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.certificate import Certificate, z_gauge
from controller.models import CoMModel, Gains, closed_loop
from scenarios.runlog.ticks import FeedbackTick, axis_arrays, zoh_error
from scenarios.spec import AXES

__all__ = ["UNITS", "Series", "certificate_from_record", "error_series", "u_hat_series",
           "unit_of", "wbc_error_series"]

# the unit of each variable's error and bound; Z is the gauge of the error state in the mRPI set
UNITS = {"c": "m", "cdot": "m/s", "xi": "m", "pc": "m", "pc_des": "m", "Z": "1"}


def unit_of(row: str) -> str:
    """The unit of a variables-table row (``c_x``, ``cdot_y@10ms``, ``Z_x``)."""
    return UNITS.get(row.split("@")[0].rsplit("_", 1)[0], "")


@dataclass(frozen=True)
class Series:
    """One variable of one axis over the feedback ticks: ``t`` [s], signed ``value`` and the
    symmetric ``bound`` (in ``unit``)."""

    key: str
    axis: str
    t: np.ndarray
    value: np.ndarray
    bound: float
    unit: str

    @property
    def name(self) -> str:
        return f"{self.key}_{self.axis}"

    @property
    def one_sided(self) -> bool:
        """The Z gauge is >= 0 (Z is symmetric about 0): only its upper bound means anything."""
        return self.key == "Z"


def certificate_from_record(cert: dict) -> Certificate:
    """The :class:`Certificate` of a log's own /certificate record (what the run used)."""
    gamma = cert.get("gamma") if cert["model"] == "pdxp" else None
    return Certificate(CoMModel(cert["model"], cert["omega"], gamma), cert["tau"],
                       Gains(cert["k"], cert["lam"]), cert["u_peak"], dict(cert["bounds"]),
                       cert["w_perp_peak"])


def error_series(cert: Certificate, ticks: list[FeedbackTick]) -> list[Series]:
    """Every tracking error x~ . L (eqs. 4.9-4.13) at the N + 1 states the check sees (the
    last period's end included), the input error u - u_ref (4.8, 4.14) over the N periods and,
    for two-state models, the gauge of x~ in Z (bound 1), per axis."""
    a, b = cert.model.discretise(cert.tau)
    a_k = closed_loop(a, b, cert.gains.row(cert.model.model))
    t_u = np.array([tick.t for tick in ticks])
    t_x = np.append(t_u, t_u[-1] + cert.tau) if len(t_u) else t_u
    out = []
    for axis in AXES:
        x, x_ref, u, u_ref, _ = axis_arrays(ticks, axis, a, b)
        err = x - x_ref
        for key, row in cert.rows().items():
            out.append(Series(key, axis, t_x, err @ row, cert.bounds[key], UNITS[key]))
        out.append(Series(cert.input_key, axis, t_u, u - u_ref, cert.bounds[cert.input_key],
                          "m"))
        if cert.model.n_states == 2 and cert.u_peak > 0.0:
            gauge = z_gauge(a_k, b, cert.u_peak, err, cert.w_perp_peak)
            out.append(Series("Z", axis, t_x, gauge, 1.0, "1"))
    return out


def u_hat_series(cert: Certificate, ticks: list[FeedbackTick]) -> list[Series]:
    """The effective disturbance back-computed per period, B.(x~+ - A_K x~)/|B|^2 [m], per
    axis, against u^_peak: the assumption the certificate rests on (``check_axis``)."""
    a, b = cert.model.discretise(cert.tau)
    a_k = closed_loop(a, b, cert.gains.row(cert.model.model))
    t = np.array([tick.t for tick in ticks])
    out = []
    for axis in AXES:
        x, x_ref, _u, _u_ref, x_ref_next = axis_arrays(ticks, axis, a, b)
        err = x - x_ref
        residual = (x[1:] - x_ref_next) - err[:-1] @ a_k.T
        out.append(Series("u_hat", axis, t, residual @ b / (b @ b), cert.u_peak, "m"))
    return out


def wbc_error_series(ticks: list[FeedbackTick], budget: float) -> list[Series]:
    """|u - (u_cmd + a^ - n^)| per axis [m] (the WBC's realisation error of the held input)
    against the WBC budget in u^_peak."""
    t = np.array([tick.t for tick in ticks])
    err = zoh_error(ticks)
    return [Series("wbc_error", axis, t, err[:, j], budget, "m") for j, axis in enumerate(AXES)]
