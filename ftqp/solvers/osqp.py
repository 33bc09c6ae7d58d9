"""The ``osqp`` backend: an OSQP object set up once on a fixed dense sparsity pattern, values updated in place
(no per-step dense→sparse conversion), warm-started.
"""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.solvers.base import Backend, SolverFailed


class OsqpBackend(Backend):
    """The arm step's QP with OSQP, one solver object kept and warm-started (the module text)."""

    name = "osqp"
    tol = 1e-6
    stateful = True  # warm start, scaling and rho of the setup

    def __init__(self, n: int, m: int):
        import osqp
        import scipy.sparse as sp

        self.n, self.m = n, m
        # Fixed dense patterns, set up once: P upper triangle, A = [J; I].
        self.P = sp.triu(np.ones((n, n)), format="csc")
        self.Aall = sp.csc_matrix(np.vstack([np.ones((m, n)), np.eye(n)]))
        self.Aall.sort_indices()
        rows, cols = self.P.nonzero()
        order = np.lexsort((rows, cols))
        self.p_rows, self.p_cols = rows[order], cols[order]
        arows, acols = self.Aall.nonzero()
        aorder = np.lexsort((arows, acols))
        self.a_rows, self.a_cols = arows[aorder], acols[aorder]
        self.l = np.zeros(m + n)
        self.u = np.zeros(m + n)
        self.solver = osqp.OSQP()
        self.ready = False
        self._osqp = osqp
        self._full = np.zeros((m + n, n))
        self._full[m:] = np.eye(n)

    def solve(self, qp: StepQP) -> np.ndarray | None:
        m = self.m
        self.l[:m] = qp.b
        self.u[:m] = qp.b
        self.l[m:] = qp.lb
        self.u[m:] = qp.ub
        self._full[:m] = qp.A
        px = qp.H[self.p_rows, self.p_cols]
        ax = self._full[self.a_rows, self.a_cols]
        try:
            if not self.ready:
                self.P.data[:] = px
                self.Aall.data[:] = ax
                self.solver.setup(
                    self.P, qp.c, self.Aall, self.l, self.u, verbose=False, eps_abs=1e-9, eps_rel=1e-9,
                    polishing=True, max_iter=20000,
                )  # fmt: skip
                self.ready = True
            else:
                self.solver.update(q=qp.c, l=self.l, u=self.u, Px=px, Ax=ax)
            res = self.solver.solve(raise_error=False)
        except Exception as exc:  # OSQPException on data it rejects (non-convex, lb > ub)
            if not self.ready:
                self.solver = self._osqp.OSQP()  # a failed setup leaves the object unusable
            raise SolverFailed(f"osqp raised {type(exc).__name__}: {exc}", qp.copy()) from exc
        status = getattr(res.info, "status_val", None)
        if status not in (1, 2):  # solved, solved inaccurate
            return None
        return np.asarray(res.x).copy()
