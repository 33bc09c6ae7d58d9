"""The acceleration step's QP solved from the last step's active set, DAQP deciding when that fails.

minimise ½xᵀHx + cᵀx  s.t.  A x = b,  G x ≤ h,  lb ≤ x ≤ ub  (a :class:`~ftqp.control.qp.WholeBodyQP`,
H positive definite). From one control step to the next the active set rarely changes (standing,
usually no inequality is active at all), so :class:`GuessedDaqp` first solves the
equality-constrained QP on the equalities and the rows and bounds active at the last solution W::

    H x + c + Cᵀν = 0,   C x = d          (C = [A; G_W; ±e_W], d = [b; h_W; ±bound_W])

with H = L Lᵀ (Cholesky; H's trailing diagonal block, the contact forces' regularisation, kept
diagonal), Z = L⁻¹Cᵀ with its columns scaled to unit norm (as DAQP normalises its rows), the Schur
complement S = ZᵀZ = C H⁻¹ Cᵀ: ν = −S⁻¹(d + Zᵀ L⁻¹c), x = −L⁻ᵀ(L⁻¹c + Zν) (DAQP's own dual, on
the guessed working set), then :data:`REFINE` steps of iterative refinement on the KKT system
(the Schur complement squares the conditioning; the refinement gives the digits back: without it
the equality residual was 1e-8 against DAQP's 1e-14 on humanoid_reach_physics). These are the KKT
conditions of the QP, so x is its unique optimum exactly when every other row and bound holds and
every inequality multiplier is ≥ 0; the kernel checks both, strictly (a row within 1e-12 of its
bound, a multiplier below −1e-12, a nearly dependent working set or an equality residual above
1e-13 (1 + max|b|) is not taken), and otherwise the step goes to DAQP
(:class:`~ftqp.solvers.inequality.DaqpInequality`, warm-started from its own last working set),
whose active set (its nonzero multipliers) is the next step's guess. The result is the QP's
optimum either way; it differs from DAQP's own by rounding (1e-14 relative on the bench's steps;
``tests/solvers/test_active_set.py``). The guess held on 2348 of humanoid_reach_physics' 2501
steps and on 9999 of humanoid_stand's 10001.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftqp.control.qp import WholeBodyQP
from ftqp.solvers.dots import residuals_into, rows4, rows4_sub
from ftqp.solvers.inequality import DaqpInequality

_OPTS = dict(cache=True, fastmath=False, nogil=True)
#: steps of iterative refinement of the KKT solution
REFINE = 1


@nb.njit(**_OPTS)
def _row(G, lb, ub, p, n, code, out):
    """Row `code` of the inequality set (G rows, then −e_i for lower bounds, then e_i for upper) into
    out; returns its right-hand side."""
    if code < p:
        for j in range(n):
            out[j] = G[code, j]
        return 0.0  # caller reads h
    out[:] = 0.0
    if code < p + n:
        out[code - p] = -1.0
        return -lb[code - p]
    out[code - p - n] = 1.0
    return ub[code - p - n]


@nb.njit(**_OPTS)
def _fwd(L, nd, v):
    """v ← L⁻¹ v (L lower, dense on its first nd rows, diagonal after)."""
    n = v.shape[0]
    for i in range(nd):
        s = v[i]
        for j in range(i):
            s -= L[i, j] * v[j]
        v[i] = s / L[i, i]
    for i in range(nd, n):
        v[i] = v[i] / L[i, i]


@nb.njit(**_OPTS)
def _bwd(L, nd, t, x):
    """x ← −L⁻ᵀ t."""
    n = t.shape[0]
    for i in range(n - 1, nd - 1, -1):
        x[i] = -t[i] / L[i, i]
    for i in range(nd - 1, -1, -1):
        s = -t[i]
        for j in range(i + 1, nd):
            s -= L[j, i] * x[j]
        x[i] = s / L[i, i]


@nb.njit(**_OPTS)
def _schur(S, k, v):
    """v ← S⁻¹ v with S's lower Cholesky factor in place (k × k)."""
    for i in range(k):
        s = v[i]
        for j in range(i):
            s -= S[i, j] * v[j]
        v[i] = s / S[i, i]
    for i in range(k - 1, -1, -1):
        s = v[i]
        for j in range(i + 1, k):
            s -= S[j, i] * v[j]
        v[i] = s / S[i, i]


@nb.njit(**_OPTS)
def _primal_t(Zt, k, nu, t):
    """t ← t + Zᵀν (Zt = Zᵀ, n × k), each t[j] summed from its value in r's order, four rows at a time."""
    n = t.shape[0]
    j = 0
    while j + 4 <= n:
        t[j], t[j + 1], t[j + 2], t[j + 3] = rows4(Zt, j, nu, k, t[j], t[j + 1], t[j + 2], t[j + 3])
        j += 4
    while j < n:
        s = t[j]
        for r in range(k):
            s += Zt[j, r] * nu[r]
        t[j] = s
        j += 1


