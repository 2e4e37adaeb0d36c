"""Compiled (numba) fill of one contact mode's QP and of the torques: the 1 kHz hot path.

`fill_mode` writes exactly what WholeBodyController's numpy build writes (wbc.controller, the
reference the tests compare it with to 1e-12): the regularisation diagonal, the trunk, posture and
swing tasks on vdot, the centroidal task on the corner forces, the floating-base and stance-sole
equalities, the torque rows and their bounds, and the normal-force caps. Python would spend about
90 us per tick on the ~70 small numpy calls this replaces (measured in the walk loop).

Layout (wbc.qp.ModeQP): x = [vdot (nv), f (3 per corner, 4 corners per stance sole)]; stance
soles are consecutive in the stacked sole buffers of WholeBodyState, from sole index s0 to s1 - 1.
"""

from __future__ import annotations

import numpy as np

from controller.jitlinalg import jit as _jit

# Indices into the scalar parameter vector `par` of fill_mode.
P_MASS, P_W_BASE, P_W_POSTURE, P_KP_POSTURE, P_KD_POSTURE, P_W_SWING = range(6)
P_K_ANGMOM, P_KD_CONTACT, P_H = 6, 7, 8
N_PAR = 9


@_jit
def _corner_jacobians(J_all, pos_all, corners_all, s0, s1, out):
    """out (12 ns, nv) <- linear Jacobians of the stance corners: J_lin - [r]x J_ang."""
    nv = J_all.shape[1]
    for s in range(s0, s1):
        o = 6 * s
        for c in range(4):
            k = 3 * (4 * (s - s0) + c)
            pt = corners_all[4 * s + c]
            rx, ry, rz = pt[0] - pos_all[s, 0], pt[1] - pos_all[s, 1], pt[2] - pos_all[s, 2]
            for q in range(nv):
                wx, wy, wz = J_all[o + 3, q], J_all[o + 4, q], J_all[o + 5, q]
                out[k, q] = J_all[o, q] - (ry * wz - rz * wy)
                out[k + 1, q] = J_all[o + 1, q] - (rz * wx - rx * wz)
                out[k + 2, q] = J_all[o + 2, q] - (rx * wy - ry * wx)


@_jit
def _centroidal_task(H, g, nv, corners_all, s0, s1, com, L, a_com, gravity, w_force, par, cen,
                     cen_b):
    """H[nv:, nv:] += A^T W A, g[nv:] -= A^T W b for A = [sum f; sum (p - c) x f] / m.

    cen (6, >= 12 ns) and cen_b (6,) are scratch buffers for A and b.
    """
    mass = par[P_MASS]
    ncorner = 4 * (s1 - s0)
    nf = 3 * ncorner
    A = cen[:, :nf]
    A[:, :] = 0.0
    for k in range(ncorner):
        pt = corners_all[4 * s0 + k]
        rx, ry, rz = (pt[0] - com[0]) / mass, (pt[1] - com[1]) / mass, (pt[2] - com[2]) / mass
        col = 3 * k
        for j in range(3):
            A[j, col + j] = 1.0 / mass
        # rows 3..5: [r]x = [[0, -rz, ry], [rz, 0, -rx], [-ry, rx, 0]]
        A[3, col + 1], A[3, col + 2] = -rz, ry
        A[4, col], A[4, col + 2] = rz, -rx
        A[5, col], A[5, col + 1] = -ry, rx
    b = cen_b
    for i in range(3):
        b[i] = a_com[i] - gravity[i]
        b[3 + i] = -par[P_K_ANGMOM] * L[i] / mass
    for p in range(nf):
        for q in range(nf):
            acc = 0.0
            for i in range(6):
                acc += A[i, p] * w_force[i] * A[i, q]
            H[nv + p, nv + q] += acc
        acc = 0.0
        for i in range(6):
            acc += A[i, p] * w_force[i] * b[i]
        g[nv + p] -= acc


