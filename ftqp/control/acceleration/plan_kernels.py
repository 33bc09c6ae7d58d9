"""The compiled kernels of :mod:`ftqp.control.acceleration.plan`: the record they read
(:data:`PLAN_TABLE`, :mod:`ftqp.measures.tables`: sizes, parameters and every buffer's address),
the column layout of its per-task, per-contact, per-fault-term and per-support-limit tables,
:func:`build_into` (the build, in two stages: the rigid-body terms, then the tasks, contact points
and QP blocks, with the fault term, the base velocity and CoM support rows and the bounds when the
plan is ``full``) and
:func:`finish_step` (the acceptance check and τ's recovery). The formulas are the modules' they
call: :mod:`.dynamics`, :mod:`.frames`, :mod:`.contacts`, :mod:`.assembly`, :mod:`.priorities`,
:mod:`.recovery`, :mod:`.fault` (:func:`_fault_into`), :mod:`.bounds` (:func:`_com_support_into`,
:func:`_base_rows_into`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ftqp import mjc
from ftqp.control.acceleration import assembly as ak
from ftqp.control.acceleration.contacts import _frame_points
from ftqp.control.acceleration.dynamics import _NAMES as TERM_FNS
from ftqp.control.acceleration.dynamics import _subtree_acc, terms_into
from ftqp.control.acceleration.frames import _com_rows, _frame_drift, _posture_rows, _rows
from ftqp.control.acceleration.priorities import _acceptable
from ftqp.control.acceleration.recovery import finish_into
from ftqp.measures import general_kernels as gk
from ftqp.measures.kernels import _f1, _f2, _i1, _i2
from ftqp.measures.tables import Buffer, TableSpec, Value

_OPTS = dict(cache=True, fastmath=False, nogil=True)
F8, I8 = np.float64, np.int64

#: C functions beyond the rigid-body terms' (slots after theirs in ``fns``)
FNS = (*TERM_FNS, "mj_jacSite", "mj_jacBody", "mj_jacSubtreeCom", "mj_jac", "mju_mat2Quat", "mju_quat2Vel",
       "mj_differentiatePos")  # fmt: skip
NT_FN = len(TERM_FNS)
FN_SITE, FN_BODY, FN_COM, FN_JAC, FN_M2Q, FN_Q2V, FN_DIFF = range(NT_FN, NT_FN + 7)

#: task kinds (column KIND of the integer table)
FRAME, COM, POSTURE, PYTHON = 0, 1, 2, 3
# integer table columns
KIND, NAX, NACT, ROWOFF, OBJ_ID, SITE, BODY, HASROT = range(8)
NI = 8
# float table columns
K_FB, KP, KD, WEIGHT = range(4)
NF = 4
# address table columns
P_J, P_E, P_FF, P_FFA, P_JDV, P_V, P_AXES, P_JAC, P_POS, P_MAT, P_E6, P_FF6, P_FFA6, P_REF, P_DOFS = range(15)
NP = 15
# contact point sets: integers, floats, addresses
C_K, C_BODY, C_FACES, C_JL0, C_COL0 = range(5)
NCI = 5
C_MU, C_FMIN = range(2)
NCF = 2
Q_LOCAL, Q_MAT, Q_POS, Q_NLOCAL, Q_WORLD, Q_N, Q_T1, Q_T2, Q_JAC, Q_CS = range(10)
NCP = 10
#: scratch: [diff nv | E 9 | quat 4 | rv 3]
SCRATCH = 16
# fault terms (:class:`~ftqp.control.acceleration.fault.FaultTerm`): integers, floats, addresses
F_M = 0
NFI = 1
F_KP, F_KD, F_SCALE, F_W = range(4)
NFF = 4
F_GPTR, F_GDIMS, F_BLOCK, F_K, F_DK, F_WH, F_W_, F_J, F_R, F_SCR = range(10)
NFP = 10
# com_support limits: integers (body, edges k), floats (margin), addresses (normals k × 2, offsets k)
L_BODY, L_K = range(2)
NLI = 2
L_MARGIN = 0
NLF = 1
L_N, L_OFFS = range(2)
NLP = 2


def _sz(*names):
    return lambda d: tuple(d[n] if isinstance(n, str) else n for n in names)


PLAN_TABLE = TableSpec(
    "acceleration_plan",
    (
        Value("nv", I8), Value("nq", I8), Value("n", I8, "QP variables nv + 3P"), Value("m", I8), Value("p", I8),
        Value("mc", I8, "never-scaled equality rows"), Value("nt", I8, "tasks"), Value("ncp", I8, "contact point sets"),
        Value("nbody", I8), Value("nwc", I8, "the world's children"), Value("nrows", I8, "active task rows, stacked"),
        Value("nU", I8), Value("nhi", I8), Value("nlo", I8), Value("nbrake", I8),
        Value("nsoft", I8), Value("ncont", I8), Value("nhard", I8), Value("p_cone", I8), Value("nfl", I8, "3P"),
        Value("model", I8, "mjModel address"), Value("data", I8, "mjData address"),
        Value("reg_a", F8), Value("reg_f", F8), Value("lock_time", F8),
        Buffer("fns", I8, _sz(len(FNS)), "the C functions of FNS"),
        Buffer("qpos", F8, _sz("nq")), Buffer("qvel", F8, _sz("nv")), Buffer("qacc", F8, _sz("nv")),
        Buffer("qfrc_bias", F8, _sz("nv")), Buffer("qfrc_passive", F8, _sz("nv")),
        Buffer("cvel", F8, _sz("nbody", 6)), Buffer("cacc", F8, _sz("nbody", 6)),
        Buffer("subtree_com", F8, _sz("nbody", 3)), Buffer("cfrc_int", F8, _sz("nbody", 6)),
        Buffer("bias", F8, _sz("nv")), Buffer("M", F8, _sz("nv", "nv")), Buffer("h", F8, _sz("nv")),
        Buffer("vterm", F8, _sz("nv"), "RigidBodyTerms.v"), Buffer("dchange", F8, _sz("nv")),
        Buffer("damp0", F8, _sz("nv"), "the model's dof damping"), Value("hstep", F8, "implicit damping's h (0: none)"),
        Buffer("gravity", F8, _sz(3)), Buffer("root", I8, _sz("nbody")), Buffer("smass", F8, _sz("nbody")),
        Buffer("wchild", I8, _sz("nwc")), Buffer("one", I8, _sz("nbody", 1)),
        Buffer("q", F8, _sz("nq"), "the step's q (copied in)"), Buffer("v", F8, _sz("nv")),
        Buffer("ti", I8, _sz("nt", NI)), Buffer("tf", F8, _sz("nt", NF)), Buffer("tp", I8, _sz("nt", NP)),
        Buffer("rows_all", I8, _sz("nrows"), "each task's active rows"), Buffer("errs", F8, _sz("nt", 3)),
        Buffer("ci", I8, _sz("ncp", NCI)), Buffer("cf", F8, _sz("ncp", NCF)), Buffer("cpp", I8, _sz("ncp", NCP)),
        Buffer("soft_ids", I8, _sz("nsoft")), Buffer("contact_ids", I8, _sz("ncont")),
        Buffer("hard_ids", I8, _sz("nhard")), Buffer("brakes", I8, _sz("nbrake")),
        Buffer("U", I8, _sz("nU")), Buffer("hi", I8, _sz("nhi")), Buffer("lo", I8, _sz("nlo")),
        Buffer("upper", F8, _sz("nv")), Buffer("lower", F8, _sz("nv")),
        Buffer("Jl", F8, _sz("nfl", "nv")),
        Buffer("H", F8, _sz("n", "n")), Buffer("c", F8, _sz("n")), Buffer("A", F8, _sz("m", "n")),
        Buffer("b", F8, _sz("m")), Buffer("G", F8, _sz("p", "n")), Buffer("hh", F8, _sz("p")),
        Buffer("lb", F8, _sz("n")), Buffer("ub", F8, _sz("n")), Buffer("bfix", F8, lambda d: (d["m"] - d["mc"],)),
        Buffer("scratch", F8, lambda d: (d["nv"] + SCRATCH,)),
        Buffer("cols", I8, _sz("nv"), "scratch: a soft row's nonzero columns"),
        Value("nact", I8, "actuated dofs"),
        Buffer("act", I8, _sz("nact"), "the actuated dofs (sorted)"), Buffer("clip", I8, _sz("nv"), "1: τ clipped"),
        Buffer("vdot", F8, _sz("nv")), Buffer("lam", F8, _sz("nfl")), Buffer("tau", F8, _sz("nv")),
        Value("full", I8, "1: the fault term, base velocity and CoM support rows and the bounds here too"),
        Value("nfault", I8, "fault terms measured (f)"), Value("fault_qp", I8, "1: their cost in H, c"),
        Buffer("fi", I8, _sz("nfault", NFI)), Buffer("ffl", F8, _sz("nfault", NFF)),
        Buffer("fp", I8, _sz("nfault", NFP)), Buffer("fault_f", F8, _sz(1), "out: f at q"),
        Value("base", I8, "1: the base velocity rows and bounds"), Value("free_dof", I8), Value("free_body", I8),
        Value("base_T", F8), Value("base_lin", F8), Value("base_ang", F8), Buffer("xmat", F8, _sz("nbody", 9)),
        Value("ncom", I8, "com_support limits"), Value("com_T", F8), Value("com_c2", F8), Value("com_omega", F8),
        Buffer("li", I8, _sz("ncom", NLI)), Buffer("lf", F8, _sz("ncom", NLF)), Buffer("lp", I8, _sz("ncom", NLP)),
        Buffer("jcom", F8, _sz(3, "nv")),
        Value("nj", I8, "joint-bounded dofs"), Value("jb_T", F8), Value("jb_c", F8), Value("jb_omega", F8),
        Buffer("jb_qadr", I8, _sz("nj")), Buffer("jb_dofs", I8, _sz("nj")), Buffer("jb_lower", F8, _sz("nj")),
        Buffer("jb_upper", F8, _sz("nj")), Buffer("jb_lower_in", F8, _sz("nj")),
        Buffer("jb_upper_in", F8, _sz("nj")), Buffer("jb_vmax", F8, _sz("nj")),
        Value("npassive", I8), Buffer("passive", I8, _sz("npassive"), "free-swinging dofs (unbounded)"),
    ),
)  # fmt: skip


@nb.njit(**_OPTS)
def _fault_into(fp, fi, ffl, s, q, v, nv):
    """One fault term at q (:meth:`.fault.FaultTerm.compute`): the measures (one compiled call of
    :func:`ftqp.measures.general_kernels.compute_into`), y = W½k, J = W½Dk, r = −K_d J v − K_p y;
    returns its f = scale · kᵀWk."""
    m = fi[s, F_M]
    gk.compute_into(
        _i1(fp[s, F_GPTR], gk.N_GPTR), _i1(fp[s, F_GDIMS], gk.N_DIMS), q, _f1(fp[s, F_BLOCK], 4 * m + 4 * m * nv)
    )
    k = _f1(fp[s, F_K], m)
    dk = _f2(fp[s, F_DK], m, nv)
    Wh = _f2(fp[s, F_WH], m, m)
    W = _f2(fp[s, F_W_], m, m)
    J = _f2(fp[s, F_J], m, nv)
    r = _f1(fp[s, F_R], m)
    y = _f1(fp[s, F_SCR], m)
    for i in range(m):
        acc = 0.0
        for a in range(m):
            acc += Wh[i, a] * k[a]
        y[i] = acc
    for i in range(m):
        for j in range(nv):
            acc = 0.0
            for a in range(m):
                acc += Wh[i, a] * dk[a, j]
            J[i, j] = acc
    kd, kp = ffl[s, F_KD], ffl[s, F_KP]
    for i in range(m):
        acc = 0.0
        for j in range(nv):
            acc += J[i, j] * v[j]
        r[i] = -kd * acc - kp * y[i]
    f = 0.0
    for j in range(m):
        acc = 0.0
        for i in range(m):
            acc += k[i] * W[i, j]
        f += acc * k[j]
    return ffl[s, F_SCALE] * f


@nb.njit(**_OPTS)
def _fault_cost_into(fp, fi, w, s, H, c, nv):
    """The fault term's ½ w ‖J v̇ − r‖² into H, c (the v̇ block): H += w JᵀJ, c −= w Jᵀr."""
    m = fi[s, F_M]
    J = _f2(fp[s, F_J], m, nv)
    r = _f1(fp[s, F_R], m)
    for i in range(nv):
        for j in range(nv):
            acc = 0.0
            for a in range(m):
                acc += J[a, i] * J[a, j]
            H[i, j] += w * acc
    for i in range(nv):
        acc = 0.0
        for a in range(m):
            acc += J[a, i] * r[a]
        c[i] -= w * acc


