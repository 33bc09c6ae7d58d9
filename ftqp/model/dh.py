"""Standard Denavit–Hartenberg robot files (YAML), validated and built into a MuJoCo model.

Convention (the paper's): frame i sits at joint i+1, so joint i moves about z_{i-1};
frame i is reached from frame i-1 by Rot_z(θ_i) Trans_z(d_i) Trans_x(a_i) Rot_x(α_i). Link i is
rigid with frame i and its centre of mass and inertia (about the centre of mass) are given in
frame i. For a revolute joint θ_i = theta + q_i; for a prismatic joint d_i = d + q_i.

The MuJoCo model has one body per link. Body i's frame is frame i-1 rotated by the fixed part of
the joint transform (Rot_z(θ) for revolute, Rot_z(θ) Trans_z(d) for prismatic), so that joint i
is a hinge/slide about the body's z axis through its origin; the remaining fixed transform
F_i (frame i in body i) places the link inertial, the next body, the payload and the end
effector site ``ee``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np
from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from ftqp.schema import Strict, config_error, finite, finite_validator, read_yaml


class _Strict(Strict):
    model_config = ConfigDict(frozen=True)


def check_inertia(inertia: np.ndarray) -> None:
    """Raise ``ValueError`` unless the 3x3 inertia is symmetric PSD and obeys the triangle
    inequality of its principal moments (a physical rigid body)."""
    eig = np.linalg.eigvalsh(inertia)
    scale = max(float(np.max(np.abs(eig))), 1e-300)
    if eig[0] < -1e-12 * scale:
        raise ValueError(f"inertia is not positive semidefinite (principal moments {eig.tolist()})")
    a, b, c = eig
    if a + b < c - 1e-9 * scale:
        raise ValueError(
            "inertia violates the triangle inequality of principal moments "
            f"({a:.6g} + {b:.6g} < {c:.6g}): no rigid body has it"
        )


class Inertial(_Strict):
    """Mass properties of a rigid body: mass (kg), centre of mass (m) and inertia about the centre of
    mass (kg m^2, ``[ixx, iyy, izz, ixy, ixz, iyz]``), both in the body's DH frame."""

    mass: float = Field(gt=0.0, description="kg, > 0")
    #: m, centre of mass in the body's DH frame
    com: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3)
    #: kg m², about the centre of mass: [ixx, iyy, izz, ixy, ixz, iyz] (a physical rigid body)
    inertia: list[float] = Field(min_length=6, max_length=6)

    _mass_finite = finite_validator("mass", message="mass must be finite")
    _com = finite_validator("com")

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, v: list[float]) -> list[float]:
        finite(v, "inertia")
        check_inertia(inertia_matrix(v))
        return v


def inertia_matrix(v: list[float] | np.ndarray) -> np.ndarray:
    """3x3 matrix from ``[ixx, iyy, izz, ixy, ixz, iyz]``."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(x) for x in v)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


class DHJoint(_Strict):
    """One joint of a DH file and the link it moves (standard DH: frame i at joint i+1)."""

    #: the joint's name (unique)
    name: str = Field(min_length=1)
    #: ``revolute`` (θ is the variable) or ``prismatic`` (d is the variable)
    type: Literal["revolute", "prismatic"]
    #: m, link length
    a: float = 0.0
    #: rad, link twist
    alpha: float = 0.0
    #: m, link offset (the variable's offset for a prismatic joint)
    d: float = 0.0
    #: rad, joint angle offset (the variable's offset for a revolute joint)
    theta: float = 0.0
    #: [lower, upper] in rad (m), lower < upper; None: unlimited
    limits: tuple[float, float] | None = None
    #: link i's mass properties, in frame i
    link: Inertial
    armature: float = Field(default=0.0, ge=0.0, description="rotor inertia, kg m^2 (off by default)")
    #: N m s/rad (N s/m), viscous joint damping in the MuJoCo model
    damping: float = Field(default=0.0, ge=0.0)
    #: rad/s (m/s for prismatic): the joint's velocity limit, a run's default rate cap
    velocity_limit: float | None = Field(default=None, gt=0.0, description="rad/s (m/s), > 0")

    _finite_scalar = finite_validator("a", "alpha", "d", "theta", message="must be a finite number")
    _finite_velocity = finite_validator("velocity_limit", message="velocity_limit must be a finite number > 0")

    @field_validator("limits")
    @classmethod
    def _limits(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and not (math.isfinite(v[0]) and math.isfinite(v[1]) and v[0] < v[1]):
            raise ValueError(f"limits must be two finite numbers [lower, upper] with lower < upper, got {list(v)}")
        return v


class EndEffector(_Strict):
    """The end-effector point, the site ``ee`` of the model."""

    #: m, the end-effector point in frame n
    pos: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3)

    _pos = finite_validator("pos")


class DHRobot(_Strict):
    """Schema of a DH robot file; every key is checked, unknown keys are errors."""

    #: the robot's name
    name: str = Field(min_length=1)
    #: m/s², in the base frame
    gravity: list[float] = Field(default_factory=lambda: [0.0, 0.0, -9.81], min_length=3, max_length=3)
    #: the joints from the base outwards, names unique
    joints: list[DHJoint] = Field(min_length=1)
    payload: Inertial | None = None
    #: the point of frame n that is the end-effector site ``ee``
    end_effector: EndEffector = Field(default_factory=EndEffector)
    #: free text: what the robot is
    description: str | None = None
    #: free text: what the file assumes where data is missing (one item each)
    assumptions: list[str] | None = None
    #: free text: where the numbers come from
    sources: list[str] | None = None

    _gravity = finite_validator("gravity")

    @model_validator(mode="after")
    def _unique_names(self) -> DHRobot:
        names = [j.name for j in self.joints]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"joint names must be unique, repeated: {dup}")
        return self


def _rotz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _transform(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


def _quat(rot: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).reshape(9))
    return q


def _pre(j: DHJoint) -> np.ndarray:
    """Fixed part of joint i's transform that comes before the joint variable (body i in frame i-1)."""
    if j.type == "revolute":
        return _transform(_rotz(j.theta), np.zeros(3))
    return _transform(_rotz(j.theta), np.array([0.0, 0.0, j.d]))


