"""The acceleration step's build (:meth:`AccelerationController.build`) as one compiled call.

:class:`StepPlan` lays out at :meth:`~AccelerationController._layout` time one record
(:data:`PLAN_TABLE`, :mod:`ftqp.measures.tables`) with the addresses of every buffer the build
reads or writes — MuJoCo's arrays, the rigid-body terms, each task's and contact point set's own
buffers (per-task rows of address, integer and float tables), the QP's blocks — and
:func:`build_into` does per step what the Python build did, in its order and with the same C
functions and kernels (so the same numbers):

1. the rigid-body terms (:func:`ftqp.control.acceleration.dynamics.terms_into`);
2. each task of :data:`ftqp.control.acceleration.frames.FAST` (exact types): a frame or contact
   task's error x_d − x (rotation: the rotation vector of R_d Rᵀ by ``mju_mat2Quat`` /
   ``mju_quat2Vel``), Jacobian (``mj_jacSite`` / ``mj_jacBody``), tracked rows and J̇v; a CoM task
   (``mj_jacSubtreeCom``, J̇v the subtree's CoM acceleration); a posture task
   (``mj_differentiatePos``, J̇v = 0). Any other task (a subclass, ``joint``, ``relative_frame``,
   a CoM of a massless subtree) is updated by its own Python ``update``/``drift`` between the
   two stages of the call (``stage`` 1: the terms; 2: the rest), into its own buffers;
3. the contact points (world points, normal, tangents, ``mj_jac`` per point) and J_λ;
4. the QP blocks of :mod:`ftqp.control.acceleration.assembly`: the regularisation and the soft
   tasks' terms in H, c; the dynamics rows and torque limits; the contacts', braked joints' and
   hard tasks' rows; the friction pyramids; the bounds opened (the controller then applies the
   joint bounds, the fault term, the base velocity and CoM support rows in Python).

The targets are sampled in Python each step (``task.reference(t)``, a CoM or posture target)
into the plan's own buffers. The record holds addresses of this process's arrays: a copy or a
pickle drops the plan and the copy lays out its own (:meth:`AccelerationController._plan_for`).
"""

from __future__ import annotations

import mujoco
import numba as nb
import numpy as np

from ftqp.control.acceleration import assembly as ak
from ftqp.control.acceleration.contacts import _frame_points
from ftqp.control.acceleration.dynamics import _NAMES as TERM_FNS
from ftqp.control.acceleration.dynamics import _subtree_acc, terms_into
from ftqp.control.acceleration.frames import FAST, _com_rows, _frame_drift, _posture_rows, _rows
from ftqp.control.acceleration.priorities import _acceptable
from ftqp.control.acceleration.recovery import finish_into
from ftqp.control.tasks.com import ComTask
from ftqp.control.tasks.contact import ContactTask
from ftqp.control.tasks.frame import FrameTask
from ftqp.control.tasks.posture import PostureTask
from ftqp.measures.kernels import _f1, _f2, _i1, _i2
from ftqp.measures.tables import Buffer, TableSpec, Value
from ftqp.sim import mjc

_OPTS = dict(cache=True, fastmath=False, nogil=True)
_SITE = mujoco.mjtObj.mjOBJ_SITE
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
    ),
)  # fmt: skip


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
            _f1(r.qfrc_passive, nv), _f1(r.bias, nv), M, h, _f1(r.vterm, nv), dchange, changed,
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


class NotPlanned(Exception):
    """A buffer the plan would read by address is not a C-contiguous array of the right dtype and
    size (the controller keeps its Python build)."""


def _address(keep: list, arr, dtype, size: int) -> int:
    arr = np.asarray(arr) if not isinstance(arr, np.ndarray) else arr
    if arr.dtype != dtype or not arr.flags.c_contiguous or arr.size < size:
        raise NotPlanned
    if arr.size == 0:
        arr = np.zeros(1, dtype=dtype)
    keep.append(arr)
    return int(arr.ctypes.data)


