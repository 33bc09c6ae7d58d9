"""Compiled kernel (numba) for the whole-body step QP: the same mathematics as the reference build
:meth:`ftqp.control.wholebody.WholeBodyController.build_reference`, in one call, into caller-owned
buffers; nothing is allocated.

One call of :func:`assemble`: q into ``qpos``; MuJoCo's ``mj_kinematics`` and ``mj_comPos``; every
known task's Jacobian (MuJoCo's own ``mj_jacSite`` / ``mj_jacBody`` / ``mj_jacSubtreeCom``, called
through their C addresses, so the Jacobians are MuJoCo's to the bit), error and commanded velocity
v = v_ff + K e; the hard rows ``A u = b`` (contacts first); the fault-measure terms
(:func:`ftqp.measures.general_kernels.general_into` on the same ``MjData``: f = Σ scale kᵀWk (2),
∇f = 2 Dkᵀ W k (3), Gauss–Newton Σ scale DkᵀWDk) and the soft tasks into ``H, c``; the box
bounds ``lb, ub``; the ``com_support`` rows ``G u ≤ h``; and, when the backend is daqp, its
constraint buffers. All in u coordinates (:mod:`ftqp.control.state`: the free joint's linear
columns times the base rotation R).

The data the kernel reads are NumPy **record arrays with named fields** (no slot tables):
:data:`CTX` (one record: MuJoCo addresses, dimensions, controller parameters and the addresses
of every buffer), :data:`TASK` (one record per compiled task), :data:`GM` (one per measured joint
set), :data:`TERM` (one per fault-measure term) and :data:`LIMIT` (one per ``com_support``
limit). :mod:`ftqp.control.assembly` builds them from the typed task and limit objects.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftqp import mjc
from ftqp.measures import general_kernels as gk
from ftqp.measures.kernels import _f1, _f2, _i1  # views of caller-owned buffers by address

_OPTS = dict(cache=True, fastmath=False, nogil=True)

# task kinds
T_FRAME, T_RELATIVE, T_COM, T_JOINT, T_POSTURE = range(5)
# cost forms
COST_NONE, COST_GRADIENT, COST_GAUSS_NEWTON = 0, 1, 2

_i8, _f8 = np.int64, np.float64

#: the one context record: MuJoCo (model, data, C entry points, arrays), sizes, parameters, buffers
CTX = np.dtype(
    [
        # MuJoCo
        ("mj_m", _i8), ("mj_d", _i8),
        ("fn_kinematics", _i8), ("fn_compos", _i8), ("fn_jacsite", _i8), ("fn_jacbody", _i8),
        ("fn_jacsubtreecom", _i8), ("fn_differentiatepos", _i8), ("fn_mat2quat", _i8), ("fn_quat2vel", _i8),
        ("qpos", _i8), ("xpos", _i8), ("xmat", _i8), ("site_xpos", _i8), ("site_xmat", _i8), ("subtree_com", _i8),
        ("nbody", _i8), ("nsite", _i8),
        # sizes
        ("nq", _i8), ("nv", _i8), ("m", _i8), ("p", _i8), ("ntask", _i8), ("ngm", _i8), ("nterm", _i8),
        ("nlim", _i8), ("free_dof", _i8), ("free_body", _i8), ("maxm", _i8),
        # the QP (WholeBodyQP's arrays)
        ("H", _i8), ("c", _i8), ("A", _i8), ("b", _i8), ("G", _i8), ("h", _i8), ("lb", _i8), ("ub", _i8),
        # scratch
        ("jac_a", _i8), ("jac_b", _i8), ("j6", _i8), ("jcom", _i8),
        ("diff", _i8), ("grad", _i8), ("dscr", _i8), ("wd", _i8), ("wk", _i8), ("small", _i8),
        ("err", _i8),  #: (ntask, 3): position, rotation, joint error per task
        # cost
        ("cost", _i8), ("ncost", _i8), ("sign", _f8), ("gain", _f8), ("dt", _f8), ("damping", _f8),
        # box bounds
        ("njoint", _i8), ("jdof", _i8), ("jqpos", _i8), ("lower", _i8), ("upper", _i8), ("caps", _i8),
        ("base_limit", _i8), ("has_base_limit", _i8),
        # daqp's buffers (0: another backend)
        ("daqp", _i8), ("daqp_M", _i8), ("daqp_bu", _i8), ("daqp_bl", _i8), ("h_prev", _i8),
        # outputs
        ("f", _f8), ("h_changed", _i8),
        # residual check
        ("tol", _f8),
    ]
)  # fmt: skip

#: one record per compiled task
TASK = np.dtype(
    [
        ("kind", _i8), ("hard", _i8), ("row", _i8), ("rows", _i8),
        ("site_a", _i8), ("id_a", _i8), ("site_b", _i8), ("id_b", _i8), ("body", _i8),
        ("axes", _i8, (6,)), ("has_rot", _i8),
        ("qadr", _i8), ("dadr", _i8),  #: addresses of int64 index arrays (joint: qpos and dof; posture: dofs)
        ("K", _f8), ("weight", _f8),
        ("pos_d", _i8), ("rot_d", _i8), ("ff", _i8),  #: addresses of the reference (target) arrays
        ("J", _i8), ("v", _i8),  #: addresses of the task's own J (rows × nv) and v: left in u coordinates
    ]
)  # fmt: skip

#: one record per measured joint set (a GeneralModel sharing the controller's MjData)
GM = np.dtype([("ptr", _i8), ("dims", _i8), ("block", _i8), ("size", _i8)])

#: one record per fault-measure term scale·kᵀWk
TERM = np.dtype([("gm", _i8), ("m", _i8), ("voff", _i8), ("joff", _i8), ("W", _i8), ("scale", _f8), ("cost", _i8)])

#: one record per com_support limit
LIMIT = np.dtype([("body", _i8), ("row", _i8), ("rows", _i8), ("normals", _i8), ("offsets", _i8), ("margin", _f8)])

_DAQP_INF = 1e30


# ---- pieces (MuJoCo's C functions called by address through ftqp.mjc's intrinsics) ----


@nb.njit(**_OPTS)
def _to_u(J, rows, fd, R):
    """J ← J T on the first `rows` rows (the free joint's linear columns fd..fd+2 times R)."""
    if fd < 0:
        return
    for r in range(rows):
        a0 = J[r, fd]
        a1 = J[r, fd + 1]
        a2 = J[r, fd + 2]
        for j in range(3):
            J[r, fd + j] = a0 * R[j] + a1 * R[3 + j] + a2 * R[6 + j]


@nb.njit(**_OPTS)
def _rotation_error(c, Rd, R, out, o):
    """out[o:o+3] = the rotation vector of R_d Rᵀ (MuJoCo's mju_mat2Quat and mju_quat2Vel, as
    :func:`ftqp.model.kinematics.rotation_error`)."""
    small = _f1(c.small, 32)
    for i in range(3):
        for j in range(3):
            small[3 * i + j] = Rd[3 * i] * R[3 * j] + Rd[3 * i + 1] * R[3 * j + 1] + Rd[3 * i + 2] * R[3 * j + 2]
    quat = c.small + 9 * 8
    vel = c.small + 13 * 8
    mjc.call2(c.fn_mat2quat, quat, c.small)
    mjc.call_quat2vel(c.fn_quat2vel, vel, quat, 1.0)
    out[o] = small[13]
    out[o + 1] = small[14]
    out[o + 2] = small[15]


@nb.njit(**_OPTS)
def _frame_jac(c, site, fid, jac):
    """The 6 × nv world Jacobian of a site (site = 1) or body into `jac` (rows: linear, angular)."""
    nv = c.nv
    addr = jac.ctypes.data
    fn = c.fn_jacsite if site == 1 else c.fn_jacbody
    mjc.call_jac(fn, c.mj_m, c.mj_d, addr, addr + 3 * nv * 8, fid)


@nb.njit(**_OPTS)
def _frame_pose(c, site, fid):
    if site == 1:
        return _f1(c.site_xpos + 24 * fid, 3), _f1(c.site_xmat + 72 * fid, 9)
    return _f1(c.xpos + 24 * fid, 3), _f1(c.xmat + 72 * fid, 9)


@nb.njit(**_OPTS)
def _norm_axes(e, axes, rows, lo, hi):
    s = 0.0
    for r in range(rows):
        a = axes[r]
        if lo <= a < hi:
            s += e[a] * e[a]
    return math.sqrt(s)


@nb.njit(**_OPTS)
def _task(c, t, i, q, J, v, err, jac_too):
    """Jacobian J (rows × nv, qvel coordinates), v = v_ff + K e and the errors of task record t;
    `jac_too` False: v and the errors only (J untouched, no Jacobian computed: the errors do not use it)."""
    nv = c.nv
    rows = t.rows
    small = _f1(c.small, 32)
    e = small[16:22]  # the 6-vector error
    kind = t.kind
    if kind == T_FRAME or kind == T_RELATIVE:
        jac = _f2(c.jac_a, 6, nv)
        pa, Ra = _frame_pose(c, t.site_a, t.id_a)
        pd = _f1(t.pos_d, 3)
        if kind == T_FRAME:
            if jac_too:
                _frame_jac(c, t.site_a, t.id_a, jac)
            for k in range(3):
                e[k] = pd[k] - pa[k]
            if t.has_rot == 1:
                _rotation_error(c, _f1(t.rot_d, 9), Ra, e, 3)
            else:
                e[3] = e[4] = e[5] = 0.0
            ff = _f1(t.ff, 6)
            for r in range(rows):
                a = t.axes[r]
                if jac_too:
                    for k in range(nv):
                        J[r, k] = jac[a, k]
                v[r] = ff[a] + t.K * e[a]
        else:
            jb = _f2(c.jac_b, 6, nv)
            j6 = _f2(c.j6, 6, nv)
            pb, Rb = _frame_pose(c, t.site_b, t.id_b)
            d0, d1, d2 = pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]
            if jac_too:
                _frame_jac(c, t.site_a, t.id_a, jac)
                _frame_jac(c, t.site_b, t.id_b, jb)
            for k in range(nv if jac_too else 0):
                # w = J_pA − J_pB + [d]× J_rB, then R_Bᵀ w; R_Bᵀ (J_rA − J_rB)
                w0 = jac[0, k] - jb[0, k] + (-d2 * jb[4, k] + d1 * jb[5, k])
                w1 = jac[1, k] - jb[1, k] + (d2 * jb[3, k] - d0 * jb[5, k])
                w2 = jac[2, k] - jb[2, k] + (-d1 * jb[3, k] + d0 * jb[4, k])
                r0 = jac[3, k] - jb[3, k]
                r1 = jac[4, k] - jb[4, k]
                r2 = jac[5, k] - jb[5, k]
                for i3 in range(3):
                    j6[i3, k] = Rb[i3] * w0 + Rb[3 + i3] * w1 + Rb[6 + i3] * w2
                    j6[3 + i3, k] = Rb[i3] * r0 + Rb[3 + i3] * r1 + Rb[6 + i3] * r2
            # the relative pose p = R_Bᵀ d, R = R_Bᵀ R_A
            Rrel = small[22:31]
            for i3 in range(3):
                e[i3] = pd[i3] - (Rb[i3] * d0 + Rb[3 + i3] * d1 + Rb[6 + i3] * d2)
                for j3 in range(3):
                    Rrel[3 * i3 + j3] = Rb[i3] * Ra[j3] + Rb[3 + i3] * Ra[3 + j3] + Rb[6 + i3] * Ra[6 + j3]
            if t.has_rot == 1:
                _rotation_error(c, _f1(t.rot_d, 9), Rrel, e, 3)
            else:
                e[3] = e[4] = e[5] = 0.0
            for r in range(rows):
                a = t.axes[r]
                if jac_too:
                    for k in range(nv):
                        J[r, k] = j6[a, k]
                v[r] = t.K * e[a]
        err[i, 0] = _norm_axes(e, t.axes, rows, 0, 3)
        err[i, 1] = _norm_axes(e, t.axes, rows, 3, 6)
    elif kind == T_COM:
        jcom = _f2(c.jcom, 3, nv)
        if jac_too:
            mjc.call_jac_com(c.fn_jacsubtreecom, c.mj_m, c.mj_d, jcom.ctypes.data, t.body)
        com = _f1(c.subtree_com + 24 * t.body, 3)
        target = _f1(t.pos_d, rows)
        s = 0.0
        for r in range(rows):
            a = t.axes[r]
            er = target[r] - com[a]
            s += er * er
            if jac_too:
                for k in range(nv):
                    J[r, k] = jcom[a, k]
            v[r] = t.K * er
        err[i, 0] = math.sqrt(s)
    elif kind == T_JOINT:
        qadr = _i1(t.qadr, rows)
        dadr = _i1(t.dadr, rows)
        target = _f1(t.pos_d, rows)
        s = 0.0
        for r in range(rows):
            if jac_too:
                for k in range(nv):
                    J[r, k] = 0.0
                J[r, dadr[r]] = 1.0
            er = target[r] - q[qadr[r]]
            s += er * er
            v[r] = t.K * er
        err[i, 2] = math.sqrt(s)
    else:  # T_POSTURE: v = K · difference(q, q_ref) on its dofs
        dofs = _i1(t.dadr, rows)
        diff = _f1(c.diff, nv)
        mjc.call_diffpos(c.fn_differentiatepos, c.mj_m, c.diff, 1.0, q.ctypes.data, t.pos_d)
        s = 0.0
        for r in range(rows):
            if jac_too:
                for k in range(nv):
                    J[r, k] = 0.0
                J[r, dofs[r]] = 1.0
            er = diff[dofs[r]]
            s += er * er
            v[r] = t.K * er
        err[i, 2] = math.sqrt(s)