@nb.njit(**_OPTS)
def _primal(L, nd, Zt, k, u, nu, t, x):
    """x = −L⁻ᵀ(u + Zᵀν) (Zt = Zᵀ, n × k)."""
    for j in range(u.shape[0]):
        t[j] = u[j]
    _primal_t(Zt, k, nu, t)
    _bwd(L, nd, t, x)


@nb.njit(**_OPTS)
def solve_guess(H, c, A, b, G, h, lb, ub, act, na, L, Zt, S, d, u, t, nu, x, w, dnu, dx, eq_tol, p_tol, d_tol):
    """Solve the QP on the working set act[:na] (codes: see :func:`_row`); returns 1 when x is the
    QP's optimum (see the module text), 0 when the guess does not hold, −1 when H or the working
    set's S is not (clearly) positive definite. `Zt` holds Zᵀ (n × rows): every loop below runs
    over a contiguous row, each sum taken in the order of the row-by-row formulas (the same
    numbers as those)."""
    n = H.shape[0]
    m = A.shape[0]
    p = G.shape[0]
    # Cholesky H = L Lᵀ with a trailing diagonal block (rows nd.. have no off-diagonal entries)
    nd = 0
    for i in range(n - 1, -1, -1):
        off = False
        for j in range(i):
            if H[i, j] != 0.0 or H[j, i] != 0.0:
                off = True
                break
        if off:
            nd = i + 1
            break
    # L[i, j] = (½(H_ij + H_ji) − L_i0 L_j0 − L_i1 L_j1 − …) / L_jj, four rows i side by side
    for j in range(nd):
        s = H[j, j]
        for q in range(j):
            s -= L[j, q] * L[j, q]
        if not s > 0.0:
            return -1
        dj = math.sqrt(s)
        L[j, j] = dj
        i = j + 1
        while i + 4 <= nd:
            s0, s1, s2, s3 = rows4_sub(
                L, i, L, j, j, 0.5 * (H[i, j] + H[j, i]), 0.5 * (H[i + 1, j] + H[j, i + 1]),
                0.5 * (H[i + 2, j] + H[j, i + 2]), 0.5 * (H[i + 3, j] + H[j, i + 3]),
            )  # fmt: skip
            L[i, j], L[i + 1, j], L[i + 2, j], L[i + 3, j] = s0 / dj, s1 / dj, s2 / dj, s3 / dj
            i += 4
        while i < nd:
            s2 = 0.5 * (H[i, j] + H[j, i])
            for q in range(j):
                s2 -= L[i, q] * L[j, q]
            L[i, j] = s2 / dj
            i += 1
    for i in range(nd, n):
        if not H[i, i] > 0.0:
            return -1
        L[i, i] = math.sqrt(H[i, i])
    k = m + na
    # Zᵀ = L⁻¹ C̃ᵀ with C̃ the rows of C scaled to unit ‖L⁻¹ C_r‖ (as DAQP normalises), d̃ alike
    for r in range(k):
        if r < m:
            for j in range(n):
                Zt[j, r] = A[r, j]
            d[r] = b[r]
        else:
            code = act[r - m]
            rhs = _row(G, lb, ub, p, n, code, w)
            for j in range(n):
                Zt[j, r] = w[j]
            d[r] = h[code] if code < p else rhs
    for j in range(nd):  # forward substitution on all k columns at once (row j final, then subtracted below)
        piv = L[j, j]
        for r in range(k):
            Zt[j, r] = Zt[j, r] / piv
        for i in range(j + 1, nd):
            lij = L[i, j]
            for r in range(k):
                Zt[i, r] -= lij * Zt[j, r]
    for i in range(nd, n):
        piv = L[i, i]
        for r in range(k):
            Zt[i, r] = Zt[i, r] / piv
    for r in range(k):
        dnu[r] = 0.0
    for j in range(n):
        for r in range(k):
            dnu[r] += Zt[j, r] * Zt[j, r]
    for r in range(k):
        if not dnu[r] > 0.0:
            return -1
        dnu[r] = 1.0 / math.sqrt(dnu[r])
        d[r] *= dnu[r]
    for j in range(n):
        for r in range(k):
            Zt[j, r] *= dnu[r]
    for j in range(n):
        u[j] = c[j]
    _fwd(L, nd, u)
    # S = Z Zᵀ (its lower Cholesky factor in place), ν = −S⁻¹(d̃ + Z u)
    for r in range(k):
        nu[r] = 0.0
        for q in range(r + 1):
            S[r, q] = 0.0
    for j in range(n):
        uj = u[j]
        for r in range(k):
            a = Zt[j, r]
            nu[r] += a * uj
            for q in range(r + 1):
                S[r, q] += a * Zt[j, q]
    for r in range(k):
        nu[r] = -(d[r] + nu[r])
    for j in range(k):
        s = S[j, j]
        for q in range(j):
            s -= S[j, q] * S[j, q]
        if not s > 1e-8 * S[j, j]:  # a (nearly) dependent working set: DAQP decides
            return -1
        dj = math.sqrt(s)
        S[j, j] = dj
        for i in range(j + 1, k):
            s2 = S[i, j]
            for q in range(j):
                s2 -= S[i, q] * S[j, q]
            S[i, j] = s2 / dj
    _schur(S, k, nu)
    _primal(L, nd, Zt, k, u, nu, t, x)
    # REFINE steps of iterative refinement on the KKT system H x + c + C̃ᵀν = 0, C̃ x = d̃
    # (C̃ᵀν = L Zᵀν, C̃ x = Z Lᵀx): the Schur complement loses what the refinement gives back
    for _ in range(REFINE):
        for j in range(n):  # t = Zᵀν, then r1 = H x + c + L t into u
            t[j] = 0.0
        _primal_t(Zt, k, nu, t)
        i = 0
        while i + 4 <= nd:  # H's rows nd.. are diagonal (and its columns nd.. zero above)
            s0, s1, s2, s3 = rows4(H, i, x, nd, c[i], c[i + 1], c[i + 2], c[i + 3])
            s0, s1, s2, s3 = rows4(L, i, t, i + 1, s0, s1, s2, s3)  # L t: the common columns, then each row's own
            s1 += L[i + 1, i + 1] * t[i + 1]
            s2 += L[i + 2, i + 1] * t[i + 1]
            s2 += L[i + 2, i + 2] * t[i + 2]
            s3 += L[i + 3, i + 1] * t[i + 1]
            s3 += L[i + 3, i + 2] * t[i + 2]
            s3 += L[i + 3, i + 3] * t[i + 3]
            u[i], u[i + 1], u[i + 2], u[i + 3] = s0, s1, s2, s3
            i += 4
        while i < nd:
            s = c[i]
            for j in range(nd):
                s += H[i, j] * x[j]
            for j in range(i + 1):
                s += L[i, j] * t[j]
            u[i] = s
            i += 1
        for i in range(nd, n):
            u[i] = (c[i] + H[i, i] * x[i]) + L[i, i] * t[i]
        for i in range(n):  # w = Lᵀx (row by row: each w[i] summed over j = i, i + 1, … in order)
            w[i] = 0.0
        for j in range(nd):
            xj = x[j]
            for i in range(j + 1):
                w[i] += L[j, i] * xj
        for i in range(nd, n):
            w[i] = L[i, i] * x[i]
        _fwd(L, nd, u)  # u1 = L⁻¹ r1
        for r in range(k):  # S dν = r2 − Z u1, r2 = Z w − d̃
            dnu[r] = -d[r]
        for j in range(n):
            wu = w[j] - u[j]
            for r in range(k):
                dnu[r] += Zt[j, r] * wu
        _schur(S, k, dnu)
        _primal(L, nd, Zt, k, u, dnu, t, dx)
        for j in range(n):
            x[j] += dx[j]
        for r in range(k):
            nu[r] += dnu[r]
    # checks: equalities, multipliers of the active rows, the inactive rows and bounds
    bmax = 0.0
    for r in range(m):
        bmax = max(bmax, abs(b[r]))
    residuals_into(A, m, x, n, b, dnu)  # dnu: scratch from here on
    for r in range(m):
        if not abs(dnu[r]) <= eq_tol * (1.0 + bmax):
            return 0
    numax = 0.0
    for r in range(m, k):
        numax = max(numax, abs(nu[r]))
    for r in range(m, k):
        if not nu[r] >= -d_tol * (1.0 + numax):
            return 0
    residuals_into(G, p, x, n, h, dnu)
    for i in range(p):
        if dnu[i] > -p_tol * (1.0 + abs(h[i])):
            active = False
            for r in range(na):
                if act[r] == i:
                    active = True
                    break
            if not active:
                return 0
    for i in range(n):
        if x[i] < lb[i] + p_tol * (1.0 + abs(lb[i])) or x[i] > ub[i] - p_tol * (1.0 + abs(ub[i])):
            active = False
            for r in range(na):
                if act[r] == p + i or act[r] == p + n + i:
                    active = True
                    break
            if not active:
                return 0
    return 1


