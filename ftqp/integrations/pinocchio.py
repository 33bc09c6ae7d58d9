"""Pinocchio models rebuilt from MuJoCo models: the independent reference for tests and benchmarks.

Needs the ``pin`` package (``pip install ftqp[test]``).

* :func:`pinocchio_from_mujoco` rebuilds a compiled MuJoCo model of hinge and slide joints as a
  Pinocchio model, from MuJoCo's raw model arrays only (body_pos/body_quat, jnt_pos/jnt_axis,
  body_mass/body_ipos/body_iquat/body_inertia, opt.gravity). Nothing of ftqp is used.

It returns a :class:`PinRef` whose methods take q in the robot's (MuJoCo's) joint order. (The
tests also build Pinocchio models straight from DH files, without MuJoCo.)

MuJoCo's body/joint semantics, reproduced here: a body's frame B0 is its parent's frame times
(body_pos, body_quat); its joints act in the order listed, each expressed in the body frame as
moved by the joints before it: a hinge with axis a and anchor p maps B to B·T(p)·R(a, q)·T(−p),
a slide to B·T(a q) (qpos0 = ref = 0 for these models, so MuJoCo's qpos is Pinocchio's q).
Pinocchio joint k (one per MuJoCo joint) therefore sits at B·T(p_k) with the identity rotation
and its axis a_k expressed there; the body frame seen from it is T(−p_k). Several joints on
one body become a chain of Pinocchio joints with massless intermediate frames (only the last
carries the body's inertia). Bodies without joints are merged into the joint that moves them
(``appendBodyToJoint``); bodies welded to the world go to Pinocchio's universe joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


def _quat_mat(q: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=float) / np.linalg.norm(q))
    return mat.reshape(3, 3)


def _se3(rot: np.ndarray, pos: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(rot, dtype=float), np.asarray(pos, dtype=float).copy())


def _joint_model(jtype: int, axis: np.ndarray):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    if jtype == _HINGE:
        return pin.JointModelRevoluteUnaligned(axis)
    if jtype == _SLIDE:
        return pin.JointModelPrismaticUnaligned(axis)
    raise ValueError(f"only hinge and slide joints are supported, got MuJoCo joint type {jtype}")


@dataclass
class PinRef:
    """A Pinocchio model and the map from its joint order to the robot's.

    ``perm[k]`` is the robot (MuJoCo) joint index of Pinocchio's k-th velocity coordinate; give
    it directly, or give ``names`` (the robot's joint names in its order) to match Pinocchio's
    joint names. All methods take and return quantities in the robot's joint order.
    """

    model: pin.Model
    perm: np.ndarray | None = None
    names: list[str] | None = None

    def __post_init__(self) -> None:
        if self.perm is None:
            if self.names is None:
                raise ValueError("PinRef needs perm or names")
            perm = np.empty(self.model.nv, dtype=int)
            for jid in range(1, self.model.njoints):
                perm[self.model.joints[jid].idx_v] = self.names.index(self.model.names[jid])
            self.perm = perm
        self.data = self.model.createData()
        self.inv = np.argsort(self.perm)

    def _q(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration vector: velocity order, and (cos, sin) for joints that
        Pinocchio keeps on the unit circle (URDF `continuous` joints: nq = 2, nv = 1)."""
        v = np.asarray(q, dtype=float)[self.perm]
        if self.model.nq == self.model.nv:
            return v.copy()
        out = np.zeros(self.model.nq)
        for jid in range(1, self.model.njoints):
            j = self.model.joints[jid]
            x = v[j.idx_v]
            if j.nq == 2:
                out[j.idx_q], out[j.idx_q + 1] = np.cos(x), np.sin(x)
            else:
                out[j.idx_q] = x
        return out

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity torque g(q) (the torque holding the arm still)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._q(q))[self.inv]

    def gravity_derivatives(self, q: np.ndarray) -> np.ndarray:
        """∂g_i/∂q_j."""
        d = pin.computeGeneralizedGravityDerivatives(self.model, self.data, self._q(q))
        return np.asarray(d)[np.ix_(self.inv, self.inv)]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The joint-space mass matrix (CRBA; Pinocchio fills the upper triangle)."""
        m = np.array(pin.crba(self.model, self.data, self._q(q)))
        m = np.triu(m) + np.triu(m, 1).T
        return m[np.ix_(self.inv, self.inv)]


def pinocchio_from_mujoco(m: mujoco.MjModel) -> PinRef:
    """A Pinocchio model of MuJoCo model `m` (hinge and slide joints, ref = 0) with gravity
    ``m.opt.gravity`` and zero armature (Pinocchio's CRBA adds ``model.armature``)."""
    if np.any(m.qpos0 != 0):
        raise ValueError("pinocchio_from_mujoco assumes qpos0 = 0 (joint ref = 0)")
    model = pin.Model()
    model.gravity.linear = np.array(m.opt.gravity, dtype=float)
    # For each MuJoCo body: the Pinocchio joint that moves it and the body frame in that joint frame.
    body_joint = np.zeros(m.nbody, dtype=int)
    body_in_joint: list[pin.SE3] = [pin.SE3.Identity()] * m.nbody
    perm: list[int] = []
    for b in range(1, m.nbody):  # MuJoCo body ids: parents before children
        p = int(m.body_parentid[b])
        jid = int(body_joint[p])
        frame = body_in_joint[p] * _se3(_quat_mat(m.body_quat[b]), m.body_pos[b])
        start, count = int(m.body_jntadr[b]), int(m.body_jntnum[b])
        for k in range(start, start + count):
            anchor = np.array(m.jnt_pos[k], dtype=float)
            placement = frame * _se3(np.eye(3), anchor)
            jid = model.addJoint(jid, _joint_model(int(m.jnt_type[k]), m.jnt_axis[k]), placement, f"jnt{k}")
            frame = _se3(np.eye(3), -anchor)
            perm.append(k)
        body_joint[b] = jid
        body_in_joint[b] = frame
        if m.body_mass[b] > 0 or np.any(m.body_inertia[b] > 0):  # a massless body can still have inertia
            inertia = pin.Inertia(float(m.body_mass[b]), np.zeros(3), np.diag(np.array(m.body_inertia[b], dtype=float)))
            com_frame = frame * _se3(_quat_mat(m.body_iquat[b]), m.body_ipos[b])
            model.appendBodyToJoint(jid, inertia, com_frame)
    model.armature = np.zeros(model.nv)
    return PinRef(model=model, perm=np.array(perm, dtype=int))
