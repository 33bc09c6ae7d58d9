"""Independent Pinocchio references for the tests (a helper module, not a test file).

* :func:`pinocchio_from_mujoco` (from :mod:`ftqp.integrations.pinocchio`, shared with ``ftqp bench measures``) rebuilds a compiled MuJoCo model of hinge and slide joints as a
  Pinocchio model, from MuJoCo's raw model arrays only (body_pos/body_quat, jnt_pos/jnt_axis,
  body_mass/body_ipos/body_iquat/body_inertia, opt.gravity). Nothing of ftqp is used.
* :func:`pinocchio_from_dh` builds a Pinocchio model straight from a DH dict (the schema of
  :class:`ftqp.model.dh.DHRobot`), without MuJoCo: an independent check of the DH → MuJoCo
  conversion in ``ftqp/model/dh.py`` as well.
* :func:`pinocchio_from_urdf` is Pinocchio's own URDF parser (``buildModelFromXML``): an
  independent check of ftqp's URDF loading (through MuJoCo's URDF importer).

All return a :class:`PinRef` whose methods take q in the robot's (MuJoCo's) joint order.

The MuJoCo body/joint semantics that the rebuild reproduces are described in :mod:`ftqp.integrations.pinocchio`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ftqp.integrations.pinocchio import PinRef, _se3, pinocchio_from_mujoco

__all__ = ["PinRef", "pinocchio_from_dh", "pinocchio_from_mujoco", "pinocchio_from_urdf"]


# ---------------------------------------------------------------------------------------------
# DH, without MuJoCo
# ---------------------------------------------------------------------------------------------


def _rotz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _inertia3(v) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = (float(x) for x in v)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _dh_const(j: dict) -> pin.SE3:
    """The constant part of DH transform i: Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha).
    The joint variable (Rot_z(q) or Trans_z(q)) commutes with Rot_z(theta) Trans_z(d), so frame
    i = (joint frame i) · motion(q_i) · this."""
    a, alpha, d, theta = (float(j.get(k, 0.0)) for k in ("a", "alpha", "d", "theta"))
    rot = _rotz(theta) @ _rotx(alpha)
    pos = _rotz(theta) @ np.array([a, 0.0, 0.0]) + np.array([0.0, 0.0, d])
    return _se3(rot, pos)


def pinocchio_from_dh(params: dict) -> PinRef:
    """A Pinocchio model of a DH robot dict (:class:`ftqp.model.dh.DHRobot` schema), in the paper's
    convention: joint i moves about z_{i-1} of frame i-1; link i (mass, com, inertia about the
    com) and the payload are given in frame i / frame n."""
    model = pin.Model()
    model.gravity.linear = np.array(params.get("gravity", [0.0, 0.0, -9.81]), dtype=float)
    placement = pin.SE3.Identity()  # joint frame i (= DH frame i-1) in the previous joint frame
    jid = 0
    joints = params["joints"]
    for j in joints:
        jm = pin.JointModelRZ() if j["type"] == "revolute" else pin.JointModelPZ()
        jid = model.addJoint(jid, jm, placement, j["name"])
        const = _dh_const(j)  # frame i in joint frame i
        link = j["link"]
        inertia = pin.Inertia(float(link["mass"]), np.zeros(3), _inertia3(link["inertia"]))
        model.appendBodyToJoint(jid, inertia, const * _se3(np.eye(3), link.get("com", [0.0, 0.0, 0.0])))
        placement = const
    payload = params.get("payload")
    if payload is not None:
        inertia = pin.Inertia(float(payload["mass"]), np.zeros(3), _inertia3(payload["inertia"]))
        model.appendBodyToJoint(jid, inertia, placement * _se3(np.eye(3), payload.get("com", [0.0, 0.0, 0.0])))
    model.armature = np.zeros(model.nv)
    return PinRef(model=model, names=[j["name"] for j in joints])


# ---------------------------------------------------------------------------------------------
# URDF, with Pinocchio's own parser
# ---------------------------------------------------------------------------------------------


def pinocchio_from_urdf(urdf: str, joint_names: list[str]) -> PinRef:
    """Pinocchio's own model of a URDF text (fixed base, gravity −9.81 z, armature 0);
    `joint_names` in the robot's order (robot.joint_names: MuJoCo keeps the URDF names)."""
    model = pin.buildModelFromXML(urdf)
    model.armature = np.zeros(model.nv)
    return PinRef(model=model, names=list(joint_names))
