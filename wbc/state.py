"""Pinocchio quantities the QP needs at one state, computed once per tick into fixed buffers."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc import kernels
from wbc.types import SIDES

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def corners_local(rect) -> np.ndarray:
    """Corners (4, 3) m of a SoleRectangle in its sole frame (z = 0), counter-clockwise."""
    return np.hstack([rect.vertices(), np.zeros((4, 1))])


class WholeBodyState:
    """Dynamics and sole kinematics at (q, v), Pinocchio conventions (v: base in the local frame).

    After `update(q, v)`: M (nv, nv) joint-space inertia (with armature), nle (nv,) = C v + g,
    com (3,) m, vcom (3,) m/s, L (3,) centroidal angular momentum kg m^2/s (world axes, at the
    CoM), R_base (3, 3); per side: J (6, nv) sole Jacobian in LOCAL_WORLD_ALIGNED, drift (6,) =
    Jdot v (classical linear acceleration of the sole origin and angular acceleration at
    vdot = 0), vel (6,) = J v, pos (3,), rot (3, 3), corners (4, 3) world positions.
    """

    def __init__(self, robot):
        self.model, self.data = robot.pin_model, robot.pin_model.createData()
        nv = self.model.nv
        self.mass = float(pin.computeTotalMass(self.model))
        self.fids = {s: robot.sole_frame_ids[s] for s in SIDES}
        self.corners_local = {s: corners_local(robot.sole_rectangles[s]) for s in SIDES}
        # M, nle: views of Pinocchio's buffers (refreshed in place by computeAllTerms)
        self.M, self.nle = self.data.M, self.data.nle
        self.q, self.v = np.zeros(self.model.nq), np.zeros(nv)
        self.com, self.vcom, self.L = np.zeros(3), np.zeros(3), np.zeros(3)
        self.R_base = np.eye(3)
        # per-side quantities are views of stacked buffers (SIDES order), so that the
        # controller fills the rows of both soles with one operation
        self.J_all, self.drift_all = np.zeros((12, nv)), np.zeros(12)
        self.vel_all, self.pos_all = np.zeros(12), np.zeros((2, 3))
        self.corners_all = np.zeros((8, 3))
        self.J = {s: self.J_all[6 * i:6 * i + 6] for i, s in enumerate(SIDES)}
        self.drift = {s: self.drift_all[6 * i:6 * i + 6] for i, s in enumerate(SIDES)}
        self.vel = {s: self.vel_all[6 * i:6 * i + 6] for i, s in enumerate(SIDES)}
        self.pos = {s: self.pos_all[i] for i, s in enumerate(SIDES)}
        self.rot_all = np.tile(np.eye(3), (len(SIDES), 1, 1))
        self.rot = {s: self.rot_all[i] for i, s in enumerate(SIDES)}
        self._corners_local_all = np.vstack([self.corners_local[s] for s in SIDES])
        self.corners = {s: self.corners_all[4 * i:4 * i + 4] for i, s in enumerate(SIDES)}
        self._maps(robot)

    def _maps(self, robot) -> None:
        """Permutations MuJoCo qpos/qvel -> Pinocchio q/v (base quaternion w,x,y,z -> x,y,z,w)."""
        jm = robot.joints
        self.perm_q = np.zeros(self.model.nq, dtype=np.int64)
        self.perm_q[:7] = [0, 1, 2, 4, 5, 6, 3]
        self.perm_q[jm.pin_q] = jm.mj_q
        self.perm_v = np.arange(self.model.nv, dtype=np.int64)
        self.perm_v[jm.pin_v] = jm.mj_v

    def update_from_mujoco(self, d) -> None:
        """update() at MuJoCo data d's qpos/qvel (world linear base velocity -> local)."""
        kernels.map_state(d.qpos, d.qvel, self.perm_q, self.perm_v, self.q, self.v)
        self._compute()

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute everything at Pinocchio (q (nq,), v (nv,))."""
        self.q[:], self.v[:] = q, v
        self._compute()

    def _compute(self) -> None:
        m, d = self.model, self.data
        pin.computeAllTerms(m, d, self.q, self.v)  # M, nle, J, com, Ag, hg, kinematics at vdot = 0
        self.com[:] = d.com[0]
        hg = d.hg
        np.multiply(hg.linear, 1.0 / self.mass, out=self.vcom)
        self.L[:] = hg.angular
        self.R_base[:] = d.oMi[1].rotation
        for s in SIDES:
            fid = self.fids[s]
            # only the soles' frames are read (of 121 on TALOS: updateFramePlacements was 2.7 us)
            placement = pin.updateFramePlacement(m, d, fid)
            self.J[s][:] = pin.getFrameJacobian(m, d, fid, LWA)
            self.drift[s][:] = pin.getFrameClassicalAcceleration(m, d, fid, LWA).vector
            self.pos[s][:] = placement.translation
            self.rot[s][:] = placement.rotation
        # vel = J v (= getFrameVelocity(LWA)) and the world corners, both soles in one call
        kernels.soles(self.J_all, self.v, self.rot_all, self.pos_all, self._corners_local_all,
                      self.vel_all, self.corners_all)
