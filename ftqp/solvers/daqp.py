"""The ``daqp`` backend: DAQP called directly on kept buffers (bounds as simple bounds, equalities by ``sense``);
each solve starts cold — on these small problems it takes ~4 µs. The solution returned is DAQP's own
new array (not copied, not reused by the next solve).
"""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.solvers.base import Backend


class DaqpBackend(Backend):
    """The arm step's QP with DAQP (the default solver), driven directly (the module text)."""

    name = "daqp"

    def __init__(self, n: int, m: int):
        import daqp

        self._solve = daqp.solve
        self.bu = np.zeros(n + m)
        self.bl = np.zeros(n + m)
        self.sense = np.zeros(n + m, dtype=np.int32)
        self.sense[n:] = 5  # equality rows
        self.n, self.m = n, m

    def solve(self, qp: StepQP) -> np.ndarray | None:
        n = self.n
        self.bu[:n] = qp.ub
        self.bl[:n] = qp.lb
        self.bu[n:] = qp.b
        self.bl[n:] = qp.b
        x, _, flag, _ = self._solve(qp.H, qp.c, qp.A, self.bu, self.bl, self.sense, primal_tol=1e-9)
        if flag < 1:
            return None
        # daqp.solve returns a new float64 array each call (over its own buffer, not shared with the next
        # call's), so it is handed on as is: no copy. It must stay fresh: QPController.step returns it to
        # the caller, who may keep it across steps (a buffer of this backend would change under them).
        return np.asarray(x, dtype=float)
