"""``relative_frame``: the pose of frame A relative to frame B (bimanual: one hand in the other's frame).

p = R_Bᵀ (p_A − p_B), R = R_Bᵀ R_A. With d = p_A − p_B and world Jacobians J_A, J_B:

    ṗ = R_Bᵀ (J_pA − J_pB + [d]× J_rB) q̇        (since −ω_B × d = [d]× ω_B)
    ω_rel (in B) = R_Bᵀ (J_rA − J_rB) q̇

the rotation error is the rotation vector of R_d Rᵀ, in B's frame. Axes (``x … rz``) are B's.
Target: a fixed relative pose (default: the one at the start).

Acceleration level (J̇v at v̇ = 0, world bias accelerations a_A⁰, a_B⁰, α_A⁰, α_B⁰ of the two
origins and bodies, ω the world angular velocities, ḋ = ṗ_A − ṗ_B; d/dt Rᵀx = Rᵀ(ẋ − ω_B × x)):

    J̇v_lin = R_Bᵀ (a_A⁰ − a_B⁰ − α_B⁰ × d − 2 ω_B × ḋ + ω_B × (ω_B × d))
    J̇v_ang = R_Bᵀ (α_A⁰ − α_B⁰ − ω_B × (ω_A − ω_B))
"""

from __future__ import annotations

import numpy as np

from ftqp.control.tasks.base import Task
from ftqp.control.tasks.frame import FramePoint
from ftqp.model.kinematics import parse_axes, rotation_error


def _skew(d: np.ndarray, out: np.ndarray) -> np.ndarray:
    out[:] = 0.0
    out[0, 1], out[0, 2], out[1, 2] = -d[2], d[1], -d[0]
    out[1, 0], out[2, 0], out[2, 1] = d[2], -d[1], d[0]
    return out


class RelativeFrameTask(Task):
    """The ``relative_frame`` task (the module text): the pose of `frame` in `relative_to` on the
    `track` axes towards `target` (default: the relative pose at the start)."""

    type = "relative_frame"

    def __init__(self, name, frame: str, relative_to: str, track="position", target=None, **kw):
        super().__init__(name, **kw)
        self.frame, self.relative_to = frame, relative_to
        self.axes = parse_axes(track)
        self.has_rot = bool(np.any(self.axes >= 3))
        self.rows = len(self.axes)
        self.target = target
        self._j6 = None
        self._e = np.zeros(6)
        self._S = np.zeros((3, 3))
        self._b6 = np.zeros(6)

    def bind(self, wb, default_gain, dt=None):
        super().bind(wb, default_gain, dt)
        self.a = FramePoint(wb, self.frame)
        self.b = FramePoint(wb, self.relative_to)
        self._j6 = np.zeros((6, wb.nv))

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of `frame` in the coordinates of `relative_to`."""
        RB = self.b.R()
        return RB.T @ (self.a.pos - self.b.pos), RB.T @ self.a.R()

    def reset(self, q0):
        if self.target is None:
            self.target = self.pose()
        elif self.target[1] is None:
            self.target = (np.asarray(self.target[0], dtype=float), self.pose()[1])

    def update(self, q, t):
        ja, jb = self.a.jacobian(), self.b.jacobian()
        RB = self.b.R()
        d = self.a.pos - self.b.pos
        S = _skew(d, self._S)
        j6 = self._j6
        j6[:3] = RB.T @ (ja[:3] - jb[:3] + S @ jb[3:])
        j6[3:] = RB.T @ (ja[3:] - jb[3:])
        p, R = self.pose()
        pd, Rd = self.target
        e = self._e
        e[:3] = pd - p
        e[3:] = rotation_error(Rd, R) if self.has_rot else 0.0
        ax = self.axes
        self.J[:] = j6[ax]
        self.v[:] = self.K * e[ax]
        self.e[:] = e[ax]
        pa, ra = ax[ax < 3], ax[ax >= 3]
        self.position_error = float(np.linalg.norm(e[pa])) if pa.size else 0.0
        self.rotation_error = float(np.linalg.norm(e[ra])) if ra.size else 0.0

    def drift(self, terms):
        from ftqp.control.acceleration.dynamics import cross

        a, b = self.a, self.b
        ba, bb = a.body, b.body
        RB = b.R()
        d = a.pos - b.pos
        wa, wb = terms.omega(ba), terms.omega(bb)
        dd = terms.point_vel(ba, a.pos) - terms.point_vel(bb, b.pos)
        lin = terms.point_acc(ba, a.pos) - terms.point_acc(bb, b.pos)
        lin -= cross(terms.ang_acc(bb), d) + 2.0 * cross(wb, dd) - cross(wb, cross(wb, d))
        ang = terms.ang_acc(ba) - terms.ang_acc(bb) - cross(wb, wa - wb)
        j6 = self._b6
        j6[:3] = RB.T @ lin
        j6[3:] = RB.T @ ang
        self.jdv[:] = j6[self.axes]


__all__ = ["RelativeFrameTask"]
