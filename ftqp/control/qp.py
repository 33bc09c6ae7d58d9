"""The control-step QP as a typed value, built apart from solving it (``math.md`` §5).

One class, :class:`WholeBodyQP` (H, c, A, b, G, h, lb, ub); the arm's step is the same value with
no inequality rows, :class:`StepQP`::

    minimise    ½ q̇ᵀ H q̇ + cᵀ q̇
    subject to  A q̇ = b              (A = J, b = ẋ_d + K (x_d − x): tracking, hard)
                lb ≤ q̇ ≤ ub          (rate caps and joint limits, as bounds)

with lb = max(−cap, (q_min − q)/dt), ub = min(cap, (q_max − q)/dt). The compiled kernel
:func:`ftqp.measures.kernels.assemble` fills it in place each step.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np


class Residuals(NamedTuple):
    """How far a candidate solution is from feasible (0 where it is)."""

    eq: float  #: max |A x − b|
    ineq: float  #: max (G x − h)⁺ (0 without inequality rows)
    bounds: float  #: max bound violation


@dataclass(eq=False)
class WholeBodyQP:
    """The whole-body step QP as a value, built apart from solving it (issue 7 §3)::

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
        """A problem of n variables, m equality and p inequality rows: H = 1, the rest zero, bounds open."""
        return cls(
            np.eye(n), np.zeros(n), np.zeros((m, n)), np.zeros(m), np.zeros((p, n)), np.zeros(p),
            np.full(n, -np.inf), np.full(n, np.inf),
        )  # fmt: skip

    @property
    def n(self) -> int:
        """Number of variables."""
        return self.c.shape[0]

    @property
    def m(self) -> int:
        """Number of equality rows."""
        return self.b.shape[0]

    @property
    def p(self) -> int:
        """Number of inequality rows."""
        return self.h.shape[0]

    def copy(self):
        """A snapshot: the same class, every array copied."""
        out = copy.copy(self)
        for f in fields(WholeBodyQP):
            setattr(out, f.name, getattr(self, f.name).copy())
        return out

    def residuals(self, x: np.ndarray) -> Residuals:
        """(max |A x − b|, max (G x − h)⁺, max bound violation) of a candidate solution."""
        eq = float(np.max(np.abs(self.A @ x - self.b))) if self.m else 0.0
        ineq = float(max(np.max(self.G @ x - self.h), 0.0)) if self.p else 0.0
        viol = float(max(np.max(self.lb - x), np.max(x - self.ub), 0.0)) if self.n else 0.0
        return Residuals(eq, ineq, viol)


class StepQP(WholeBodyQP):
    """The arm's step QP (a frame task, :class:`ftqp.control.controllers.Controller`): a
    :class:`WholeBodyQP` with no inequality rows (``G`` is 0 × n). The controller owns the arrays
    and :func:`ftqp.measures.kernels.assemble` overwrites them each step; the arm's backends
    (:mod:`ftqp.solvers`) read H, c, A, b, lb, ub."""

    def __init__(self, H: np.ndarray, c: np.ndarray, A: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray):
        n = c.shape[0]
        super().__init__(H, c, A, b, np.zeros((0, n)), np.zeros(0), lb, ub)

    @classmethod
    def empty(cls, n: int, m: int) -> StepQP:
        """A problem of n variables and m equality rows: H = 1, the rest zero, bounds open."""
        return cls(np.eye(n), np.zeros(n), np.zeros((m, n)), np.zeros(m), np.full(n, -np.inf), np.full(n, np.inf))
