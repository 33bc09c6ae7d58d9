"""The model state the whole-body controller works on: nq position and nv velocity coordinates.

:class:`WholeBodyModel` wraps an :class:`ftqp.Robot` or a bare ``mujoco.MjModel`` (free, ball,
hinge and slide joints) with its own ``MjData``: names, address maps, per-dof limits, and
``integrate`` / ``difference`` (MuJoCo's ``mj_integratePos`` / ``mj_differentiatePos``), the only
ways the controller and the whole-body runs move or compare configurations.

**The velocity variable.** MuJoCo's free-joint qvel is (linear velocity of the base origin in
the *world* frame, angular velocity in the *base* frame). The controller's decision variable
``u`` equals qvel except that the free joint's linear part is in the base frame,
``u_lin = Rᵀ qvel_lin`` (R the base orientation), so that a body-frame base velocity limit
``|u_lin| ≤ linear``, ``|u_ang| ≤ angular`` is a native box bound. ``qvel = T u`` with
``T = blockdiag(R, 1, …)``; a Jacobian in qvel becomes ``J T`` (the three linear columns times R).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp.errors import InputError

_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


def _name(m, obj, i: int) -> str:
    return mujoco.mj_id2name(m, obj, i) or ""


class WholeBodyModel:
    """Names, addresses and limits of a MuJoCo tree (see the module text)."""

    def __init__(self, source, name: str | None = None):
        from ftqp.model.robot import model_velocity_limits

        self.robot = None if isinstance(source, mujoco.MjModel) else source
        m = source if isinstance(source, mujoco.MjModel) else source.model
        self.model = m
        self.data = mujoco.MjData(m)
        self.name = name or getattr(source, "name", None) or "robot"
        self.nq, self.nv = int(m.nq), int(m.nv)
        jt = np.array(m.jnt_type)
        J = mujoco.mjtObj.mjOBJ_JOINT
        #: hinge/slide joints: the measurable joints, what rate caps and position limits speak of
        self.joints = [j for j in range(m.njnt) if jt[j] in (_HINGE, _SLIDE)]
        self.joint_names = [_name(m, J, j) or f"joint{j}" for j in self.joints]
        self.joint_qpos = np.array([m.jnt_qposadr[j] for j in self.joints], dtype=np.int64)
        self.joint_dof = np.array([m.jnt_dofadr[j] for j in self.joints], dtype=np.int64)
        lim = np.array([bool(m.jnt_limited[j]) for j in self.joints], dtype=bool)
        rng = np.array([m.jnt_range[j] for j in self.joints]).reshape(-1, 2)
        self.lower = np.where(lim, rng[:, 0], -np.inf)
        self.upper = np.where(lim, rng[:, 1], np.inf)
        vl = getattr(self.robot, "velocity_limit", None)
        if vl is not None and len(vl) == len(self.joints):
            self.velocity_limit = np.asarray(vl, dtype=float)
        else:
            self.velocity_limit = model_velocity_limits(m, self.joint_names, self.name)
        frees = [j for j in range(m.njnt) if jt[j] == _FREE]
        if len(frees) > 1:
            raise InputError("more than one free joint: one floating base is supported")
        self.free_joint = frees[0] if frees else None
        self.free_dof = int(m.jnt_dofadr[frees[0]]) if frees else -1
        self.free_qpos = int(m.jnt_qposadr[frees[0]]) if frees else -1
        self.free_body = int(m.jnt_bodyid[frees[0]]) if frees else -1
        # names per position and per velocity coordinate
        qn, dn = [], []
        for j in range(m.njnt):
            nm = _name(m, J, j) or f"joint{j}"
            if jt[j] == _FREE:
                base = nm if nm else "floating_base"
                qn += [f"{base}_{s}" for s in ("x", "y", "z", "qw", "qx", "qy", "qz")]
                dn += [f"{base}_{s}" for s in ("vx", "vy", "vz", "wx", "wy", "wz")]
            elif jt[j] == _BALL:
                qn += [f"{nm}_{s}" for s in ("qw", "qx", "qy", "qz")]
                dn += [f"{nm}_{s}" for s in ("wx", "wy", "wz")]
            else:
                qn.append(nm)
                dn.append(nm)
        self.qpos_names, self.dof_names = qn, dn
        #: per-dof position bounds (inf for free and ball dofs: never silently given a limit)
        self.dof_lower = np.full(self.nv, -np.inf)
        self.dof_upper = np.full(self.nv, np.inf)
        self.dof_lower[self.joint_dof] = self.lower
        self.dof_upper[self.joint_dof] = self.upper
        self._v = np.zeros(self.nv)

    # -- moving and comparing configurations ------------------------------------------------------

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float = 1.0) -> np.ndarray:
        """q ⊕ v·dt (``mj_integratePos``), a new array."""
        out = np.array(q, dtype=float)
        mujoco.mj_integratePos(self.model, out, np.asarray(v, dtype=float), float(dt))
        return out

    def difference(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
        """v with integrate(q1, v, 1) = q2 (``mj_differentiatePos``)."""
        v = np.zeros(self.nv)
        mujoco.mj_differentiatePos(self.model, v, 1.0, np.asarray(q1, dtype=float), np.asarray(q2, dtype=float))
        return v

    def keyframe(self, name: str) -> np.ndarray:
        """The qpos of the model's keyframe `name` (an InputError listing the keyframes otherwise)."""
        kid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, name)
        if kid < 0:
            keys = [_name(self.model, mujoco.mjtObj.mjOBJ_KEY, k) for k in range(self.model.nkey)]
            raise InputError(f"no keyframe named '{name}'; keyframes: {', '.join(keys) or 'none'}")
        return np.array(self.model.key_qpos[kid], dtype=float)

    def neutral(self) -> np.ndarray:
        """The model's reference configuration qpos0."""
        return np.array(self.model.qpos0, dtype=float)

    def frame(self, name: str) -> tuple[mujoco.mjtObj, int]:
        """(object type, id) of a site or body name (sites first)."""
        for obj in (mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_BODY):
            i = mujoco.mj_name2id(self.model, obj, name)
            if i >= 0:
                return obj, i
        raise InputError(f"'{name}' is not a site or body of {self.name}")

    def joint_index(self, name: str) -> int:
        """Index into :attr:`joint_names` of a hinge/slide joint."""
        if name not in self.joint_names:
            raise InputError(f"unknown joint '{name}'; hinge/slide joints: {', '.join(self.joint_names)}")
        return self.joint_names.index(name)

    def kinematics(self, q: np.ndarray) -> None:
        """Positions, frames, subtree CoMs and cdof at q (``mj_kinematics`` + ``mj_comPos``)."""
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def base_rotation(self) -> np.ndarray | None:
        """R of the floating base at the last :meth:`kinematics` (a view), or None."""
        if self.free_body < 0:
            return None
        return self.data.xmat[self.free_body].reshape(3, 3)

    def to_qvel(self, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """qvel = T u at the last :meth:`kinematics` (see the module text)."""
        out = np.array(u, dtype=float) if out is None else out
        if out is not u:
            out[:] = u
        if self.free_dof >= 0:
            R = self.base_rotation()
            a = self.free_dof
            out[a : a + 3] = R @ u[a : a + 3]
        return out

    def to_u_jacobian(self, J: np.ndarray) -> None:
        """J ← J T in place (a qvel Jacobian to one in u)."""
        if self.free_dof >= 0 and J.size:
            a = self.free_dof
            J[:, a : a + 3] = J[:, a : a + 3] @ self.base_rotation()


__all__ = ["WholeBodyModel"]