@nb.njit(**_OPTS)
def _com_support_into(r, fns, li, lf, lp, s, v, G, hh, r0, nv, nbody):
    """The 2k rows of com_support limit s from G row r0 (:func:`.bounds.com_support_rows`):
    n_iᵀ (c + T ċ + c₂ c̈)_xy ≤ d_i − m and n_iᵀ c̈ ≤ ω² (d_i − m − n_iᵀc) − 2ω n_iᵀċ, c̈ = J_c v̇ + J̇_c v.
    Returns the next row."""
    body = li[s, L_BODY]
    k = li[s, L_K]
    mjc.call_jac_com(fns[FN_COM], r.model, r.data, r.jcom, body)
    jcom = _f2(r.jcom, 3, nv)
    scom = _f2(r.subtree_com, nbody, 3)
    cx, cy = scom[body, 0], scom[body, 1]
    cd0 = 0.0
    cd1 = 0.0
    for j in range(nv):
        cd0 += jcom[0, j] * v[j]
    for j in range(nv):
        cd1 += jcom[1, j] * v[j]
    if body == 0:
        bodies = _i1(r.wchild, r.nwc)
    else:
        bodies = _i2(r.one, nbody, 1)[body]
    acc = _subtree_acc(_f2(r.cfrc_int, nbody, 6), bodies, _f1(r.smass, nbody)[body], _f1(r.gravity, 3))
    N = _f2(lp[s, L_N], k, 2)
    offs = _f1(lp[s, L_OFFS], k)
    margin = lf[s, L_MARGIN]
    T, c2, om = r.com_T, r.com_c2, r.com_omega
    x0 = T * cd0 + c2 * acc[0]
    x1 = T * cd1 + c2 * acc[1]
    for i in range(k):
        n0, n1 = N[i, 0], N[i, 1]
        room = offs[i] - margin - (n0 * cx + n1 * cy)
        for j in range(nv):
            nj = n0 * jcom[0, j] + n1 * jcom[1, j]
            G[r0 + i, j] = c2 * nj
            G[r0 + k + i, j] = nj
        hh[r0 + i] = room - (n0 * x0 + n1 * x1)
        hh[r0 + k + i] = om * om * room - 2.0 * om * (n0 * cd0 + n1 * cd1) - (n0 * acc[0] + n1 * acc[1])
    return r0 + 2 * k


