"""The backend interface every QP solver module implements, and the errors of a solve.

Every backend takes a :class:`ftqp.control.qp.StepQP` (equality ``A x = b`` and bounds ``lb ≤ x ≤ ub``,
never as inequality rows) and returns the solution or ``None`` when the problem is infeasible or
the solver did not converge. Backends keep their buffers or solver objects between steps.
"""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.errors import FtqpError


class SolverFailed(FtqpError, RuntimeError):
    """A solver failed outright (not an infeasible step); carries the problem and the status."""

    def __init__(self, message: str, problem: StepQP | None = None, status=None):
        super().__init__(message)
        self.problem = problem
        self.status = status


class Backend:
    """A QP backend for n variables and m equality rows.

    **Copies and pickles** (``copy.deepcopy``, ``pickle``) are fresh backends of the same size:
    the solver objects and buffers are rebuilt, never copied. A *stateful* backend (one whose
    result depends on earlier solves: warm starts, kept preconditioners or factorisations —
    proxqp, osqp, piqp, clarabel) is also reset to fresh when it is copied, so the original and
    the copy continue bit for bit alike; its next solve starts cold (the results of a copied run
    differ from an uncopied one only within the solver's tolerance).
    """

    name = "?"
    tol = 1e-10
    #: the result of a solve depends on earlier solves (warm start, kept scaling): reset on copy
    stateful = False
    n: int
    m: int

    def solve(self, qp: StepQP) -> np.ndarray | None:  # pragma: no cover - interface
        """The minimiser of `qp`, or None when the solver reports it infeasible or not solved."""
        raise NotImplementedError

    def reset(self) -> None:
        """Forget every earlier solve: the next one is solved as by a new backend."""
        if self.stateful:
            self.__init__(self.n, self.m)

    def _init_args(self) -> tuple:
        """The constructor's arguments (a backend of a solver of its own: n, m)."""
        return (self.n, self.m)

    def __reduce__(self):
        # a copy (pickle, deepcopy, Dask) is a new backend of the same solver and size: no solver
        # state travels (what :meth:`reset` gives)
        self.reset()
        return (type(self), self._init_args())
