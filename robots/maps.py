"""Maps between MuJoCo and Pinocchio coordinates of the same free-floating robot.

Conventions (nj = number of revolute joints, the same joints in both models, matched by name):
- Pinocchio q (nj+7,): base position (world), quaternion x,y,z,w, joints in Pinocchio order.
  v (nj+6,): base linear AND angular velocity in the LOCAL base frame, joints.
- MuJoCo qpos (nj+7,): base position (world), quaternion w,x,y,z, joints in MuJoCo order.
  qvel (nj+6,): base linear velocity in the WORLD frame, angular velocity in the LOCAL frame.
So with R the base rotation: v_mj = S v_pin, S = blockdiag(R, I3, P) (P a permutation), and
generalized forces map by the transpose: f_pin = S^T f_mj.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from robots.errors import RobotError
from robots.mjmodel import PAD_PREFIX


@dataclass(frozen=True)
class JointMap:
    """Index arrays pairing the revolute joints of the two models (all shapes (nj,)).

    names: joint names in MuJoCo joint order; pin_q/pin_v, mj_q/mj_v: their q and v indices.
    act_pin_v, act_mj_v: for MuJoCo actuator i, the v index of its joint in each model.
    mj_nq, mj_nv, pin_nq, pin_nv: sizes of each model (MuJoCo has more with MuJoCo-only joints,
    e.g. the compliant ground's pads).
    """

    names: tuple[str, ...]
    pin_q: np.ndarray
    pin_v: np.ndarray
    mj_q: np.ndarray
    mj_v: np.ndarray
    act_pin_v: np.ndarray
    act_mj_v: np.ndarray
    mj_nq: int
    mj_nv: int
    pin_nq: int
    pin_nv: int

    @classmethod
    def build(cls, pm: pin.Model, mm: mujoco.MjModel) -> JointMap:
        """Match hinge joints of `mm` to Pinocchio joints of the same name."""
        hinges = [j for j in range(mm.njnt) if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
                  and not mm.joint(j).name.startswith(PAD_PREFIX)]
        names = tuple(mm.joint(j).name for j in hinges)
        if sorted(names) != sorted(pm.names[2:]):
            diff = sorted(set(names) ^ set(pm.names[2:]))
            raise RobotError(f"MuJoCo and Pinocchio joint sets differ: {', '.join(diff)}")
        pid = [pm.getJointId(n) for n in names]
        act_j = [int(mm.actuator_trnid[i, 0]) for i in range(mm.nu)]
        act_pid = [pm.getJointId(mm.joint(j).name) for j in act_j]
        return cls(
            names=names,
            pin_q=np.array([pm.idx_qs[i] for i in pid]),
            pin_v=np.array([pm.idx_vs[i] for i in pid]),
            mj_q=np.array([mm.jnt_qposadr[j] for j in hinges]),
            mj_v=np.array([mm.jnt_dofadr[j] for j in hinges]),
            act_pin_v=np.array([pm.idx_vs[i] for i in act_pid]),
            act_mj_v=np.array([mm.jnt_dofadr[j] for j in act_j]),
            mj_nq=mm.nq, mj_nv=mm.nv, pin_nq=pm.nq, pin_nv=pm.nv,
        )

    def q_pin_to_mj(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) -> MuJoCo qpos (mj nq,); MuJoCo-only joints at 0."""
        out = np.zeros(self.mj_nq)
        out[:3] = q[:3]
        out[3] = q[6]
        out[4:7] = q[3:6]
        out[self.mj_q] = q[self.pin_q]
        return out

    def q_mj_to_pin(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo qpos (mj nq,) -> Pinocchio configuration (nq,)."""
        out = np.empty(self.pin_nq)
        out[:3] = q[:3]
        out[3:6] = q[4:7]
        out[6] = q[3]
        out[self.pin_q] = q[self.mj_q]
        return out

    def v_pin_to_mj(self, v: np.ndarray, q_pin: np.ndarray) -> np.ndarray:
        """Pinocchio velocity (nv,) at Pinocchio configuration q_pin -> MuJoCo qvel (mj nv,)."""
        out = np.zeros(self.mj_nv)
        out[:3] = _rot_pin(q_pin) @ v[:3]
        out[3:6] = v[3:6]
        out[self.mj_v] = v[self.pin_v]
        return out

    def v_mj_to_pin(self, v: np.ndarray, q_mj: np.ndarray) -> np.ndarray:
        """MuJoCo qvel (mj nv,) at MuJoCo qpos q_mj -> Pinocchio velocity (nv,)."""
        out = np.empty(self.pin_nv)
        out[:3] = _rot_mj(q_mj).T @ v[:3]
        out[3:6] = v[3:6]
        out[self.pin_v] = v[self.mj_v]
        return out

    def tau_pin_to_ctrl(self, tau: np.ndarray) -> np.ndarray:
        """Pinocchio joint torques (nv,) or (nv-6,) -> MuJoCo ctrl (nu,), N m."""
        full = tau.shape[0] == len(self.names) + 6
        return tau[self.act_pin_v] if full else tau[self.act_pin_v - 6]


def _rot_pin(q: np.ndarray) -> np.ndarray:
    """Base rotation (3, 3) of a Pinocchio configuration (quaternion x,y,z,w, normalised here)."""
    x, y, z, w = q[3:7] / np.linalg.norm(q[3:7])
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def _rot_mj(q: np.ndarray) -> np.ndarray:
    """Base rotation (3, 3) of a MuJoCo qpos (quaternion w,x,y,z)."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q[3:7] / np.linalg.norm(q[3:7]))
    return R.reshape(3, 3)
