"""The control-step QP as a typed value, built apart from solving it (``math.md`` §5).

minimise    ½ q̇ᵀ H q̇ + cᵀ q̇
subject to  A q̇ = b              (A = J, b = ẋ_d + K (x_d − x): tracking, hard)
            lb ≤ q̇ ≤ ub          (rate caps and joint limits, as bounds)

with lb = max(−cap, (q_min − q)/dt), ub = min(cap, (q_max − q)/dt). The compiled kernel
:func:`ftqp.measures.kernels.assemble` fills it in place each step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(eq=False)
class StepQP:
    """One control step's QP; arrays are owned by the controller and overwritten each step."""

    H: np.ndarray  # (n, n)
    c: np.ndarray  # (n,)
    A: np.ndarray  # (m, n)
    b: np.ndarray  # (m,)
    lb: np.ndarray  # (n,)
    ub: np.ndarray  # (n,)

    @classmethod
    def empty(cls, n: int, m: int) -> StepQP:
        return cls(np.eye(n), np.zeros(n), np.zeros((m, n)), np.zeros(m), np.full(n, -np.inf), np.full(n, np.inf))

    @property
    def n(self) -> int:
        return self.c.shape[0]

    @property
    def m(self) -> int:
        return self.b.shape[0]

    def copy(self) -> StepQP:
        return StepQP(self.H.copy(), self.c.copy(), self.A.copy(), self.b.copy(), self.lb.copy(), self.ub.copy())

    def residuals(self, x: np.ndarray) -> tuple[float, float]:
        """(max |A x − b|, max bound violation) of a candidate solution."""
        eq = float(np.max(np.abs(self.A @ x - self.b))) if self.m else 0.0
        viol = float(max(np.max(self.lb - x), np.max(x - self.ub), 0.0))
        return eq, viol


@dataclass(eq=False)
class WholeBodyQP:
    """The whole-body step QP as a value, built apart from solving it (issue 7 §3):

    minimise    ½ uᵀ H u + cᵀ u
    subject to  A u = b         (hard task rows, contacts first)
                G u ≤ h         (inequality limits, e.g. ``com_support``)
                lb ≤ u ≤ ub     (joint position limits, rate caps, base velocity limit)

    ``u`` is the velocity variable of :mod:`ftqp.control.wholebody` (MuJoCo's qvel with the free
    joint's linear part expressed in the base frame). Arrays are owned by the builder and
    overwritten each step; :meth:`copy` takes a snapshot.
    """

    H: np.ndarray  # (n, n)
    c: np.ndarray  # (n,)
    A: np.ndarray  # (m, n)
    b: np.ndarray  # (m,)
    G: np.ndarray  # (p, n)
    h: np.ndarray  # (p,)
    lb: np.ndarray  # (n,)
    ub: np.ndarray  # (n,)

    @classmethod
    def empty(cls, n: int, m: int, p: int = 0) -> WholeBodyQP:
        return cls(
            np.eye(n), np.zeros(n), np.zeros((m, n)), np.zeros(m), np.zeros((p, n)), np.zeros(p),
            np.full(n, -np.inf), np.full(n, np.inf),
        )  # fmt: skip

    @property
    def n(self) -> int:
        return self.c.shape[0]

    @property
    def m(self) -> int:
        return self.b.shape[0]

    @property
    def p(self) -> int:
        return self.h.shape[0]

    def copy(self) -> WholeBodyQP:
        return WholeBodyQP(*(a.copy() for a in (self.H, self.c, self.A, self.b, self.G, self.h, self.lb, self.ub)))

    def residuals(self, x: np.ndarray) -> tuple[float, float, float]:
        """(max |A x − b|, max (G x − h)⁺, max bound violation) of a candidate solution."""
        eq = float(np.max(np.abs(self.A @ x - self.b))) if self.m else 0.0
        ineq = float(max(np.max(self.G @ x - self.h), 0.0)) if self.p else 0.0
        viol = float(max(np.max(self.lb - x), np.max(x - self.ub), 0.0)) if self.n else 0.0
        return eq, ineq, viol
