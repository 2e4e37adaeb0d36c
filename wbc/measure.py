"""What the robot actually did, measured on MuJoCo's side (the truth of the testbed).

The realised compensated CoP is p_c = c_xy - c''_xy / omega^2 (thesis eqs. 2.15, 3.9: the
horizontal CoM dynamics c'' = omega^2 (c - p_c) hold exactly with p_c = p - n), with c'' the true
CoM acceleration: total external force on the robot / m + gravity.

Timing: `mujoco.mj_step` runs the forward pass at state k (positions, contacts, constraint forces
from ctrl_k) and then integrates to state k+1 without recomputing positions. So right after
`mj_step`, `d.subtree_com` and the contact forces are still those of state k: `realised_ccop`
called then measures the cCoP that the torques of step k produced. `true_com` (recompute=True)
recomputes the kinematics at the current qpos/qvel and overwrites `d.subtree_com`; call it after
`realised_ccop` (or pass `c` explicitly).
"""

from __future__ import annotations

import mujoco
import numpy as np

from wbc.types import SIDES


def root_body(robot) -> int:
    """MuJoCo id of the body carrying the free joint (its subtree is the whole robot).

    Cached on the robot: this is called several times per 1 ms step.
    """
    cached = robot.__dict__.get("_root_body")
    if cached is None:
        m = robot.mj_model
        free = np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
        cached = robot.__dict__["_root_body"] = int(m.jnt_bodyid[free[0]])
    return cached


def robot_mass(robot) -> float:
    """MuJoCo mass of the robot, kg (the subtree mass of the root body)."""
    return float(robot.mj_model.body_subtreemass[root_body(robot)])


