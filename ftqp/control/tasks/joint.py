"""``joint``: some hinge/slide joints towards targets (default: their initial values);
J the unit rows at their dofs, v = K (q_d − q)."""

from __future__ import annotations

import numpy as np

from ftqp.control.tasks.base import Task
from ftqp.errors import InputError


class JointTask(Task):
    """The ``joint`` task (the module text): `joints` towards `targets` (default: their initial
    values)."""

    type = "joint"
    error_kind = "joint"

    def __init__(self, name, joints, targets=None, **kw):
        super().__init__(name, **kw)
        self.joint_list = [joints] if isinstance(joints, str) else list(joints)
        if not self.joint_list:
            raise InputError(f"task '{name}': joints must name at least one joint")
        self.rows = len(self.joint_list)
        self.targets = None if targets is None else np.asarray(targets, dtype=float)
        if self.targets is not None and self.targets.shape != (self.rows,):
            raise InputError(f"task '{name}': targets needs {self.rows} numbers (one per joint)")

    def bind(self, wb, default_gain, dt=None):
        super().bind(wb, default_gain, dt)
        idx = [wb.joint_index(j) for j in self.joint_list]
        self.qadr = wb.joint_qpos[idx]
        self.dadr = wb.joint_dof[idx]
        self.J[np.arange(self.rows), self.dadr] = 1.0

    def reset(self, q0):
        if self.targets is None:
            self.targets = np.asarray(q0, dtype=float)[self.qadr].copy()

    def update(self, q, t):
        e = self.targets - q[self.qadr]
        self.v[:] = self.K * e
        self.e[:] = e
        self.joint_error = float(np.linalg.norm(e))


__all__ = ["JointTask"]
