"""Task references and the rows they add to the QP (weighted least squares, H += w A^T A).

Every task is a residual A x - b in acceleration units (m/s^2, rad/s^2); force tasks are divided
by the mass so that their weights compare with the joint-space ones.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc.types import SIDES


def com_acc_ref(st, p_c_cmd: np.ndarray, omega: float, z_ref: float, cfg) -> np.ndarray:
    """Desired CoM acceleration (3,) m/s^2: xy = omega^2 (c - p_c_cmd) (eq. 3.9), z a PD."""
    a = np.empty(3)
    a[:2] = omega**2 * (st.com[:2] - p_c_cmd)
    a[2] = cfg.kp_com_z * (z_ref - st.com[2]) - cfg.kd_com_z * st.vcom[2]
    return a


# skew(r) entries as (row, col, component of r, sign): [r]x = [[0,-z,y],[z,0,-x],[-y,x,0]]
_SKEW = ((0, 1, 2, -1.0), (0, 2, 1, 1.0), (1, 0, 2, 1.0), (1, 2, 0, -1.0), (2, 0, 1, -1.0),
         (2, 1, 0, 1.0))


def skew_index(n_blocks: int, row0: int, n_cols: int, col_stride: int) -> tuple:
    """Flat indices into a (rows, n_cols) array of n_blocks [r_k]x blocks (block k at rows
    row0..row0+2, columns col_stride*k..+2), the r component feeding each, and the signs."""
    k = np.arange(n_blocks)
    idx = np.concatenate([(row0 + i) * n_cols + col_stride * k + j for i, j, _, _ in _SKEW])
    comp = np.concatenate([3 * k + c for _, _, c, _ in _SKEW])
    sign = np.repeat([sg for *_, sg in _SKEW], n_blocks)
    return idx, comp, sign


def centroidal_rows(st, stance, out_A: np.ndarray, index: tuple) -> None:
    """out_A (6, 12 ns) <- [sum f; sum (p_i - c) x f_i] / m over the stance corners (world).

    The linear rows (I / m per corner) are constant, set once by the caller; `index` is
    skew_index(4 ns, 3, 12 ns, 3).
    """
    i0, i1 = SIDES.index(stance[0]), SIDES.index(stance[-1]) + 1  # stance in SIDES order
    r = (st.corners_all[4 * i0:4 * i1] - st.com).ravel() / st.mass
    idx, comp, sign = index
    out_A.flat[idx] = r[comp] * sign


def corner_jacobians(st, side: str, out: np.ndarray, K: np.ndarray, index: tuple) -> None:
    """out (12, nv) <- world linear Jacobians of the 4 sole corners, rows 3k + (x, y, z).

    J_k = J_lin - [r_k]x J_ang = [I, -[r_k]x] J, r_k = corner - sole origin; J_c^T f = out^T f.
    K (12, 6) scratch with K[3k:3k+3, :3] = I; `index` is skew_index(4, 0, 6, ...) shifted so
    that block k sits at rows 3k, columns 3..5 (see WholeBodyController).
    """
    r = (st.corners[side] - st.pos[side]).ravel()
    idx, comp, sign = index
    K.flat[idx] = -r[comp] * sign
    np.matmul(K, st.J[side], out=out)


def corner_jacobians_stacked(st, rows6: slice, rows3: slice, out: np.ndarray, K: np.ndarray,
                             index: tuple) -> None:
    """corner_jacobians of consecutive sides at once: out (12 ns, nv) <- K (12 ns, 6 ns) @
    st.J_all[rows6], corners st.corners_all[rows3] about their sole origins st.pos_all.

    K block-diagonal of per-sole selectors (corner_selector(ns)); index corner_index(ns).
    """
    c = st.corners_all[rows3]
    r = (c.reshape(-1, 4, 3) - st.pos_all[rows6.start // 6:rows6.stop // 6, None, :]).ravel()
    idx, comp, sign = index
    K.flat[idx] = -r[comp] * sign
    np.matmul(K, st.J_all[rows6], out=out)


def corner_index(n_soles: int = 1) -> tuple:
    """Flat indices of the 4 n_soles -[r_k]x blocks in K (12 n_soles, 6 n_soles) (corner k of
    sole i at rows 3k.., columns 6i + 3..5; k counts over all soles)."""
    k = np.arange(4 * n_soles)
    cols = 6 * n_soles
    idx = np.concatenate([(3 * k + i) * cols + 6 * (k // 4) + 3 + j for i, j, _, _ in _SKEW])
    comp = np.concatenate([3 * k + c for _, _, c, _ in _SKEW])
    sign = np.repeat([sg for *_, sg in _SKEW], 4 * n_soles)
    return idx, comp, sign


def corner_selector(n_soles: int = 1) -> np.ndarray:
    """K (12 n_soles, 6 n_soles) with the identity blocks of corner_jacobians set, the skew
    blocks zero (block-diagonal over the soles)."""
    K = np.zeros((12 * n_soles, 6 * n_soles))
    for i in range(n_soles):
        K[12 * i:12 * i + 12, 6 * i:6 * i + 3] = np.tile(np.eye(3), (4, 1))
    return K


def add_task(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, w: np.ndarray | float,
             cols: slice) -> None:
    """H[cols, cols] += A^T W A, g[cols] -= A^T W b (W diagonal, w scalar or (rows,))."""
    WA = A * (np.asarray(w)[:, None] if np.ndim(w) else w)
    H[cols, cols] += WA.T @ A
    g[cols] -= WA.T @ b


def base_acc_ref(st, R_ref: np.ndarray, cfg) -> np.ndarray:
    """Trunk angular acceleration (3,) rad/s^2, base frame: kp log3(R^T R_ref) - kd omega."""
    return cfg.kp_base * pin.log3(st.R_base.T @ R_ref) - cfg.kd_base * st.v[3:6]


def posture_acc_ref(st, q_ref: np.ndarray, cfg) -> np.ndarray:
    """Joint accelerations (nv-6,) rad/s^2: kp (q_ref - q) - kd qdot (revolute joints only)."""
    return cfg.kp_posture * (q_ref[7:] - st.q[7:]) - cfg.kd_posture * st.v[6:]


def swing_acc_ref(st, side: str, target, cfg) -> np.ndarray:
    """Sole acceleration (6,) (LWA: linear m/s^2, angular rad/s^2): feed-forward + PD."""
    a = np.empty(6)
    vel = st.vel[side]
    kp, kd = cfg.kp_swing, cfg.kd_swing
    k_xy = kp * target.stiffness_xy  # x 1.0 is exact: a full-stiffness swing keeps its bits
    # the (3,) arithmetic in plain floats, in the same order (the same bits, ~4 us less a tick)
    a[:3] = [ac + k * (p - q) + kd * (w - v) for ac, k, p, q, w, v in zip(
        np.asarray(target.acceleration, float).tolist(), (k_xy, k_xy, kp),
        np.asarray(target.position).tolist(), st.pos[side].tolist(),
        np.asarray(target.velocity, float).tolist(), vel[:3].tolist(), strict=True)]
    rot = st.rot[side]
    # no rotation: the identity's, R^T itself (I @ R^T is exact)
    error = pin.log3(rot.T if target.rotation is None else target.rotation @ rot.T)
    a[3:] = kp * error - kd * vel[3:]
    return a
