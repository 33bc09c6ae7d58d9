"""Box limits on the velocity variable u (:mod:`ftqp.control.state`), written into lb, ub.

* :class:`JointPositionLimit` — hinge/slide dofs: (q_min − q)/dt ≤ u ≤ (q_max − q)/dt, never
  excluding 0 (as the arm step, ``math.md`` §5); free and ball dofs get none.
* :class:`RateCap` — hinge/slide dofs: |u_i| ≤ cap_i (default the model's velocity limits, as the
  arm controller: :attr:`ftqp.control.controllers.ControllerParams.rate_cap`); never on free or ball dofs.
* :class:`BaseVelocityLimit` — the free joint's six dofs, base frame: |u_lin| ≤ linear (m/s),
  |u_ang| ≤ angular (rad/s). u's linear part is body-frame by construction, so this is a box.
"""

from __future__ import annotations

import numpy as np

from ftqp.errors import InputError


class JointPositionLimit:
    """Joint position limits of the hinge/slide dofs as bounds on u over one period dt (the
    module text)."""

    def __init__(self, wb, dt: float):
        self.dofs, self.qadr = wb.joint_dof, wb.joint_qpos
        self.lower, self.upper, self.dt = wb.lower, wb.upper, float(dt)

    def apply(self, q: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
        """Tighten `lb`, `ub` (nv) to the joint limits reachable from q in one period."""
        qj = q[self.qadr]
        lo = np.minimum((self.lower - qj) / self.dt, 0.0)
        hi = np.maximum((self.upper - qj) / self.dt, 0.0)
        np.maximum(lb[self.dofs], lo, out=lo)
        np.minimum(ub[self.dofs], hi, out=hi)
        lb[self.dofs] = lo
        ub[self.dofs] = hi


class RateCap:
    """Rate caps |u_i| ≤ cap_i of the hinge/slide dofs (the module text)."""

    def __init__(self, wb, caps):
        n = len(wb.joint_dof)
        c = np.full(n, np.inf)
        if caps is None:
            pass
        elif np.ndim(caps) == 0:
            c[:] = float(caps)
        else:
            arr = np.asarray(caps, dtype=float)
            if arr.shape != (n,):
                raise InputError(f"rate_cap has {arr.size} entries; the robot has {n} hinge/slide joints")
            c[:] = arr
        if np.any(~(c > 0)):
            raise InputError("rate caps must be > 0 (inf: uncapped)")
        self.caps, self.dofs = c, wb.joint_dof

    def apply(self, q, lb, ub) -> None:
        """Tighten `lb`, `ub` (nv) to ±cap on the capped dofs."""
        lb[self.dofs] = np.maximum(lb[self.dofs], -self.caps)
        ub[self.dofs] = np.minimum(ub[self.dofs], self.caps)


class BaseVelocityLimit:
    """A box on the free joint's six velocity dofs in the base frame (the module text)."""

    def __init__(self, wb, linear: float, angular: float):
        if wb.free_dof < 0:
            raise InputError("base_velocity_limit: the robot has no floating base (free joint)")
        for nm, v in (("linear", linear), ("angular", angular)):
            if not (v > 0):
                raise InputError(f"base_velocity_limit.{nm} must be > 0, got {v}")
        a = wb.free_dof
        self.sl = slice(a, a + 6)
        self.lim = np.array([linear] * 3 + [angular] * 3, dtype=float)

    def apply(self, q, lb, ub) -> None:
        """Tighten `lb`, `ub` (nv) to ±limit on the free joint's dofs."""
        lb[self.sl] = np.maximum(lb[self.sl], -self.lim)
        ub[self.sl] = np.minimum(ub[self.sl], self.lim)


__all__ = ["BaseVelocityLimit", "JointPositionLimit", "RateCap"]