@_jit
def _joint_tasks(H, g, nv, par, a_base, q, v, q_ref, swing_rows, a_swing, J_all, drift_all):
    """Trunk (g[3:6]), posture (g[6:nv]) and swing-sole tasks (H[:nv, :nv], g[:nv])."""
    for i in range(3):
        g[3 + i] -= par[P_W_BASE] * a_base[i]
    kp, kd, w = par[P_KP_POSTURE], par[P_KD_POSTURE], par[P_W_POSTURE]
    for j in range(6, nv):
        g[j] -= w * (kp * (q_ref[j + 1] - q[j + 1]) - kd * v[j])
    ws = par[P_W_SWING]
    for s in swing_rows:  # sole index of each swing side (a_swing row)
        J = J_all[6 * s:6 * s + 6]  # a view: no copy
        for p in range(nv):
            for qq in range(p, nv):
                acc = 0.0
                for i in range(6):
                    acc += J[i, p] * J[i, qq]
                H[p, qq] += ws * acc
                if qq != p:
                    H[qq, p] += ws * acc
            acc = 0.0
            for i in range(6):
                acc += J[i, p] * (a_swing[s, i] - drift_all[6 * s + i])
            g[p] -= ws * acc


@_jit
def _constraints(A, b, C, l, u, nv, n_fric, M, nle, J_all, drift_all, vel_all, s0, s1, Jc,
                 damping, tau_max, v, bias, par):
    """Floating-base and stance-sole equalities, torque rows and their bounds (wbc.qp)."""
    nf = Jc.shape[0]
    nu = nv - 6
    for i in range(6):
        for q in range(nv):
            A[i, q] = M[i, q]
        b[i] = -nle[i]
        for p in range(nf):
            A[i, nv + p] = -Jc[p, i]
    for r in range(nu):
        row = n_fric + r
        for q in range(nv):
            C[row, q] = M[6 + r, q]
        C[row, 6 + r] += par[P_H] * damping[r]
        for p in range(nf):
            C[row, nv + p] = -Jc[p, 6 + r]
        bias[r] = damping[r] * v[6 + r] + nle[6 + r]
        l[row] = -tau_max[r] - bias[r]
        u[row] = tau_max[r] - bias[r]
    kdc = par[P_KD_CONTACT]
    for k in range(6 * (s1 - s0)):
        src = 6 * s0 + k
        for q in range(nv):
            A[6 + k, q] = J_all[src, q]
        b[6 + k] = -kdc * vel_all[src] - drift_all[src]


@_jit
def fill_mode(H, g, A, b, C, l, u, diag, n_fric, s0, s1, fz_caps, fz_floors, par, M, nle, J_all,
              drift_all, vel_all, pos_all, corners_all, com, L, q, v, q_ref, a_base, swing_rows,
              a_swing, a_com, gravity, w_force, damping, tau_max, Jc, bias, cen, cen_b):
    """Fill a mode's (H, g, A, b, C torque rows, l, u) at the current state (see module doc).

    fz_caps, fz_floors (ns,) N: per-corner normal-force cap and floor of each stance sole; Jc
    (12 ns, nv) and bias (nu,) are outputs too (corner Jacobians and the torque bias for
    `torques`); cen (6, 24) and cen_b (6,) are scratch (preallocated by the caller, so the
    tick allocates nothing here).
    """
    n = H.shape[0]
    nv = M.shape[0]
    H[:, :] = 0.0
    g[:] = 0.0
    for i in range(n):
        H[i, i] = diag[i]
    _joint_tasks(H, g, nv, par, a_base, q, v, q_ref, swing_rows, a_swing, J_all, drift_all)
    _centroidal_task(H, g, nv, corners_all, s0, s1, com, L, a_com, gravity, w_force, par, cen,
                     cen_b)
    _corner_jacobians(J_all, pos_all, corners_all, s0, s1, Jc)
    _constraints(A, b, C, l, u, nv, n_fric, M, nle, J_all, drift_all, vel_all, s0, s1, Jc,
                 damping, tau_max, v, bias, par)
    for s in range(s1 - s0):
        for c in range(4):
            u[20 * s + 5 * c] = fz_caps[s]
            l[20 * s + 5 * c] = fz_floors[s]


@_jit
def torques(C, x, bias, n_fric, act_rows, tau_max_act, out) -> float:
    """out (nu,) <- (C_tau x + bias)[act_rows] clipped to +-tau_max_act; returns the largest
    excess max(|tau| - tau_max, 0) N m before clipping."""
    excess = 0.0
    for a in range(act_rows.shape[0]):
        r = act_rows[a]
        acc = bias[r]
        row = n_fric + r
        for p in range(x.shape[0]):
            acc += C[row, p] * x[p]
        lim = tau_max_act[a]
        excess = max(excess, abs(acc) - lim)
        out[a] = min(max(acc, -lim), lim)
    return excess


