"""``posture``: every non-free dof towards a configuration (default the initial one):
v = K · difference(q, q_ref) on those dofs (``mj_differentiatePos``: ball joints included), J the
matching rows of the identity. The floating base is left to the other tasks (as mink's posture
task does)."""

from __future__ import annotations

import numpy as np

from ftqp.control.tasks.base import Task
from ftqp.errors import InputError


class PostureTask(Task):
    """The ``posture`` task (the module text): every non-free dof towards `target` (nq numbers;
    default the initial configuration)."""

    type = "posture"
    error_kind = "joint"

    def __init__(self, name, target=None, **kw):
        super().__init__(name, **kw)
        self.target = None if target is None else np.asarray(target, dtype=float)

    def bind(self, wb, default_gain, dt=None):
        fd = wb.free_dof
        self.dofs = np.array([k for k in range(wb.nv) if not (fd >= 0 and fd <= k < fd + 6)], dtype=np.int64)
        self.rows = len(self.dofs)
        super().bind(wb, default_gain, dt)
        self.J[np.arange(self.rows), self.dofs] = 1.0
        if self.target is not None and self.target.shape != (wb.nq,):
            raise InputError(f"task '{self.name}': target needs nq = {wb.nq} numbers, got {self.target.size}")

    def reset(self, q0):
        if self.target is None:
            self.target = np.array(q0, dtype=float)

    def update(self, q, t):
        e = self.wb.difference(q, self.target)[self.dofs]
        self.v[:] = self.K * e
        self.e[:] = e
        self.joint_error = float(np.linalg.norm(e))


__all__ = ["PostureTask"]