@nb.njit(**_OPTS)
def _fault(c, gms, terms, H, grad, cost_too):
    """f = Σ scale kᵀWk over every term; ∇f (u coordinates) and, Gauss–Newton, k dt² scale DkᵀWDk
    into H over the cost terms (`cost_too` False: f only, H untouched). Returns f."""
    nv = c.nv
    for k in range(nv):
        grad[k] = 0.0
    for g in range(c.ngm):
        rec = gms[g]
        gk.general_into(_i1(rec.ptr, gk.N_GPTR), _i1(rec.dims, gk.N_DIMS), _f1(rec.block, rec.size))
    fsum = 0.0
    wk = _f1(c.wk, c.maxm)
    R = _f1(c.xmat + 72 * c.free_body, 9) if c.free_body >= 0 else _f1(c.xmat, 9)
    for it in range(c.nterm):
        tm = terms[it]
        m = tm.m
        blk = gms[tm.gm].block
        kv = _f1(blk + 8 * tm.voff, m)
        W = _f2(tm.W, m, m)
        f = 0.0
        for a in range(m):
            s = 0.0
            for b in range(m):
                s += W[a, b] * kv[b]
            wk[a] = s
            f += kv[a] * s
        fsum += tm.scale * f
        if tm.cost == 0 or not cost_too:
            continue
        dk = _f2(blk + 8 * tm.joff, m, nv)
        D = _f2(c.dscr, m, nv)
        for a in range(m):
            for k in range(nv):
                D[a, k] = dk[a, k]
        _to_u(D, m, c.free_dof, R)
        s2 = tm.scale * 2.0
        for k in range(nv):
            s = 0.0
            for a in range(m):
                s += D[a, k] * wk[a]
            grad[k] += s2 * s
        if c.cost == COST_GAUSS_NEWTON:
            WD = _f2(c.wd, m, nv)
            for a in range(m):
                for k in range(nv):
                    s = 0.0
                    for b in range(m):
                        s += W[a, b] * D[b, k]
                    WD[a, k] = s
            coef = c.gain * c.dt * c.dt * tm.scale
            for i in range(nv):
                for j in range(nv):
                    s = 0.0
                    for a in range(m):
                        s += D[a, i] * WD[a, j]
                    H[i, j] += coef * s
    return fsum


