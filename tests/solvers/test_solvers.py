"""Every QP backend ftqp knows (a missing one skipped, by name) on seeded random step QPs (inactive
and active bounds, infeasible) against a certified solution (the KKT point, checked: see
:func:`tests.helpers.solvers.certified_solution`; infeasibility certified by an LP), fresh and reused
with changing data (the warm-start path), and the registry's errors."""

from __future__ import annotations

import numpy as np
import pytest

from ftqp.control.qp import StepQP
from ftqp.measures import kernels
from ftqp.solvers import SolverFailed, SolverNotFound, available_solvers, backend_class, make_backend, registry
from ftqp.solvers.clarabel import ClarabelBackend
from ftqp.solvers.daqp import DaqpBackend
from ftqp.solvers.piqp import PiqpBackend
from ftqp.solvers.qpsolvers_fallback import QpsolversBackend
from ftqp.solvers.quadprog import QuadprogBackend
from tests.helpers.solvers import KNOWN, certified_infeasible, certified_solution, missing, solver_params

SOLVERS = available_solvers()
SHAPES = [(3, 2), (5, 3), (7, 6), (8, 4), (7, 3)]  # (n, m)


def random_qp(rng: np.random.Generator, n: int, m: int, kind: str) -> StepQP:
    """A step QP like the controller's: H PD, a box around 0, b reachable from inside the box
    ("inactive": a small linear term, no bound active; "active": a large one pushes onto bounds);
    "infeasible": row 0 of A x = b cannot be met anywhere in the box."""
    M = rng.standard_normal((n, n))
    H = M @ M.T / n + 0.5 * np.eye(n)
    A = rng.standard_normal((m, n))
    lb, ub = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
    b = A @ rng.uniform(0.3 * lb, 0.3 * ub)
    c = (0.05 if kind == "inactive" else 20.0) * rng.standard_normal(n)
    if kind == "infeasible":
        b[0] = np.abs(A[0]) @ np.maximum(-lb, ub) + 1.0
    return StepQP(H, c, A, b, lb, ub)


_REFERENCES: dict[bytes, np.ndarray | None] = {}


def _reference(qp: StepQP) -> np.ndarray | None:
    """The QP's certified solution (DAQP's answer gives only the active set to certify), or None
    for a QP certified infeasible."""
    key = b"".join(np.ascontiguousarray(a).tobytes() for a in (qp.H, qp.c, qp.A, qp.b, qp.lb, qp.ub))
    if key not in _REFERENCES:
        guess = DaqpBackend(qp.n, qp.m).solve(qp)
        if guess is None:
            assert certified_infeasible(qp.A, qp.b, qp.lb, qp.ub), "daqp found no solution to a feasible QP"
            _REFERENCES[key] = None
        else:
            _REFERENCES[key] = certified_solution(qp.H, qp.c, qp.A, qp.b, qp.lb, qp.ub, guess)
    return _REFERENCES[key]


def _n_active(qp: StepQP, x: np.ndarray) -> int:
    return int(np.sum((x <= qp.lb + 1e-9) | (x >= qp.ub - 1e-9)))


def _cases(seed: int = 7, per_shape: int = 3) -> list[tuple[str, StepQP]]:
    rng = np.random.default_rng(seed)
    kinds = ("inactive", "active", "infeasible")
    return [(k, random_qp(rng, n, m, k)) for k in kinds for n, m in SHAPES for _ in range(per_shape)]


CASES = _cases()


def test_the_cases_are_what_they_claim():
    active = []
    for kind, qp in CASES:
        x = _reference(qp)
        if kind == "infeasible":
            assert x is None
            continue
        assert x is not None
        if kind == "inactive":
            assert _n_active(qp, x) == 0
        else:
            active.append(_n_active(qp, x))
    assert sum(a > 0 for a in active) >= 0.8 * len(active), active  # (a push can miss the bounds)
    assert max(active) >= 2


def _check(name: str, qp: StepQP, x: np.ndarray | None, ref: np.ndarray | None, what: str) -> None:
    if ref is None:
        assert x is None, f"{name}: {what}: a solution to an infeasible QP"
        return
    assert x is not None, f"{name}: {what}: no solution to a feasible QP"
    err = float(np.max(np.abs(x - ref)) / max(1.0, float(np.max(np.abs(ref)))))
    assert err <= 1e-7, f"{name}: {what}: differs from the certified solution by {err:.3g}"
    eq, ineq, viol = qp.residuals(x)
    assert ineq == 0.0  # the arm's step QP has no inequality rows
    assert eq <= 1e-8 * (1.0 + float(np.max(np.abs(qp.b)))), f"{name}: {what}: |Ax - b| = {eq:.3g}"
    assert viol <= 1e-8, f"{name}: {what}: bound violated by {viol:.3g}"
    # what the controller does with it: accepted at 1e3·tol, then projected onto the box
    backend_tol = max(make_backend(name, qp.n, qp.m).tol, 1e-9)
    y = x.copy()
    assert kernels.accept(qp.A, qp.b, qp.lb, qp.ub, y, 1e3 * backend_tol, 1e3 * backend_tol)


@pytest.mark.parametrize("solver", solver_params())
def test_fresh_backend_matches_the_certified_solution(solver):
    for i, (kind, qp) in enumerate(CASES):
        x = make_backend(solver, qp.n, qp.m).solve(qp)
        _check(solver, qp, x, _reference(qp), f"case {i} ({kind}, n={qp.n}, m={qp.m})")


