"""The one record of a run: what the loop writes at every control step, and what the summary,
the CSV and the plots read.

Columns (arrays of ``rows`` filled rows, grown as a run with failures goes on past its horizon):
``t``, ``q`` (nq, MuJoCo's qpos), ``qd`` (nv: the commanded qvel on the kinematic plant, the
measured one on a physics plant), ``x`` (the positions of the run's end-effector frames, 3 each:
:attr:`ftqp.experiment.build.setup.Setup.frames`), ``task_error``, ``position_error`` and
``rotation_error`` (the largest over the hard frame-like tasks), ``f`` (the criterion), ``s`` (the
task-velocity scale), ``infeasible``, ``stuck``, ``step_us`` (wall time of the controller's step),
``err`` (per task: position and rotation error, or joint error and 0) and ``com_margin`` (per
``com_support`` limit). Torque runs (the acceleration level) also fill ``tau`` (nv: the
controller's generalised forces, 0 on the base and passive dofs), ``normal_force`` and
``friction_ratio`` (per contact point of the QP: n·f (N) and ‖f_t‖/f_n) and ``contact_force``
(per contact, 3: the world-frame force MuJoCo's floor exerts on the contact's body at the end of
the period, ``mj_contactForce``); other runs have them with no columns. A branch of a sweep restores a snapshot by its row count: the rows after
it are overwritten, never copied.
"""

from __future__ import annotations

import numpy as np

#: the per-step columns: name -> (shape after the row axis, dtype) given (nq, nv, nx, ntasks, nlim,
#: ntau, npoints, ncontacts)
_COLUMNS = {
    "t": lambda d: ((), float),
    "q": lambda d: ((d[0],), float),
    "qd": lambda d: ((d[1],), float),
    "x": lambda d: ((d[2],), float),
    "task_error": lambda d: ((), float),
    "position_error": lambda d: ((), float),
    "rotation_error": lambda d: ((), float),
    "f": lambda d: ((), float),
    "s": lambda d: ((), float),
    "infeasible": lambda d: ((), bool),
    "stuck": lambda d: ((), bool),
    "step_us": lambda d: ((), float),
    "err": lambda d: ((d[3], 2), float),
    "com_margin": lambda d: ((d[4],), float),
    "tau": lambda d: ((d[5],), float),
    "normal_force": lambda d: ((d[6],), float),
    "friction_ratio": lambda d: ((d[6],), float),
    "contact_force": lambda d: ((3 * d[7],), float),
}


class Records:
    """Pre-allocated per-step arrays (see the module text); ``rows`` of them are filled."""

    def __init__(
        self,
        capacity: int,
        nq: int,
        nv: int,
        nx: int = 0,
        tasks=(),
        nlim: int = 0,
        ntau: int = 0,
        npoints: int = 0,
        ncontacts: int = 0,
    ):
        self.rows = 0
        #: the task names, in the order of ``err``'s columns
        self.task_names = list(tasks)
        self._dims = (nq, nv, nx, len(self.task_names), nlim, ntau, npoints, ncontacts)
        cap = max(int(capacity), 1)
        for name, shape in _COLUMNS.items():
            tail, dtype = shape(self._dims)
            setattr(self, name, np.zeros((cap, *tail), dtype=dtype))

    @property
    def capacity(self) -> int:
        return len(self.t)

    def reserve(self, rows: int) -> None:
        """Room for at least `rows` rows (doubling; the filled rows are kept)."""
        if rows <= self.capacity:
            return
        cap = max(rows, 2 * self.capacity)
        for name in _COLUMNS:
            old = getattr(self, name)
            new = np.zeros((cap, *old.shape[1:]), dtype=old.dtype)
            new[: self.rows] = old[: self.rows]
            setattr(self, name, new)

    def view(self, name: str) -> np.ndarray:
        return getattr(self, name)[: self.rows]

    def errors(self, task: str) -> np.ndarray:
        """The filled rows of one task's errors (position, rotation; or joint error, 0)."""
        return self.err[: self.rows, self.task_names.index(task)]


__all__ = ["Records"]
