"""Compiled kernel (numba) for the jointwise measures on trees with any MuJoCo joints.

One pass per call, from MuJoCo's world-frame kinematics (``xpos``, ``xmat``, ``xipos``,
``ximat``, ``xanchor``, ``xaxis`` after ``mj_kinematics``) into caller-owned buffers; nothing
is allocated. Every buffer is reached through one address table (slots ``G_*``) so a call passes
three arguments. The mathematics is ``docs/math.md`` § "General dofs":

* each velocity coordinate k moves the subtree of its body rigidly with the world twist
  (ω_k, v_k at p_k): hinge (xaxis, 0, xanchor), slide (0, xaxis), ball coordinate d
  (column d of the body's xmat, 0, xanchor), free translation d (0, e_d), free rotation d
  (column d of xmat, 0, xpos);
* subtree sums per body by one backward pass (mass, first moment and inertia about the body
  origin), shifted to each point that needs them;
* for a measured joint i: rotational dofs inboard of i enter through one 3-vector dot per
  measure (∂X_i/∂q_k = ω_k · χ_i), dofs outboard through the subtree vector
  δ_k = M_k v_k + ω_k × s_k and the symmetric matrix A_k (∂M_ii).
"""

from __future__ import annotations

import math

import numba as nb

from ftqp import mjc
from ftqp.measures.kernels import _f1, _f2, _i1, _i2

_OPTS = dict(cache=True, fastmath=False, nogil=True)

# dof kinds (GeneralModel.dof_kind)
K_HINGE, K_SLIDE, K_BALL, K_FREE_T, K_FREE_R = range(5)
# measured joint types
M_HINGE, M_SLIDE = 0, 1

# address-table slots (ftqp.measures.general.GeneralModel builds the table)
(
    G_XPOS,
    G_XMAT,
    G_XIPOS,
    G_XIMAT,
    G_XANCHOR,
    G_XAXIS,
    G_PARENT,
    G_BMASS,
    G_BINERTIA,
    G_DKIND,
    G_DJNT,
    G_DBODY,
    G_DAX,
    G_DNEED,
    G_MJNT,
    G_MTYPE,
    G_MBODY,
    G_ANCPTR,
    G_ANCIDX,
    G_OUTRNG,
    G_GUP,
    G_ARM,
    G_BM,
    G_BF,
    G_BJ,
    G_OMEGA,
    G_DELTA,
    G_AK,
    G_QPOS,
    G_ZPTR,
    G_ZIDX,
    G_ROOT,
    G_MJFN,
    G_MJMODEL,
    G_MJDATA,
) = range(35)
N_GPTR = 35
# dims slots
D_NBODY, D_NV, D_M, D_NANC, D_NOUT, D_NQ, D_NJNT, D_NZERO = range(8)  # D_NOUT: informative
N_DIMS = 8


@nb.njit(**_OPTS)
def compute_into(ptr, dims, q, out):
    """The whole call in one pass: q into qpos, MuJoCo's ``mj_kinematics`` (called through its
    address in the table), then :func:`general_into`. Returns 0, or −1 if q is not finite."""
    if set_qpos(ptr, dims, q) != 0:
        return -1
    mjc.call2(ptr[G_MJFN], ptr[G_MJMODEL], ptr[G_MJDATA])
    general_into(ptr, dims, out)
    return 0


@nb.njit(**_OPTS)
def set_qpos(ptr, dims, q):
    """Copy q into MuJoCo's qpos; returns 0, or −1 if q has a non-finite entry."""
    nq = dims[D_NQ]
    qpos = _f1(ptr[G_QPOS], nq)
    for k in range(nq):
        v = q[k]
        if not math.isfinite(v):
            return -1
        qpos[k] = v
    return 0


