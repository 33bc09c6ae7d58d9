"""The ``piqp`` backend: a PIQP dense solver with the bounds as ``x_l``/``x_u``, ``setup`` once then ``update``
(interior point: no warm start).
"""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.solvers.base import Backend, SolverFailed


class PiqpBackend(Backend):
    """A PIQP dense solver: bounds as ``x_l``/``x_u``, ``setup`` once, ``update`` each step."""

    name = "piqp"
    tol = 1e-9
    stateful = True  # set up once, then updated: the result depends on the setup's data (~1e-14)

    def __init__(self, n: int, m: int):
        import piqp

        self.n, self.m = n, m
        self.solver = piqp.DenseSolver()
        st = self.solver.settings
        st.verbose = False
        st.eps_abs = 1e-10
        st.eps_rel = 1e-12
        st.eps_duality_gap_abs = 1e-12
        st.eps_duality_gap_rel = 1e-12
        st.max_iter = 100
        self._solved = piqp.PIQP_SOLVED
        # PIQP takes Fortran-ordered matrices (anything else is converted on every call)
        self.H = np.zeros((n, n), order="F")
        self.A = np.zeros((m, n), order="F")
        self.ready = False

    def solve(self, qp: StepQP) -> np.ndarray | None:
        self.H[:] = qp.H
        self.A[:] = qp.A
        s = self.solver
        try:
            if self.ready:
                s.update(self.H, qp.c, self.A, qp.b, None, None, None, qp.lb, qp.ub)
            else:
                s.setup(self.H, qp.c, self.A, qp.b, None, None, None, qp.lb, qp.ub)
                self.ready = True
            status = s.solve()
        except Exception as exc:
            self.ready = False  # set up afresh next time
            raise SolverFailed(f"piqp raised {type(exc).__name__}: {exc}", qp.copy()) from exc
        if status != self._solved:
            return None
        return np.array(s.result.x, dtype=float)
