"""The ``proxqp`` backend: a ProxSuite dense QP object with box constraints, ``init`` once then ``update``,
warm-started (a step the warm start misses is solved again from a fresh ``init``).
"""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.solvers.base import Backend


class ProxqpBackend(Backend):
    """The arm step's QP with ProxQP, one solver object kept and warm-started (the module text)."""

    name = "proxqp"
    stateful = True  # warm start, preconditioner of the last cold init

    def __init__(self, n: int, m: int):
        import proxsuite

        self.n, self.m = n, m
        self.qp = proxsuite.proxqp.dense.QP(n, m, 0, True)
        self.qp.settings.eps_abs = 1e-10
        self.qp.settings.eps_rel = 0.0
        self.qp.settings.verbose = False
        # an infeasible step otherwise spins through ~10^4 outer × 1500 inner iterations (~1 s)
        self.qp.settings.max_iter = 500
        self.qp.settings.max_iter_in = 100
        self.initialised = False
        self._solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        self._warm = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._cold = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS

    def solve(self, qp: StepQP) -> np.ndarray | None:
        if self.initialised:
            self.qp.update(qp.H, qp.c, qp.A, qp.b, None, None, None, qp.lb, qp.ub, update_preconditioner=False)
            self.qp.solve()
            if self.qp.results.info.status == self._solved:
                return self.qp.results.x.copy()
            # Warm-started (and preconditioned for an earlier step), ProxQP can miss a solvable
            # step (max iterations, or "infeasible" after an infeasible one): decide afresh.
        settings = self.qp.settings
        settings.initial_guess = self._cold
        self.qp.init(qp.H, qp.c, qp.A, qp.b, None, None, None, qp.lb, qp.ub)
        self.qp.solve()
        # warm start from the previous step; only valid once a result exists (else it crashes)
        settings.initial_guess = self._warm
        self.initialised = True
        if self.qp.results.info.status != self._solved:
            return None
        return self.qp.results.x.copy()