@nb.njit(**_OPTS)
def _base_rows_into(r, v, G, hh, r0, nbody):
    """The base velocity limit's 6 rows from G row r0 (:meth:`.bounds.BaseVelocityBound.rows_into`):
    ±T Rᵀ v̇_lin ≤ linear ∓ Rᵀ v_lin."""
    R = _f2(r.xmat, nbody, 9)[r.free_body]
    a = r.free_dof
    T = r.base_T
    for i in range(3):
        vb = 0.0
        for j in range(3):
            vb += R[3 * j + i] * v[a + j]
        for j in range(3):
            G[r0 + i, a + j] = T * R[3 * j + i]
            G[r0 + 3 + i, a + j] = -T * R[3 * j + i]
        hh[r0 + i] = r.base_lin - vb
        hh[r0 + 3 + i] = r.base_lin + vb


@nb.njit(**_OPTS)
def _rest_into(r, fns, q, v, G, hh, lb, ub, r0, nv, n):
    """What the controller's ``_rest`` does after the torque limits: the base velocity rows, the
    CoM support rows, then the bounds (the joints' :func:`.assembly.joint_bounds_into`, the
    free-swinging dofs opened, the base's angular velocity limit |ω + T v̇| ≤ angular)."""
    nbody = r.nbody
    if r.base:
        _base_rows_into(r, v, G, hh, r0, nbody)
        r0 += 6
    ncom = r.ncom
    li = _i2(r.li, ncom, NLI)
    lf = _f2(r.lf, ncom, NLF)
    lp = _i2(r.lp, ncom, NLP)
    for s in range(ncom):
        r0 = _com_support_into(r, fns, li, lf, lp, s, v, G, hh, r0, nv, nbody)
    nj = r.nj
    ak.joint_bounds_into(
        q, v, _i1(r.jb_qadr, nj), _i1(r.jb_dofs, nj), _f1(r.jb_lower, nj), _f1(r.jb_upper, nj),
        _f1(r.jb_lower_in, nj), _f1(r.jb_upper_in, nj), _f1(r.jb_vmax, nj), r.jb_T, r.jb_c, r.jb_omega, lb, ub,
    )  # fmt: skip
    passive = _i1(r.passive, r.npassive)
    for i in range(r.npassive):
        lb[passive[i]] = -np.inf
        ub[passive[i]] = np.inf
    if r.base:
        T, ang = r.base_T, r.base_ang
        for d in range(r.free_dof + 3, r.free_dof + 6):
            lo = (-ang - v[d]) / T
            hi = (ang - v[d]) / T
            if lo > lb[d]:
                lb[d] = lo
            if hi < ub[d]:
                ub[d] = hi


