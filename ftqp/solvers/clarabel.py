"""The ``clarabel`` backend: a Clarabel solver on a CSC pattern built once (``P`` upper triangle, constraints
``[A; I; −I]`` in a zero cone and two nonnegative-cone blocks), values refreshed by ``update``
(interior point: no warm start). Infinite bounds are left out of the constraint rows (a change in
which bounds are finite rebuilds the pattern).
"""

from __future__ import annotations

import math

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.solvers.base import Backend, SolverFailed


class ClarabelBackend(Backend):
    """A Clarabel solver on a fixed dense pattern: ``P`` the upper triangle of ``H``, constraint rows
    ``[A; I; −I]`` with cones (zero ``m``, nonnegative for ``x ≤ ub``, nonnegative for ``−x ≤ −lb``);
    the values are refreshed each step with ``update`` (presolve off, so updates are allowed)."""

    name = "clarabel"
    tol = 1e-9
    stateful = True  # the equilibration of the data it was built on (~1e-11)

    def __init__(self, n: int, m: int):
        import clarabel
        import scipy.sparse as sp

        self._clarabel = clarabel
        self._sp = sp
        self.n, self.m = n, m
        st = self.settings = clarabel.DefaultSettings()
        st.verbose = False
        st.presolve_enable = False  # data updates need it off
        st.chordal_decomposition_enable = False
        st.input_sparse_dropzeros = False
        # tol_feas is relative to ‖b‖ (the bounds reach ~1e3 at small dt): 1e-12 would stall as
        # InsufficientProgress; the gap, not feasibility, limits the accuracy of x
        st.tol_feas = 1e-10
        st.tol_gap_abs = 1e-12
        st.tol_gap_rel = 1e-12
        st.tol_ktratio = 1e-8
        st.max_iter = 100
        self._solved = clarabel.SolverStatus.Solved
        # P: the dense upper triangle, values gathered from H.ravel() in CSC order
        self.P = sp.triu(np.ones((n, n)), format="csc")
        self.P.sort_indices()
        rows = self.P.indices
        cols = np.repeat(np.arange(n), np.diff(self.P.indptr))
        self.p_idx = rows * n + cols
        self.p_data = np.zeros(self.p_idx.size)
        self.q = np.zeros(n)
        self.fin = np.zeros(2 * n, dtype=bool)  # which of [ub, lb] are finite this step
        self.mask = self.fin.copy()  # ... and for the current pattern
        self.all_finite = False
        self.solver = None

    def _pattern(self, qp: StepQP) -> None:
        """The constraint pattern for the bounds finite in ``self.fin``, and a solver on it with
        qp's data (once, and again only when which bounds are finite changes)."""
        sp, n, m = self._sp, self.n, self.m
        fin_u, fin_l = self.fin[:n], self.fin[n:]
        nu, nl = int(fin_u.sum()), int(fin_l.sum())
        eye = np.eye(n)
        G = np.vstack([np.ones((m, n)), eye[fin_u], -eye[fin_l]])
        self.G = sp.csc_matrix(G)
        self.G.sort_indices()
        # the A entries of the data vector: column j's first m entries, in row order
        starts = self.G.indptr[:-1]
        self.a_pos = (starts[None, :] + np.arange(m)[:, None]).ravel()  # A's C order: (r, j)
        self.g_data = self.G.data.copy()
        self.u_rows = np.flatnonzero(fin_u)
        self.l_rows = np.flatnonzero(fin_l)
        self.all_finite = bool(self.fin.all())
        self.h = np.zeros(m + nu + nl)
        self._fill(qp)
        cl = self._clarabel
        cones = [cl.ZeroConeT(m), cl.NonnegativeConeT(nu), cl.NonnegativeConeT(nl)]
        self.P.data[:] = self.p_data
        self.G.data[:] = self.g_data
        self.solver = cl.DefaultSolver(self.P, self.q, self.G, self.h, cones, self.settings)
        self.mask = self.fin.copy()

    def _fill(self, qp: StepQP) -> None:
        m = self.m
        np.take(qp.H, self.p_idx, out=self.p_data)
        self.g_data[self.a_pos] = qp.A.ravel()
        self.q[:] = qp.c
        h = self.h
        h[:m] = qp.b
        if self.all_finite:
            h[m : m + self.n] = qp.ub
            np.negative(qp.lb, out=h[m + self.n :])
        else:
            nu = self.u_rows.size
            h[m : m + nu] = qp.ub[self.u_rows]
            np.negative(qp.lb[self.l_rows], out=h[m + nu :])

    def _same_pattern(self, qp: StepQP) -> bool:
        """True if the current solver's pattern fits qp's finite bounds (else ``self.fin`` is set)."""
        if self.solver is not None and self.all_finite and math.isfinite(qp.lb @ qp.lb + qp.ub @ qp.ub):
            return True  # the usual case, checked cheaply
        n, fin = self.n, self.fin
        np.isfinite(qp.ub, out=fin[:n])
        np.isfinite(qp.lb, out=fin[n:])
        return self.solver is not None and bool(np.array_equal(fin, self.mask))

    def solve(self, qp: StepQP) -> np.ndarray | None:
        try:
            if not self._same_pattern(qp):
                self._pattern(qp)
            else:
                self._fill(qp)
                self.solver.update(P=self.p_data, q=self.q, A=self.g_data, b=self.h)
            sol = self.solver.solve()
        except Exception as exc:
            self.solver = None  # build afresh next time
            raise SolverFailed(f"clarabel raised {type(exc).__name__}: {exc}", qp.copy()) from exc
        if sol.status != self._solved:
            return None
        return np.array(sol.x, dtype=float)
