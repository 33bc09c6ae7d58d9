"""Priorities on an infeasible acceleration step (issue 14 §1, as at velocity level, issue 7 §4).

The first ``mc`` equality rows (floating-base dynamics, contacts, locked joints) are never
scaled; the other hard tasks' rows J v̇ = ẍ_ref + K_d (ẋ_ref − J v) + K_p e − J̇v are split into
b_o = b_s + b_f with b_f = −K_d J v − J̇v (the braking part) and b_s = ẍ_ref + K_d ẋ_ref + K_p e (the
commanded part), and the commanded part is scaled by the largest common s ∈ [0, 1]
(:mod:`ftqp.control.scaling`, shared with the velocity level)::

    stage 1:  maximise s over (x, s):  A_c x = b_c,  A_o x = s b_s + b_f,  G x ≤ h,  lb ≤ x ≤ ub
              (minimise ½ε‖y‖² + ½s² − s over y = x/σ: σ = 1, ε = 1e-9, then σ the largest
              finite bound and ε = 1e-7 when the solver declines the first)
    stage 2:  the step QP with b_o scaled by that s (stage 1's x when stage 2 fails).

s = 0 is the acceleration-level "hold still" of the velocity level (J u = 0): the task frame brakes
to rest with its K_d (it does not keep its velocity, as J v̇ = 0 would).

Stage 1 infeasible even at s = 0: the controller's stage 3 (the hard rows as a weighted term,
:func:`relaxed`; then the last stage, :func:`contacts_relaxed`) or, when even that fails, a **stuck** step (recorded by the
controller, never an exception).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftqp.control.qp import WholeBodyQP
from ftqp.control.scaling import HardTaskScaler
from ftqp.solvers.dots import rows4


def acceptable(qp: WholeBodyQP, x, tol: float, eq_tol: float = 1e-9) -> bool:
    """A finite x with max|A x − b| ≤ eq_tol (1 + max|b|) (the dynamics rows: 1e-9 relative) and
    the inequality rows and bounds within tol (1 + max|h|) (compiled: :func:`_acceptable`)."""
    if x is None:
        return False
    return bool(_acceptable(qp.A, qp.b, qp.G, qp.h, qp.lb, qp.ub, np.asarray(x, dtype=float), tol, eq_tol))


@nb.njit(cache=True, nogil=True)
def _acceptable(A, b, G, h, lb, ub, x, tol, eq_tol):
    n = x.shape[0]
    for j in range(n):
        if not math.isfinite(x[j]):
            return False
    bmax, eq = 0.0, 0.0
    m = A.shape[0]
    i = 0
    while i < m:  # A x four rows side by side (ftqp.solvers.dots: each row summed in j's order)
        if i + 4 <= m:
            s4 = rows4(A, i, x, n, 0.0, 0.0, 0.0, 0.0)
            for q in range(4):
                eq = max(eq, abs(s4[q] - b[i + q]))
                bmax = max(bmax, abs(b[i + q]))
            i += 4
            continue
        s = 0.0
        for j in range(n):
            s += A[i, j] * x[j]
        eq = max(eq, abs(s - b[i]))
        bmax = max(bmax, abs(b[i]))
        i += 1
    hmax, ineq = 0.0, 0.0
    p = G.shape[0]
    i = 0
    while i < p:
        if i + 4 <= p:
            s4 = rows4(G, i, x, n, 0.0, 0.0, 0.0, 0.0)
            for q in range(4):
                ineq = max(ineq, s4[q] - h[i + q])
                hmax = max(hmax, abs(h[i + q]))
            i += 4
            continue
        s = 0.0
        for j in range(n):
            s += G[i, j] * x[j]
        ineq = max(ineq, s - h[i])
        hmax = max(hmax, abs(h[i]))
        i += 1
    viol = 0.0
    for j in range(n):
        viol = max(viol, lb[j] - x[j], x[j] - ub[j])
    scale = 1.0 + hmax
    return eq <= eq_tol * (1.0 + bmax) and ineq <= tol * scale and viol <= tol * scale


class Scaler(HardTaskScaler):
    """Stage 1 and 2 of the module text: :class:`ftqp.control.scaling.HardTaskScaler` (shared with
    the velocity level) with this level's acceptance check (:func:`acceptable` at `tol`)."""

    def solve(self, qp: WholeBodyQP, mc: int, bfix: np.ndarray, backend, stage1_backend, tol: float):
        """(x or None, s, stage-2 failed); ``qp.b[mc:]`` = b_s + b_f, `bfix` = b_f."""
        return super().solve(qp, mc, bfix, backend, stage1_backend, lambda p, x: acceptable(p, x, tol))


