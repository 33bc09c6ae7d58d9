"""QP backends with inequality rows, for the whole-body step (:class:`ftqp.control.qp.WholeBodyQP`).

minimise ½xᵀHx + cᵀx  s.t.  A x = b,  G x ≤ h,  lb ≤ x ≤ ub.  Every backend returns x or ``None``
(infeasible, or not converged); a solver that fails outright raises
:class:`ftqp.solvers.base.SolverFailed`.

* ``daqp`` — one ``daqp.Model`` kept across calls (workspace set up once, data updated, the last
  working set as the start) on kept buffers: the bounds as DAQP's simple bounds, ``[A; G]`` as
  general rows (equalities by ``sense``, inequalities with an open lower side);
* ``quadprog`` — ``solve_qp`` with ``C = [Aᵀ, −Gᵀ, I, −I]`` (``meq = m``; infinite bounds left out);
* ``proxqp`` — one ProxSuite dense QP object per problem shape, kept: ``update`` and a warm
  start, a fresh ``init`` when the warm solve does not reach "solved";
* ``osqp``, ``piqp``, ``clarabel`` and any other qpsolvers backend — through
  ``qpsolvers.solve_problem`` (a new problem each call: for comparison, not speed; the arm
  backends of :mod:`ftqp.solvers.registry` keep their solver objects).

``tests/test_wholebody_solvers.py`` checks each installed backend against daqp.
"""

from __future__ import annotations

import math

import numpy as np

from ftqp.control.qp import WholeBodyQP
from ftqp.solvers.base import SolverFailed
from ftqp.solvers.registry import SolverNotFound, available_solvers

#: DAQP's "no bound" (its own default infinity)
_DAQP_INF = 1e30


class InequalityBackend:
    """Base class of the whole-body QP's backends: :meth:`solve` returns x or None (the module
    text)."""

    name = "?"
    tol = 1e-9

    def solve(self, qp: WholeBodyQP) -> np.ndarray | None:  # pragma: no cover - interface
        """The minimiser of `qp`, or None (infeasible, or not converged)."""
        raise NotImplementedError


class DaqpInequality(InequalityBackend):
    """DAQP through one ``daqp.Model`` kept across calls: its workspace is set up once per problem
    shape and each call updates the data (``H`` only when it changed) and solves, starting from
    the previous call's working set. After a failed solve the next one starts cold. The optimum
    of these strictly convex QPs is unique, so the warm start changes the path, not the answer:
    ``tests/solvers/test_daqp_model.py`` checks it against ``daqp.solve`` (a fresh workspace)."""

    name = "daqp"

    def __init__(self):
        import daqp

        self._daqp = daqp
        self._shape = None
        self._model = None
        self._cold = True
        self._h_dirty = True

    def __getstate__(self):
        # copies and pickles: the buffers, not DAQP's workspace (the copy sets up its own, cold)
        state = self.__dict__.copy()
        state.update(_daqp=None, _model=None, _cold=True, _h_dirty=True)
        return state

    def __setstate__(self, state):
        import daqp

        self.__dict__.update(state)
        self._daqp = daqp

    def prepare(self, n: int, m: int, p: int) -> None:
        """Buffers (and a new workspace at the next solve) for problems of n variables, m equality
        and p inequality rows; a no-op for the shape already prepared."""
        if self._shape == (n, m, p):
            return
        self._shape = (n, m, p)
        self._model = None
        self.M = np.zeros((m + p, n))
        self.bu = np.zeros(n + m + p)
        self.bl = np.zeros(n + m + p)
        self.sense = np.zeros(n + m + p, dtype=np.int32)
        self.sense[n : n + m] = 5  # equality rows
        self.bl[n + m :] = -_DAQP_INF

    def load(self, qp: WholeBodyQP) -> None:
        """Copy `qp` into the buffers: the bounds as DAQP's simple bounds, [A; G] as its rows."""
        n, m, p = qp.n, qp.m, qp.p
        self.prepare(n, m, p)
        M, bu, bl = self.M, self.bu, self.bl
        M[:m] = qp.A
        M[m:] = qp.G
        np.clip(qp.ub, -_DAQP_INF, _DAQP_INF, out=bu[:n])
        np.clip(qp.lb, -_DAQP_INF, _DAQP_INF, out=bl[:n])
        bu[n : n + m] = qp.b
        bl[n : n + m] = qp.b
        bu[n + m :] = qp.h

    def solve(self, qp: WholeBodyQP) -> np.ndarray | None:
        self.load(qp)
        x = self.solve_loaded(qp.H, qp.c, True)
        self._h_dirty = True  # the next solve_loaded must not assume the H of a compiled build
        return x

    def solve_loaded(self, H: np.ndarray, c: np.ndarray, h_changed: bool = True) -> np.ndarray | None:
        """Solve with cost (H, c) and the constraints in the buffers (:meth:`load`, or the
        compiled assembly); `h_changed` False reuses the factorisation of the last H (only when H
        is exactly the last one)."""
        mdl = self._model
        h_changed = h_changed or self._h_dirty
        self._h_dirty = False
        if mdl is None:
            mdl = self._daqp.Model()
            flag, _ = mdl.setup(H, c, self.M, self.bu, self.bl, self.sense)
            settings = mdl.settings
            settings["primal_tol"] = 1e-9
            mdl.settings = settings
            if flag < 0:  # e.g. H not positive definite: no workspace
                return None
            self._model = mdl
        else:
            A = self.M if self.M.shape[0] else None  # daqp's update refuses an empty A
            if self._cold:
                mdl.update(H=H, f=c, A=A, bupper=self.bu, blower=self.bl, sense=self.sense)
            elif h_changed:
                mdl.update(H=H, f=c, A=A, bupper=self.bu, blower=self.bl)
            else:
                mdl.update(f=c, A=A, bupper=self.bu, blower=self.bl)
        x, _, flag, _ = mdl.solve()
        self._cold = flag < 1
        if flag < 1:
            return None
        return x  # a new array on every solve (DAQP's own; not reused)


