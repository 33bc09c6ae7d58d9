"""Task updates and J̇v for the acceleration step without the per-step allocations.

:class:`FrameUpdater` does what the tasks' own ``update`` (and ``drift``) do, into the tasks' own
buffers, for exactly the classes of :data:`FAST` (a subclass may change ``update`` and keeps its
own): a frame or contact task (:meth:`ftqp.control.tasks.frame.FrameTask.update`: the error x_d − x
with the rotation vector of R_d Rᵀ from MuJoCo's ``mju_mat2Quat``/``mju_quat2Vel``, the Jacobian
from ``mj_jacSite``/``mj_jacBody``, the tracked rows of J, v = ẋ_d + K e, e, ẋ_d, ẍ_d and the
position/rotation errors; J̇v from the body's bias accelerations), a CoM task (``mj_jacSubtreeCom``)
and a posture task (``mj_differentiatePos`` into a kept buffer). Rows are copied and norms taken
in one compiled call each. The controller's compiled build (:mod:`ftqp.control.acceleration.plan`)
does the same for these classes inside its one call, with this module's row kernels; this class
serves the Python build and the tasks the plan leaves to Python.
"""

from __future__ import annotations

import math

import mujoco
import numba as nb
import numpy as np

from ftqp.control.acceleration.dynamics import _point_acc
from ftqp.control.tasks.com import ComTask
from ftqp.control.tasks.contact import ContactTask
from ftqp.control.tasks.frame import FrameTask
from ftqp.control.tasks.posture import PostureTask

_FRAMES = (FrameTask, ContactTask)
#: task classes whose update this module replaces (exact types)
FAST = (FrameTask, ContactTask, ComTask, PostureTask)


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


@nb.njit(cache=True, nogil=True)
def _com_rows(jac, c, ax, target, K, J, v, e):
    nv = jac.shape[1]
    s = 0.0
    for i in range(ax.shape[0]):
        a = ax[i]
        ei = target[i] - c[a]
        for j in range(nv):
            J[i, j] = jac[a, j]
        v[i] = K * ei
        e[i] = ei
        s += ei * ei
    return math.sqrt(s)


@nb.njit(cache=True, nogil=True)
def _posture_rows(diff, dofs, K, v, e):
    s = 0.0
    for i in range(dofs.shape[0]):
        ei = diff[dofs[i]]
        v[i] = K * ei
        e[i] = ei
        s += ei * ei
    return math.sqrt(s)


@nb.njit(cache=True, nogil=True)
def _frame_drift(cvel, cacc, o, p, g, ax, jdv):
    lin = _point_acc(cvel, cacc, o, p, g)
    for i in range(ax.shape[0]):
        a = ax[i]
        jdv[i] = lin[a] if a < 3 else cacc[a - 3]


class FrameUpdater:
    """Scratch buffers for :meth:`update` and :meth:`drift` (one per controller)."""

    def __init__(self):
        self._E = np.zeros((3, 3))
        self._quat = np.zeros(4)
        self._rv = np.zeros(3)
        self._diff = None

    def drift(self, task, terms) -> None:
        """``task.drift(terms)``, compiled for a frame or contact task."""
        if type(task) in _FRAMES:
            p = task.point
            b = p.body
            _frame_drift(
                terms.cvel[b],
                terms.cacc[b],
                terms.subtree_com[terms.root[b]],
                p.pos,
                terms.gravity,
                task.axes,
                task.jdv,
            )
        else:
            task.drift(terms)

    def update(self, task, q, t: float) -> None:
        """``task.update(q, t)`` for a task of :data:`FAST` (see the module text)."""
        kind = type(task)
        if kind is ComTask:
            wb = task.wb
            mujoco.mj_jacSubtreeCom(wb.model, wb.data, task.jac, task.body)
            task.position_error = _com_rows(
                task.jac, task.c, task.axes, task.target, float(task.K), task.J, task.v, task.e
            )
            return
        if kind is PostureTask:
            wb = task.wb
            if self._diff is None or self._diff.shape[0] != wb.nv:
                self._diff = np.zeros(wb.nv)
            tgt = task.target
            if not (q.flags.c_contiguous and tgt.dtype == np.float64 and tgt.flags.c_contiguous):
                task.update(q, t)
                return
            mujoco.mj_differentiatePos(wb.model, self._diff, 1.0, q, tgt)
            task.joint_error = _posture_rows(self._diff, task.dofs, float(task.K), task.v, task.e)
            return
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