#: regularisation added to every variable at the last stage (:func:`contacts_relaxed`): the
#: contact weight 1e4 over ``reg_acceleration`` 1e-6 leaves a condition number of ~1e10, where the
#: active-set solvers decline (a humanoid's waist at 40 rad/s: daqp and ProxQP fail, with it daqp solves)
LAST_STAGE_REG = 1e-4


def relaxed(qp: WholeBodyQP, mc: int, bfix: np.ndarray, w: float, backend, tol: float, joint_dofs):
    """Stage 3 (s = 0 infeasible): the s = 0 rows (the hard frames braking, A_o x = b_f) as a
    weighted term ½ w ‖A_o x − b_f‖² under the never-scaled first `mc` rows; then, if that fails,
    the same without the position/velocity bounds of `joint_dofs` (a joint that hit a stop in the
    plant, or a failed joint's impact, can leave no v̇ inside them that the torques can make);
    None when even that fails."""
    Ao = qp.A[mc:]
    H, c = qp.H + w * (Ao.T @ Ao), qp.c - w * (Ao.T @ bfix)
    sub = WholeBodyQP(H, c, qp.A[:mc], qp.b[:mc], qp.G, qp.h, qp.lb, qp.ub)
    x = backend.solve(sub)
    if acceptable(sub, x, tol):
        return x
    lb, ub = qp.lb.copy(), qp.ub.copy()
    lb[joint_dofs], ub[joint_dofs] = -np.inf, np.inf
    sub = WholeBodyQP(H, c, qp.A[:mc], qp.b[:mc], qp.G, qp.h, lb, ub)
    x = backend.solve(sub)
    return x if acceptable(sub, x, tol) else None


def contacts_relaxed(
    qp: WholeBodyQP, n_dyn: int, mc: int, bfix: np.ndarray, w: float, w_contact: float, n_keep: int, backend, tol: float
):
    """The last stage (the controller's module text): the first `n_dyn` rows (the floating-base
    dynamics) as constraints with the first `n_keep` inequality rows (the friction pyramids and
    the torque limits); the contacts' and braked joints' rows (`n_dyn`..`mc`) weighted by
    `w_contact`, the hard tasks' braking rows by `w`; no CoM support, joint or base-velocity
    bounds; :data:`LAST_STAGE_REG` on every variable. None only when the solver fails."""
    Ac, bc = qp.A[n_dyn:mc], qp.b[n_dyn:mc]
    Ao = qp.A[mc:]
    H = qp.H + w_contact * (Ac.T @ Ac) + w * (Ao.T @ Ao)
    H.flat[:: qp.n + 1] += LAST_STAGE_REG
    c = qp.c - w_contact * (Ac.T @ bc) - w * (Ao.T @ bfix)
    free = np.full(qp.n, np.inf)
    sub = WholeBodyQP(H, c, qp.A[:n_dyn], qp.b[:n_dyn], qp.G[:n_keep], qp.h[:n_keep], -free, free)
    x = backend.solve(sub)
    return x if acceptable(sub, x, tol) else None


__all__ = ["LAST_STAGE_REG", "Scaler", "acceptable", "contacts_relaxed", "relaxed"]
