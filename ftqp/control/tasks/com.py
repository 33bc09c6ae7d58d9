"""``com``: the centre of mass of a body's subtree (default: the whole model) on chosen world
axes (default ``x, y``), towards a fixed target (default: where it is at the start).
J = rows of ``mj_jacSubtreeCom``, v = K (c_d − c). Acceleration level: J̇v = the subtree CoM's
acceleration at v̇ = 0, Σ_b m_b a_b / Σ_b m_b over the subtree's bodies (a_b the classical
acceleration of body b's centre of mass; :meth:`RigidBodyTerms.com_acc`)."""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp.control.tasks.base import Task
from ftqp.errors import InputError

_AX = {"x": 0, "y": 1, "z": 2}


def com_axes(axes) -> np.ndarray:
    """Indices (sorted) of CoM axes given as names (``x``, ``y``, ``z``; distinct, at least one)."""
    axes = [axes] if isinstance(axes, str) else list(axes)
    bad = [a for a in axes if a not in _AX]
    if bad or not axes or len(set(axes)) != len(axes):
        raise InputError(f"com axes must be distinct entries of x, y, z; got {axes}")
    return np.array(sorted(_AX[a] for a in axes))


class ComTask(Task):
    """The ``com`` task (the module text): `axes` of the subtree CoM of `body` towards `target`."""

    type = "com"

    def __init__(self, name, axes=("x", "y"), target=None, body: str | None = None, **kw):
        super().__init__(name, **kw)
        self.axes = com_axes(axes)
        self.rows = len(self.axes)
        self.target = None if target is None else np.asarray(target, dtype=float)
        if self.target is not None and self.target.shape != (self.rows,):
            raise InputError(f"task '{name}': target needs {self.rows} numbers (axes {list(axes)})")
        self.body_name = body

    def bind(self, wb, default_gain, dt=None):
        super().bind(wb, default_gain, dt)
        if self.body_name is None:
            self.body = 0
        else:
            self.body = mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_BODY, self.body_name)
            if self.body < 0:
                raise InputError(f"task '{self.name}': no body named '{self.body_name}'")
        self.jac = np.zeros((3, wb.nv))
        self.c = wb.data.subtree_com[self.body]

    # a copy or pickle reads the copy's MjData, not a frozen copy of the original's CoM
    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("c", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if "wb" in state:
            self.c = self.wb.data.subtree_com[self.body]

    def reset(self, q0):
        if self.target is None:
            self.target = self.c[self.axes].copy()

    def update(self, q, t):
        wb = self.wb
        mujoco.mj_jacSubtreeCom(wb.model, wb.data, self.jac, self.body)
        e = self.target - self.c[self.axes]
        self.J[:] = self.jac[self.axes]
        self.v[:] = self.K * e
        self.e[:] = e
        self.position_error = float(np.linalg.norm(e))

    def drift(self, terms):
        self.jdv[:] = terms.com_acc(self.body)[self.axes]


__all__ = ["ComTask", "com_axes"]
