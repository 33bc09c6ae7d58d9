"""A frame or contact task's update for the acceleration step, without the per-step allocations.

:func:`update_frame` does what :meth:`ftqp.control.tasks.frame.FrameTask.update` does (the same
error x_d − x with the rotation vector of R_d Rᵀ from MuJoCo's ``mju_mat2Quat``/``mju_quat2Vel``,
the Jacobian from ``mj_jacSite``/``mj_jacBody``, the tracked rows of J, v = ẋ_d + K e, e, ẋ_d, ẍ_d
and the position/rotation errors) into the task's own buffers, for exactly these classes
(:data:`FAST`; a subclass may change ``update`` and keeps its own); the rows are copied and the
errors' norms taken in one compiled call.
"""

from __future__ import annotations

import math

import mujoco
import numba as nb
import numpy as np

from ftqp.control.tasks.contact import ContactTask
from ftqp.control.tasks.frame import FrameTask

#: task classes whose update this module replaces (exact types)
FAST = (FrameTask, ContactTask)


@nb.njit(cache=True, nogil=True)
def _rows(jac, ax, e6, ff6, ffa6, K, J, v, e, ff, ffa):
    """The tracked rows; returns (‖position error‖, ‖rotation error‖) over the tracked axes."""
    nv = jac.shape[1]
    sp, sr = 0.0, 0.0
    for i in range(ax.shape[0]):
        a = ax[i]
        for j in range(nv):
            J[i, j] = jac[a, j]
        v[i] = ff6[a] + K * e6[a]
        e[i] = e6[a]
        ff[i] = ff6[a]
        ffa[i] = ffa6[a]
        if a < 3:
            sp += e6[a] * e6[a]
        else:
            sr += e6[a] * e6[a]
    return math.sqrt(sp), math.sqrt(sr)


class FrameUpdater:
    """Scratch buffers for :meth:`update` (one per controller)."""

    def __init__(self):
        self._E = np.zeros((3, 3))
        self._quat = np.zeros(4)
        self._rv = np.zeros(3)

    def update(self, task, t: float) -> None:
        pos_d, rot_d = task.reference(t)
        p = task.point
        e = task._e
        np.subtract(pos_d, p.pos, out=e[:3])
        if task.has_rot:
            np.matmul(rot_d, p.R().T, out=self._E)
            mujoco.mju_mat2Quat(self._quat, self._E.reshape(9))
            mujoco.mju_quat2Vel(self._rv, self._quat, 1.0)
            e[3:] = self._rv
        else:
            e[3:] = 0.0
        jac = p.jacobian()
        task.position_error, task.rotation_error = _rows(
            jac, task.axes, e, task._ff, task._ffa, float(task.K), task.J, task.v, task.e, task.ff, task.ffa
        )


__all__ = ["FAST", "FrameUpdater"]
