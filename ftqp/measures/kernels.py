"""Compiled kernels (numba) for the jointwise measures and all their Jacobians.

Inputs are MuJoCo's world-frame kinematics (``xaxis``, ``xanchor``, ``xipos``, ``ximat``) and the
per-robot index arrays of :class:`ftqp.model.robot.Robot`; outputs go into caller-owned buffers, so a
call allocates nothing. Notation and equations follow ``math.md`` and the paper:

* z_i, o_i: axis and anchor of joint i;  B_i: bodies it moves;  M_i: their mass (9);
* s_i = Σ_{b∈B_i} m_b (c_b − o_i): first moment about o_i (10);
* J_i = Σ_{b∈B_i} R_b I_b R_bᵀ + m_b(‖r‖²1 − r rᵀ), r = c_b − o_i: inertia about o_i (26).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# cache=True: compiled code goes to NUMBA_CACHE_DIR, which ftqp/_numba_cache.py points at a per-user folder
_OPTS = dict(cache=True, fastmath=False, nogil=True)

HINGE = 0
INBOARD = 1
OUTBOARD = 2


@nb.njit(**_OPTS)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(**_OPTS)
def composite(xaxis, xanchor, xipos, ximat, body_mass, body_inertia, sub_ptr, sub_idx, tot_mass, z, o, s, J):
    """z_i, o_i, s_i (10) and J_i (26) for every joint, in world coordinates."""
    n = z.shape[0]
    for i in range(n):
        for k in range(3):
            z[i, k] = xaxis[i, k]
            o[i, k] = xanchor[i, k]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        j00 = 0.0
        j11 = 0.0
        j22 = 0.0
        j01 = 0.0
        j02 = 0.0
        j12 = 0.0
        for p in range(sub_ptr[i], sub_ptr[i + 1]):
            b = sub_idx[p]
            m = body_mass[b]
            r0 = xipos[b, 0] - o[i, 0]
            r1 = xipos[b, 1] - o[i, 1]
            r2 = xipos[b, 2] - o[i, 2]
            s0 += m * r0
            s1 += m * r1
            s2 += m * r2
            # R diag(I) R^T with R = ximat (row-major 3x3)
            i0 = body_inertia[b, 0]
            i1 = body_inertia[b, 1]
            i2 = body_inertia[b, 2]
            R = ximat[b]
            a00 = R[0] * R[0] * i0 + R[1] * R[1] * i1 + R[2] * R[2] * i2
            a11 = R[3] * R[3] * i0 + R[4] * R[4] * i1 + R[5] * R[5] * i2
            a22 = R[6] * R[6] * i0 + R[7] * R[7] * i1 + R[8] * R[8] * i2
            a01 = R[0] * R[3] * i0 + R[1] * R[4] * i1 + R[2] * R[5] * i2
            a02 = R[0] * R[6] * i0 + R[1] * R[7] * i1 + R[2] * R[8] * i2
            a12 = R[3] * R[6] * i0 + R[4] * R[7] * i1 + R[5] * R[8] * i2
            rr = r0 * r0 + r1 * r1 + r2 * r2
            j00 += a00 + m * (rr - r0 * r0)
            j11 += a11 + m * (rr - r1 * r1)
            j22 += a22 + m * (rr - r2 * r2)
            j01 += a01 - m * r0 * r1
            j02 += a02 - m * r0 * r2
            j12 += a12 - m * r1 * r2
        s[i, 0] = s0
        s[i, 1] = s1
        s[i, 2] = s2
        J[i, 0, 0] = j00
        J[i, 1, 1] = j11
        J[i, 2, 2] = j22
        J[i, 0, 1] = j01
        J[i, 1, 0] = j01
        J[i, 0, 2] = j02
        J[i, 2, 0] = j02
        J[i, 1, 2] = j12
        J[i, 2, 1] = j12


@nb.njit(**_OPTS)
def measures(jtype, rel, tot_mass, gup, z, o, s, J, arm, g, dg, mii, dmii, a, da, swing, dswing, want):
    """The jointwise measures and their Jacobians X[i], dX[i, j] = ∂X_i/∂q_j.

    ``want`` bits: 1 torque, 2 acceleration (needs torque), 4 swing angle. Rows not wanted are
    left untouched. ``arm`` is added to M_ii (motor armature; zeros to match the paper).
    """
    n = z.shape[0]
    gx = gup[0]
    gy = gup[1]
    gz = gup[2]
    gnorm = math.sqrt(gx * gx + gy * gy + gz * gz)
    do_g = (want & 3) != 0
    do_a = (want & 2) != 0
    do_s = (want & 4) != 0
    for i in range(n):
        zi0 = z[i, 0]
        zi1 = z[i, 1]
        zi2 = z[i, 2]
        si0 = s[i, 0]
        si1 = s[i, 1]
        si2 = s[i, 2]
        hinge_i = jtype[i] == HINGE
        Mi = tot_mass[i]
        # ---- values ------------------------------------------------------------------------
        if hinge_i:
            c0, c1, c2 = _cross(zi0, zi1, zi2, si0, si1, si2)
            gi = c0 * gx + c1 * gy + c2 * gz  # (8)
            # M_ii = z^T J z  (25)
            Jz0 = J[i, 0, 0] * zi0 + J[i, 0, 1] * zi1 + J[i, 0, 2] * zi2
            Jz1 = J[i, 1, 0] * zi0 + J[i, 1, 1] * zi1 + J[i, 1, 2] * zi2
            Jz2 = J[i, 2, 0] * zi0 + J[i, 2, 1] * zi1 + J[i, 2, 2] * zi2
            Mii = zi0 * Jz0 + zi1 * Jz1 + zi2 * Jz2 + arm[i]
            # swing angle (38, 39, 42, 43): u1 = z·(ĝ×s), u2 = (s×z)·(z×ĝ)
            gs0, gs1, gs2 = _cross(gx, gy, gz, si0, si1, si2)
            u1 = zi0 * gs0 + zi1 * gs1 + zi2 * gs2
            sz0, sz1, sz2 = _cross(si0, si1, si2, zi0, zi1, zi2)
            zg0, zg1, zg2 = _cross(zi0, zi1, zi2, gx, gy, gz)
            u2 = sz0 * zg0 + sz1 * zg1 + sz2 * zg2
            snorm = math.sqrt(si0 * si0 + si1 * si1 + si2 * si2)
            den = u1 * u1 + u2 * u2
            tol = 1e-12 * snorm * gnorm
            degenerate = den <= tol * tol or snorm == 0.0
            th = 0.0 if degenerate else math.atan2(u1, u2)
        else:
            gi = Mi * (zi0 * gx + zi1 * gy + zi2 * gz)  # (12)
            Mii = Mi + arm[i]  # (28)
            degenerate = True
            th = 0.0
            u1 = 0.0
            u2 = 0.0
            den = 1.0
            Jz0 = Jz1 = Jz2 = 0.0
            gs0 = gs1 = gs2 = 0.0
            sz0 = sz1 = sz2 = 0.0
            zg0 = zg1 = zg2 = 0.0
        if do_g:
            g[i] = gi
        mii[i] = Mii
        if do_a:
            a[i] = -gi / Mii  # (22)
        if do_s:
            swing[i] = th
        # ---- derivatives -------------------------------------------------------------------
        for j in range(n):
            r = rel[i, j]
            if r == 0:
                if do_g:
                    dg[i, j] = 0.0
                dmii[i, j] = 0.0
                if do_a:
                    da[i, j] = 0.0
                if do_s:
                    dswing[i, j] = 0.0
                continue
            zj0 = z[j, 0]
            zj1 = z[j, 1]
            zj2 = z[j, 2]
            hinge_j = jtype[j] == HINGE
            # ∂z_i/∂q_j (14, 16)
            if hinge_j and r == INBOARD:
                dz0, dz1, dz2 = _cross(zj0, zj1, zj2, zi0, zi1, zi2)
            else:
                dz0 = dz1 = dz2 = 0.0
            # ∂s_i/∂q_j (15, 16)
            if hinge_j:
                if r == INBOARD:
                    ds0, ds1, ds2 = _cross(zj0, zj1, zj2, si0, si1, si2)
                else:
                    ds0, ds1, ds2 = _cross(zj0, zj1, zj2, s[j, 0], s[j, 1], s[j, 2])
            else:
                if r == OUTBOARD or j == i:
                    Mj = tot_mass[j]
                    ds0 = Mj * zj0
                    ds1 = Mj * zj1
                    ds2 = Mj * zj2
                else:
                    ds0 = ds1 = ds2 = 0.0
            # ∂g_i/∂q_j (11, 13)
            if hinge_i:
                e0, e1, e2 = _cross(dz0, dz1, dz2, si0, si1, si2)
                f0, f1, f2 = _cross(zi0, zi1, zi2, ds0, ds1, ds2)
                dgi = (e0 + f0) * gx + (e1 + f1) * gy + (e2 + f2) * gz
            else:
                dgi = Mi * (dz0 * gx + dz1 * gy + dz2 * gz)
            # ∂M_ii/∂q_j (29-35, with the corrected (31) and (33))
            dM = 0.0
            if hinge_i and r == OUTBOARD:
                p0 = o[j, 0] - o[i, 0]
                p1 = o[j, 1] - o[i, 1]
                p2 = o[j, 2] - o[i, 2]
                w0, w1, w2 = _cross(zi0, zi1, zi2, zj0, zj1, zj2)  # z_i × z_j
                if hinge_j:
                    zp0, zp1, zp2 = _cross(zi0, zi1, zi2, p0, p1, p2)
                    v0, v1, v2 = _cross(zj0, zj1, zj2, s[j, 0], s[j, 1], s[j, 2])
                    zv0, zv1, zv2 = _cross(zi0, zi1, zi2, v0, v1, v2)
                    Jjz0 = J[j, 0, 0] * zi0 + J[j, 0, 1] * zi1 + J[j, 0, 2] * zi2
                    Jjz1 = J[j, 1, 0] * zi0 + J[j, 1, 1] * zi1 + J[j, 1, 2] * zi2
                    Jjz2 = J[j, 2, 0] * zi0 + J[j, 2, 1] * zi1 + J[j, 2, 2] * zi2
                    dM = 2.0 * (zp0 * zv0 + zp1 * zv1 + zp2 * zv2 + w0 * Jjz0 + w1 * Jjz1 + w2 * Jjz2)
                else:
                    Mj = tot_mass[j]
                    t0 = s[j, 0] + Mj * p0
                    t1 = s[j, 1] + Mj * p1
                    t2 = s[j, 2] + Mj * p2
                    y0, y1, y2 = _cross(zi0, zi1, zi2, t0, t1, t2)
                    dM = 2.0 * (w0 * y0 + w1 * y1 + w2 * y2)
            if do_g:
                dg[i, j] = dgi
            dmii[i, j] = dM
            if do_a:
                da[i, j] = (-dgi * Mii + dM * gi) / (Mii * Mii)  # (24)
            if do_s:
                if degenerate:
                    dswing[i, j] = 0.0
                else:
                    # (44): ∂u1 = ∂z·(ĝ×s) + z·(ĝ×∂s)
                    h0, h1, h2 = _cross(gx, gy, gz, ds0, ds1, ds2)
                    du1 = dz0 * gs0 + dz1 * gs1 + dz2 * gs2 + zi0 * h0 + zi1 * h1 + zi2 * h2
                    # (45): ∂u2 = (∂s×z + s×∂z)·(z×ĝ) + (s×z)·(∂z×ĝ)
                    k0, k1, k2 = _cross(ds0, ds1, ds2, zi0, zi1, zi2)
                    l0, l1, l2 = _cross(si0, si1, si2, dz0, dz1, dz2)
                    m0, m1, m2 = _cross(dz0, dz1, dz2, gx, gy, gz)
                    du2 = (k0 + l0) * zg0 + (k1 + l1) * zg1 + (k2 + l2) * zg2 + sz0 * m0 + sz1 * m1 + sz2 * m2
                    dswing[i, j] = (du1 * u2 - du2 * u1) / den  # (41)


@nb.njit(**_OPTS)
def criterion(k, dk, W, grad, tmp):
    """f = kᵀWk (2) and ∇f = 2[Dk]ᵀWk (3); returns f, writes ∇f into `grad`."""
    n = k.shape[0]
    f = 0.0
    for r in range(n):
        acc = 0.0
        for c in range(n):
            acc += W[r, c] * k[c]
        tmp[r] = acc
        f += k[r] * acc
    for c in range(n):
        acc = 0.0
        for r in range(n):
            acc += dk[r, c] * tmp[r]
        grad[c] = 2.0 * acc
    return f


@intrinsic
def _voidptr(typingctx, addr):
    """An integer address as a ``void*`` (to view caller-owned buffers without passing them)."""
    sig = types.voidptr(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@nb.njit(**_OPTS)
def _f1(addr, n):
    return nb.carray(_voidptr(addr), (n,), dtype=np.float64)


@nb.njit(**_OPTS)
def _f2(addr, n, m):
    return nb.carray(_voidptr(addr), (n, m), dtype=np.float64)


@nb.njit(**_OPTS)
def _i1(addr, n):
    return nb.carray(_voidptr(addr), (n,), dtype=np.int64)


@nb.njit(**_OPTS)
def _i2(addr, n, m):
    return nb.carray(_voidptr(addr), (n, m), dtype=np.int64)


# Slots of the address table built by ftqp.measures.jointwise.Workspace
P_XAXIS, P_XANCHOR, P_XIPOS, P_XIMAT, P_BMASS, P_BINERTIA, P_SUBPTR, P_SUBIDX = range(8)
P_TOTMASS, P_GUP, P_JTYPE, P_REL, P_Z, P_O, P_S, P_J, P_QPOS, P_ARM = range(8, 18)
N_PTR = 18


@nb.njit(**_OPTS)
def set_q(ptr, dims, q):
    """Copy q into MuJoCo's qpos after checking it; returns 0, or −1 if q has a non-finite entry
    (apart from :func:`measures_into` because MuJoCo's kinematics run between the two)."""
    n = dims[0]
    qpos = _f1(ptr[P_QPOS], n)
    for k in range(n):
        v = q[k]
        if not math.isfinite(v):
            return -1
        qpos[k] = v
    return 0


@nb.njit(**_OPTS)
def measures_into(ptr, dims, out, want):
    """All measures and Jacobians from the current MuJoCo kinematics into one flat block `out`:
    [g, mii, a, swing] (n each) then [dg, dmii, da, dswing] (n*n each, row-major)."""
    n = dims[0]
    nbody = dims[1]
    nsub = dims[2]
    z = _f2(ptr[P_Z], n, 3)
    o = _f2(ptr[P_O], n, 3)
    s = _f2(ptr[P_S], n, 3)
    J = nb.carray(_voidptr(ptr[P_J]), (n, 3, 3), dtype=np.float64)
    tot = _f1(ptr[P_TOTMASS], n)
    composite(
        _f2(ptr[P_XAXIS], n, 3),
        _f2(ptr[P_XANCHOR], n, 3),
        _f2(ptr[P_XIPOS], nbody, 3),
        _f2(ptr[P_XIMAT], nbody, 9),
        _f1(ptr[P_BMASS], nbody),
        _f2(ptr[P_BINERTIA], nbody, 3),
        _i1(ptr[P_SUBPTR], n + 1),
        _i1(ptr[P_SUBIDX], nsub),
        tot,
        z,
        o,
        s,
        J,
    )
    base = out.ctypes.data
    nn = n * n
    measures(
        _i1(ptr[P_JTYPE], n),
        _i2(ptr[P_REL], n, n),
        tot,
        _f1(ptr[P_GUP], 3),
        z,
        o,
        s,
        J,
        _f1(ptr[P_ARM], n),
        _f1(base, n),
        _f2(base + 8 * (4 * n), n, n),
        _f1(base + 8 * n, n),
        _f2(base + 8 * (4 * n + nn), n, n),
        _f1(base + 8 * (2 * n), n),
        _f2(base + 8 * (4 * n + 2 * nn), n, n),
        _f1(base + 8 * (3 * n), n),
        _f2(base + 8 * (4 * n + 3 * nn), n, n),
        want,
    )


# ---- the control step (ftqp.control.controllers) ---------------------------------------------------------

S_SITEPOS, S_SITEMAT, S_JAC, S_Q, S_LOWER, S_UPPER, S_H, S_C, S_A, S_B, S_LB, S_UB = range(12)
S_W, S_BLOCK, S_REF, S_AXES, S_KINDS, S_SCALES, S_PARAMS, S_OUT, S_GRAD, S_TMP = range(12, 22)
S_CAPS = 22  #: per-joint rate caps (n), rad/s (m/s); inf where a joint is not capped
N_SPTR = 23
# S_PARAMS entries (PR_CAP is unused: the caps are per joint, in S_CAPS)
PR_K, PR_GAIN, PR_DT, PR_CAP, PR_DAMPING, PR_COST, PR_HASROT = range(7)
COST_NONE, COST_GRADIENT, COST_GAUSS_NEWTON = 0, 1, 2
# S_OUT entries: ‖e‖ on the tracked axes, f, and ‖e‖ of the tracked position (m) and rotation
# (rad) axes apart (the run's tolerance compares each with its own unit)
OUT_TASK_ERROR, OUT_F, OUT_POS_ERROR, OUT_ROT_ERROR = range(4)
N_OUT = 4


@nb.njit(**_OPTS)
def rotation_vector(E, out):
    """Rotation vector (axis × angle, angle in [0, π]) of a rotation matrix E (row-major 9)."""
    # matrix -> unit quaternion (Shepperd), then angle = 2 atan2(|v|, w)
    tr = E[0] + E[4] + E[8]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w = 0.25 * s
        x = (E[7] - E[5]) / s
        y = (E[2] - E[6]) / s
        z = (E[3] - E[1]) / s
    elif E[0] > E[4] and E[0] > E[8]:
        s = 2.0 * math.sqrt(1.0 + E[0] - E[4] - E[8])
        w = (E[7] - E[5]) / s
        x = 0.25 * s
        y = (E[1] + E[3]) / s
        z = (E[2] + E[6]) / s
    elif E[4] > E[8]:
        s = 2.0 * math.sqrt(1.0 + E[4] - E[0] - E[8])
        w = (E[2] - E[6]) / s
        x = (E[1] + E[3]) / s
        y = 0.25 * s
        z = (E[5] + E[7]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + E[8] - E[0] - E[4])
        w = (E[3] - E[1]) / s
        x = (E[2] + E[6]) / s
        y = (E[5] + E[7]) / s
        z = 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    vn = math.sqrt(x * x + y * y + z * z)
    if vn < 1e-300:
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 0.0
        return
    angle = 2.0 * math.atan2(vn, w)
    f = angle / vn
    out[0] = f * x
    out[1] = f * y
    out[2] = f * z


@nb.njit(**_OPTS)
def assemble(ptr, dims):
    """The step QP from the current kinematics and measures (math.md §5), written in place:

    A = J (tracked rows), b = ẋ_d + K (x_d − x), lb/ub = per-joint rate caps ∩ joint limits,
    f = Σ scale kᵀWk (2), ∇f (3), and H, c of the chosen cost form.
    """
    n = dims[0]
    m = dims[1]
    T = dims[2]
    pos = _f1(ptr[S_SITEPOS], 3)
    mat = _f1(ptr[S_SITEMAT], 9)
    jac = _f2(ptr[S_JAC], 6, n)
    q = _f1(ptr[S_Q], n)
    lower = _f1(ptr[S_LOWER], n)
    upper = _f1(ptr[S_UPPER], n)
    H = _f2(ptr[S_H], n, n)
    c = _f1(ptr[S_C], n)
    A = _f2(ptr[S_A], m, n)
    b = _f1(ptr[S_B], m)
    lb = _f1(ptr[S_LB], n)
    ub = _f1(ptr[S_UB], n)
    W = nb.carray(_voidptr(ptr[S_W]), (T, n, n), dtype=np.float64)
    block = _f1(ptr[S_BLOCK], 4 * n + 4 * n * n)
    ref = _f1(ptr[S_REF], 18)  # pos 3, vel 3, rot 9, omega 3
    axes = _i1(ptr[S_AXES], m)
    kinds = _i1(ptr[S_KINDS], T)
    scales = _f1(ptr[S_SCALES], T)
    prm = _f1(ptr[S_PARAMS], 8)
    out = _f1(ptr[S_OUT], N_OUT)
    grad = _f1(ptr[S_GRAD], n)
    tmp = _f1(ptr[S_TMP], 4 * n + 18)  # [gt n | wk n | GN n | · n | e 6 | rotvec 3 | R_d Rᵀ 9]
    caps = _f1(ptr[S_CAPS], n)
    K = prm[PR_K]
    dt = prm[PR_DT]
    # task error e (6) and commanded velocity on the tracked axes
    e6 = tmp[4 * n : 4 * n + 6]
    e6[0] = ref[0] - pos[0]
    e6[1] = ref[1] - pos[1]
    e6[2] = ref[2] - pos[2]
    if prm[PR_HASROT] != 0.0:
        E = tmp[4 * n + 9 : 4 * n + 18]  # R_d Rᵀ (its own slot: gt/wk/e must not overlap it)
        for r in range(3):
            for cc in range(3):
                E[3 * r + cc] = (
                    ref[6 + 3 * r] * mat[3 * cc]
                    + ref[6 + 3 * r + 1] * mat[3 * cc + 1]
                    + ref[6 + 3 * r + 2] * mat[3 * cc + 2]
                )
        rotation_vector(E, tmp[4 * n + 6 : 4 * n + 9])
        for k in range(3):
            e6[3 + k] = tmp[4 * n + 6 + k]
    else:
        e6[3] = 0.0
        e6[4] = 0.0
        e6[5] = 0.0
    pos2 = 0.0
    rot2 = 0.0
    for r in range(m):
        ax = axes[r]
        er = e6[ax]
        if ax < 3:
            pos2 += er * er
        else:
            rot2 += er * er
        ff = ref[3 + ax] if ax < 3 else ref[15 + ax - 3]
        b[r] = ff + K * er
        for j in range(n):
            A[r, j] = jac[ax, j]
    out[OUT_TASK_ERROR] = math.sqrt(pos2 + rot2)
    out[OUT_POS_ERROR] = math.sqrt(pos2)
    out[OUT_ROT_ERROR] = math.sqrt(rot2)
    # bounds: lb = max(-cap_j, (q_min - q)/dt), ub = min(cap_j, (q_max - q)/dt), never excluding 0
    for j in range(n):
        lo = (lower[j] - q[j]) / dt
        hi = (upper[j] - q[j]) / dt
        if lo > 0.0:
            lo = 0.0
        if hi < 0.0:
            hi = 0.0
        cap = caps[j]  # > 0; inf: not capped
        if lo < -cap:
            lo = -cap
        if hi > cap:
            hi = cap
        lb[j] = lo
        ub[j] = hi
    # measure f and gradient (2, 3)
    f = 0.0
    for j in range(n):
        grad[j] = 0.0
    gt = tmp[:n]
    wk = tmp[n : 2 * n]
    nn = n * n
    for t in range(T):
        kind = kinds[t]  # 0 torque, 2 acceleration, 3 swing: slot in the block
        k = block[kind * n : (kind + 1) * n]
        dk = block[4 * n + kind * nn : 4 * n + (kind + 1) * nn]
        ft = criterion(k, dk.reshape((n, n)), W[t], gt, wk)
        f += scales[t] * ft
        for j in range(n):
            grad[j] += scales[t] * gt[j]
    out[OUT_F] = f
    cost = prm[PR_COST]
    gain = prm[PR_GAIN]
    for r in range(n):
        for cc in range(n):
            H[r, cc] = 0.0
    if cost == COST_GRADIENT:
        for j in range(n):
            H[j, j] = 1.0
            c[j] = gain * grad[j]
    elif cost == COST_GAUSS_NEWTON:
        # H = k dt² Σ scale DkᵀWDk + λ1, c = k dt Σ scale DkᵀWk = ½ k dt ∇f
        for t in range(T):
            kind = kinds[t]
            dk = block[4 * n + kind * nn : 4 * n + (kind + 1) * nn].reshape((n, n))
            w = W[t]
            sc = scales[t] * gain * dt * dt
            for a in range(n):
                for r in range(n):
                    # (W Dk)[r, a]
                    acc = 0.0
                    for s in range(n):
                        acc += w[r, s] * dk[s, a]
                    tmp[2 * n + r] = acc
                for bb in range(a, n):
                    acc = 0.0
                    for r in range(n):
                        acc += dk[r, bb] * tmp[2 * n + r]
                    H[a, bb] += sc * acc
                    if bb != a:
                        H[bb, a] += sc * acc
        for j in range(n):
            H[j, j] += prm[PR_DAMPING]
            c[j] = 0.5 * gain * dt * grad[j]
    else:
        for j in range(n):
            H[j, j] = 1.0
            c[j] = 0.0


@nb.njit(**_OPTS)
def accept(A, b, lb, ub, x, tol_eq, tol_box):
    """True if x meets A x = b and the box to tolerance; then x is projected onto the box."""
    m, n = A.shape
    bmax = 0.0
    for r in range(m):
        if abs(b[r]) > bmax:
            bmax = abs(b[r])
    for r in range(m):
        acc = -b[r]
        for j in range(n):
            acc += A[r, j] * x[j]
        if abs(acc) > tol_eq * (1.0 + bmax):
            return False
    for j in range(n):
        if x[j] < lb[j] - tol_box or x[j] > ub[j] + tol_box:
            return False
    for j in range(n):
        if x[j] < lb[j]:
            x[j] = lb[j]
        elif x[j] > ub[j]:
            x[j] = ub[j]
    return True


# Slots of the address table built by ftqp.sim.plants.MujocoPlant (MjData buffers and the plant's own)
V_QFRC, V_QPOS, V_BIAS, V_REF, V_HQD, V_KP, V_KDQD, V_ON = range(8)
N_SERVO = 8


@nb.njit(**_OPTS)
def servo_into(ptr, n):
    """The servo torque of one physics step, into ``qfrc_applied`` (see :mod:`ftqp.sim.plants`):
    τ = on·qfrc_bias + K_p,on (r − q) + K_d,on q̇_ref (the −K_d q̇ part is MuJoCo's implicit joint
    damping); then the reference moves on, r ← r + h·q̇_ref. ``on`` is 1 for servoed joints, 0 for
    failed or locked ones (whose K_p,on and K_d,on q̇_ref are 0 too)."""
    f = _f1(ptr[V_QFRC], n)
    q = _f1(ptr[V_QPOS], n)
    bias = _f1(ptr[V_BIAS], n)
    r = _f1(ptr[V_REF], n)
    hqd = _f1(ptr[V_HQD], n)
    kp = _f1(ptr[V_KP], n)
    kdqd = _f1(ptr[V_KDQD], n)
    on = _f1(ptr[V_ON], n)
    for i in range(n):
        f[i] = on[i] * bias[i] + kp[i] * (r[i] - q[i]) + kdqd[i]
        r[i] += hqd[i]