@nb.njit(**_OPTS)
def _set_q(c, q, nq):
    """q into the robot's ``qpos`` and ``mj_kinematics`` there; False (nothing run) if q is not finite."""
    qpos = _f1(c.qpos, nq)
    for k in range(nq):
        if not math.isfinite(q[k]):
            return False
        qpos[k] = q[k]
    mjc.call2(c.fn_kinematics, c.mj_m, c.mj_d)
    return True


@nb.njit(**_OPTS)
def assemble(ctx, tasks, gms, terms, lims, q):
    """The whole step QP at q (see the module text). Returns 0, or −1 if q is not finite."""
    c = ctx[0]
    nv, nq, m, p = c.nv, c.nq, c.m, c.p
    full = nv > 0  # True, as a value (not a literal): one specialization of _task and _fault with observe's
    if not _set_q(c, q, nq):
        return -1
    mjc.call2(c.fn_compos, c.mj_m, c.mj_d)
    fd = c.free_dof
    R = _f1(c.xmat + 72 * c.free_body, 9) if c.free_body >= 0 else _f1(c.xmat, 9)
    H = _f2(c.H, nv, nv)
    cc = _f1(c.c, nv)
    A = _f2(c.A, m, nv)
    b = _f1(c.b, m)
    err = _f2(c.err, max(c.ntask, 1), 3)
    # hard tasks: each task's own J, v (u coordinates), then the rows of A u = b
    for i in range(c.ntask):
        t = tasks[i]
        if t.hard == 1:
            rows = t.rows
            Jt = _f2(t.J, rows, nv)
            vt = _f1(t.v, rows)
            _task(c, t, i, q, Jt, vt, err, full)
            _to_u(Jt, rows, fd, R)
            for r in range(rows):
                for k in range(nv):
                    A[t.row + r, k] = Jt[r, k]
                b[t.row + r] = vt[r]
    # cost: the fault term, then the soft tasks
    for i in range(nv):
        for j in range(nv):
            H[i, j] = 0.0
        cc[i] = 0.0
    grad = _f1(c.grad, nv)
    c_f = _fault(c, gms, terms, H, grad, full) if c.nterm > 0 else 0.0
    ctx[0].f = c_f
    if c.ncost > 0 and c.cost == COST_GAUSS_NEWTON:
        for i in range(nv):
            H[i, i] += c.damping
        s = 0.5 * c.sign * c.gain * c.dt
        for i in range(nv):
            cc[i] += s * grad[i]
    else:
        for i in range(nv):
            H[i, i] = 1.0
        if c.ncost > 0:
            s = c.sign * c.gain
            for i in range(nv):
                cc[i] += s * grad[i]
    for i in range(c.ntask):
        t = tasks[i]
        if t.hard == 1:
            continue
        rows = t.rows
        Js = _f2(t.J, rows, nv)
        vs = _f1(t.v, rows)
        _task(c, t, i, q, Js, vs, err, full)
        w = t.weight
        if t.kind == T_JOINT or t.kind == T_POSTURE:
            # J is a selection of identity rows: JᵀJ and Jᵀv have one entry per row
            dofs = _i1(t.dadr, rows)
            for r in range(rows):
                d = dofs[r]
                H[d, d] += w * 1.0
                cc[d] -= w * vs[r]
            continue
        _to_u(Js, rows, fd, R)
        for i2 in range(nv):
            s = 0.0
            for r in range(rows):
                s += Js[r, i2] * vs[r]
            cc[i2] -= w * s
            for j2 in range(nv):
                s = 0.0
                for r in range(rows):
                    s += Js[r, i2] * Js[r, j2]
                H[i2, j2] += w * s
    # box bounds: joint position limits, rate caps, base velocity limit
    lb = _f1(c.lb, nv)
    ub = _f1(c.ub, nv)
    for k in range(nv):
        lb[k] = -np.inf
        ub[k] = np.inf
    nj = c.njoint
    jdof = _i1(c.jdof, nj)
    jqpos = _i1(c.jqpos, nj)
    lower = _f1(c.lower, nj)
    upper = _f1(c.upper, nj)
    caps = _f1(c.caps, nj)
    dt = c.dt
    for j in range(nj):
        d = jdof[j]
        qj = q[jqpos[j]]
        lo = min((lower[j] - qj) / dt, 0.0)
        hi = max((upper[j] - qj) / dt, 0.0)
        lo = max(lb[d], lo)
        hi = min(ub[d], hi)
        lb[d] = max(lo, -caps[j])
        ub[d] = min(hi, caps[j])
    if c.has_base_limit == 1:
        lim = _f1(c.base_limit, 6)
        for k in range(6):
            lb[fd + k] = max(lb[fd + k], -lim[k])
            ub[fd + k] = min(ub[fd + k], lim[k])
    # com_support rows: dt nᵢᵀ J_c,xy u ≤ dᵢ − margin − nᵢᵀ c
    G = _f2(c.G, max(p, 1), nv)
    h = _f1(c.h, max(p, 1))
    jcom = _f2(c.jcom, 3, nv)
    for il in range(c.nlim):
        L = lims[il]
        mjc.call_jac_com(c.fn_jacsubtreecom, c.mj_m, c.mj_d, jcom.ctypes.data, L.body)
        _to_u(jcom, 3, fd, R)
        nrm = _f2(L.normals, L.rows, 2)
        off = _f1(L.offsets, L.rows)
        com = _f1(c.subtree_com + 24 * L.body, 3)
        for r in range(L.rows):
            n0, n1 = nrm[r, 0], nrm[r, 1]
            for k in range(nv):
                G[L.row + r, k] = dt * (n0 * jcom[0, k] + n1 * jcom[1, k])
            h[L.row + r] = off[r] - L.margin - (n0 * com[0] + n1 * com[1])
    # daqp's buffers: [A; G] rows, bounds clipped to its infinity, and whether H changed
    if c.daqp == 1:
        M = _f2(c.daqp_M, m + p, nv) if m + p > 0 else _f2(c.daqp_M, 1, nv)
        bu = _f1(c.daqp_bu, nv + m + p)
        bl = _f1(c.daqp_bl, nv + m + p)
        for r in range(m):
            for k in range(nv):
                M[r, k] = A[r, k]
            bu[nv + r] = b[r]
            bl[nv + r] = b[r]
        for r in range(p):
            for k in range(nv):
                M[m + r, k] = G[r, k]
            bu[nv + m + r] = h[r]
        for k in range(nv):
            bu[k] = min(max(ub[k], -_DAQP_INF), _DAQP_INF)
            bl[k] = min(max(lb[k], -_DAQP_INF), _DAQP_INF)
        Hp = _f2(c.h_prev, nv, nv)
        changed = 0
        for i in range(nv):
            for j in range(nv):
                if Hp[i, j] != H[i, j]:
                    changed = 1
                    Hp[i, j] = H[i, j]
        ctx[0].h_changed = changed
    return 0


