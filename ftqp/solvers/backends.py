"""QP backends behind one guarded registry.

Every backend takes a :class:`ftqp.control.qp.StepQP` (equality ``A x = b`` and bounds ``lb ≤ x ≤ ub``,
never as inequality rows) and returns the solution or ``None`` when the problem is infeasible or
the solver did not converge. Backends keep their buffers or solver objects between steps:

* ``daqp`` — DAQP called directly on kept buffers (bounds as simple bounds, equalities by
  ``sense``); each solve starts cold — on these small problems it takes ~4 µs;
* ``proxqp`` — a ProxSuite dense QP object with box constraints, ``init`` once then ``update``,
  warm-started (a step the warm start misses is solved again from a fresh ``init``);
* ``osqp`` — an OSQP object set up once on a fixed dense sparsity pattern, values updated in place
  (no per-step dense→sparse conversion), warm-started;
* ``quadprog`` — ``solve_qp`` on a preallocated constraint matrix ``[Aᵀ, I, −I]`` with ``meq = m``
  (quadprog has no bounds; Goldfarb–Idnani keeps no state between calls, so no warm start);
* ``piqp`` — a PIQP dense solver with the bounds as ``x_l``/``x_u``, ``setup`` once then ``update``
  (interior point: no warm start);
* ``clarabel`` — a Clarabel solver on a CSC pattern built once (``P`` upper triangle, constraints
  ``[A; I; −I]`` in a zero cone and two nonnegative-cone blocks), values refreshed by ``update``
  (interior point: no warm start);
* any other qpsolvers backend through ``qpsolvers.solve_problem`` (a new problem each call).

Infinite bounds are left out of quadprog's and clarabel's constraint rows (a change in which bounds
are finite rebuilds clarabel's pattern); the control step's bounds are finite whenever a rate cap or
joint limits are set.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable

import numpy as np

from ftqp.control.qp import StepQP
from ftqp.errors import FtqpError


class SolverNotFound(FtqpError, ValueError):
    """The named QP solver is not installed; the message lists the installed ones."""


class SolverFailed(FtqpError, RuntimeError):
    """A solver failed outright (not an infeasible step); carries the problem and the status."""

    def __init__(self, message: str, problem: StepQP | None = None, status=None):
        super().__init__(message)
        self.problem = problem
        self.status = status


def _has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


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
        raise NotImplementedError

    def reset(self) -> None:
        """Forget every earlier solve: the next one is solved as by a new backend."""
        if self.stateful:
            self.__init__(self.n, self.m)

    def __reduce__(self):
        self.reset()
        return (make_backend, (self.name, self.n, self.m))


class DaqpBackend(Backend):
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
        return np.array(x, dtype=float)


class ProxqpBackend(Backend):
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


class OsqpBackend(Backend):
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


class QpsolversBackend(Backend):
    """Any other qpsolvers backend (a new problem each call; for comparison, not speed)."""

    tol = 1e-7

    def __init__(self, name: str, n: int, m: int):
        import qpsolvers

        self.name = name
        self.n, self.m = n, m
        self._qpsolvers = qpsolvers

    def solve(self, qp: StepQP) -> np.ndarray | None:
        qs = self._qpsolvers
        problem = qs.Problem(qp.H, qp.c, None, None, qp.A, qp.b, qp.lb, qp.ub)
        try:
            sol = qs.solve_problem(problem, solver=self.name)
        except Exception as exc:  # qpsolvers backends raise their own types
            raise SolverFailed(f"{self.name} raised {type(exc).__name__}: {exc}", qp.copy()) from exc
        if not sol.found or sol.x is None:
            return None
        return np.array(sol.x, dtype=float)


_DIRECT: dict[str, tuple[str, Callable[[int, int], Backend]]] = {
    "daqp": ("daqp", DaqpBackend),
    "proxqp": ("proxsuite", ProxqpBackend),
    "osqp": ("osqp", OsqpBackend),
    "quadprog": ("quadprog", QuadprogBackend),
    "piqp": ("piqp", PiqpBackend),
    "clarabel": ("clarabel", ClarabelBackend),
}

#: preference order for the default: fastest measured first (see README, ``ftqp bench step``)
PREFERENCE = ("daqp", "quadprog", "piqp", "proxqp", "osqp", "clarabel")


def available_solvers() -> list[str]:
    """Installed QP solvers, by name."""
    import qpsolvers

    names = set(qpsolvers.available_solvers)
    names |= {k for k, (mod, _) in _DIRECT.items() if _has(mod)}
    ordered = [s for s in PREFERENCE if s in names]
    return ordered + sorted(names - set(ordered))


def chosen_solvers(names=None) -> list[str]:
    """`names` as a list (default: every installed solver); an :class:`~ftqp.errors.InputError`
    listing the installed ones when some are not installed."""
    from ftqp.errors import InputError

    installed = available_solvers()
    names = list(installed if names is None else names)
    missing = [s for s in names if s not in installed]
    if missing:
        raise InputError(f"solvers not installed: {', '.join(missing)}; installed: {', '.join(installed)}")
    return names


def default_solver() -> str:
    solvers = available_solvers()
    if not solvers:
        raise SolverNotFound(
            "no QP solver is installed; pip install daqp (or: pip install 'qpsolvers[open_source_solvers]')"
        )
    return solvers[0]


def make_backend(name: str, n: int, m: int) -> Backend:
    """A backend for an n-variable, m-equality QP; raises :class:`SolverNotFound` if missing."""
    installed = available_solvers()
    if name not in installed:
        raise SolverNotFound(
            f"QP solver '{name}' is not installed; installed: {', '.join(installed) or 'none'} "
            f"(pip install 'qpsolvers[{name}]' to add it)"
        )
    if name in _DIRECT:
        return _DIRECT[name][1](n, m)
    return QpsolversBackend(name, n, m)