@nb.njit(**_OPTS)
def _subtrees(nbody, parent, bmass, binertia, xpos, xipos, ximat, bM, bF, bJ):
    """Per body b: subtree mass bM, first moment bF = Σ m (c − x_b) and inertia bJ (xx yy zz xy
    xz yz) about the body origin x_b, world axes (one backward pass; parent id < child id)."""
    for b in range(nbody):
        m = bmass[b]
        r0 = xipos[b, 0] - xpos[b, 0]
        r1 = xipos[b, 1] - xpos[b, 1]
        r2 = xipos[b, 2] - xpos[b, 2]
        i0 = binertia[b, 0]
        i1 = binertia[b, 1]
        i2 = binertia[b, 2]
        R = ximat[b]
        rr = r0 * r0 + r1 * r1 + r2 * r2
        bM[b] = m
        bF[b, 0] = m * r0
        bF[b, 1] = m * r1
        bF[b, 2] = m * r2
        bJ[b, 0] = R[0] * R[0] * i0 + R[1] * R[1] * i1 + R[2] * R[2] * i2 + m * (rr - r0 * r0)
        bJ[b, 1] = R[3] * R[3] * i0 + R[4] * R[4] * i1 + R[5] * R[5] * i2 + m * (rr - r1 * r1)
        bJ[b, 2] = R[6] * R[6] * i0 + R[7] * R[7] * i1 + R[8] * R[8] * i2 + m * (rr - r2 * r2)
        bJ[b, 3] = R[0] * R[3] * i0 + R[1] * R[4] * i1 + R[2] * R[5] * i2 - m * r0 * r1
        bJ[b, 4] = R[0] * R[6] * i0 + R[1] * R[7] * i1 + R[2] * R[8] * i2 - m * r0 * r2
        bJ[b, 5] = R[3] * R[6] * i0 + R[4] * R[7] * i1 + R[5] * R[8] * i2 - m * r1 * r2
    for b in range(nbody - 1, 0, -1):
        p = parent[b]
        if p == 0:
            continue
        d0 = xpos[b, 0] - xpos[p, 0]
        d1 = xpos[b, 1] - xpos[p, 1]
        d2 = xpos[b, 2] - xpos[p, 2]
        M = bM[b]
        F0 = bF[b, 0]
        F1 = bF[b, 1]
        F2 = bF[b, 2]
        bM[p] += M
        bF[p, 0] += F0 + M * d0
        bF[p, 1] += F1 + M * d1
        bF[p, 2] += F2 + M * d2
        # J about x_p = J about x_b + 2(F·d)1 − (F dᵀ + d Fᵀ) + M(|d|²1 − d dᵀ)
        fd = F0 * d0 + F1 * d1 + F2 * d2
        dd = d0 * d0 + d1 * d1 + d2 * d2
        bJ[p, 0] += bJ[b, 0] + 2.0 * fd - 2.0 * F0 * d0 + M * (dd - d0 * d0)
        bJ[p, 1] += bJ[b, 1] + 2.0 * fd - 2.0 * F1 * d1 + M * (dd - d1 * d1)
        bJ[p, 2] += bJ[b, 2] + 2.0 * fd - 2.0 * F2 * d2 + M * (dd - d2 * d2)
        bJ[p, 3] += bJ[b, 3] - (F0 * d1 + d0 * F1) - M * d0 * d1
        bJ[p, 4] += bJ[b, 4] - (F0 * d2 + d0 * F2) - M * d0 * d2
        bJ[p, 5] += bJ[b, 5] - (F1 * d2 + d1 * F2) - M * d1 * d2