@nb.njit(**_OPTS)
def observe(ctx, tasks, gms, terms, q):
    """What a record row needs of the step at q, without the step's QP (after a ``hold`` no step is
    taken: :func:`ftqp.sim.hold.wb_held_periods`): q into ``qpos``, ``mj_kinematics``,
    ``mj_comPos`` when a CoM task reads ``subtree_com``, every compiled task's v and errors into
    ``err`` (:func:`_task` without its Jacobian) and the fault measure f (:func:`_fault` without
    its gradient) into the context's ``f``: the numbers :func:`assemble` gives for them, by the
    same code on the same inputs. The QP's arrays, the tasks' J and daqp's buffers are left as
    they were. Returns 0, or −1 if q is not finite."""
    c = ctx[0]
    nv, nq = c.nv, c.nq
    if not _set_q(c, q, nq):
        return -1
    com = False
    for i in range(c.ntask):
        if tasks[i].kind == T_COM:
            com = True
    if com:
        mjc.call2(c.fn_compos, c.mj_m, c.mj_d)
    err = _f2(c.err, max(c.ntask, 1), 3)
    part = nv < 0  # False, as a value (not a literal: assemble's specializations of _task and _fault)
    for i in range(c.ntask):
        t = tasks[i]
        _task(c, t, i, q, _f2(t.J, t.rows, nv), _f1(t.v, t.rows), err, part)
    ctx[0].f = _fault(c, gms, terms, _f2(c.H, nv, nv), _f1(c.grad, nv), part) if c.nterm > 0 else 0.0
    return 0


