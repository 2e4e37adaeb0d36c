"""Optimal feedback gains (thesis ch. 5): the gains that minimise the cCoP tracking-error bound.

The cost is the cCoP bound of (4.10) / (4.14): J(K) = (1 + sum_i |K (A+BK)^i B|) u_peak(K), where
u_peak depends on K whenever estimation errors or a delay enter through K x^ (3.63, 3.65, 3.67).
The search covers the stable region of (3.46)-(3.60) only: a global grid in barycentric
coordinates of the stable triangle (an interval for P->X), then a bounded local refinement
(Nelder-Mead) that is clipped to the interior, so no returned gain is ever outside the region.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from controller.models import CoMModel, Gains, closed_loop
from controller.mrpi import orthogonal_ratio, ratio
from controller.regions import GainRegion, stable_region
from controller.uncertainty import SourceBounds, u_peak

# barycentric weights never go below this, keeping poles strictly inside the unit circle
_INTERIOR = 1e-9


@dataclass(frozen=True)
class OptimalGains:
    """Result of the search.

    Attributes:
        gains: the optimal gains.
        pc_bound: the minimal cCoP tracking-error bound [m].
        u_peak: the disturbance bound at the optimum [m].
        region: the stable region searched.
        evaluations: number of cost evaluations.
    """

    gains: Gains
    pc_bound: float
    u_peak: float
    region: GainRegion
    evaluations: int


def pc_bound(model: CoMModel, gains: Gains, tau: float, sources: SourceBounds,
             w_peak: float = 0.0) -> float:
    """The cCoP tracking-error bound (1 + r_K) u_peak(K) [m] of (4.10)/(4.14); inf if unstable.

    w_peak [m] > 0 adds the part of a residual orthogonal to B (mrpi.orthogonal_bounds).
    """
    a, b = model.discretise(tau)
    k_row = gains.row(model.model)
    a_k = closed_loop(a, b, k_row)
    if np.abs(np.linalg.eigvals(a_k)).max() >= 1.0:
        return float("inf")
    return ((1.0 + ratio(a_k, b, k_row)) * u_peak(model, gains, tau, sources, w_peak)
            + orthogonal_ratio(a_k, b, k_row, w_peak))


def _gains_from_weights(region: GainRegion, w: np.ndarray) -> Gains:
    inv_k, lam = w @ region.vertices
    return Gains(k=1.0 / inv_k, lam=lam)


def _to_weights(z: np.ndarray) -> np.ndarray:
    """Map an unconstrained 2-vector to strictly positive barycentric weights (softmax)."""
    e = np.exp(np.concatenate([[0.0], z]) - max(0.0, z.max()))
    w = e / e.sum()
    w = np.maximum(w, _INTERIOR)
    return w / w.sum()


def _grid_weights(n: int) -> np.ndarray:
    """Barycentric grid of the triangle's interior, shape (m, 3)."""
    pts = [(i, j, n - i - j) for i in range(1, n) for j in range(1, n - i)]
    return np.array(pts, dtype=float) / n


def optimal_gains(
    model: CoMModel, tau: float, sources: SourceBounds, grid: int = 40, w_peak: float = 0.0
) -> OptimalGains:
    """Minimise the cCoP bound over the stable gains of ``model`` at period ``tau`` [s]
    (with a declared residual orthogonal to B of w_peak [m], see pc_bound)."""
    region = stable_region(model, tau)
    count = 0

    def cost(gains: Gains) -> float:
        nonlocal count
        count += 1
        return pc_bound(model, gains, tau, sources, w_peak)

    if model.model == "px":
        lo, hi = region.vertices
        ks = lo + (hi - lo) * (np.arange(1, grid * 4) / (grid * 4))
        k0 = ks[int(np.argmin([cost(Gains(k)) for k in ks]))]
        step = (hi - lo) / (grid * 4)
        res = minimize_scalar(lambda k: cost(Gains(k)), bounds=(max(lo, k0 - step) + 1e-12,
                              min(hi, k0 + step) - 1e-12), method="bounded",
                              options={"xatol": 1e-10 * (hi - lo)})
        best = Gains(float(res.x))
    else:
        weights = _grid_weights(grid)
        costs = [cost(_gains_from_weights(region, w)) for w in weights]
        w0 = weights[int(np.argmin(costs))]
        z0 = np.log(w0[1:] / w0[0])
        res = minimize(lambda z: cost(_gains_from_weights(region, _to_weights(z))), z0,
                       method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-13})
        best = _gains_from_weights(region, _to_weights(res.x))
        if cost(best) > min(costs):  # refinement never makes it worse than the grid
            best = _gains_from_weights(region, w0)
    return OptimalGains(
        gains=best,
        pc_bound=pc_bound(model, best, tau, sources, w_peak),
        u_peak=u_peak(model, best, tau, sources, w_peak),
        region=region,
        evaluations=count,
    )


def bound_versus_period(
    model: CoMModel, taus: np.ndarray, sources: SourceBounds, grid: int = 30
) -> np.ndarray:
    """Minimal cCoP bound [m] for each sampling period in ``taus`` [s] (Fig. 5.6)."""
    return np.array([optimal_gains(model, float(t), sources, grid).pc_bound for t in taus])
