"""Joint position and velocity limits, and the base velocity limit, as bounds on v̇ (issue 14 §1).

The control period T = k h (k physics steps of h; the controller's ``dt`` and ``timestep``) holds
v̇ constant; MuJoCo's semi-implicit Euler step (v ← v + h v̇, then q ← q + h v) gives after k steps

    v_k = v + T v̇,        q_k = q + T v + c v̇,   c = h² k (k + 1) / 2   (c = T² for k = 1)

(``docs/math.md`` § "Acceleration level"). With the velocity inside its limit at every intermediate
step (v_j is between v and v_k) and q_k inside, the bounds are

    (−v_max − v)/T ≤ v̇ ≤ (v_max − v)/T,        (q_min − q − T v)/c ≤ v̇ ≤ (q_max − q − T v)/c

and, because those alone let a joint reach its limit at a speed no torque can stop within one
period (the QP then has no solution), a critically damped approach with ω = ``limit_omega``:

    v̇ ≤ ω² (q_max − δ − q) − 2ω v,        v̇ ≥ ω² (q_min + δ − q) − 2ω v

(inactive far from a limit; near it the joint approaches like a critically damped spring, which
does not overshoot), all intersected. The approach aims δ = ``limit_margin`` inside the range
(at most a quarter of it): the plant's soft contacts move a stance leg's joints by ~1e-5 rad
from the QP's v̇ in a step, so a joint the QP brings to rest exactly at its limit is pushed past
it in the physics; resting δ inside, it is not (the one-period bound keeps the limit itself). Where they conflict (a joint at speed right at a limit: lb > ub) the position
bound wins (lb = ub = the position bound nearest the velocity bound): a joint limit is a hard stop
in the plant, a velocity limit is not. Free and ball dofs get none; the base velocity limit is
|v_ang + T v̇_ang| ≤ angular on the free joint's angular dofs (base frame in MuJoCo's qvel) and
|Rᵀ(v_lin + T v̇_lin)| ≤ linear as 6 inequality rows (the linear velocity is world-frame in qvel;
the limit is in the base frame, as at velocity level).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp.control.acceleration.assembly import joint_bounds_into


def horizon(dt: float, timestep: float | None) -> tuple[float, float]:
    """(T, c) of the module text for a control period `dt` made of steps of `timestep`."""
    h = float(dt if timestep is None else timestep)
    k = max(1, round(float(dt) / h))
    return k * h, h * h * k * (k + 1) / 2.0


class JointBounds:
    """Position and velocity limits of the hinge/slide dofs as bounds on v̇ (see the module text)."""

    def __init__(
        self,
        wb,
        dt: float,
        timestep: float | None = None,
        position: bool = True,
        velocity: bool = True,
        omega: float = 20.0,
        margin: float = 0.0,
    ):
        self.dofs = np.asarray(wb.joint_dof, dtype=np.int64)
        self.qadr = np.asarray(wb.joint_qpos, dtype=np.int64)
        self.lower = np.asarray(wb.lower if position else np.full(len(self.dofs), -np.inf), dtype=float)
        self.upper = np.asarray(wb.upper if position else np.full(len(self.dofs), np.inf), dtype=float)
        vl = np.asarray(wb.velocity_limit, dtype=float) if velocity else np.full(len(self.dofs), np.inf)
        self.vmax = np.where(vl > 0, vl, np.inf)
        self.T, self.c = horizon(dt, timestep)
        self.omega = float(omega)
        #: the range the damped approach aims at: δ inside each finite limit (at most ¼ of the range)
        span = self.upper - self.lower
        delta = np.where(
            np.isfinite(span), np.minimum(float(margin), 0.25 * np.where(np.isfinite(span), span, 0.0)), float(margin)
        )
        self.lower_in = self.lower + delta
        self.upper_in = self.upper - delta

    def apply(self, q: np.ndarray, v: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
        """lb, ub ← their intersection with the bounds of the module text (compiled:
        :func:`ftqp.control.acceleration.assembly.joint_bounds_into`)."""
        joint_bounds_into(
            q, v, self.qadr, self.dofs, self.lower, self.upper, self.lower_in, self.upper_in, self.vmax,
            self.T, self.c, self.omega, lb, ub,
        )  # fmt: skip


class BaseVelocityBound:
    """|Rᵀ(v_lin + T v̇_lin)| ≤ linear (6 rows), |v_ang + T v̇_ang| ≤ angular (bounds)."""

    rows = 6

    def __init__(self, wb, linear: float, angular: float, dt: float, timestep: float | None = None):
        from ftqp.errors import InputError

        if wb.free_dof < 0:
            raise InputError("base_velocity_limit: the robot has no floating base (free joint)")
        for nm, x in (("linear", linear), ("angular", angular)):
            if not (x > 0):
                raise InputError(f"base_velocity_limit.{nm} must be > 0, got {x}")
        self.wb = wb
        self.a = wb.free_dof
        self.linear, self.angular = float(linear), float(angular)
        self.T, _ = horizon(dt, timestep)

    def apply(self, v: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
        """lb, ub of the base's angular dofs ← their intersection with |ω + T v̇| ≤ angular over the
        period T (the linear part is a row of its own: :meth:`rows_into`)."""
        s = slice(self.a + 3, self.a + 6)
        lb[s] = np.maximum(lb[s], (-self.angular - v[s]) / self.T)
        ub[s] = np.minimum(ub[s], (self.angular - v[s]) / self.T)

    def rows_into(self, v: np.ndarray, G: np.ndarray, h: np.ndarray) -> None:
        """G (6 × n, the v̇ columns of the base's linear dofs), h (6)."""
        R = self.wb.base_rotation()
        a = self.a
        vb = R.T @ v[a : a + 3]
        G[:] = 0.0
        G[:3, a : a + 3] = self.T * R.T
        G[3:, a : a + 3] = -self.T * R.T
        h[:3] = self.linear - vb
        h[3:] = self.linear + vb


def com_support_rows(lim, wb, terms, jcom: np.ndarray, v: np.ndarray, T: float, c2: float, omega: float, G, h) -> None:
    """The 2k rows of a ``com_support`` limit with k edges (n_i, d_i; margin m) into G, h, with
    c̈ = J_c v̇ + J̇_c v: n_iᵀ (c + T ċ + c₂ c̈)_xy ≤ d_i − m (the CoM after the period, T and c₂ of
    :func:`horizon`) and n_iᵀ c̈ ≤ ω² (d_i − m − n_iᵀc) − 2ω n_iᵀċ (a critically damped approach to
    the edge, ω = ``com_limit_omega``: without it the CoM reaches the edge at a speed the feet
    cannot stop). `jcom` (3 × nv) is a buffer; `terms` the step's RigidBodyTerms."""
    mujoco.mj_jacSubtreeCom(wb.model, wb.data, jcom, lim.body)
    Jxy = jcom[:2]
    cxy = lim.com_xy()
    cd = Jxy @ v
    acc = terms.com_acc(lim.body)[:2]
    N = lim.normals
    k = len(N)
    room = lim.offsets - lim.margin - N @ cxy
    G[:k] = c2 * (N @ Jxy)
    h[:k] = room - N @ (T * cd + c2 * acc)
    G[k:] = N @ Jxy
    h[k:] = omega * omega * room - 2.0 * omega * (N @ cd) - N @ acc


__all__ = ["BaseVelocityBound", "JointBounds", "com_support_rows", "horizon"]
