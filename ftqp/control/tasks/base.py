"""The task interface of the whole-body controller (issue 7 §3).

A task at (q, t) writes its Jacobian ``J`` (rows × nv, MuJoCo's qvel coordinates) and commanded
velocity ``v = v_ff + K e`` into buffers allocated once, and records its error: ``position_error``
(m) and ``rotation_error`` (rad) for frame-like tasks, ``joint_error`` (rad or m) for joint-space
ones. It knows nothing of the solver: the controller makes a **hard** task an equality row of the
QP (J u = v) and a **soft** one a least-squares cost term ``weight · ‖J u − v‖²``.

**The acceleration level** (:mod:`ftqp.control.acceleration`, issue 14 §1) reuses the same task
objects: :meth:`Task.update` also leaves the error ``e`` (x_ref − x, rows), the reference velocity
``ff`` (ẋ_ref) and the reference acceleration ``ffa`` (ẍ_ref) in buffers, and
:meth:`Task.drift` writes ``jdv`` = J̇v from the bias accelerations of
:class:`ftqp.control.acceleration.dynamics.RigidBodyTerms`. The controller then commands
J v̇ = ẍ_ref + K_d (ẋ_ref − J v) + K_p e − J̇v with the task's ``kp`` (1/s²) and ``kd`` (1/s;
default 2√kp, critically damped). The velocity level reads only ``J`` and ``v``.
"""

from __future__ import annotations

import numpy as np

from ftqp.errors import InputError


class Task:
    """Base class; subclasses set :attr:`rows` in ``__init__`` and implement :meth:`reset` and
    :meth:`update` (``wb.kinematics(q)`` has been called: ``wb.data`` holds the frames)."""

    type = "?"
    #: contacts are never scaled when hard rows conflict (issue 7 §4)
    is_contact = False
    #: "frame" (position m / rotation rad errors) or "joint" (joint-space error)
    error_kind = "frame"

    def __init__(
        self,
        name: str,
        *,
        hard: bool = False,
        weight: float | None = None,
        gain: float | None = None,
        kp: float | None = None,
        kd: float | None = None,
    ):
        if hard and weight is not None:
            raise InputError(f"task '{name}': give either hard: true or a weight, not both")
        if not hard:
            if weight is None or not (np.isfinite(weight) and weight > 0):
                raise InputError(f"task '{name}': a soft task needs a weight > 0 (or hard: true), got {weight}")
        if gain is not None and not (np.isfinite(gain) and gain >= 0):
            raise InputError(f"task '{name}': feedback gain must be a finite number >= 0, got {gain}")
        for nm, g in (("kp", kp), ("kd", kd)):
            if g is not None and not (np.isfinite(g) and g >= 0):
                raise InputError(f"task '{name}': {nm} must be a finite number >= 0, got {g}")
        self.name = name
        self.hard = bool(hard)
        #: acceleration-level gains: K_p (1/s²) and K_d (1/s); None: the controller's defaults
        #: (K_d = 2√K_p when only K_p is known: critically damped)
        self.kp = None if kp is None else float(kp)
        self.kd = None if kd is None else float(kd)
        self.weight = None if hard else float(weight)
        self.gain = gain  #: feedback gain K (1/s); None: the controller's feedback_gain
        self.position_error = 0.0
        self.rotation_error = 0.0
        self.joint_error = 0.0

    def allocate(self, nv: int) -> None:
        """Allocate the buffers (``J``: rows × nv, ``v``, ``e``, ``ff``, ``ffa``, ``jdv``) once."""
        self.J = np.zeros((self.rows, nv))
        self.v = np.zeros(self.rows)
        #: acceleration level: error x_ref − x, ẋ_ref, ẍ_ref and J̇v (rows each; see the module text)
        self.e = np.zeros(self.rows)
        self.ff = np.zeros(self.rows)
        self.ffa = np.zeros(self.rows)
        self.jdv = np.zeros(self.rows)

    def bind(self, wb, default_gain: float, dt: float | None = None) -> None:
        """Attach to a model (resolve names, allocate buffers); `dt` is the control period."""
        self.wb = wb
        self.K = float(default_gain if self.gain is None else self.gain)
        self.allocate(wb.nv)

    def reset(self, q0: np.ndarray) -> None:
        """Targets that default to the initial state (kinematics at q0 are current)."""

    def update(self, q: np.ndarray, t: float) -> None:  # pragma: no cover - interface
        """Write ``J``, ``v`` and the errors (and at the acceleration level ``e``, ``ff``, ``ffa``) at
        (q, t); ``wb.kinematics(q)`` has been called."""
        raise NotImplementedError

    def drift(self, terms) -> None:
        """J̇v (rows) into ``jdv`` at the state of `terms` (a
        :class:`~ftqp.control.acceleration.dynamics.RigidBodyTerms` computed at (q, v) after
        :meth:`update`); constant-Jacobian tasks (posture, joint) leave it 0."""
        self.jdv[:] = 0.0

    def errors(self) -> dict:
        """The task's errors at the last update: ``joint_error`` for joint-space tasks, else
        ``position_error`` (m) and ``rotation_error`` (rad)."""
        if self.error_kind == "joint":
            return {"joint_error": self.joint_error}
        return {"position_error": self.position_error, "rotation_error": self.rotation_error}


__all__ = ["Task"]
