"""Linear CoM models of thesis ch. 3 and their exact zero-order-hold discretisation.

Three systems, per horizontal axis (x and y are independent and identical):

- ``pcc``  P->CCdot (3.10): state (c, cdot), input the cCoP p_c.
- ``px``   P->X (3.11): state xi (the DCM), input the cCoP p_c.
- ``pdxp`` Pd->XP (3.13): state (xi, p_c), input the desired cCoP p_c_des, with the CoP lag gamma
  (3.4) of a compliant contact.

Every matrix is a numpy array: ``A`` has shape (n, n) and ``B`` shape (n,), n = 1 or 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.errors import BoundwalkError

MODELS = ("pcc", "px", "pdxp")

# Terms of a brute-force (numeric reference) sum of the series (4.17), used where the analytic
# bounds are checked independently: the neglected relative tail ~ |q|^N is 1.4e-11 at |q| = 0.995.
SERIES_TERMS = 5000

STATE_NAMES = {"pcc": ("c", "cdot"), "px": ("xi",), "pdxp": ("xi", "pc")}


class ModelError(BoundwalkError):
    """A model name or parameter outside its valid range."""


def check_model(model: str) -> str:
    """Return ``model`` if it is a known CoM model, else raise listing the valid names."""
    if model not in MODELS:
        raise ModelError(f"model: unknown {model!r}; valid choices: {', '.join(MODELS)}")
    return model


def _check_positive(name: str, value: float) -> float:
    if not np.isfinite(value) or value <= 0.0:
        raise ModelError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class CoMModel:
    """One of the linear CoM systems (3.10), (3.11), (3.13).

    Attributes:
        model: ``"pcc"``, ``"px"`` or ``"pdxp"``.
        omega: natural frequency sqrt(g / c_z) [1/s].
        gamma: CoP convergence rate of eq. (3.4) [1/s]; required for ``pdxp`` only.
    """

    model: str
    omega: float
    gamma: float | None = None

    def __post_init__(self) -> None:
        check_model(self.model)
        _check_positive("omega", self.omega)
        if self.model == "pdxp":
            if self.gamma is None:
                raise ModelError("gamma: required for model pdxp (CoP lag of eq. 3.4), > 0 1/s")
            _check_positive("gamma", self.gamma)

    @property
    def n_states(self) -> int:
        return 1 if self.model == "px" else 2

    @property
    def state_names(self) -> tuple[str, ...]:
        return STATE_NAMES[self.model]

    def continuous(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time (G, H) of x' = G x + H u, eqs. (3.10), (3.11), (3.13)."""
        w = self.omega
        if self.model == "pcc":
            return np.array([[0.0, 1.0], [w * w, 0.0]]), np.array([0.0, -w * w])
        if self.model == "px":
            return np.array([[w]]), np.array([-w])
        g = float(self.gamma)
        return np.array([[w, -w], [0.0, -g]]), np.array([0.0, g])

    def discretise(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold matrices (A, B) for a period ``tau`` [s] (3.25).

        Closed forms (3.27) for pcc, (3.29) for px and (3.31) for pdxp. A period of 0 gives
        (I, 0), which is what a zero delay means in the Smith predictor (3.43).
        """
        if not np.isfinite(tau) or tau < 0.0:
            raise ModelError(f"tau: must be a finite period >= 0 s, got {tau!r}")
        w = self.omega
        wt = w * tau
        if self.model == "pcc":
            ch, sh = np.cosh(wt), np.sinh(wt)
            return np.array([[ch, sh / w], [w * sh, ch]]), np.array([1.0 - ch, -w * sh])
        if self.model == "px":
            e = np.exp(wt)
            return np.array([[e]]), np.array([1.0 - e])
        g = float(self.gamma)
        ew, eg = np.exp(wt), np.exp(-g * tau)
        a = np.array([[ew, w / (g + w) * (eg - ew)], [0.0, eg]])
        b = np.array([(w * (1.0 - eg) + g * (1.0 - ew)) / (g + w), 1.0 - eg])
        return a, b


@dataclass(frozen=True)
class Gains:
    """Feedback gains of eqs. (3.34)-(3.35): K = k [1, lam] (pcc, pdxp) or K = k (px).

    Attributes:
        k: proportional gain [-].
        lam: second-state weight; [s] for pcc (weights cdot), [-] for pdxp (weights p_c).
    """

    k: float
    lam: float = 0.0

    def row(self, model: str) -> np.ndarray:
        """The gain row K, shape (n,)."""
        if check_model(model) == "px":
            return np.array([self.k])
        return np.array([self.k, self.k * self.lam])


def input_key(model: str) -> str:
    """Key of the input tracking error u~ (4.8): ``pc_des`` for Pd->XP (4.14), else ``pc``."""
    return "pc_des" if model == "pdxp" else "pc"


def dcm(c, cdot, omega: float):
    """The DCM (capture point) xi = c + cdot / omega of P->CCdot (3.11), for floats or arrays."""
    return c + cdot / omega


def dcm_row(omega: float) -> tuple[float, float]:
    """Row L with L (c, cdot) = dcm(c, cdot, omega): the DCM as a linear map of the pcc state."""
    return (1.0, 1.0 / omega)


def capture_point(xi, pc, omega: float, gamma: float):
    """Pd->XP capture point zeta = xi + omega / gamma (xi - p_c): with p_c_des = zeta held, zeta
    stays constant (the terminal set of the walking MPC, ch. 6)."""
    return xi + omega / gamma * (xi - pc)


def jury_coefficients(det, tr, one=1.0) -> tuple:
    """Left-hand sides of Jury's conditions (3.46)-(3.48), each > 0 for a Schur-stable 2x2 loop:
    (1 - det, 1 - tr + det, 1 + tr + det).

    ``det`` and ``tr`` may be floats, or the coefficient vectors of affine functions of the gain
    (``regions``), in which case ``one`` is the constant 1 in that representation.
    """
    return one - det, one - tr + det, one + tr + det


def closed_loop(a: np.ndarray, b: np.ndarray, k_row: np.ndarray) -> np.ndarray:
    """A + B K, the tracking-error dynamics of eq. (3.39)."""
    return a + np.outer(b, k_row)


def poles(a_k: np.ndarray) -> np.ndarray:
    """Eigenvalues (complex array) of the closed-loop matrix."""
    return np.linalg.eigvals(a_k)


def jury_violations(a_k: np.ndarray) -> list[str]:
    """Names of Jury's conditions (3.46)-(3.48) that the closed-loop matrix violates.

    For a 1x1 system the only condition is |q| < 1 (3.54). An empty list means stable.
    """
    if a_k.shape == (1, 1):
        q = float(a_k[0, 0])
        return [] if abs(q) < 1.0 else [f"|q| < 1 (eq. 3.54/3.55) violated: q = {q:.6g}"]
    det, tr = float(np.linalg.det(a_k)), float(np.trace(a_k))
    c46, c47, c48 = jury_coefficients(det, tr)
    out = []
    if not c46 > 0.0:
        out.append(f"q1 q2 < 1 (eq. 3.46) violated: q1 q2 = {det:.6g}")
    if not c47 > 0.0:
        out.append(f"(q1-1)(q2-1) > 0 (eq. 3.47) violated: {c47:.6g}")
    if not c48 > 0.0:
        out.append(f"(q1+1)(q2+1) > 0 (eq. 3.48) violated: {c48:.6g}")
    return out
