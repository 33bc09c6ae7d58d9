"""``frame``: a site or body follows a path or holds a target on tracked axes (world frame).

Axes as :class:`ftqp.model.kinematics.FrameTask` (``x, y, z, rx, ry, rz``, ``position``,
``pose``); the error is x_d − x, rotation part the rotation vector of R_d Rᵀ
(:func:`ftqp.model.kinematics.rotation_error`), the Jacobian MuJoCo's ``mj_jacSite`` /
``mj_jacBody`` rows, v = ẋ_d + K e (the arm step's row, ``math.md`` §5).

Acceleration level (issue 14 §1): ``ff`` = ẋ_d, ``ffa`` = ẍ_d (a path's :meth:`acceleration`
when it has one), ``jdv`` = J̇v = (classical linear acceleration of the frame's origin, angular
acceleration) at v̇ = 0 (:meth:`FrameTask.drift`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp.control.tasks.base import Task
from ftqp.errors import InputError
from ftqp.model.kinematics import parse_axes, rotation_error


class FramePoint:
    """Pose views and the 6 × nv Jacobian of one site or body."""

    def __init__(self, wb, frame: str):
        self.frame = frame
        self.obj, self.id = wb.frame(frame)
        self.jac = np.zeros((6, wb.nv))
        self._m, self._d = wb.model, wb.data
        self._views()

    def _views(self) -> None:
        site = self.obj == mujoco.mjtObj.mjOBJ_SITE
        d = self._d
        self.pos = d.site_xpos[self.id] if site else d.xpos[self.id]
        self.mat = d.site_xmat[self.id] if site else d.xmat[self.id]
        self._jacfn = mujoco.mj_jacSite if site else mujoco.mj_jacBody

    # a copy or pickle holds views of the copy's MjData, not frozen copies of the original's poses
    def __getstate__(self):
        state = self.__dict__.copy()
        for k in ("pos", "mat", "_jacfn"):
            state.pop(k, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._views()

    def R(self) -> np.ndarray:
        """The frame's world rotation matrix (3 × 3, a view of MuJoCo's data)."""
        return self.mat.reshape(3, 3)

    @property
    def body(self) -> int:
        """The body the frame is fixed to."""
        return int(self._m.site_bodyid[self.id]) if self.obj == mujoco.mjtObj.mjOBJ_SITE else int(self.id)

    def bias(self, terms, out: np.ndarray) -> np.ndarray:
        """J̇v of the 6 × nv Jacobian (out, 6): the frame origin's classical linear acceleration and
        the body's angular acceleration at v̇ = 0 (`terms`: RigidBodyTerms at (q, v))."""
        b = self.body
        out[:3] = terms.point_acc(b, self.pos)
        out[3:] = terms.ang_acc(b)
        return out

    def jacobian(self) -> np.ndarray:
        """The frame's world Jacobian (6 × nv: linear rows, then angular) at the current ``wb.data``."""
        self._jacfn(self._m, self._d, self.jac[:3], self.jac[3:], self.id)
        return self.jac


class FrameTask(Task):
    """The ``frame`` task (the module text): `frame` on the `track` axes follows `path` or holds
    `target` (neither: the pose at the start)."""

    type = "frame"

    def __init__(self, name, frame: str, track="position", path=None, target=None, **kw):
        super().__init__(name, **kw)
        self.frame = frame
        self.axes = parse_axes(track)
        self.has_rot = bool(np.any(self.axes >= 3))
        self.rows = len(self.axes)
        self.path = path  #: an object with sample(t) -> (pos, vel, rot, omega), or None
        self.target = target  #: (pos, rot or None) or None: the pose at the start
        self._e = np.zeros(6)
        self._ff = np.zeros(6)
        self._ffa = np.zeros(6)
        self._b6 = np.zeros(6)

    def bind(self, wb, default_gain, dt=None):
        super().bind(wb, default_gain, dt)
        self.point = FramePoint(wb, self.frame)

    def reset(self, q0):
        if self.path is None and self.target is None:
            self.target = (self.point.pos.copy(), self.point.R().copy())
        elif self.target is not None and self.target[1] is None and self.has_rot:
            raise InputError(f"task '{self.name}' tracks rotation axes but its target gives no rotation")

    def reference(self, t):
        """(position, rotation or None) the frame should have at time t: the path's sample (its
        velocity kept as the feed-forward), else the target."""
        if self.path is not None:
            pos, vel, rot, omega = self.path.sample(t)
            if rot is None and self.has_rot:
                raise InputError(f"task '{self.name}' tracks rotation axes but its path gives no rotation at t = {t}")
            self._ff[:3] = vel
            self._ff[3:] = 0.0 if omega is None else omega
            acc = getattr(self.path, "acceleration", None)
            if acc is not None:
                lin, ang = acc(t)
                self._ffa[:3] = lin
                self._ffa[3:] = 0.0 if ang is None else ang
            return pos, rot
        return self.target

    def update(self, q, t):
        pos_d, rot_d = self.reference(t)
        p = self.point
        e = self._e
        e[:3] = pos_d - p.pos
        e[3:] = rotation_error(rot_d, p.R()) if self.has_rot else 0.0
        jac = p.jacobian()
        ax = self.axes
        self.J[:] = jac[ax]
        self.v[:] = self._ff[ax] + self.K * e[ax]
        self.e[:] = e[ax]
        self.ff[:] = self._ff[ax]
        self.ffa[:] = self._ffa[ax]
        pa, ra = ax[ax < 3], ax[ax >= 3]
        self.position_error = float(np.linalg.norm(e[pa])) if pa.size else 0.0
        self.rotation_error = float(np.linalg.norm(e[ra])) if ra.size else 0.0

    def drift(self, terms) -> None:
        self.jdv[:] = self.point.bias(terms, self._b6)[self.axes]


__all__ = ["FramePoint", "FrameTask"]