@_jit
def map_state(qpos, qvel, perm_q, perm_v, q, v) -> None:
    """MuJoCo (qpos, qvel) -> Pinocchio (q, v): joint permutations, the base quaternion
    (w, x, y, z) -> (x, y, z, w) normalised (perm_q does the reordering), and the base linear
    velocity from world to base axes (v_lin <- R^T v_lin, R the base rotation)."""
    for i in range(q.shape[0]):
        q[i] = qpos[perm_q[i]]
    for i in range(v.shape[0]):
        v[i] = qvel[perm_v[i]]
    norm = np.sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6])
    for i in range(3, 7):
        q[i] /= norm
    x, y, z, w = q[3], q[4], q[5], q[6]
    a, b, c = v[0], v[1], v[2]
    # v_lin <- R^T v_lin, R the rotation matrix of the unit quaternion (w, x, y, z)
    v[0] = (1 - 2 * (y * y + z * z)) * a + 2 * (x * y + w * z) * b + 2 * (x * z - w * y) * c
    v[1] = 2 * (x * y - w * z) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z + w * x) * c
    v[2] = 2 * (x * z + w * y) * a + 2 * (y * z - w * x) * b + (1 - 2 * (x * x + y * y)) * c


@_jit
def soles(J_all, v, rot_all, pos_all, corners_local, vel_all, corners_all) -> None:
    """Per sole s: vel = J v (6,), corners = corners_local R^T + pos (4, 3), world.

    J_all (6 ns, nv), rot_all (ns, 3, 3), pos_all (ns, 3), corners_local / corners_all (4 ns, 3).
    """
    for r in range(J_all.shape[0]):
        acc = 0.0
        for j in range(v.shape[0]):
            acc += J_all[r, j] * v[j]
        vel_all[r] = acc
    for s in range(pos_all.shape[0]):
        for k in range(4 * s, 4 * s + 4):
            for i in range(3):
                acc = pos_all[s, i]
                for j in range(3):
                    acc += rot_all[s, i, j] * corners_local[k, j]
                corners_all[k, i] = acc


@_jit
def sole_normal_forces(geoms, efc_address, efc_force, n, sole_geoms, out) -> None:
    """out[s] <- sum of the normal forces N (first efc_force row of each elliptic contact) of
    the first n contacts that involve geom sole_geoms[s] (geoms (>= n, 2))."""
    for s in range(sole_geoms.shape[0]):
        out[s] = 0.0
    for i in range(n):
        fn = efc_force[efc_address[i]]
        for s in range(sole_geoms.shape[0]):
            if geoms[i, 0] == sole_geoms[s] or geoms[i, 1] == sole_geoms[s]:
                out[s] += fn


@_jit
def support_margin(site_xpos, site_xmat, sites, corners_local, fz, f_contact, cop) -> float:
    """Signed distance m of the point cop (2,) to the edge of the support polygon: the convex
    hull of the sole rectangles whose normal force fz[s] exceeds f_contact (> 0 inside).

    site_xpos (nsite, 3) and site_xmat (nsite, 9): MuJoCo's (world); sites (ns,) the sole sites;
    corners_local (4 ns, 3) each sole's rectangle corners in its site frame.
    For an interior point the distance to the hull's edge is min over unit directions d of
    h(d) - d.p (h the support function), reached at an edge normal; every hull edge joins two
    corners, so the normals of all corner pairs contain the edges' and the others only give
    larger values. A point outside gets a negative value (at most its distance in magnitude);
    nothing in contact, or a non-finite cop, gives -inf.
    """
    if not (np.isfinite(cop[0]) and np.isfinite(cop[1])):
        return -np.inf
    ns = sites.shape[0]
    pts = np.empty((4 * ns, 2))
    m = 0
    for s in range(ns):
        if fz[s] <= f_contact:
            continue
        o = sites[s]
        for k in range(4 * s, 4 * s + 4):
            for i in range(2):
                acc = site_xpos[o, i]
                for j in range(3):
                    acc += site_xmat[o, 3 * i + j] * corners_local[k, j]
                pts[m, i] = acc
            m += 1
    if m == 0:
        return -np.inf
    best = np.inf
    for a in range(m):
        for b in range(a + 1, m):
            ex, ey = pts[b, 0] - pts[a, 0], pts[b, 1] - pts[a, 1]
            norm = np.sqrt(ex * ex + ey * ey)
            if norm < 1e-9:
                continue
            for sign in (1.0, -1.0):
                nx, ny = sign * ey / norm, -sign * ex / norm
                h = -np.inf
                for k in range(m):
                    h = max(h, nx * pts[k, 0] + ny * pts[k, 1])
                best = min(best, h - (nx * cop[0] + ny * cop[1]))
    return best


