"""End-effector kinematics of a task frame: pose, task error and Jacobian of the tracked axes.

Tracked axes are any of ``x, y, z`` (world position) and ``rx, ry, rz`` (world angular velocity
components; the orientation error is the rotation vector of R_d Rᵀ). ``position`` means
``[x, y, z]``, ``pose`` all six.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ftqp.errors import ConfigError, InputError
from ftqp.model.robot import Robot

AXES = ("x", "y", "z", "rx", "ry", "rz")


def parse_axes(track) -> np.ndarray:
    """Indices (into x, y, z, rx, ry, rz) of a ``track`` value."""
    if isinstance(track, str):
        if track == "position":
            return np.array([0, 1, 2])
        if track == "pose":
            return np.arange(6)
        track = [track]
    idx = []
    for a in track:
        if a not in AXES:
            raise ConfigError(f"unknown axis '{a}'; allowed: {', '.join(AXES)}, or 'position' / 'pose'", field="track")
        k = AXES.index(a)
        if k in idx:
            raise ConfigError(f"axis '{a}' listed twice", field="track")
        idx.append(k)
    if not idx:
        raise ConfigError("track at least one axis", field="track")
    return np.array(sorted(idx))


def rotation_error(R_d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (world frame) of R_d Rᵀ: the angular error to close."""
    E = R_d @ R.T
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(E).reshape(9))
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


def exp_rotation(v) -> np.ndarray:
    """Rotation matrix of a rotation vector v = θ â (Rodrigues); the inverse of
    ``rotation_error(·, I)`` for θ ∈ [0, π]."""
    v = np.asarray(v, dtype=float)
    th = float(np.linalg.norm(v))
    if th < 1e-15:
        return np.eye(3)
    k = v / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(th) * K + (1.0 - math.cos(th)) * (K @ K)


class FrameTask:
    """Pose and Jacobian of one robot frame (site or body), restricted to tracked axes."""

    def __init__(self, robot: Robot, frame: str | None = None, track="position"):
        self.robot = robot
        name = frame or robot.default_frame()
        self.frame = name
        self.obj, self.id = robot.frame(name)
        self.axes = parse_axes(track)
        self.m = len(self.axes)
        self.has_rot = bool(np.any(self.axes >= 3))
        n = robot.nq
        self._jac = np.zeros((6, n))
        self.J = np.zeros((self.m, n))
        self._pos = robot.data.site_xpos[self.id] if self.obj == mujoco.mjtObj.mjOBJ_SITE else robot.data.xpos[self.id]
        self._mat = robot.data.site_xmat[self.id] if self.obj == mujoco.mjtObj.mjOBJ_SITE else robot.data.xmat[self.id]

    def __reduce__(self):
        # Rebuild on the (copied) robot: _pos and _mat are views into its MjData, never copied.
        return (type(self), (self.robot, self.frame, [AXES[k] for k in self.axes]))

    def update(self, q: np.ndarray) -> None:
        """Kinematics at q (MuJoCo's mj_kinematics + mj_comPos, needed by mj_jac)."""
        r = self.robot
        r._qpos[:] = q
        mujoco.mj_kinematics(r.model, r.data)
        mujoco.mj_comPos(r.model, r.data)

    def position(self) -> np.ndarray:
        return self._pos.copy()

    def rotation(self) -> np.ndarray:
        return self._mat.reshape(3, 3).copy()

    def jacobian(self) -> np.ndarray:
        """Jacobian of the tracked axes at the last :meth:`update` (shape m × n), into self.J."""
        r = self.robot
        jp, jr = self._jac[:3], self._jac[3:]
        if self.obj == mujoco.mjtObj.mjOBJ_SITE:
            mujoco.mj_jacSite(r.model, r.data, jp, jr, self.id)
        else:
            mujoco.mj_jacBody(r.model, r.data, jp, jr, self.id)
        self.J[:] = self._jac[self.axes]
        return self.J

    def error(self, pos_d: np.ndarray, rot_d: np.ndarray | None) -> np.ndarray:
        """Task error e = x_d − x on the tracked axes (rotation part: rotation vector)."""
        full = np.zeros(6)
        full[:3] = pos_d - self._pos
        if self.has_rot:
            if rot_d is None:
                raise InputError("tracking orientation needs a target rotation")
            full[3:] = rotation_error(rot_d, self._mat.reshape(3, 3))
        return full[self.axes]


def iterate_to_target(
    task: FrameTask, q: np.ndarray, pos_d, rot_d, step, *, iters: int, tol: float
) -> tuple[np.ndarray, bool]:
    """Up to `iters` steps ``q ← step(q, J, e)`` towards the tracked target; returns (q, whether
    ‖e‖ < tol was reached at it). The last q returned unreached has not been evaluated."""
    for _ in range(iters):
        task.update(q)
        e = task.error(pos_d, rot_d)
        if float(e @ e) < tol**2:
            return q, True
        q = step(q, task.jacobian(), e)
    return q, False


def solve_ik(
    task: FrameTask,
    pos_d: np.ndarray,
    rot_d: np.ndarray | None = None,
    q0: np.ndarray | None = None,
    *,
    tol: float = 1e-10,
    iters: int = 200,
    restarts: int = 50,
    seed: int = 0,
) -> np.ndarray | None:
    """A configuration within the joint limits reaching the tracked target, or None.

    Damped least squares with clamping to the limits, from q0 and then from seeded random starts.
    """
    robot = task.robot
    lo, hi = robot.lower, robot.upper
    slo, shi = robot.joint_ranges()
    rng = np.random.default_rng(seed)
    starts = [] if q0 is None else [np.asarray(q0, float)]
    starts += [rng.uniform(slo, shi) for _ in range(restarts)]
    lam = 1e-3

    def dls(q, J, e):
        return np.clip(q + J.T @ np.linalg.solve(J @ J.T + lam * np.eye(task.m), e), lo, hi)

    for q in starts:
        q, reached = iterate_to_target(task, np.clip(q.copy(), lo, hi), pos_d, rot_d, dls, iters=iters, tol=tol)
        if reached:
            return q
    return None