@nb.njit(**_OPTS)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(**_OPTS)
def general_into(ptr, dims, out):
    """Measures of the measured joints and their (m, nv) Jacobians into the flat block `out`:
    [g, mii, a, swing] (m each) then [dg, dmii, da, dswing] (m·nv each, row-major)."""
    nbody = dims[D_NBODY]
    nv = dims[D_NV]
    m = dims[D_M]
    njnt = dims[D_NJNT]
    xpos = _f2(ptr[G_XPOS], nbody, 3)
    xmat = _f2(ptr[G_XMAT], nbody, 9)
    xanchor = _f2(ptr[G_XANCHOR], njnt, 3)
    xaxis = _f2(ptr[G_XAXIS], njnt, 3)
    bM = _f1(ptr[G_BM], nbody)
    bF = _f2(ptr[G_BF], nbody, 3)
    bJ = _f2(ptr[G_BJ], nbody, 6)
    _subtrees(
        nbody,
        _i1(ptr[G_PARENT], nbody),
        _f1(ptr[G_BMASS], nbody),
        _f2(ptr[G_BINERTIA], nbody, 3),
        xpos,
        _f2(ptr[G_XIPOS], nbody, 3),
        _f2(ptr[G_XIMAT], nbody, 9),
        bM,
        bF,
        bJ,
    )
    dkind = _i1(ptr[G_DKIND], nv)
    djnt = _i1(ptr[G_DJNT], nv)
    dbody = _i1(ptr[G_DBODY], nv)
    dax = _i1(ptr[G_DAX], nv)
    rootb = _i1(ptr[G_ROOT], nbody)
    dneed = _i1(ptr[G_DNEED], nv)
    # per-dof scratch, one row per component (structure of arrays: the outboard loop vectorises)
    omega = _f2(ptr[G_OMEGA], 3, nv)
    delta = _f2(ptr[G_DELTA], 3, nv)
    Ak = _f2(ptr[G_AK], 6, nv)  # coefficients of z0² z1² z2² z0z1 z0z2 z1z2 in ∂M_ii
    # ---- per dof: world twist, and for dofs outboard of a measured hinge δ_k, A_k --------------
    for k in range(nv):
        kind = dkind[k]
        b = dbody[k]
        if kind == K_HINGE or kind == K_SLIDE:
            jn = djnt[k]
            a0 = xaxis[jn, 0]
            a1 = xaxis[jn, 1]
            a2 = xaxis[jn, 2]
            p0 = xanchor[jn, 0]
            p1 = xanchor[jn, 1]
            p2 = xanchor[jn, 2]
        elif kind == K_FREE_T:
            d = dax[k]
            a0 = 1.0 if d == 0 else 0.0
            a1 = 1.0 if d == 1 else 0.0
            a2 = 1.0 if d == 2 else 0.0
            p0 = xpos[b, 0]
            p1 = xpos[b, 1]
            p2 = xpos[b, 2]
        else:  # ball or free rotation: column d of the body's xmat (the child frame)
            d = dax[k]
            a0 = xmat[b, d]
            a1 = xmat[b, 3 + d]
            a2 = xmat[b, 6 + d]
            if kind == K_BALL:
                jn = djnt[k]
                p0 = xanchor[jn, 0]
                p1 = xanchor[jn, 1]
                p2 = xanchor[jn, 2]
            else:
                p0 = xpos[b, 0]
                p1 = xpos[b, 1]
                p2 = xpos[b, 2]
        rot = kind != K_SLIDE and kind != K_FREE_T
        if rot:
            omega[0, k] = a0
            omega[1, k] = a1
            omega[2, k] = a2
        else:
            omega[0, k] = 0.0
            omega[1, k] = 0.0
            omega[2, k] = 0.0
        if dneed[k] == 0:
            continue
        Mk = bM[b]
        # s_k about p_k and (rotational dofs) J_k about p_k
        e0 = p0 - xpos[b, 0]
        e1 = p1 - xpos[b, 1]
        e2 = p2 - xpos[b, 2]
        s0 = bF[b, 0] - Mk * e0
        s1 = bF[b, 1] - Mk * e1
        s2 = bF[b, 2] - Mk * e2
        if rot:
            fe = bF[b, 0] * e0 + bF[b, 1] * e1 + bF[b, 2] * e2
            ee = e0 * e0 + e1 * e1 + e2 * e2
            F0 = bF[b, 0]
            F1 = bF[b, 1]
            F2 = bF[b, 2]
            j00 = bJ[b, 0] - 2.0 * fe + 2.0 * F0 * e0 + Mk * (ee - e0 * e0)
            j11 = bJ[b, 1] - 2.0 * fe + 2.0 * F1 * e1 + Mk * (ee - e1 * e1)
            j22 = bJ[b, 2] - 2.0 * fe + 2.0 * F2 * e2 + Mk * (ee - e2 * e2)
            j01 = bJ[b, 3] + (F0 * e1 + e0 * F1) - Mk * e0 * e1
            j02 = bJ[b, 4] + (F0 * e2 + e0 * F2) - Mk * e0 * e2
            j12 = bJ[b, 5] + (F1 * e2 + e1 * F2) - Mk * e1 * e2
            # δ = ω × s
            dl0, dl1, dl2 = _cross(a0, a1, a2, s0, s1, s2)
            # P = [ω]× J ; Q = P + Pᵀ
            P00 = a1 * j02 - a2 * j01
            P01 = a1 * j12 - a2 * j11
            P02 = a1 * j22 - a2 * j12
            P10 = a2 * j00 - a0 * j02
            P11 = a2 * j01 - a0 * j12
            P12 = a2 * j02 - a0 * j22
            P20 = a0 * j01 - a1 * j00
            P21 = a0 * j11 - a1 * j01
            P22 = a0 * j12 - a1 * j02
            Ak[0, k] = 2.0 * P00
            Ak[1, k] = 2.0 * P11
            Ak[2, k] = 2.0 * P22
            Ak[3, k] = 2.0 * (P01 + P10)
            Ak[4, k] = 2.0 * (P02 + P20)
            Ak[5, k] = 2.0 * (P12 + P21)
        else:
            # δ = M v ; A = 2(v·s)1 − (v sᵀ + s vᵀ)
            dl0 = Mk * a0
            dl1 = Mk * a1
            dl2 = Mk * a2
            vs = 2.0 * (a0 * s0 + a1 * s1 + a2 * s2)
            Ak[0, k] = vs - 2.0 * a0 * s0
            Ak[1, k] = vs - 2.0 * a1 * s1
            Ak[2, k] = vs - 2.0 * a2 * s2
            Ak[3, k] = -2.0 * (a0 * s1 + s0 * a1)
            Ak[4, k] = -2.0 * (a0 * s2 + s0 * a2)
            Ak[5, k] = -2.0 * (a1 * s2 + s1 * a2)
        delta[0, k] = dl0
        delta[1, k] = dl1
        delta[2, k] = dl2
        # fold the p_k terms of ∂M_ii into A_k (z unit): A_k − (δ p̃ᵀ + p̃ δᵀ) + 2(δ·p̃)1, with
        # p̃ = p_k − r relative to the tree's root body r (the measured joint uses the same r)
        rb = rootb[b]
        t0 = p0 - xpos[rb, 0]
        t1 = p1 - xpos[rb, 1]
        t2 = p2 - xpos[rb, 2]
        dp2 = 2.0 * (dl0 * t0 + dl1 * t1 + dl2 * t2)
        Ak[0, k] += dp2 - 2.0 * dl0 * t0
        Ak[1, k] += dp2 - 2.0 * dl1 * t1
        Ak[2, k] += dp2 - 2.0 * dl2 * t2
        Ak[3, k] -= 2.0 * (dl0 * t1 + t0 * dl1)
        Ak[4, k] -= 2.0 * (dl0 * t2 + t0 * dl2)
        Ak[5, k] -= 2.0 * (dl1 * t2 + t1 * dl2)
    # ---- per measured joint --------------------------------------------------------------------
    mjnt = _i1(ptr[G_MJNT], m)
    mtype = _i1(ptr[G_MTYPE], m)
    mbody = _i1(ptr[G_MBODY], m)
    anc_ptr = _i1(ptr[G_ANCPTR], m + 1)
    anc_rng = _i2(ptr[G_ANCIDX], max(dims[D_NANC], 1), 2)  # inboard dof ranges [lo, hi) of row i
    out_rng = _i2(ptr[G_OUTRNG], m, 2)  # outboard dofs of row i: range(out_rng[i, 0], out_rng[i, 1])
    gup = _f1(ptr[G_GUP], 3)
    arm = _f1(ptr[G_ARM], m)
    gx = gup[0]
    gy = gup[1]
    gz = gup[2]
    gnorm = math.sqrt(gx * gx + gy * gy + gz * gz)
    g = out[0:m]
    mii = out[m : 2 * m]
    acc = out[2 * m : 3 * m]
    swing = out[3 * m : 4 * m]
    base = 4 * m
    mn = m * nv
    dg = out[base : base + mn]
    dmii = out[base + mn : base + 2 * mn]
    da = out[base + 2 * mn : base + 3 * mn]
    dsw = out[base + 3 * mn : base + 4 * mn]
    z_ptr = _i1(ptr[G_ZPTR], m + 1)
    z_idx = _i1(ptr[G_ZIDX], max(dims[D_NZERO], 1))
    for i in range(m):
        row = i * nv
        # zeros where dof k does not move X_i: a contiguous fill of the row (vectorised) when
        # most of it is zero, else only the listed entries
        if 2 * (z_ptr[i + 1] - z_ptr[i]) > nv:
            for k in range(row, row + nv):
                dg[k] = 0.0
                dmii[k] = 0.0
                da[k] = 0.0
                dsw[k] = 0.0
        else:
            for p in range(z_ptr[i], z_ptr[i + 1]):
                k = z_idx[p]
                dg[row + k] = 0.0
                dmii[row + k] = 0.0
                da[row + k] = 0.0
                dsw[row + k] = 0.0
        jn = mjnt[i]
        b = mbody[i]
        zi0 = xaxis[jn, 0]
        zi1 = xaxis[jn, 1]
        zi2 = xaxis[jn, 2]
        o0 = xanchor[jn, 0]
        o1 = xanchor[jn, 1]
        o2 = xanchor[jn, 2]
        Mi = bM[b]
        if mtype[i] == M_HINGE:
            e0 = o0 - xpos[b, 0]
            e1 = o1 - xpos[b, 1]
            e2 = o2 - xpos[b, 2]
            F0 = bF[b, 0]
            F1 = bF[b, 1]
            F2 = bF[b, 2]
            si0 = F0 - Mi * e0
            si1 = F1 - Mi * e1
            si2 = F2 - Mi * e2
            fe = F0 * e0 + F1 * e1 + F2 * e2
            ee = e0 * e0 + e1 * e1 + e2 * e2
            j00 = bJ[b, 0] - 2.0 * fe + 2.0 * F0 * e0 + Mi * (ee - e0 * e0)
            j11 = bJ[b, 1] - 2.0 * fe + 2.0 * F1 * e1 + Mi * (ee - e1 * e1)
            j22 = bJ[b, 2] - 2.0 * fe + 2.0 * F2 * e2 + Mi * (ee - e2 * e2)
            j01 = bJ[b, 3] + (F0 * e1 + e0 * F1) - Mi * e0 * e1
            j02 = bJ[b, 4] + (F0 * e2 + e0 * F2) - Mi * e0 * e2
            j12 = bJ[b, 5] + (F1 * e2 + e1 * F2) - Mi * e1 * e2
            zz0 = zi0 * zi0
            zz1 = zi1 * zi1
            zz2 = zi2 * zi2
            zz3 = zi0 * zi1
            zz4 = zi0 * zi2
            zz5 = zi1 * zi2
            # values (8), (25), (22), (38, 39)
            c0, c1, c2 = _cross(zi0, zi1, zi2, si0, si1, si2)
            gi = c0 * gx + c1 * gy + c2 * gz
            Mii = j00 * zz0 + j11 * zz1 + j22 * zz2 + 2.0 * (j01 * zz3 + j02 * zz4 + j12 * zz5) + arm[i]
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
            # inboard rotational dofs: ∂X_i/∂q_k = ω_k · χ_i
            # torque: χ = (z × s) × ĝ
            hg0, hg1, hg2 = _cross(c0, c1, c2, gx, gy, gz)
            # swing: ∂u1 = ω·a1, a1 = z×(ĝ×s) + s×(z×ĝ); ∂u2 = ω·a2, a2 = (s×z)×(z×ĝ) − (z·ĝ)(s×z)
            if degenerate:
                hs0 = hs1 = hs2 = 0.0
                bs0 = bs1 = bs2 = 0.0
            else:
                x0, x1, x2 = _cross(zi0, zi1, zi2, gs0, gs1, gs2)
                y0, y1, y2 = _cross(si0, si1, si2, zg0, zg1, zg2)
                v0, v1, v2 = _cross(sz0, sz1, sz2, zg0, zg1, zg2)
                zdg = zi0 * gx + zi1 * gy + zi2 * gz
                a10 = x0 + y0
                a11 = x1 + y1
                a12 = x2 + y2
                a20 = v0 - zdg * sz0
                a21 = v1 - zdg * sz1
                a22 = v2 - zdg * sz2
                hs0 = (a10 * u2 - a20 * u1) / den
                hs1 = (a11 * u2 - a21 * u1) / den
                hs2 = (a12 * u2 - a22 * u1) / den
                # outboard: ∂u1 = δ·(z×ĝ), ∂u2 = δ·(z×(z×ĝ))
                q0, q1, q2 = _cross(zi0, zi1, zi2, zg0, zg1, zg2)
                bs0 = (zg0 * u2 - q0 * u1) / den
                bs1 = (zg1 * u2 - q1 * u1) / den
                bs2 = (zg2 * u2 - q2 * u1) / den
            # outboard torque: ∂g = δ·(ĝ × z)
            gz0, gz1, gz2 = _cross(gx, gy, gz, zi0, zi1, zi2)
            # ∂M_ii = zzᵀA_k + δ_k·w_i with w_i = 2((z·õ) z − õ), õ = o_i − r
            rb = rootb[b]
            ot0 = o0 - xpos[rb, 0]
            ot1 = o1 - xpos[rb, 1]
            ot2 = o2 - xpos[rb, 2]
            zo = 2.0 * (zi0 * ot0 + zi1 * ot1 + zi2 * ot2)
            wi0 = zo * zi0 - 2.0 * ot0
            wi1 = zo * zi1 - 2.0 * ot1
            wi2 = zo * zi2 - 2.0 * ot2
            inv = 1.0 / Mii
            inv2 = inv * inv
            # inboard dofs: a few contiguous ranges (translations in them have ω = 0: zero entries)
            for p in range(anc_ptr[i], anc_ptr[i + 1]):
                lo = anc_rng[p, 0]
                hi = anc_rng[p, 1]
                W0 = omega[0, lo:hi]
                W1 = omega[1, lo:hi]
                W2 = omega[2, lo:hi]
                og = dg[row + lo : row + hi]
                om = dmii[row + lo : row + hi]
                oa = da[row + lo : row + hi]
                os = dsw[row + lo : row + hi]
                for t in range(hi - lo):
                    w0 = W0[t]
                    w1 = W1[t]
                    w2 = W2[t]
                    dgk = w0 * hg0 + w1 * hg1 + w2 * hg2
                    og[t] = dgk
                    om[t] = 0.0
                    oa[t] = (0.0 - dgk) * inv  # (24) with ∂M_ii = 0
                    os[t] = w0 * hs0 + w1 * hs1 + w2 * hs2
            # outboard dofs: one contiguous range; 1-D views so the loop vectorises
            lo = out_rng[i, 0]
            hi = out_rng[i, 1]
            D0 = delta[0, lo:hi]
            D1 = delta[1, lo:hi]
            D2 = delta[2, lo:hi]
            A0 = Ak[0, lo:hi]
            A1 = Ak[1, lo:hi]
            A2 = Ak[2, lo:hi]
            A3 = Ak[3, lo:hi]
            A4 = Ak[4, lo:hi]
            A5 = Ak[5, lo:hi]
            og = dg[row + lo : row + hi]
            om = dmii[row + lo : row + hi]
            oa = da[row + lo : row + hi]
            os = dsw[row + lo : row + hi]
            for t in range(hi - lo):
                d0 = D0[t]
                d1 = D1[t]
                d2 = D2[t]
                dgk = d0 * gz0 + d1 * gz1 + d2 * gz2
                dM = (
                    A0[t] * zz0
                    + A1[t] * zz1
                    + A2[t] * zz2
                    + A3[t] * zz3
                    + A4[t] * zz4
                    + A5[t] * zz5
                    + d0 * wi0
                    + d1 * wi1
                    + d2 * wi2
                )
                og[t] = dgk
                om[t] = dM
                oa[t] = (-dgk * Mii + dM * gi) * inv2
                os[t] = d0 * bs0 + d1 * bs1 + d2 * bs2
        else:
            # slide (12), (28): g = M z·ĝ, M_ii = M; only inboard rotations change z
            zdg = zi0 * gx + zi1 * gy + zi2 * gz
            gi = Mi * zdg
            Mii = Mi + arm[i]
            th = 0.0
            hg0, hg1, hg2 = _cross(Mi * zi0, Mi * zi1, Mi * zi2, gx, gy, gz)
            inv = 1.0 / Mii
            for p in range(anc_ptr[i], anc_ptr[i + 1]):
                lo = anc_rng[p, 0]
                hi = anc_rng[p, 1]
                W0 = omega[0, lo:hi]
                W1 = omega[1, lo:hi]
                W2 = omega[2, lo:hi]
                og = dg[row + lo : row + hi]
                om = dmii[row + lo : row + hi]
                oa = da[row + lo : row + hi]
                os = dsw[row + lo : row + hi]
                for t in range(hi - lo):
                    dgk = W0[t] * hg0 + W1[t] * hg1 + W2[t] * hg2
                    og[t] = dgk
                    om[t] = 0.0
                    oa[t] = (0.0 - dgk) * inv
                    os[t] = 0.0
        g[i] = gi
        mii[i] = Mii
        acc[i] = -gi / Mii
        swing[i] = th