def true_com(robot, recompute: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """True CoM position c (3,) m and velocity cdot (3,) m/s, world frame, from MuJoCo.

    recompute: run mj_kinematics, mj_comPos, mj_comVel, mj_subtreeVel at the current
    qpos/qvel first (they only write position/velocity-stage fields, never contacts or forces);
    False reads what the last forward pass left (inside mj_step: the state before the step).
    """
    m, d = robot.mj_model, robot.mj_data
    if recompute:
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
    mujoco.mj_subtreeVel(m, d)
    b = root_body(robot)
    return d.subtree_com[b].copy(), d.subtree_linvel[b].copy()


def contact_forces(robot) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Floor contacts of the last forward pass: [(robot geom id, point (3,) m, force (3,) N)].

    force: the force the floor exerts on the robot, world frame.
    """
    m, d = robot.mj_model, robot.mj_data
    f6 = np.zeros(6)
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        mujoco.mj_contactForce(m, d, i, f6)
        f_world = c.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        if g1 == robot.mj_floor_geom:
            out.append((g2, c.pos.copy(), f_world))
        elif g2 == robot.mj_floor_geom:
            out.append((g1, c.pos.copy(), -f_world))
    return out


def total_contact_force(robot) -> np.ndarray:
    """Sum (3,) N of the floor's contact forces on the robot, world, last forward pass.

    With elliptic cones (robots/ sets them) a contact's force in its frame is efc_force at the
    contact's first rows (normal, tangent 1, tangent 2), so the sum is one vectorised product;
    other cone types go through mj_contactForce contact by contact.
    """
    m, d = robot.mj_model, robot.mj_data
    n = d.ncon
    if n == 0:
        return np.zeros(3)
    if m.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
        return sum((f for _, _, f in contact_forces(robot)), np.zeros(3))
    con = d.contact
    rows = con.efc_address[:n, None] + np.arange(3)
    f_local = d.efc_force[rows]
    sign = np.where(con.geom[:n, 0] == robot.mj_floor_geom, 1.0, -1.0)  # geom1 acts on geom2
    return np.einsum("n,nji,nj->i", sign, con.frame[:n].reshape(n, 3, 3), f_local)


def true_cop(robot) -> np.ndarray:
    """True centre of pressure (2,) m of the floor's contact forces, last forward pass: the
    normal-force-weighted mean of the contact points (the floor is the plane z = 0); NaN when
    nothing touches. It differs from the realised cCoP by the height and angular-momentum
    terms of eq. 3.9 (part of n), which is why both are logged.

    Vectorised over the contacts as :func:`total_contact_force` (elliptic cones; others go
    through mj_contactForce).
    """
    m, d = robot.mj_model, robot.mj_data
    n = d.ncon
    if m.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
        found = contact_forces(robot)
        fz = np.array([f[2] for _, _, f in found])
        pts = np.array([p[:2] for _, p, _ in found]).reshape(-1, 2)
    else:
        con = d.contact
        floor = (con.geom[:n, 0] == robot.mj_floor_geom) | (con.geom[:n, 1] == robot.mj_floor_geom)
        rows = con.efc_address[:n, None] + np.arange(3)
        sign = np.where(con.geom[:n, 0] == robot.mj_floor_geom, 1.0, -1.0)
        f_world = np.einsum("n,nji,nj->ni", sign, con.frame[:n].reshape(n, 3, 3),
                            d.efc_force[rows])
        fz, pts = f_world[floor, 2], con.pos[:n][floor, :2]
    total = fz.sum()
    return pts.T @ fz / total if total > 0 else np.full(2, np.nan)


def external_force(robot) -> np.ndarray:
    """Total external force (3,) N on the robot but gravity: contacts + xfrc_applied, world.

    The force rows of MuJoCo's cfrc_ext (mj_rnePostConstraint, from the last forward pass's
    constraint forces) summed over the bodies: one C call, 4x cheaper than summing contacts in
    Python (tests/test_measure.py checks both against mj_contactForce).
    """
    m, d = robot.mj_model, robot.mj_data
    mujoco.mj_rnePostConstraint(m, d)
    return d.cfrc_ext[1:, 3:].sum(axis=0)


def com_acceleration(robot) -> np.ndarray:
    """True CoM acceleration c'' (3,) m/s^2 of the last forward pass: F_ext / m + gravity."""
    return external_force(robot) / robot_mass(robot) + robot.mj_model.opt.gravity


def com_acceleration_rne(robot) -> np.ndarray:
    """Same c'' (3,) m/s^2 from mj_rnePostConstraint body accelerations (needs d.qacc current).

    sum_b m_b a_b / m with a_b the classical acceleration of body b's CoM (mj_objectAcceleration,
    which includes MuJoCo's -gravity offset of the world acceleration, hence + gravity).
    """
    m, d = robot.mj_model, robot.mj_data
    mujoco.mj_rnePostConstraint(m, d)
    acc, res = np.zeros(3), np.zeros(6)
    for b in range(1, m.nbody):
        mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_BODY, b, res, 0)
        acc += m.body_mass[b] * res[3:]
    return acc / robot_mass(robot) + m.opt.gravity


def realised_ccop(robot, c: np.ndarray | None = None) -> np.ndarray:
    """Realised cCoP p_c = c_xy - c''_xy / omega^2 (2,) m (eqs. 2.15, 3.9), last forward pass.

    c: CoM (3,) at which the forces were computed; default d.subtree_com of the root body as the
    last forward pass left it (right after mj_step: the state before the step).
    omega: robot.omega (constant, sqrt(g / com_height)).
    """
    if c is None:
        c = robot.mj_data.subtree_com[root_body(robot)]
    return c[:2] - com_acceleration(robot)[:2] / robot.omega**2


def soles_only(robot) -> bool:
    """True if every floor contact of the last forward pass is a sole box (read from the
    contacts' geom pairs: no force is needed for it; a dozen pairs, plain Python is fastest)."""
    d, floor = robot.mj_data, robot.mj_floor_geom
    soles = set(robot.mj_sole_geoms.values())
    for g1, g2 in d.contact.geom[:d.ncon].tolist():
        if (g1 == floor and g2 not in soles) or (g2 == floor and g1 not in soles):
            return False
    return True


def sole_normal_forces(robot) -> dict[str, float]:
    """Normal force N the floor exerts on each sole box in the last forward pass, by side.

    With elliptic cones (robots/ sets them) a contact's normal force is its first efc_force row;
    other cone types go through mj_contactForce.
    """
    m, d = robot.mj_model, robot.mj_data
    sides = robot.mj_sole_geoms
    n = d.ncon
    if n == 0:
        return dict.fromkeys(sides, 0.0)
    con = d.contact
    if m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC:
        from wbc import kernels  # numba: loaded with the first contact, not with wbc.measure

        cache = robot.__dict__.get("_sole_fn")  # (sole geom ids, output), per robot
        if cache is None:
            cache = robot.__dict__["_sole_fn"] = (
                np.array(list(sides.values()), dtype=con.geom.dtype), np.zeros(len(sides)))
        ids, fn = cache
        # one compiled pass instead of a dozen small numpy calls (~15 us, every 1 ms step)
        kernels.sole_normal_forces(con.geom, con.efc_address, d.efc_force, n, ids, fn)
        return dict(zip(sides, fn.tolist(), strict=True))
    geoms = con.geom[:n]
    f6 = np.zeros(6)
    fn = np.empty(n)
    for i in range(n):
        mujoco.mj_contactForce(m, d, i, f6)
        fn[i] = f6[0]
    out = dict.fromkeys(sides, 0.0)
    for side, g in sides.items():
        hit = (geoms[:, 0] == g) | (geoms[:, 1] == g)
        out[side] = float(fn[hit].sum())
    return out


# N: a sole carrying more than this is part of the support polygon. 0: any load, since the true
# CoP carries every sole's force (with 1 N, a sole at 0.5 N pulled the CoP 0.35 mm outside)
CONTACT_N = 0.0


def sole_corners(robot) -> tuple[np.ndarray, np.ndarray]:
    """The sole sites (2,) in SIDES order and each sole's rectangle corners in its site frame
    (8, 3) m, the support polygon's inputs (``kernels.support_margin``)."""
    local = []
    for side in SIDES:
        rect = robot.sole_rectangles[side]
        (hx, hy), (cx, cy) = rect.half_size, rect.centre
        local += [(cx + sx * hx, cy + sy * hy, 0.0) for sx, sy in
                  ((1, 1), (1, -1), (-1, -1), (-1, 1))]
    return np.array([robot.mj_sole_sites[s] for s in SIDES]), np.array(local)


def sole_normal_force_array(robot) -> np.ndarray:
    """:func:`sole_normal_forces` as an array (2,) N in SIDES order (a new array each call)."""
    f = sole_normal_forces(robot)
    return np.array([f[s] for s in SIDES])


class FloorForces:
    """The floor's forces of the last forward pass, measured once per 1 ms step (one compiled
    pass over the contacts instead of sole_normal_forces, true_cop and external_force each
    reading them: ~40 us -> ~3 us a step in the walk loop). Call :meth:`update` right after
    ``mj_step``; then, of the step's forward pass:

    sole_fn (2,) N: the soles' normal forces in SIDES order (the bits of sole_normal_forces);
    sole_fxy (2, 2) N: the floor's horizontal force on each sole, world, in SIDES order;
    cop (2,) m: the true CoP (true_cop, NaN with no contact); pc (2,) m: the realised cCoP
    (realised_ccop, from the contacts plus xfrc_applied: cfrc_ext's sum without
    mj_rnePostConstraint); margin m: the true CoP's distance inside the support polygon, the
    convex hull of the sole rectangles carrying any load (CONTACT_N; > 0 inside, < 0 outside,
    -inf when no sole carries load; a sole that tips onto an edge still counts its whole
    rectangle, so a CoP pressed to that edge shows as a margin near 0; about 2 us).
    The arrays are reused: copy what must outlive the next update.
    Elliptic cones only (robots/ sets them); other models raise.
    """

    def __init__(self, robot):
        m = robot.mj_model
        if m.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            raise ValueError("FloorForces: elliptic cones only (robots/ sets them)")
        self.robot = robot
        self.sole_fn, self.cop, self.pc = np.zeros(len(SIDES)), np.zeros(2), np.zeros(2)
        self.sole_fxy = np.zeros((len(SIDES), 2))
        self.ext_force = np.zeros(3)
        self._soles = np.array([robot.mj_sole_geoms[s] for s in SIDES],
                               dtype=robot.mj_data.contact.geom.dtype)
        self._root = root_body(robot)
        self._par = np.array([robot_mass(robot), *m.opt.gravity[:2], robot.omega**2])
        self._sites, self._corners = sole_corners(robot)
        self.margin = -np.inf

    def update(self) -> None:
        from wbc import kernels  # numba: loaded with the first contact, not with wbc.measure

        d, robot = self.robot.mj_data, self.robot
        con = d.contact
        kernels.floor_contacts(con.geom, con.efc_address, d.efc_force, con.frame, con.pos,
                               d.ncon, robot.mj_floor_geom, self._soles, d.xfrc_applied,
                               d.subtree_com[self._root], self._par, self.sole_fn,
                               self.sole_fxy, self.ext_force, self.cop, self.pc)
        self.margin = kernels.support_margin(d.site_xpos, d.site_xmat, self._sites,
                                             self._corners, self.sole_fn, CONTACT_N, self.cop)

    def sole_forces(self) -> dict[str, float]:
        """sole_fn as sole_normal_forces' dict, by side."""
        return dict(zip(SIDES, self.sole_fn.tolist(), strict=True))