class StepPlan:
    """The record of :func:`build_into` for one controller layout, and the per-step Python around
    it (:meth:`run`). :meth:`make` returns None when the compiled path cannot be used (the C
    functions not found, a buffer not as the kernels read it)."""

    @classmethod
    def make(cls, ctl) -> StepPlan | None:
        fns = np.array([mjc.address(nm) for nm in FNS], dtype=np.int64)
        if not fns.all() or ctl.terms._fast is None:
            return None
        try:
            return cls(ctl, fns)
        except NotPlanned:
            return None

    def __init__(self, ctl, fns):
        wb, terms, p = ctl.wb, ctl.terms, ctl.params
        m, d = wb.model, wb.data
        nv, nq = wb.nv, wb.nq
        keep: list = []
        self.keep = keep
        tasks = ctl.tasks
        index = {id(t): k for k, t in enumerate(tasks)}
        nt = len(tasks)
        ti = np.zeros((nt, NI), dtype=np.int64)
        tf = np.zeros((nt, NF))
        tp = np.zeros((nt, NP), dtype=np.int64)
        rows_all = []
        #: per step: (task, its target buffer) to sample; the Python tasks with their buffers
        self.frames, self.targets, self.python = [], [], []
        #: (task, k, kind) whose errors come back in errs
        self.fast = []
        for k, t in enumerate(tasks):
            kind = type(t)
            rws = t.rows
            kp, kd = ctl.gains[t.name]
            tf[k] = (float(getattr(t, "K", 0.0)), kp, kd, ctl._soft_weight.get(t.name, 0.0))
            act = np.ascontiguousarray(ctl._rows[t.name], dtype=np.int64)
            ti[k, ROWOFF], ti[k, NACT], ti[k, NAX] = len(rows_all), len(act), rws
            rows_all.extend(int(a) for a in act)
            for col, name in ((P_J, "J"), (P_E, "e"), (P_FF, "ff"), (P_FFA, "ffa"), (P_JDV, "jdv"), (P_V, "v")):
                arr = getattr(t, name)
                tp[k, col] = _address(keep, arr, np.float64, rws * (nv if name == "J" else 1))
            if kind in (FrameTask, ContactTask):
                pt = t.point
                ti[k, KIND], ti[k, OBJ_ID], ti[k, SITE] = FRAME, pt.id, int(pt.obj == _SITE)
                ti[k, BODY], ti[k, HASROT] = pt.body, int(t.has_rot)
                tp[k, P_AXES] = _address(keep, t.axes, np.int64, rws)
                tp[k, P_JAC] = _address(keep, pt.jac, np.float64, 6 * nv)
                tp[k, P_POS] = _address(keep, pt.pos, np.float64, 3)
                tp[k, P_MAT] = _address(keep, pt.mat, np.float64, 9)
                tp[k, P_E6] = _address(keep, t._e, np.float64, 6)
                tp[k, P_FF6] = _address(keep, t._ff, np.float64, 6)
                tp[k, P_FFA6] = _address(keep, t._ffa, np.float64, 6)
                ref = np.zeros(12)
                tp[k, P_REF] = _address(keep, ref, np.float64, 12)
                self.frames.append((t, ref[:3], ref[3:].reshape(3, 3), t.has_rot))
                self.fast.append((t, k, FRAME))
            elif kind is ComTask and float(terms._subtree_mass[t.body]) > 0.0:
                ti[k, KIND], ti[k, BODY] = COM, t.body
                tp[k, P_AXES] = _address(keep, t.axes, np.int64, rws)
                tp[k, P_JAC] = _address(keep, t.jac, np.float64, 3 * nv)
                ref = np.zeros(rws)
                tp[k, P_REF] = _address(keep, ref, np.float64, rws)
                self.targets.append((t, ref))
                self.fast.append((t, k, COM))
            elif kind is PostureTask:
                ti[k, KIND] = POSTURE
                tp[k, P_DOFS] = _address(keep, t.dofs, np.int64, rws)
                ref = np.zeros(nq)
                tp[k, P_REF] = _address(keep, ref, np.float64, nq)
                self.targets.append((t, ref))
                self.fast.append((t, k, POSTURE))
            else:
                ti[k, KIND] = PYTHON
                self.python.append((t, tuple(getattr(t, nm) for nm in ("J", "e", "ff", "ffa", "jdv"))))
        ncp = len(ctl.points)
        ci = np.zeros((ncp, NCI), dtype=np.int64)
        cf = np.zeros((ncp, NCF))
        cpp = np.zeros((ncp, NCP), dtype=np.int64)
        for s, (cp, rows, c0) in enumerate(zip(ctl.points, ctl._jl_rows, ctl._cone_cols)):
            pt = cp.task.point
            ci[s] = (cp.k, cp.body, cp.faces, rows.start, c0)
            cf[s] = (cp._mu_c, cp.f_min)
            for col, arr, size in (
                (Q_LOCAL, cp.local, 3 * cp.k), (Q_MAT, pt.mat, 9), (Q_POS, pt.pos, 3), (Q_NLOCAL, cp.normal_local, 3),
                (Q_WORLD, cp.world, 3 * cp.k), (Q_N, cp.n, 3), (Q_T1, cp.t1, 3), (Q_T2, cp.t2, 3),
                (Q_JAC, cp.jac, 3 * cp.k * nv), (Q_CS, cp._cs, 2 * cp.faces),
            ):  # fmt: skip
                cpp[s, col] = _address(keep, arr, np.float64, size)
        self.points = ctl.points
        self.q = np.zeros(nq)
        self.v = np.zeros(nv)
        self.errs = np.zeros((nt, 3))
        ids = lambda ts: np.array([index[id(t)] for t in ts], dtype=np.int64)  # noqa: E731
        act, qp = ctl.actuation, ctl.qp
        buffers = dict(
            fns=fns, qpos=d.qpos, qvel=d.qvel, qacc=d.qacc, qfrc_bias=d.qfrc_bias, qfrc_passive=d.qfrc_passive,
            cvel=d.cvel, cacc=d.cacc, subtree_com=d.subtree_com, cfrc_int=d.cfrc_int,
            bias=terms._bias, M=terms.M, h=terms.h, vterm=terms.v, dchange=terms.damping_change,
            gravity=terms.gravity, root=terms.root, smass=terms._subtree_mass, wchild=terms._world_children,
            one=terms._one, q=self.q, v=self.v, ti=ti, tf=tf, tp=tp, rows_all=np.array(rows_all, dtype=np.int64),
            errs=self.errs, ci=ci, cf=cf, cpp=cpp, soft_ids=ids(ctl.soft), contact_ids=ids(ctl.contacts),
            hard_ids=ids(ctl._active), brakes=ctl._brake_dofs, U=ctl.U_dofs, hi=ctl.hi_dofs, lo=ctl.lo_dofs,
            upper=act.upper, lower=act.lower, Jl=ctl._Jl, H=qp.H, c=qp.c, A=qp.A, b=qp.b, G=qp.G, hh=qp.h,
            lb=qp.lb, ub=qp.ub, bfix=ctl._bfix, scratch=np.zeros(nv + SCRATCH),
            cols=np.zeros(nv, dtype=np.int64), act=ctl.A_dofs, clip=ctl._clip.astype(np.int64), vdot=ctl._vdot, lam=ctl._lam, tau=ctl._tau,
        )  # fmt: skip
        for name, arr in buffers.items():
            spec = PLAN_TABLE.buffers[name]
            if not isinstance(arr, np.ndarray) or arr.dtype != spec.dtype or not arr.flags.c_contiguous:
                raise NotPlanned
        self.table = PLAN_TABLE.build(
            buffers,
            nv=nv, nq=nq, n=ctl.n, m=ctl.m, p=ctl.p, mc=ctl.mc, nt=nt, ncp=ncp, nbody=int(m.nbody),
            nwc=len(terms._world_children), nrows=len(rows_all), nU=len(ctl.U_dofs), nhi=len(ctl.hi_dofs),
            nlo=len(ctl.lo_dofs), nbrake=len(ctl._brake_dofs), nsoft=len(ctl.soft), ncont=len(ctl.contacts),
            nhard=len(ctl._active), p_cone=ctl.p_cone, nfl=3 * ctl.P, model=mjc.struct_address(m),
            data=mjc.struct_address(d), nact=len(ctl.A_dofs), reg_a=p.reg_acceleration, reg_f=p.reg_force, lock_time=p.lock_time or p.dt,
        )  # fmt: skip
        self.array = self.table.array
        self.terms = terms
        self.updater = ctl._frames
        self._upper, self._lower, self._qp = act.upper, act.lower, qp

    @staticmethod
    def takes(x) -> bool:
        """x can go to :meth:`finish` (a float64 1-D C-contiguous array)."""
        return isinstance(x, np.ndarray) and x.dtype == np.float64 and x.ndim == 1 and x.flags.c_contiguous

    def finish(self, x: np.ndarray, tol: float) -> tuple[bool, float, float]:
        """:func:`finish_step` on x (:meth:`takes`)."""
        return finish_step(self.array, x, tol, 1e-9)

    def valid(self, ctl) -> bool:
        """The controller's torque limits and QP, and the Python-updated tasks' buffers, are still
        the arrays the plan reads (one replaced, not written in place: the plan is made again)."""
        act = ctl.actuation
        if act.upper is not self._upper or act.lower is not self._lower or ctl.qp is not self._qp:
            return False
        for t, bufs in self.python:
            if any(getattr(t, nm) is not a for nm, a in zip(("J", "e", "ff", "ffa", "jdv"), bufs)):
                return False
        return True

    def run(self, q, v, t: float) -> int:
        """The build's compiled part at (q, v, t) (module text); returns the first G row after the
        torque limits."""
        self.q[:] = q
        self.v[:] = v
        for task, pos, rot, has_rot in self.frames:
            pos_d, rot_d = task.reference(t)
            pos[:] = pos_d
            if has_rot:
                rot[:] = rot_d
        for task, ref in self.targets:
            ref[:] = task.target
        terms = self.terms
        if self.python:
            build_into(self.array, 1)
            terms._com.clear()
            fast = self.updater
            for task, _ in self.python:
                if type(task) in FAST:
                    fast.update(task, q, t)
                else:
                    task.update(q, t)
                fast.drift(task, terms)
            r_tau = build_into(self.array, 2)
        else:
            r_tau = build_into(self.array, 3)
            terms._com.clear()
        errs = self.errs.tolist()
        for task, k, kind in self.fast:
            e = errs[k]
            if kind == FRAME:
                task.position_error, task.rotation_error = e[0], e[1]
            elif kind == COM:
                task.position_error = e[0]
            else:
                task.joint_error = e[2]
        return r_tau


__all__ = ["PLAN_TABLE", "StepPlan", "build_into"]