def _drifting_sequence(rng: np.random.Generator, n: int, m: int, steps: int) -> list[StepQP]:
    """Consecutive steps of one problem drifting as in a closed loop, pushed onto the bounds and
    off them, with infeasible steps and steps with some infinite bounds in between."""
    base = random_qp(rng, n, m, "inactive")
    seq = []
    for k in range(steps):
        qp = base.copy()
        qp.A += 0.05 * k * rng.standard_normal((m, n)) / steps
        qp.b += 0.02 * rng.standard_normal(m)
        qp.c = (20.0 if k % 4 in (1, 2) else 0.05) * rng.standard_normal(n)
        if k % 7 == 3:
            qp.b[0] = np.abs(qp.A[0]) @ np.maximum(-qp.lb, qp.ub) + 1.0  # infeasible
        if k % 11 in (5, 6):
            qp.lb[0], qp.ub[n - 1] = -np.inf, np.inf
        seq.append(qp)
    return seq


@pytest.mark.parametrize("solver", solver_params())
def test_reused_backend_stays_correct(solver):
    """One backend object solving a changing problem (the warm-start / update path), recovering
    after infeasible steps and after steps whose bounds are not all finite."""
    rng = np.random.default_rng(11)
    for n, m in [(7, 6), (7, 3), (4, 2)]:
        backend = make_backend(solver, n, m)
        seq = _drifting_sequence(rng, n, m, 30)
        kinds = {"feasible": 0, "infeasible": 0, "active": 0}
        for k, qp in enumerate(seq):
            ref = _reference(qp)
            _check(solver, qp, backend.solve(qp), ref, f"n={n}, m={m}, step {k}")
            kinds["infeasible" if ref is None else "feasible"] += 1
            kinds["active"] += ref is not None and _n_active(qp, ref) > 0
        assert min(kinds.values()) >= 3, kinds  # the sequence exercised every kind


def test_known_is_every_direct_backend():
    """The parametrisations' list (the registry's preference order) names every backend the
    registry drives directly, each once, and each has its backend class."""
    assert sorted(KNOWN) == sorted(registry._DIRECT) and len(set(KNOWN)) == len(KNOWN)
    for name in KNOWN:
        assert backend_class(name).__name__.lower().startswith(name.lower())


@pytest.mark.parametrize("name", solver_params(exclude=("daqp", "proxqp", "osqp")))
def test_direct_backends_are_registered(name):
    backend = make_backend(name, 5, 3)
    assert type(backend) is {"quadprog": QuadprogBackend, "piqp": PiqpBackend, "clarabel": ClarabelBackend}[name]
    assert backend.name == name and backend_class(name) is type(backend)


def test_qpsolvers_fallback_still_solves():
    """QpsolversBackend stays for solvers without a direct backend; check it on one that has."""
    # solvers that are accurate at qpsolvers' default settings (osqp's defaults stop at ~1e-3)
    name = next((s for s in ("quadprog", "piqp", "clarabel") if s in SOLVERS), None)
    if name is None:
        pytest.skip("quadprog, piqp and clarabel not installed (pip install '.[solvers]')")
    for i, (kind, qp) in enumerate(CASES[::4]):
        x = QpsolversBackend(name, qp.n, qp.m).solve(qp)
        ref = _reference(qp)
        assert (x is None) == (ref is None), (i, kind)
        if ref is not None:
            np.testing.assert_allclose(x, ref, atol=1e-5)


def test_unknown_solver_lists_installed():
    with pytest.raises(SolverNotFound) as err:
        make_backend("nope", 5, 3)
    msg = str(err.value)
    assert "'nope'" in msg and "installed:" in msg
    for s in SOLVERS:
        assert s in msg


@missing("quadprog")
def test_quadprog_failure_is_wrapped():
    qp = random_qp(np.random.default_rng(0), 5, 3, "inactive")
    qp.H *= -1.0  # not positive definite: quadprog's ValueError
    with pytest.raises(SolverFailed, match="positive definite") as err:
        QuadprogBackend(5, 3).solve(qp)
    assert isinstance(err.value.problem, StepQP) and err.value.problem is not qp
    np.testing.assert_array_equal(err.value.problem.H, qp.H)


class _Boom:
    """Stands in for a solver library object that raises."""

    def __getattr__(self, name):
        def fail(*args, **kwargs):
            raise RuntimeError("boom")

        return fail


@pytest.mark.parametrize("name", solver_params(exclude=("daqp", "quadprog", "proxqp", "osqp")))
def test_library_exceptions_are_wrapped(name):
    rng = np.random.default_rng(1)
    qp = random_qp(rng, 5, 3, "inactive")
    backend = make_backend(name, 5, 3)
    assert backend.solve(qp) is not None
    real, backend.solver = backend.solver, _Boom()
    with pytest.raises(SolverFailed, match=f"{name} raised RuntimeError: boom") as err:
        backend.solve(qp)
    assert isinstance(err.value.problem, StepQP)
    # the next call sets the solver up afresh
    if name == "piqp":
        backend.solver = real
    qp2 = random_qp(rng, 5, 3, "active")
    _check(name, qp2, backend.solve(qp2), _reference(qp2), "after a failure")