@nb.njit(**_OPTS)
def finish(ctx, x, out):
    """Accept a solution: x finite and max |A x − b|, max (G x − h)⁺, max bound violation all
    ≤ tol·(1 + max |b|) (the controller's residual check). If accepted, clip x to [lb, ub] in place
    and write qvel = T x into `out` (the free joint's linear part rotated to the world); returns 1,
    else 0 (x and out untouched)."""
    c = ctx[0]
    nv, m, p = c.nv, c.m, c.p
    for k in range(nv):
        if not math.isfinite(x[k]):
            return 0
    A = _f2(c.A, max(m, 1), nv)
    b = _f1(c.b, max(m, 1))
    G = _f2(c.G, max(p, 1), nv)
    h = _f1(c.h, max(p, 1))
    lb = _f1(c.lb, nv)
    ub = _f1(c.ub, nv)
    bmax = 0.0
    eq = 0.0
    for r in range(m):
        s = 0.0
        for k in range(nv):
            s += A[r, k] * x[k]
        eq = max(eq, abs(s - b[r]))
        bmax = max(bmax, abs(b[r]))
    ineq = 0.0
    for r in range(p):
        s = 0.0
        for k in range(nv):
            s += G[r, k] * x[k]
        ineq = max(ineq, s - h[r])
    viol = 0.0
    for k in range(nv):
        viol = max(viol, lb[k] - x[k], x[k] - ub[k])
    lim = c.tol * ((1.0 + bmax) if m > 0 else 1.0)
    if not (eq <= lim and ineq <= lim and viol <= lim):
        return 0
    for k in range(nv):
        x[k] = min(max(x[k], lb[k]), ub[k])
        out[k] = x[k]
    fd = c.free_dof
    if fd >= 0:
        R = _f1(c.xmat + 72 * c.free_body, 9)
        for j in range(3):
            out[fd + j] = R[3 * j] * x[fd] + R[3 * j + 1] * x[fd + 1] + R[3 * j + 2] * x[fd + 2]
    return 1
