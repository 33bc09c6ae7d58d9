"""Priorities on an infeasible acceleration step (issue 14 §1, as at velocity level, issue 7 §4).

The first ``mc`` equality rows (floating-base dynamics, contacts, locked joints) are never
scaled; the other hard tasks' right-hand sides are scaled by the largest common s ∈ [0, 1]:

    stage 1:  maximise s over (x, s):  A_c x = b_c,  A_o x = s b_o,  G x ≤ h,  lb ≤ x ≤ ub
              (minimise ½ε‖y‖² + ½s² − s over y = x/σ: σ = 1, ε = 1e-9, then σ the largest
              finite bound and ε = 1e-7 when the solver declines the first)
    stage 2:  the step QP with b_o scaled by that s (stage 1's x when stage 2 fails).

Stage 1 infeasible even at s = 0: the step is **stuck** (recorded by the controller, never an
exception).
"""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import WholeBodyQP


def acceptable(qp: WholeBodyQP, x, tol: float) -> bool:
    if x is None or not np.all(np.isfinite(x)):
        return False
    eq, ineq, viol = qp.residuals(x)
    scale = 1.0 + (float(np.max(np.abs(qp.b))) if qp.m else 0.0) + (float(np.max(np.abs(qp.h))) if qp.p else 0.0)
    return eq <= tol * scale and ineq <= tol * scale and viol <= tol * scale


class Scaler:
    """Stage 1 and 2 of the module text, with a stage-1 QP allocated once per shape."""

    def __init__(self):
        self._sp: WholeBodyQP | None = None

    def __getstate__(self):
        return {"_sp": None}

    def solve(self, qp: WholeBodyQP, mc: int, backend, stage1_backend, tol: float):
        """(x or None, s, stage-2 failed)."""
        n, m = qp.n, qp.m
        finite = np.concatenate([qp.lb[np.isfinite(qp.lb)], qp.ub[np.isfinite(qp.ub)]])
        big = max(1.0, float(np.max(np.abs(finite)))) if finite.size else 1.0
        sp = self._sp
        if sp is None or (sp.n, sp.m, sp.p) != (n + 1, m, qp.p):
            sp = self._sp = WholeBodyQP.empty(n + 1, m, qp.p)
        y = None
        sigma = 1.0
        for sigma, eps in ((1.0, 1e-9), (big, 1e-7)):
            sp.H[:] = 0.0
            sp.H[np.arange(n), np.arange(n)] = eps
            sp.H[n, n] = 1.0
            sp.c[:] = 0.0
            sp.c[n] = -1.0
            sp.A[:, :n] = sigma * qp.A
            sp.A[:, n] = 0.0
            sp.b[:] = 0.0
            sp.b[:mc] = qp.b[:mc]
            sp.A[mc:, n] = -qp.b[mc:]
            sp.G[:, :n] = sigma * qp.G
            sp.h[:] = qp.h
            sp.lb[:n], sp.ub[:n] = qp.lb / sigma, qp.ub / sigma
            sp.lb[n], sp.ub[n] = 0.0, 1.0
            y = stage1_backend.solve(sp)
            if acceptable(sp, y, tol):
                break
            y = None
        if y is None:
            return None, 0.0, False
        s = float(np.clip(y[n], 0.0, 1.0)) * (1.0 - 1e-9)
        b_full = qp.b.copy()
        failed = False
        try:
            qp.b[mc:] *= s
            x = backend.solve(qp)
            if not acceptable(qp, x, tol):
                failed = True
                x = y[:n] * sigma
        finally:
            qp.b[:] = b_full
        return x, s, failed


__all__ = ["Scaler", "acceptable"]