@_jit
def floor_contacts(geoms, efc_address, efc_force, frames, pos, n, floor, sole_geoms,
                   xfrc_applied, com, par, sole_fn, sole_fxy, ext_force, cop, pc) -> None:
    """One pass over the first n contacts of an elliptic-cone model (a contact's force in its
    frame is efc_force at its first three rows; frames (>= n, 9): rows normal, tangent 1, 2).

    sole_fn (ns,) <- sole_normal_forces' sums, in its order of additions (the same bits);
    sole_fxy (ns, 2) <- the world horizontal force of the floor on each sole;
    ext_force (3,) <- the world force of every floor contact on the robot plus the applied forces
    of bodies 1.. (xfrc_applied (nbody, 6)): what cfrc_ext's force rows sum to (self contacts
    cancel there); cop (2,) <- the normal-force-weighted mean of the floor contact points, NaN
    when no normal force (true_cop); pc (2,) <- com[:2] - (ext_force / mass + gravity)[:2] /
    omega^2 (realised_ccop's arithmetic), par = (mass, gravity x, gravity y, omega^2)."""
    for s in range(sole_geoms.shape[0]):
        sole_fn[s] = 0.0
        sole_fxy[s, 0], sole_fxy[s, 1] = 0.0, 0.0
    ext_force[:] = 0.0
    fz_sum, px, py = 0.0, 0.0, 0.0
    for i in range(n):
        a = efc_address[i]
        fn = efc_force[a]
        for s in range(sole_geoms.shape[0]):
            if geoms[i, 0] == sole_geoms[s] or geoms[i, 1] == sole_geoms[s]:
                sole_fn[s] += fn
        if geoms[i, 0] == floor:
            sign = 1.0  # the force of geom 1 on geom 2: the floor's on the robot
        elif geoms[i, 1] == floor:
            sign = -1.0
        else:
            continue
        other = geoms[i, 1] if sign > 0.0 else geoms[i, 0]
        hit = -1  # the sole this floor contact touches, if any
        for s in range(sole_geoms.shape[0]):
            if other == sole_geoms[s]:
                hit = s
        for k in range(3):
            f = (frames[i, k] * efc_force[a] + frames[i, 3 + k] * efc_force[a + 1]
                 + frames[i, 6 + k] * efc_force[a + 2])
            ext_force[k] += sign * f
            if k < 2 and hit >= 0:
                sole_fxy[hit, k] += sign * f
            if k == 2:
                fz_sum += sign * f
                px += pos[i, 0] * sign * f
                py += pos[i, 1] * sign * f
    for b in range(1, xfrc_applied.shape[0]):
        for k in range(3):
            ext_force[k] += xfrc_applied[b, k]
    if fz_sum > 0.0:
        cop[0], cop[1] = px / fz_sum, py / fz_sum
    else:
        cop[0], cop[1] = np.nan, np.nan
    for k in range(2):
        pc[k] = com[k] - (ext_force[k] / par[0] + par[1 + k]) / par[3]


# pinocchio.log3's threshold for theta / sin(theta) -> 1: TaylorSeriesExpansion precision<3>,
# eps^(1/4); its explicit formula near pi starts 1e-2 below it
_LOG3_SMALL = np.finfo(np.float64).eps ** 0.25
_LOG3_NEAR_PI = np.pi - 1e-2