class GuessedDaqp(DaqpInequality):
    """DAQP with the last step's active set tried first (see the module text); counts how often
    the guess held (``guessed``) and how often DAQP decided (``daqp_solves``)."""

    eq_tol = 1e-13
    p_tol = 1e-12
    d_tol = 1e-12

    def __init__(self):
        super().__init__()
        self._gshape = None
        self.guessed = 0
        self.daqp_solves = 0
        self._lam = None

    # copies and pickles keep the guess and its buffers (so a copy's next guessed solve is the
    # original's, bit for bit); DAQP's workspace is set up afresh (DaqpInequality.__getstate__)

    def _buffers(self, n: int, m: int, p: int) -> None:
        self._gshape = (n, m, p)
        k = m + p + n
        self._L = np.zeros((n, n))
        self._Z = np.zeros((n, k))  # Zᵀ
        self._S = np.zeros((k, k))
        self._d = np.zeros(k)
        self._u = np.zeros(n)
        self._t = np.zeros(n)
        self._nu = np.zeros(k)
        self._x = np.zeros(n)
        self._w = np.zeros(n)
        self._dx = np.zeros(n)
        self._dnu = np.zeros(k)
        self._act = np.zeros(p + n, dtype=np.int64)
        self._na = 0

    def solve(self, qp: WholeBodyQP) -> np.ndarray | None:
        n, m, p = qp.n, qp.m, qp.p
        if self._gshape != (n, m, p):
            self._buffers(n, m, p)
        ok = solve_guess(
            qp.H, qp.c, qp.A, qp.b, qp.G, qp.h, qp.lb, qp.ub, self._act, self._na,
            self._L, self._Z, self._S, self._d, self._u, self._t, self._nu, self._x, self._w, self._dnu, self._dx,
            self.eq_tol, self.p_tol, self.d_tol,
        )  # fmt: skip
        if ok == 1:
            self.guessed += 1
            return self._x.copy()
        self.daqp_solves += 1
        self.load(qp)
        x = self.solve_loaded(qp.H, qp.c, True)
        self._h_dirty = True
        self._na = 0
        if x is not None:
            self._remember(qp, x, self._lam)
        return x

    def solve_loaded(self, H: np.ndarray, c: np.ndarray, h_changed: bool = True) -> np.ndarray | None:
        # as DaqpInequality's, keeping DAQP's multipliers (the next guess)
        mdl = self._model
        h_changed = h_changed or self._h_dirty
        self._h_dirty = False
        if mdl is None:
            mdl = self._daqp.Model()
            flag, _ = mdl.setup(H, c, self.M, self.bu, self.bl, self.sense)
            settings = mdl.settings
            settings["primal_tol"] = 1e-9
            mdl.settings = settings
            if flag < 0:
                return None
            self._model = mdl
        else:
            A = self.M if self.M.shape[0] else None
            if self._cold:
                mdl.update(H=H, f=c, A=A, bupper=self.bu, blower=self.bl, sense=self.sense)
            elif h_changed:
                mdl.update(H=H, f=c, A=A, bupper=self.bu, blower=self.bl)
            else:
                mdl.update(f=c, A=A, bupper=self.bu, blower=self.bl)
        x, _, flag, info = mdl.solve()
        self._cold = flag < 1
        if flag < 1:
            self._lam = None
            return None
        self._lam = info.get("lam") if isinstance(info, dict) else None
        return x

    def _remember(self, qp: WholeBodyQP, x: np.ndarray, lam) -> None:
        """The active set of DAQP's solution: its bounds and inequality rows with nonzero multipliers
        (a bound's side: the one x is nearer)."""
        if lam is None:
            return
        n, m, p = qp.n, qp.m, qp.p
        lam = np.asarray(lam)
        if lam.shape != (n + m + p,):
            return
        na = 0
        for i in np.flatnonzero(lam[:n]):
            lo = abs(x[i] - qp.lb[i]) <= abs(x[i] - qp.ub[i])
            self._act[na] = p + i if lo else p + n + i
            na += 1
        for i in np.flatnonzero(lam[n + m :]):
            self._act[na] = i
            na += 1
        self._na = na


def make_step_backend(name: str):
    """The backend of the acceleration step's QP: :class:`GuessedDaqp` for ``daqp``, else
    :func:`~ftqp.solvers.inequality.make_inequality_backend`'s."""
    from ftqp.solvers.inequality import make_inequality_backend

    if name == "daqp":
        make_inequality_backend(name)  # SolverNotFound when daqp is not installed
        return GuessedDaqp()
    return make_inequality_backend(name)


__all__ = ["GuessedDaqp", "make_step_backend", "solve_guess"]