def _post(j: DHJoint) -> np.ndarray:
    """Frame i in body i's frame (the rest of the DH transform after the joint variable)."""
    if j.type == "revolute":
        return _transform(_rotx(j.alpha), np.array([j.a, 0.0, j.d]))
    return _transform(_rotx(j.alpha), np.array([j.a, 0.0, 0.0]))


def _set_inertial(body: mujoco.MjsBody, inertial: Inertial, frame: np.ndarray) -> None:
    """Put an inertial given in DH frame `frame` (4x4, in body coordinates) on a MuJoCo body."""
    rot = frame[:3, :3]
    body.mass = inertial.mass
    body.ipos = frame[:3, :3] @ np.asarray(inertial.com) + frame[:3, 3]
    full = rot @ inertia_matrix(inertial.inertia) @ rot.T
    body.fullinertia = [full[0, 0], full[1, 1], full[2, 2], full[0, 1], full[0, 2], full[1, 2]]
    body.explicitinertial = True


def build_spec(robot: DHRobot) -> mujoco.MjSpec:
    """The MuJoCo model specification of a validated DH robot."""
    spec = mujoco.MjSpec()
    spec.modelname = robot.name
    spec.option.gravity = robot.gravity
    # Exact mass properties as given: no inertia balancing or bounding by MuJoCo.
    spec.compiler.balanceinertia = False
    spec.compiler.degree = False  # joint ranges are in radians (metres for prismatic joints)
    parent = spec.worldbody
    to_body = np.eye(4)  # body i in the previous body's frame (world for i = 1)
    post = np.eye(4)
    for i, j in enumerate(robot.joints):
        to_body = post @ _pre(j)
        body = parent.add_body(name=f"link{i + 1}", pos=to_body[:3, 3], quat=_quat(to_body[:3, :3]))
        jtype = mujoco.mjtJoint.mjJNT_HINGE if j.type == "revolute" else mujoco.mjtJoint.mjJNT_SLIDE
        joint = body.add_joint(name=j.name, type=jtype, axis=[0.0, 0.0, 1.0], pos=[0.0, 0.0, 0.0])
        joint.armature = j.armature
        joint.damping = [j.damping, 0.0, 0.0]
        if j.limits is not None:
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = list(j.limits)
        else:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        if j.velocity_limit is not None:  # read back by ftqp.model.robot.model_velocity_limits
            spec.add_numeric(name=f"velocity_limit:{j.name}", data=[j.velocity_limit])
        post = _post(j)
        _set_inertial(body, j.link, post)
        # A light capsule from the joint axis to the next frame, for pictures only (no mass).
        tip = post[:3, 3]
        if np.linalg.norm(tip) > 1e-9:
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0.0, 0.0, 0.0, *tip],
                size=[0.02, 0, 0],
                mass=0.0,
                contype=0,
                conaffinity=0,
            )
        parent = body
    if robot.payload is not None:
        payload = parent.add_body(name="payload", pos=post[:3, 3], quat=_quat(post[:3, :3]))
        _set_inertial(payload, robot.payload, np.eye(4))
    ee = post[:3, :3] @ np.asarray(robot.end_effector.pos) + post[:3, 3]
    parent.add_site(name="ee", pos=ee, quat=_quat(post[:3, :3]))
    return spec


def load_dh(path: str | Path) -> tuple[DHRobot, mujoco.MjSpec]:
    """Read, validate and build a DH YAML file. Errors name the file and the field."""
    path = Path(path)
    raw = read_yaml(path, "DH robot", "with keys name, gravity, joints, ...")
    try:
        robot = DHRobot.model_validate(raw)
    except ValidationError as exc:
        raise config_error(exc, path, DHRobot) from None
    return robot, build_spec(robot)
