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
