"""Pinocchio side: model from the URDF text, and the standing posture."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robots.config import RobotConfig
from robots.errors import RobotError


def build_pin_model(text: str) -> pin.Model:
    """Free-flyer Pinocchio model from URDF text."""
    return pin.buildModelFromXML(text, pin.JointModelFreeFlyer())


def set_armature(model: pin.Model, armature: dict[str, float]) -> None:
    """model.armature (nv,) from {joint: kg m^2} (joints not given and the base: 0)."""
    arm = np.zeros(model.nv)
    for j in range(2, model.njoints):
        arm[model.idx_vs[j]] = armature.get(model.names[j], 0.0)
    model.armature = arm


def nominal_q(model: pin.Model, posture: dict[str, float]) -> np.ndarray:
    """Configuration (nq,) with the named joint angles (rad), other joints 0, base at identity."""
    q = pin.neutral(model)
    for name, val in posture.items():
        if not model.existJointName(name):
            continue  # e.g. locked joints listed by the SRDF
        jid = model.getJointId(name)
        q[model.joints[jid].idx_q] = val
    return q


def sole_centre(model, data, fid: int, centre) -> np.ndarray:
    """World position (3,) of the sole rectangle centre of frame `fid` (after frame update)."""
    return data.oMf[fid].act(np.array([centre[0], centre[1], 0.0]))


def _support_dofs(model: pin.Model, fids: list[int]) -> np.ndarray:
    """v indices of the base and of the joints supporting the given frames."""
    idx = set(range(6))
    for fid in fids:
        for jid in model.supports[model.frames[fid].parentJoint]:
            j = model.joints[jid]
            if jid > 1:
                idx.update(range(j.idx_v, j.idx_v + j.nv))
    return np.array(sorted(idx))


def _stand_residual(model, data, q, fids, centres):
    """Residual (6+6+2,) and Jacobian of: soles flat at z=0 with yaw 0, CoM xy over feet middle."""
    pin.framesForwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    errs, jacs, mids = [], [], []
    for fid, c in zip(fids, centres, strict=True):
        M = data.oMf[fid]
        target = pin.SE3(np.eye(3), np.array([M.translation[0], M.translation[1], 0.0]))
        iMd = M.actInv(target)
        errs.append(pin.log6(iMd).vector)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        jacs.append(-pin.Jlog6(iMd.inverse()) @ J)
        mids.append(sole_centre(model, data, fid, c))
    com = pin.centerOfMass(model, data, q)
    Jc = pin.jacobianCenterOfMass(model, data, q)
    errs.append(com[:2] - np.mean(mids, axis=0)[:2])
    jacs.append(Jc[:2])
    return np.concatenate(errs), np.vstack(jacs)


def standing_q(model: pin.Model, cfg: RobotConfig, posture: dict[str, float]) -> np.ndarray:
    """Standing configuration (nq,): posture joints, both soles flat on z=0, CoM over the feet.

    The base pose and the leg joints are adjusted by Gauss-Newton (minimum-norm steps from the
    nominal posture) until the residual is below 1e-12; the feet middle is then put at x=y=0.
    """
    data = model.createData()
    fids = [model.getFrameId(s.frame) for s in cfg.soles.values()]
    centres = [s.centre for s in cfg.soles.values()]
    q = nominal_q(model, posture)
    pin.framesForwardKinematics(model, data, q)
    Rs = data.oMf[fids[0]].rotation
    q[3:7] = pin.Quaternion(Rs.T).coeffs()  # left sole flat: base orientation = R_sole^T
    pin.framesForwardKinematics(model, data, q)
    q[2] -= np.mean([data.oMf[f].translation[2] for f in fids])
    dofs = _support_dofs(model, fids)
    for _ in range(50):
        e, J = _stand_residual(model, data, q, fids, centres)
        if np.linalg.norm(e) < 1e-12:
            break
        v = np.zeros(model.nv)
        v[dofs] = -np.linalg.lstsq(J[:, dofs], e, rcond=None)[0]
        q = pin.integrate(model, q, v)
    else:
        raise RuntimeError(f"standing posture IK did not converge (|e|={np.linalg.norm(e):.2e})")
    pin.framesForwardKinematics(model, data, q)
    mid = np.mean([sole_centre(model, data, f, c) for f, c in zip(fids, centres, strict=True)], 0)
    q[:2] -= mid[:2]
    _check_limits(model, q)
    return q


def _check_limits(model: pin.Model, q: np.ndarray) -> None:
    """Raise if a revolute joint of q (nq,) is outside the model's position limits."""
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    bad = [model.names[j] for j in range(2, model.njoints)
           if not lo[model.idx_qs[j]] - 1e-9 <= q[model.idx_qs[j]] <= hi[model.idx_qs[j]] + 1e-9]
    if bad:
        raise RobotError(f"posture: the standing posture is outside the joint limits of "
                         f"{', '.join(bad)}")