@nb.njit(**_OPTS)
def _frame_update(r, fns, tp, ti, tf, k, nv, scratch):
    """A frame or contact task: e, J, the tracked rows, J̇v (FrameUpdater.update and drift)."""
    pos = _f1(tp[k, P_POS], 3)
    mat = _f1(tp[k, P_MAT], 9)
    ref = _f1(tp[k, P_REF], 12)
    e6 = _f1(tp[k, P_E6], 6)
    for a in range(3):
        e6[a] = ref[a] - pos[a]
    if ti[k, HASROT]:
        E = scratch[nv : nv + 9]
        quat = scratch[nv + 9 : nv + 13]
        rv = scratch[nv + 13 : nv + 16]
        for i in range(3):  # E = R_d Rᵀ
            for j in range(3):
                s = 0.0
                for a in range(3):
                    s += ref[3 + 3 * i + a] * mat[3 * j + a]
                E[3 * i + j] = s
        mjc.call2(fns[FN_M2Q], quat.ctypes.data, E.ctypes.data)
        mjc.call_quat2vel(fns[FN_Q2V], rv.ctypes.data, quat.ctypes.data, 1.0)
        for a in range(3):
            e6[3 + a] = rv[a]
    else:
        for a in range(3):
            e6[3 + a] = 0.0
    jp = tp[k, P_JAC]
    mjc.call_jac(fns[FN_SITE] if ti[k, SITE] else fns[FN_BODY], r.model, r.data, jp, jp + 3 * nv * 8, ti[k, OBJ_ID])
    nax = ti[k, NAX]
    axes = _i1(tp[k, P_AXES], nax)
    pe, re = _rows(
        _f2(jp, 6, nv), axes, e6, _f1(tp[k, P_FF6], 6), _f1(tp[k, P_FFA6], 6), tf[k, K_FB],
        _f2(tp[k, P_J], nax, nv), _f1(tp[k, P_V], nax), _f1(tp[k, P_E], nax), _f1(tp[k, P_FF], nax),
        _f1(tp[k, P_FFA], nax),
    )  # fmt: skip
    return pe, re


