"""Compiled (numba) pieces of the acceleration step's QP assembly (:meth:`AccelerationController.build`).

Each kernel writes one block of the :class:`~ftqp.control.qp.WholeBodyQP` in place from the
buffers the tasks, contact points and rigid-body terms already hold, so a step allocates nothing
there; the formulas are the controller module's (the same numbers as the numpy expressions they
replace, up to the order of summation):

* :func:`soft_into`: ½ w ‖J v̇ − a‖² of a soft task, a = ẍ_ref + K_d (ẋ_ref − J v) + K_p e − J̇v,
  added to H and c on the v̇ block (zero Jacobian entries skipped: a posture row has one);
* :func:`soft_nz_into`: the same over each row's nonzero columns (the compiled build's);
* :func:`hard_into`: a hard task's rows J v̇ = a and the braking part b_f = −K_d J v − J̇v;
* :func:`contact_into`: J_c v̇ = −J̇_c v − K_c J_c v;
* :func:`dynamics_into`: the unactuated dofs' dynamics rows M_U v̇ − J_λ,Uᵀλ = −h_U and the torque
  limits ±(M_A v̇ + h_A − J_λ,Aᵀλ) ≤ ±τ_lim on the actuated dofs that have them;
* :func:`cone_into`: a contact's friction-pyramid rows (one 3-column block per point);
* :func:`joint_bounds_into`: :class:`~ftqp.control.acceleration.bounds.JointBounds`' bounds on v̇;
* :func:`all_finite`: the step's check of q and v (``np.all(np.isfinite(a))`` without temporaries).
"""

from __future__ import annotations

import math

import numba as nb

_OPTS = dict(cache=True, fastmath=False, nogil=True)


@nb.njit(**_OPTS)
def _jv(J, r, v):
    s = 0.0
    for j in range(v.shape[0]):
        s += J[r, j] * v[j]
    return s


@nb.njit(**_OPTS)
def soft_into(H, c, J, rows, ffa, ff, e, jdv, kp, kd, w, v):
    """A soft task's term into the v̇ block: H += w JᵀJ, c −= w Jᵀa on its active `rows`, with
    a = ẍ_ref + K_d (ẋ_ref − J v) + K_p e − J̇v (the controller module text)."""
    nv = v.shape[0]
    for r in rows:
        a = ffa[r] + kd * (ff[r] - _jv(J, r, v)) + kp * e[r] - jdv[r]
        for i in range(nv):
            ji = J[r, i]
            if ji == 0.0:
                continue
            wi = w * ji
            c[i] -= wi * a
            for j in range(nv):
                H[i, j] += wi * J[r, j]


@nb.njit(**_OPTS)
def soft_nz_into(H, c, J, rows, ffa, ff, e, jdv, kp, kd, w, v, cols):
    """:func:`soft_into` over each row's nonzero columns only (listed in the scratch `cols`, nv
    int64): the same H and c (a zero J entry adds w J_ri · 0 = 0 to an entry that is never −0)."""
    nv = v.shape[0]
    for r in rows:
        a = ffa[r] + kd * (ff[r] - _jv(J, r, v)) + kp * e[r] - jdv[r]
        nz = 0
        for j in range(nv):
            if J[r, j] != 0.0:
                cols[nz] = j
                nz += 1
        for p in range(nz):
            i = cols[p]
            wi = w * J[r, i]
            c[i] -= wi * a
            for q in range(nz):
                j = cols[q]
                H[i, j] += wi * J[r, j]


@nb.njit(**_OPTS)
def hard_into(A, b, bfix, r0, f0, J, rows, ffa, ff, e, jdv, kp, kd, v):
    """Rows r0.. of A and b (v̇ columns), and bfix[f0..]; returns the next row."""
    nv = v.shape[0]
    for r in rows:
        jv = _jv(J, r, v)
        for j in range(nv):
            A[r0, j] = J[r, j]
        b[r0] = ffa[r] + kd * (ff[r] - jv) + kp * e[r] - jdv[r]
        bfix[f0] = -kd * jv - jdv[r]
        r0 += 1
        f0 += 1
    return r0


