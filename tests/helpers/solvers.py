"""Every QP backend ftqp knows, as pytest parameters, and an independent truth for a QP's solution.

:func:`solver_params` parametrises over the registry's full list (:data:`KNOWN`), whatever is
installed: a missing backend is a skip that names it, never a test that silently is not there.

:func:`certified_solution` is the reference the backends are compared with: not another solver's
answer, but the KKT point on the active set a guess shows, solved from the KKT equations and then
certified (primal feasible, multipliers of the right sign). The QPs are strictly convex, so a
certified point is *the* optimum; a wrong guess fails the certificate instead of becoming the truth.
:func:`certified_infeasible` certifies the infeasible cases with an LP (scipy's HiGHS).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from ftqp.solvers.registry import PREFERENCE, available_solvers

#: every backend ftqp drives directly (ftqp.solvers.registry), in its preference order
KNOWN: tuple[str, ...] = tuple(PREFERENCE)


def missing(name: str):
    """A skip mark for `name` when it is not installed (its reason names it)."""
    return pytest.mark.skipif(name not in available_solvers(), reason=f"QP solver {name} not installed")


def solver_params(*, exclude: tuple[str, ...] = ()) -> list:
    """pytest params over :data:`KNOWN` (minus `exclude`), each skipped when not installed."""
    return [pytest.param(s, id=s, marks=missing(s)) for s in KNOWN if s not in exclude]


def certified_infeasible(A, b, lb, ub, G=None, h=None) -> bool:
    """Whether {A x = b, G x ≤ h, lb ≤ x ≤ ub} is empty (HiGHS' LP status 2: infeasible)."""
    n = A.shape[1]
    res = linprog(
        np.zeros(n),
        A_ub=None if G is None or len(G) == 0 else G,
        b_ub=None if G is None or len(G) == 0 else h,
        A_eq=A if len(A) else None,
        b_eq=b if len(A) else None,
        bounds=[(None if np.isinf(lo) else lo, None if np.isinf(hi) else hi) for lo, hi in zip(lb, ub)],
        method="highs",
    )
    assert res.status in (0, 2), res.message
    return res.status == 2


def certified_solution(H, c, A, b, lb, ub, guess, G=None, h=None, *, tol: float = 1e-9) -> np.ndarray:
    """The minimiser of ½xᵀHx + cᵀx s.t. A x = b, G x ≤ h, lb ≤ x ≤ ub (H positive definite),
    from the active set that `guess` shows (bounds and rows within `tol`): the KKT system on that
    set solved by least squares, then certified — KKT residual, feasibility and multiplier signs —
    or an AssertionError saying what failed."""
    n = len(c)
    G = np.zeros((0, n)) if G is None else np.asarray(G)
    h = np.zeros(0) if h is None else np.asarray(h)
    scale = 1.0 + np.abs(guess)
    at_lo = np.isfinite(lb) & (guess <= lb + tol * scale)
    at_hi = np.isfinite(ub) & (guess >= ub - tol * scale) & ~at_lo
    rows = G @ guess >= h - tol * (1.0 + np.abs(h)) if len(G) else np.zeros(0, bool)
    fixed = np.flatnonzero(at_lo | at_hi)
    E = np.eye(n)[fixed]
    C = np.vstack([A, G[rows], E])  # equalities on the active set
    d = np.concatenate([b, h[rows], np.where(at_lo, lb, ub)[fixed]])
    k = len(C)
    K = np.block([[H, C.T], [C, np.zeros((k, k))]])
    rhs = np.concatenate([-c, d])
    sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    x, mult = sol[:n], sol[n:]
    s = 1.0 + float(np.max(np.abs(rhs)))
    eps = 1e-9 * s
    assert np.max(np.abs(K @ sol - rhs)) <= eps, "KKT system on the guessed active set has no solution"
    # primal feasibility, everywhere
    assert np.all(x >= lb - eps) and np.all(x <= ub + eps), "the KKT point leaves the bounds"
    if len(G):
        assert np.all(G @ x <= h + eps), "the KKT point violates G x ≤ h"
    # dual signs: ∇ = Hx + c = −Cᵀmult; an active row G_i x ≤ h_i, or x_i ≤ ub_i, needs mult ≥ 0,
    # x_i ≥ lb_i needs mult ≤ 0 (mult of an equality row is free)
    m, p = len(A), int(rows.sum())
    nu, mu = mult[m : m + p], mult[m + p :]
    assert np.all(nu >= -eps), f"an active inequality row pulls the wrong way: {nu.min():.3g}"
    assert np.all(mu[at_hi[fixed]] >= -eps) and np.all(mu[at_lo[fixed]] <= eps), "a bound pulls the wrong way"
    return x
