"""τ recovered from the acceleration step's solution (the controller's ``_finish``), compiled.

With x = (v̇, λ) the QP's solution (the controller module text), the actuated dofs A get

    τ_A = M_A v̇ + h_A − J_λ,Aᵀ λ,        τ_U = 0,

clipped to [τ_min, τ_max] on the actuated dofs that are not locked (a locked joint's actuator is
its brake: unclipped). A stuck step (no solution) returns the bias τ_A = h_A, v̇ = 0, λ = 0,
clipped alike. The dynamics residual is max_i |M v̇ + h − τ − J_λᵀλ|_i over every dof and its
scale 1 + max |h|. :func:`finish_into` writes v̇, λ and τ into the controller's kept buffers
(no allocation); the sums run in the order of the numpy expressions it replaces (each product
summed over its inner index first), the same numbers up to the order of summation in a product.
"""

from __future__ import annotations

import numba as nb

_OPTS = dict(cache=True, fastmath=False, nogil=True)


@nb.njit(**_OPTS)
def finish_into(x, solved, M, h, Jl, act, clip, lower, upper, vdot, lam, tau):
    """v̇, λ (x's parts, or 0 when not `solved`) and τ (module text) into `vdot`, `lam`, `tau`;
    `act` the actuated dofs (sorted), `clip` the flags (per dof) of those clipped. Returns (the dynamics
    residual, its scale)."""
    nv = vdot.shape[0]
    nf = lam.shape[0]
    if solved:
        for j in range(nv):
            vdot[j] = x[j]
        for k in range(nf):
            lam[k] = x[nv + k]
    else:
        vdot[:] = 0.0
        lam[:] = 0.0
    res = 0.0
    hmax = 0.0
    a = 0
    na = act.shape[0]
    for i in range(nv):  # act is sorted: τ_i, then the residual of row i, from one M_i v̇ and (J_λᵀλ)_i
        s = 0.0
        for j in range(nv):
            s += M[i, j] * vdot[j]
        f = 0.0
        for k in range(nf):
            f += Jl[k, i] * lam[k]
        ti = 0.0
        if a < na and act[a] == i:
            a += 1
            ti = (s + h[i]) - f if solved else h[i]
            if clip[i]:
                ti = min(max(ti, lower[i]), upper[i])
        tau[i] = ti
        res = max(res, abs(((s + h[i]) - ti) - f))
        hmax = max(hmax, abs(h[i]))
    return res, 1.0 + hmax


__all__ = ["finish_into"]