@nb.njit(**_OPTS)
def contact_into(A, b, r0, J, jdv, kc, v):
    """A contact's rows from r0 on: J v̇ = −J̇v − K_c J v (drift stabilised); returns the next row."""
    nv = v.shape[0]
    for r in range(J.shape[0]):
        for j in range(nv):
            A[r0, j] = J[r, j]
        b[r0] = -jdv[r] - kc * _jv(J, r, v)
        r0 += 1
    return r0


@nb.njit(**_OPTS)
def dynamics_into(A, b, G, hh, g0, M, h, Jl, U, hi, lo, upper, lower):
    """A's first len(U) rows, b alike; G and hh rows g0.. (upper limits, then lower); returns the
    next G row."""
    nv = M.shape[0]
    nf = Jl.shape[0]
    for k in range(U.shape[0]):
        d = U[k]
        for j in range(nv):
            A[k, j] = M[d, j]
        for j in range(nf):
            A[k, nv + j] = -Jl[j, d]
        b[k] = -h[d]
    r = g0
    for k in range(hi.shape[0]):
        d = hi[k]
        for j in range(nv):
            G[r, j] = M[d, j]
        for j in range(nf):
            G[r, nv + j] = -Jl[j, d]
        hh[r] = upper[d] - h[d]
        r += 1
    for k in range(lo.shape[0]):
        d = lo[k]
        for j in range(nv):
            G[r, j] = -M[d, j]
        for j in range(nf):
            G[r, nv + j] = Jl[j, d]
        hh[r] = -(lower[d] - h[d])
        r += 1
    return r


@nb.njit(**_OPTS)
def cone_into(G, hh, r0, c0, npts, cs, mu_c, n, t1, t2, f_min):
    """Point i's rows r0 + i (faces + 1) .. on its force columns c0 + 3i ..: the faces
    (cos θ_j t₁ + sin θ_j t₂ − μ cos(π/N) n) · f ≤ 0 and −n · f ≤ −f_min; returns the next row."""
    nf = cs.shape[0]
    r = r0
    for i in range(npts):
        col = c0 + 3 * i
        for j in range(nf):
            for a in range(3):
                G[r, col + a] = cs[j, 0] * t1[a] + cs[j, 1] * t2[a] - mu_c * n[a]
            hh[r] = 0.0
            r += 1
        for a in range(3):
            G[r, col + a] = -n[a]
        hh[r] = -f_min
        r += 1
    return r


@nb.njit(**_OPTS)
def joint_bounds_into(q, v, qadr, dofs, lower, upper, lower_in, upper_in, vmax, T, c, w, lb, ub):
    """lb, ub of each joint dof ← their intersection with the position bounds over the period
    (q + T v + c v̇ inside [lower, upper]), the critically damped approach of gain `w` to the
    range shrunk by the margin ([lower_in, upper_in]) and the velocity bounds |v + T v̇| ≤ vmax
    (``docs/math.md`` § "Acceleration level" 4)."""
    for k in range(dofs.shape[0]):
        d = dofs[k]
        qj, vj = q[qadr[k]], v[d]
        plo = max((lower[k] - qj - T * vj) / c, w * w * (lower_in[k] - qj) - 2.0 * w * vj)
        phi = min((upper[k] - qj - T * vj) / c, w * w * (upper_in[k] - qj) - 2.0 * w * vj)
        vlo = (-vmax[k] - vj) / T
        vhi = (vmax[k] - vj) / T
        lo = max(plo, vlo)
        hi = min(phi, vhi)
        if lo > hi:  # the position bound wins: the bound of it nearest the velocity range
            keep = plo if plo > vhi else phi
            lo = keep
            hi = keep
        lb[d] = max(lb[d], lo)
        ub[d] = min(ub[d], hi)


@nb.njit(**_OPTS)
def all_finite(a):
    """Every entry of the 1-D array `a` is finite."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


__all__ = [
    "all_finite",
    "cone_into",
    "contact_into",
    "dynamics_into",
    "hard_into",
    "joint_bounds_into",
    "soft_into",
    "soft_nz_into",
]