class QuadprogInequality(InequalityBackend):
    """quadprog's ``solve_qp`` on the stacked rows ``C = [Aᵀ, −Gᵀ, I, −I]`` (the module text)."""

    name = "quadprog"

    def __init__(self):
        import quadprog

        self._solve = quadprog.solve_qp

    def solve(self, qp: WholeBodyQP) -> np.ndarray | None:
        n = qp.n
        eye = np.eye(n)
        C = np.hstack([qp.A.T, -qp.G.T, eye, -eye])
        d = np.concatenate([qp.b, -qp.h, qp.lb, -qp.ub])
        keep = np.isfinite(d)
        try:
            return self._solve(qp.H, -qp.c, C[:, keep], d[keep], qp.m)[0]
        except ValueError as exc:
            if "no solution" in str(exc):
                return None
            raise SolverFailed(f"quadprog raised ValueError: {exc}") from exc


class QpsolversInequality(InequalityBackend):
    """Any other solver qpsolvers knows, by `name`, through ``qpsolvers.solve_problem``."""

    tol = 1e-7

    def __init__(self, name: str):
        import qpsolvers

        self.name = name
        self._qpsolvers = qpsolvers

    def __reduce__(self):
        return (QpsolversInequality, (self.name,))

    def solve(self, qp: WholeBodyQP) -> np.ndarray | None:
        qs = self._qpsolvers
        G, h = (qp.G, qp.h) if qp.p else (None, None)
        A, b = (qp.A, qp.b) if qp.m else (None, None)
        problem = qs.Problem(qp.H, qp.c, G, h, A, b, qp.lb, qp.ub)
        opts = {"proxqp": {"eps_abs": 1e-10}, "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polish": True}}
        try:
            sol = qs.solve_problem(problem, solver=self.name, **opts.get(self.name, {}))
        except Exception as exc:  # qpsolvers backends raise their own types
            raise SolverFailed(f"{self.name} raised {type(exc).__name__}: {exc}") from exc
        if not sol.found or sol.x is None or not math.isfinite(float(np.sum(sol.x))):
            return None
        return np.array(sol.x, dtype=float)


class ProxqpInequality(InequalityBackend):
    """ProxSuite's dense QP object kept across calls (one per problem shape): ``init`` once, then
    ``update`` and a solve warm-started from the last result; a warm solve that does not reach
    "solved" (or follows a failed one) is solved again from a fresh ``init``, which decides. The
    box enters as ProxSuite's own box constraints, G as its inequality rows (open lower side)."""

    name = "proxqp"
    tol = 1e-7

    def __init__(self):
        import proxsuite

        self._proxsuite = proxsuite
        self._shape = None
        self._solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        self._warm_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._cold_guess = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        #: solves answered by the warm-started update (the rest by a fresh init)
        self.warm_solves = 0

    def __reduce__(self):
        return (ProxqpInequality, ())  # copies and pickles: a fresh object (its first solve inits)

    def _setup(self, n: int, m: int, p: int) -> None:
        self._shape = (n, m, p)
        self.qp = self._proxsuite.proxqp.dense.QP(n, m, p, True)
        st = self.qp.settings
        st.eps_abs = 1e-10
        st.eps_rel = 0.0
        st.verbose = False
        st.max_iter = 2000
        self.lower = np.full(p, -1e20)
        self.warm = False

    def _args(self, qp: WholeBodyQP):
        A, b = (qp.A, qp.b) if qp.m else (None, None)
        C, u, lo = (qp.G, qp.h, self.lower) if qp.p else (None, None, None)
        return qp.H, qp.c, A, b, C, lo, u, qp.lb, qp.ub

    def solve(self, qp: WholeBodyQP) -> np.ndarray | None:
        shape = (qp.n, qp.m, qp.p)
        if self._shape != shape:
            self._setup(*shape)
        solver = self.qp
        try:
            if self.warm:
                solver.update(*self._args(qp), update_preconditioner=False)
                solver.solve()
                if solver.results.info.status == self._solved:
                    self.warm_solves += 1
                    return solver.results.x.copy()
            solver.settings.initial_guess = self._cold_guess
            solver.init(*self._args(qp))
            solver.solve()
            solver.settings.initial_guess = self._warm_guess
        except Exception as exc:  # ProxSuite raises its own types (e.g. on a bad shape)
            self._shape = None
            raise SolverFailed(f"proxqp raised {type(exc).__name__}: {exc}") from exc
        self.warm = solver.results.info.status == self._solved
        if not self.warm:
            return None
        return solver.results.x.copy()


def make_inequality_backend(name: str) -> InequalityBackend:
    """A backend for :class:`WholeBodyQP` by solver name; :class:`SolverNotFound` if not installed."""
    installed = available_solvers()
    if name not in installed:
        raise SolverNotFound(f"QP solver '{name}' is not installed; installed: {', '.join(installed) or 'none'}")
    if name == "daqp":
        return DaqpInequality()
    if name == "quadprog":
        return QuadprogInequality()
    if name == "proxqp":
        return ProxqpInequality()
    return QpsolversInequality(name)


__all__ = [
    "DaqpInequality",
    "InequalityBackend",
    "ProxqpInequality",
    "QpsolversInequality",
    "QuadprogInequality",
    "make_inequality_backend",
]