@_jit
def log3(R, out) -> None:
    """out (3,) <- the rotation vector of R (3, 3), |out| = theta in [0, pi]: below pi - 1e-2
    pinocchio.log3's antisymmetric formula (theta / (2 sin theta) times the antisymmetric part,
    theta from the trace, 1 / 2 below eps^(1/4)); above, where sin theta vanishes, the axis from
    the symmetric part: its largest diagonal component first (sign of the antisymmetric part),
    the others from the off-diagonal sums, so that the signs stay consistent up to pi itself."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos_t = min(max((tr - 1.0) / 2.0, -1.0), 1.0)
    theta = np.arccos(cos_t)
    if theta < _LOG3_NEAR_PI:
        t = (theta / np.sin(theta) if theta > _LOG3_SMALL else 1.0) / 2.0
        out[0] = t * (R[2, 1] - R[1, 2])
        out[1] = t * (R[0, 2] - R[2, 0])
        out[2] = t * (R[1, 0] - R[0, 1])
        return
    omc = 1.0 - cos_t  # R = cos I + (1 - cos) a a^T + sin [a]x
    k = 0
    for i in range(1, 3):
        if R[i, i] > R[k, k]:
            k = i
    a_k = np.sqrt(max((R[k, k] - cos_t) / omc, 0.0))
    anti = (R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    if anti[k] < 0.0:
        a_k = -a_k
    for j in range(3):
        out[j] = theta * (a_k if j == k else (R[j, k] + R[k, j]) / (2.0 * omc * a_k))


# Indices into the gains vector `gains` of trunk_and_com_refs.
G_KP_BASE, G_KD_BASE, G_OMEGA, G_KP_COM_Z, G_KD_COM_Z = range(5)
N_GAINS = 5


@_jit
def trunk_and_com_refs(R_base, R_ref, v, com, vcom, p_c_cmd, z_ref, gains, scratch, a_base,
                       a_com) -> None:
    """a_base (3,) <- kp log3(R_base^T R_ref) - kd omega_base (wbc.tasks.base_acc_ref);
    a_com (3,) <- omega^2 (c_xy - p_c_cmd), kp_z (z_ref - c_z) - kd_z cdot_z
    (wbc.tasks.com_acc_ref, eq. 3.9). scratch (3, 3) holds R_base^T R_ref."""
    for i in range(3):
        for j in range(3):
            scratch[i, j] = (R_base[0, i] * R_ref[0, j] + R_base[1, i] * R_ref[1, j]
                             + R_base[2, i] * R_ref[2, j])
    log3(scratch, a_base)
    for i in range(3):
        a_base[i] = gains[G_KP_BASE] * a_base[i] - gains[G_KD_BASE] * v[3 + i]
    w2 = gains[G_OMEGA] ** 2
    a_com[0] = w2 * (com[0] - p_c_cmd[0])
    a_com[1] = w2 * (com[1] - p_c_cmd[1])
    a_com[2] = gains[G_KP_COM_Z] * (z_ref - com[2]) - gains[G_KD_COM_Z] * vcom[2]


@_jit
def swing_ref(pos, vel, rot, t_pos, t_vel, t_acc, t_rot, has_rot, kp, kd, k_xy, scratch,
              out) -> None:
    """out (6,) <- the swing sole's acceleration (wbc.tasks.swing_acc_ref): feed-forward + PD
    on the position (gain k_xy on x, y, kp on z) and the rotation error log3(R_t R^T)
    (R^T alone when not has_rot: a flat sole, yaw 0). scratch (3, 3)."""
    gain = (k_xy, k_xy, kp)
    for i in range(3):
        out[i] = t_acc[i] + gain[i] * (t_pos[i] - pos[i]) + kd * (t_vel[i] - vel[i])
    for i in range(3):
        for j in range(3):
            if has_rot:
                scratch[i, j] = t_rot[i, 0] * rot[j, 0] + t_rot[i, 1] * rot[j, 1] + \
                    t_rot[i, 2] * rot[j, 2]
            else:
                scratch[i, j] = rot[j, i]
    log3(scratch, out[3:])
    for i in range(3):
        out[3 + i] = kp * out[3 + i] - kd * vel[3 + i]


@_jit
def com_acceleration(x, nv, mass, gravity, out) -> None:
    """out (3,) <- sum of the corner forces x[nv:] / mass + gravity: the CoM acceleration of the
    QP solution (forces summed in order, as numpy's sum over the corners does)."""
    for i in range(3):
        out[i] = 0.0
    for k in range((x.shape[0] - nv) // 3):
        for i in range(3):
            out[i] += x[nv + 3 * k + i]
    for i in range(3):
        out[i] = out[i] / mass + gravity[i]
