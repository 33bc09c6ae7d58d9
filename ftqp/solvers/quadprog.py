"""The ``quadprog`` backend: ``solve_qp`` on a preallocated constraint matrix ``[Aᵀ, I, −I]`` with ``meq = m``
(quadprog has no bounds; Goldfarb–Idnani keeps no state between calls, so no warm start).
Infinite bounds are left out of the constraint columns.
"""

from __future__ import annotations

import math

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.solvers.base import Backend, SolverFailed


class QuadprogBackend(Backend):
    """quadprog's Goldfarb–Idnani dual active set: ``Cᵀx ≥ d`` with the first ``m`` columns of
    ``C = [Aᵀ, I, −I]`` as equalities, ``d = [b, lb, −ub]``, both preallocated."""

    name = "quadprog"
    tol = 1e-10  # an active-set method: exact up to rounding

    def __init__(self, n: int, m: int):
        import quadprog

        self._solve = quadprog.solve_qp
        self.n, self.m = n, m
        # Fortran order: quadprog's routine is Fortran; the columns Aᵀ are then contiguous
        self.C = np.zeros((n, m + 2 * n), order="F")
        self.C[:, m : m + n] = np.eye(n)
        self.C[:, m + n :] = -np.eye(n)
        self.d = np.zeros(m + 2 * n)
        self.a = np.zeros(n)

    def solve(self, qp: StepQP) -> np.ndarray | None:
        n, m = self.n, self.m
        C, d = self.C, self.d
        C[:, :m] = qp.A.T
        d[:m] = qp.b
        d[m : m + n] = qp.lb
        np.negative(qp.ub, out=d[m + n :])
        np.negative(qp.c, out=self.a)
        if not math.isfinite(d @ d):  # quadprog takes no infinite bound: leave those columns out
            keep = np.isfinite(d)
            keep[:m] = True
            C, d = C[:, keep], d[keep]
        try:
            x = self._solve(qp.H, self.a, C, d, m)[0]
        except ValueError as exc:
            if "no solution" in str(exc):  # "constraints are inconsistent, no solution"
                return None
            raise SolverFailed(f"quadprog raised ValueError: {exc}", qp.copy()) from exc
        except Exception as exc:
            raise SolverFailed(f"quadprog raised {type(exc).__name__}: {exc}", qp.copy()) from exc
        return x