@nb.njit(**_OPTS)
def build_into(table, stage):
    """Stage 1: the rigid-body terms; stage 2: the tasks, contact points and QP blocks (module
    text); 3: both. Returns the first G row after the torque limits (stage 2), else 0."""
    r = table[0]
    nv, nq, n = r.nv, r.nq, r.n
    nbody = r.nbody
    fns = _i1(r.fns, len(FNS))
    q = _f1(r.q, nq)
    v = _f1(r.v, nv)
    M = _f2(r.M, nv, nv)
    h = _f1(r.h, nv)
    if stage & 1:
        dchange = _f1(r.dchange, nv)
        changed = False
        for j in range(nv):
            if dchange[j] != 0.0:
                changed = True
        terms_into(
            fns, r.model, r.data, q, v, _f1(r.qpos, nq), _f1(r.qvel, nv), _f1(r.qacc, nv), _f1(r.qfrc_bias, nv),
            _f1(r.qfrc_passive, nv), _f1(r.bias, nv), M, h, _f1(r.vterm, nv), dchange, changed, _f1(r.damp0, nv),
            r.hstep,
        )  # fmt: skip
    if not stage & 2:
        return 0
    cvel = _f2(r.cvel, nbody, 6)
    cacc = _f2(r.cacc, nbody, 6)
    scom = _f2(r.subtree_com, nbody, 3)
    gravity = _f1(r.gravity, 3)
    root = _i1(r.root, nbody)
    nt = r.nt
    ti = _i2(r.ti, nt, NI)
    tf = _f2(r.tf, nt, NF)
    tp = _i2(r.tp, nt, NP)
    errs = _f2(r.errs, nt, 3)
    scratch = _f1(r.scratch, nv + SCRATCH)
    # 2. the tasks
    for k in range(nt):
        kind = ti[k, KIND]
        nax = ti[k, NAX]
        if kind == FRAME:
            pe, re = _frame_update(r, fns, tp, ti, tf, k, nv, scratch)
            errs[k, 0] = pe
            errs[k, 1] = re
            b = ti[k, BODY]
            _frame_drift(
                cvel[b], cacc[b], scom[root[b]], _f1(tp[k, P_POS], 3), gravity, _i1(tp[k, P_AXES], nax),
                _f1(tp[k, P_JDV], nax),
            )  # fmt: skip
        elif kind == COM:
            body = ti[k, BODY]
            jac = _f2(tp[k, P_JAC], 3, nv)
            mjc.call_jac_com(fns[FN_COM], r.model, r.data, tp[k, P_JAC], body)
            axes = _i1(tp[k, P_AXES], nax)
            errs[k, 0] = _com_rows(
                jac, scom[body], axes, _f1(tp[k, P_REF], nax), tf[k, K_FB], _f2(tp[k, P_J], nax, nv),
                _f1(tp[k, P_V], nax), _f1(tp[k, P_E], nax),
            )  # fmt: skip
            if body == 0:
                bodies = _i1(r.wchild, r.nwc)
            else:
                bodies = _i2(r.one, nbody, 1)[body]
            acc = _subtree_acc(_f2(r.cfrc_int, nbody, 6), bodies, _f1(r.smass, nbody)[body], gravity)
            jdv = _f1(tp[k, P_JDV], nax)
            for i in range(nax):
                jdv[i] = acc[axes[i]]
        elif kind == POSTURE:
            diff = scratch[:nv]
            mjc.call_diffpos(fns[FN_DIFF], r.model, diff.ctypes.data, 1.0, r.q, tp[k, P_REF])
            errs[k, 2] = _posture_rows(
                diff, _i1(tp[k, P_DOFS], nax), tf[k, K_FB], _f1(tp[k, P_V], nax), _f1(tp[k, P_E], nax)
            )
            _f1(tp[k, P_JDV], nax)[:] = 0.0
    # 3. the contact points and J_λ
    ncp = r.ncp
    ci = _i2(r.ci, ncp, NCI)
    cf = _f2(r.cf, ncp, NCF)
    cpp = _i2(r.cpp, ncp, NCP)
    Jl = _f2(r.Jl, r.nfl, nv)
    for s in range(ncp):
        kp_ = ci[s, C_K]
        world = _f2(cpp[s, Q_WORLD], kp_, 3)
        _frame_points(
            _f2(cpp[s, Q_LOCAL], kp_, 3), _f1(cpp[s, Q_MAT], 9), _f1(cpp[s, Q_POS], 3), _f1(cpp[s, Q_NLOCAL], 3),
            world, _f1(cpp[s, Q_N], 3), _f1(cpp[s, Q_T1], 3), _f1(cpp[s, Q_T2], 3),
        )  # fmt: skip
        jac = _f2(cpp[s, Q_JAC], 3 * kp_, nv)
        for i in range(kp_):
            mjc.call_jac_point(
                fns[FN_JAC],
                r.model,
                r.data,
                cpp[s, Q_JAC] + 3 * i * nv * 8,
                0,
                cpp[s, Q_WORLD] + 3 * i * 8,
                ci[s, C_BODY],
            )
        j0 = ci[s, C_JL0]
        for i in range(3 * kp_):
            for j in range(nv):
                Jl[j0 + i, j] = jac[i, j]
    # 4. the QP blocks
    m, p, mc = r.m, r.p, r.mc
    H = _f2(r.H, n, n)
    c = _f1(r.c, n)
    A = _f2(r.A, m, n)
    b = _f1(r.b, m)
    G = _f2(r.G, p, n)
    hh = _f1(r.hh, p)
    bfix = _f1(r.bfix, m - mc)
    rows_all = _i1(r.rows_all, r.nrows)
    H[:] = 0.0
    c[:] = 0.0
    for i in range(nv):
        H[i, i] = r.reg_a
    for i in range(nv, n):
        H[i, i] = r.reg_f
    soft = _i1(r.soft_ids, r.nsoft)
    cols = _i1(r.cols, nv)
    for s in range(r.nsoft):
        k = soft[s]
        na = ti[k, NACT]
        if na:
            nax = ti[k, NAX]
            rows = rows_all[ti[k, ROWOFF] : ti[k, ROWOFF] + na]
            ak.soft_nz_into(
                H, c, _f2(tp[k, P_J], nax, nv), rows, _f1(tp[k, P_FFA], nax), _f1(tp[k, P_FF], nax),
                _f1(tp[k, P_E], nax), _f1(tp[k, P_JDV], nax), tf[k, KP], tf[k, KD], tf[k, WEIGHT], v, cols,
            )  # fmt: skip
    if r.full:  # the fault term: f at q (every term), its cost when the QP has it (.fault)
        nfault = r.nfault
        fi = _i2(r.fi, nfault, NFI)
        ffl = _f2(r.ffl, nfault, NFF)
        fp = _i2(r.fp, nfault, NFP)
        f = 0.0
        for s in range(nfault):
            f += _fault_into(fp, fi, ffl, s, q, v, nv)
        _f1(r.fault_f, 1)[0] = f
        if r.fault_qp:
            for s in range(nfault):
                _fault_cost_into(fp, fi, ffl[s, F_W], s, H, c, nv)
    A[:] = 0.0
    G[:] = 0.0
    r_tau = ak.dynamics_into(
        A, b, G, hh, r.p_cone, M, h, Jl, _i1(r.U, r.nU), _i1(r.hi, r.nhi), _i1(r.lo, r.nlo),
        _f1(r.upper, nv), _f1(r.lower, nv),
    )  # fmt: skip
    r0 = r.nU
    cont = _i1(r.contact_ids, r.ncont)
    for s in range(r.ncont):
        k = cont[s]
        nax = ti[k, NAX]
        r0 = ak.contact_into(A, b, r0, _f2(tp[k, P_J], nax, nv), _f1(tp[k, P_JDV], nax), tf[k, KD], v)
    brakes = _i1(r.brakes, r.nbrake)
    for s in range(r.nbrake):
        dof = brakes[s]
        A[r0, dof] = 1.0
        b[r0] = -v[dof] / r.lock_time
        r0 += 1
    hard = _i1(r.hard_ids, r.nhard)
    for s in range(r.nhard):
        k = hard[s]
        nax = ti[k, NAX]
        na = ti[k, NACT]
        rows = rows_all[ti[k, ROWOFF] : ti[k, ROWOFF] + na]
        r0 = ak.hard_into(
            A, b, bfix, r0, r0 - mc, _f2(tp[k, P_J], nax, nv), rows, _f1(tp[k, P_FFA], nax), _f1(tp[k, P_FF], nax),
            _f1(tp[k, P_E], nax), _f1(tp[k, P_JDV], nax), tf[k, KP], tf[k, KD], v,
        )  # fmt: skip
    g0 = 0
    for s in range(ncp):
        kp_ = ci[s, C_K]
        nfaces = ci[s, C_FACES]
        g0 = ak.cone_into(
            G, hh, g0, ci[s, C_COL0], kp_, _f2(cpp[s, Q_CS], nfaces, 2), cf[s, C_MU], _f1(cpp[s, Q_N], 3),
            _f1(cpp[s, Q_T1], 3), _f1(cpp[s, Q_T2], 3), cf[s, C_FMIN],
        )  # fmt: skip
    lb = _f1(r.lb, n)
    ub = _f1(r.ub, n)
    lb[:] = -np.inf
    ub[:] = np.inf
    if r.full:
        _rest_into(r, fns, q, v, G, hh, lb, ub, r_tau, nv, n)
    return r_tau


@nb.njit(**_OPTS)
def finish_step(table, x, tol, eq_tol):
    """The step's end on the QP's solution x: the acceptance check (:func:`.priorities.acceptable`)
    and, when x passes, τ's recovery (:func:`.recovery.finish_into`) into the controller's
    buffers. Returns (accepted, the dynamics residual, its scale)."""
    r = table[0]
    n, m, p, nv = r.n, r.m, r.p, r.nv
    ok = _acceptable(
        _f2(r.A, m, n), _f1(r.b, m), _f2(r.G, p, n), _f1(r.hh, p), _f1(r.lb, n), _f1(r.ub, n), x, tol, eq_tol
    )
    if not ok:
        return False, 0.0, 1.0
    res, scale = finish_into(
        x, True, _f2(r.M, nv, nv), _f1(r.h, nv), _f2(r.Jl, r.nfl, nv), _i1(r.act, r.nact), _i1(r.clip, nv),
        _f1(r.lower, nv), _f1(r.upper, nv), _f1(r.vdot, nv), _f1(r.lam, r.nfl), _f1(r.tau, nv),
    )  # fmt: skip
    return True, res, scale


__all__ = ["FNS", "PLAN_TABLE", "build_into", "finish_step"]
