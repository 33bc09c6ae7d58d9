"""The largest common scale s ∈ [0, 1] of the hard tasks on an infeasible step (issue 7 §4; the
acceleration level, issue 14 §1): one solver for both controller levels.

The step QP's equality rows are split at ``mc``: the first ``mc`` (contacts, the floating base's
dynamics, braked joints) are never scaled; the rest, A_o x = b_o, are b_o = b_s + b_f, the
commanded part b_s scaled and the fixed part b_f kept (velocity level: b_f = 0, the task rates
J_o u = s v_o; acceleration level: b_f = −K_d J v − J̇v, the braking part)::

    stage 1:  maximise s over (x, s):  A_c x = b_c,  A_o x = s b_s + b_f,  G x ≤ h,  lb ≤ x ≤ ub
              (minimise ½ε‖y‖² + ½s² − s over y = x/σ: σ = 1, ε = 1e-9, then σ the largest
              finite bound and ε = 1e-7 when the solver declines the first)
    stage 2:  the step QP with b_o = s b_s + b_f (stage 1's x when stage 2 fails).

s is shrunk by 1e-9 (relative) so that stage 2 is strictly inside what stage 1 proved feasible.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ftqp.control.qp import WholeBodyQP


class HardTaskScaler:
    """Stage 1 and 2 of the module text, the stage-1 QP and b's copy allocated once per shape."""

    def __init__(self):
        self._sp: WholeBodyQP | None = None
        self._b_full: np.ndarray | None = None

    def __getstate__(self):
        return {"_sp": None, "_b_full": None}

    def __setstate__(self, state):
        self.__dict__.update(state)

    def solve(
        self,
        qp: WholeBodyQP,
        mc: int,
        bfix: np.ndarray | None,
        backend,
        stage1_backend,
        ok: Callable[[WholeBodyQP, np.ndarray | None], bool],
    ) -> tuple[np.ndarray | None, float, bool]:
        """(x or None, s, stage 2 failed) for ``qp`` with ``qp.b[mc:]`` = b_s + b_f and `bfix` = b_f
        (None: 0). `ok(qp, x)` accepts a candidate; `backend` solves stage 2, `stage1_backend`
        stage 1. (None, 0, False) when stage 1 is infeasible even at s = 0."""
        n, m = qp.n, qp.m
        finite = np.concatenate([qp.lb[np.isfinite(qp.lb)], qp.ub[np.isfinite(qp.ub)]])
        big = max(1.0, float(np.max(np.abs(finite)))) if finite.size else 1.0
        sp = self._sp
        if sp is None or (sp.n, sp.m, sp.p) != (n + 1, m, qp.p):
            sp = self._sp = WholeBodyQP.empty(n + 1, m, qp.p)
            self._b_full = np.zeros(m)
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
            sp.b[:mc] = qp.b[:mc]
            if bfix is None:
                sp.b[mc:] = 0.0
                sp.A[mc:, n] = -qp.b[mc:]
            else:
                sp.b[mc:] = bfix
                sp.A[mc:, n] = -(qp.b[mc:] - bfix)
            sp.G[:, :n] = sigma * qp.G
            sp.h[:] = qp.h
            sp.lb[:n], sp.ub[:n] = qp.lb / sigma, qp.ub / sigma
            sp.lb[n], sp.ub[n] = 0.0, 1.0
            y = stage1_backend.solve(sp)
            if ok(sp, y):
                break
            y = None
        if y is None:
            return None, 0.0, False
        s = float(np.clip(y[n], 0.0, 1.0)) * (1.0 - 1e-9)
        b_full = self._b_full
        b_full[:] = qp.b
        failed = False
        try:
            if bfix is None:
                qp.b[mc:] *= s
            else:
                qp.b[mc:] = s * (b_full[mc:] - bfix) + bfix
            x = backend.solve(qp)
            if not ok(qp, x):
                failed = True
                x = y[:n] * sigma
        finally:
            qp.b[:] = b_full
        return x, s, failed


__all__ = ["HardTaskScaler"]
