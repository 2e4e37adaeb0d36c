"""The support polygon's margin kernel against scipy's convex hull (Qhull), on random soles."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from wbc import kernels

HALF = np.array([0.1, 0.05])  # m, a TALOS-size sole
LOCAL = np.array([(sx * HALF[0], sy * HALF[1], 0.0) for _ in range(2)
                  for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))])


def _soles(rng):
    """Two soles on the floor: random positions (up to 0.4 m apart) and yaws; sites (2, 3),
    rotation matrices (2, 9), corners (8, 2) world."""
    pos = np.zeros((2, 3))
    pos[:, :2] = rng.uniform(-0.2, 0.2, (2, 2))
    mats, corners = [], []
    for s in range(2):
        c, si = np.cos(rng.uniform(-np.pi, np.pi)), np.sin(rng.uniform(-np.pi, np.pi))
        R = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]])
        mats.append(R.ravel())
        corners.append(pos[s, :2] + LOCAL[4 * s:4 * s + 4, :2] @ R[:2, :2].T)
    return pos, np.array(mats), np.vstack(corners)


@pytest.mark.parametrize("seed", range(20))
def test_the_margin_is_the_distance_to_the_hull_edge_inside_and_negative_outside(seed):
    rng = np.random.default_rng(seed)
    pos, mats, corners = _soles(rng)
    for contact in ([1.0, 1.0], [1.0, 0.0], [0.0, 1.0]):
        fz = 100.0 * np.array(contact)
        pts = corners[np.repeat(fz > 0, 4)]
        hull = ConvexHull(pts)
        for _ in range(50):
            p = rng.uniform(pts.min(0) - 0.05, pts.max(0) + 0.05)
            # Qhull's facets: a . x + b <= 0 inside, (a unit): the distance to the edge lines
            depth = -(hull.equations[:, :2] @ p + hull.equations[:, 2])
            got = kernels.support_margin(pos, mats, np.array([0, 1]), LOCAL, fz, 1.0, p)
            if depth.min() > 0:
                assert got == pytest.approx(depth.min(), abs=1e-12)
            else:
                assert got <= 1e-12  # outside: negative, never an optimistic margin
                assert got >= -np.linalg.norm(p - pts, axis=1).min() - 1e-12


def test_no_sole_in_contact_or_no_cop_is_minus_infinity():
    rng = np.random.default_rng(0)
    pos, mats, _ = _soles(rng)
    sites = np.array([0, 1])
    assert kernels.support_margin(pos, mats, sites, LOCAL, np.zeros(2), 1.0,
                                  np.zeros(2)) == -np.inf
    assert kernels.support_margin(pos, mats, sites, LOCAL, np.full(2, 100.0), 1.0,
                                  np.full(2, np.nan)) == -np.inf
