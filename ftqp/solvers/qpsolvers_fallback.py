"""The ``qpsolvers fallback`` backend: any other qpsolvers backend through ``qpsolvers.solve_problem`` (a new problem each call)."""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.solvers.base import Backend, SolverFailed


class QpsolversBackend(Backend):
    """Any other qpsolvers backend (a new problem each call; for comparison, not speed)."""

    tol = 1e-7

    def __init__(self, name: str, n: int, m: int):
        import qpsolvers

        self.name = name
        self.n, self.m = n, m
        self._qpsolvers = qpsolvers

    def _init_args(self) -> tuple:
        return (self.name, self.n, self.m)

    def solve(self, qp: StepQP) -> np.ndarray | None:
        qs = self._qpsolvers
        problem = qs.Problem(qp.H, qp.c, None, None, qp.A, qp.b, qp.lb, qp.ub)
        try:
            sol = qs.solve_problem(problem, solver=self.name)
        except Exception as exc:  # qpsolvers backends raise their own types
            raise SolverFailed(f"{self.name} raised {type(exc).__name__}: {exc}", qp.copy()) from exc
        if not sol.found or sol.x is None:
            return None
        return np.array(sol.x, dtype=float)
