"""The acceleration step's build (:meth:`AccelerationController.build`) as one compiled call.

:class:`StepPlan` lays out at :meth:`~AccelerationController._layout` time one record
(:data:`.plan_kernels.PLAN_TABLE`, :mod:`ftqp.measures.tables`) with the addresses of every buffer the build
reads or writes — MuJoCo's arrays, the rigid-body terms, each task's and contact point set's own
buffers (per-task rows of address, integer and float tables), the QP's blocks — and
:func:`.plan_kernels.build_into` does per step what the Python build did, in its order and with the same C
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
   hard tasks' rows; the friction pyramids; the bounds opened;
5. when the plan is :attr:`StepPlan.full` (every fault term's measures compiled, every CoM support
   limit on a subtree with mass): the fault term (:mod:`.fault`: f at q, and its cost
   ½ w scale ‖W½Dk v̇ − ÿ_ref‖² added to H, c when the QP has it), the base velocity rows, the
   CoM support rows (:func:`.bounds.com_support_rows`) and the bounds (the joints' limits, the
   free-swinging dofs opened, the base's angular velocity), as the controller's ``_faults_into``
   and ``_rest`` do them (else the controller does them in Python). Their products are loops
   over the rows (numpy's BLAS sums in its own order: the same numbers to ~1e-16 relative).

After the solve, :meth:`StepPlan.finish` checks the solution and recovers τ in one more call
(:func:`.plan_kernels.finish_step`).

The kernels and the record's layout: :mod:`ftqp.control.acceleration.plan_kernels`. The targets
are sampled in Python each step (``task.reference(t)``, a CoM or posture target)
into the plan's own buffers. The record holds addresses of this process's arrays: a copy or a
pickle drops the plan and the copy lays out its own (:meth:`AccelerationController._plan_for`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp import mjc
from ftqp.control.acceleration.frames import FAST
from ftqp.control.acceleration.plan_kernels import (
    BODY,
    COM,
    F_BLOCK,
    F_DK,
    F_GDIMS,
    F_GPTR,
    F_J,
    F_K,
    F_KD,
    F_KP,
    F_M,
    F_R,
    F_SCALE,
    F_SCR,
    F_W,
    F_W_,
    F_WH,
    FNS,
    FRAME,
    HASROT,
    KIND,
    L_BODY,
    L_K,
    L_MARGIN,
    L_N,
    L_OFFS,
    NACT,
    NAX,
    NCF,
    NCI,
    NCP,
    NF,
    NFF,
    NFI,
    NFP,
    NI,
    NLF,
    NLI,
    NLP,
    NP,
    OBJ_ID,
    P_AXES,
    P_DOFS,
    P_E,
    P_E6,
    P_FF,
    P_FF6,
    P_FFA,
    P_FFA6,
    P_J,
    P_JAC,
    P_JDV,
    P_MAT,
    P_POS,
    P_REF,
    P_V,
    PLAN_TABLE,
    POSTURE,
    PYTHON,
    Q_CS,
    Q_JAC,
    Q_LOCAL,
    Q_MAT,
    Q_N,
    Q_NLOCAL,
    Q_POS,
    Q_T1,
    Q_T2,
    Q_WORLD,
    ROWOFF,
    SCRATCH,
    SITE,
    build_into,
    finish_step,
)  # fmt: skip
from ftqp.control.tasks.com import ComTask
from ftqp.control.tasks.contact import ContactTask
from ftqp.control.tasks.frame import FrameTask
from ftqp.control.tasks.posture import PostureTask

_SITE = mujoco.mjtObj.mjOBJ_SITE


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
        """The plan of controller `ctl` as laid out now, or None when it cannot be compiled (MuJoCo's
        C functions not found, or a buffer not as the kernels read it: the step stays in Python)."""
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
            bias=terms._bias, M=terms.M, h=terms.h, vterm=terms.v, dchange=terms.damping_change, damp0=terms._damping,
            gravity=terms.gravity, root=terms.root, smass=terms._subtree_mass, wchild=terms._world_children,
            one=terms._one, q=self.q, v=self.v, ti=ti, tf=tf, tp=tp, rows_all=np.array(rows_all, dtype=np.int64),
            errs=self.errs, ci=ci, cf=cf, cpp=cpp, soft_ids=ids(ctl.soft), contact_ids=ids(ctl.contacts),
            hard_ids=ids(ctl._active), brakes=ctl._brake_dofs, U=ctl.U_dofs, hi=ctl.hi_dofs, lo=ctl.lo_dofs,
            upper=act.upper, lower=act.lower, Jl=ctl._Jl, H=qp.H, c=qp.c, A=qp.A, b=qp.b, G=qp.G, hh=qp.h,
            lb=qp.lb, ub=qp.ub, bfix=ctl._bfix, scratch=np.zeros(nv + SCRATCH),
            cols=np.zeros(nv, dtype=np.int64), act=ctl.A_dofs, clip=ctl._clip.astype(np.int64), vdot=ctl._vdot, lam=ctl._lam, tau=ctl._tau,
        )  # fmt: skip
        rest = self._rest_buffers(ctl, keep)
        buffers.update(rest.pop("buffers"))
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
            data=mjc.struct_address(d), nact=len(ctl.A_dofs), reg_a=p.reg_acceleration, reg_f=p.reg_force, lock_time=p.lock_time or p.dt, hstep=terms.implicit_step,
            **rest,
        )  # fmt: skip
        self.array = self.table.array
        self.terms = terms
        self.updater = ctl._frames
        self._upper, self._lower, self._qp = act.upper, act.lower, qp

    def _rest_buffers(self, ctl, keep: list) -> dict:
        """The record's fields of step 5 (module text): the fault terms', the base velocity
        limit's, the CoM support limits' and the bounds'; :attr:`full` False (and the fields
        empty) when a fault term's measures are not one compiled call or a support limit's
        subtree has no mass (the controller then does step 5 in Python)."""
        wb, terms, p = ctl.wb, ctl.terms, ctl.params
        nv = wb.nv
        report, faults = list(ctl._report), list(ctl.faults)
        full = all(ft.gm.fused and ft.gm.nv == nv for ft in report) and all(
            float(terms._subtree_mass[lim.body]) > 0.0 for lim in ctl.limits
        )
        full = full and (not faults or faults == report)
        self.full = bool(full)
        #: what step 5 reads and :meth:`valid` checks is still there (a term's W, a limit's polygon)
        self._watched = (
            tuple(faults),
            tuple((ft, ft.W, ft.Wh, ft.J, ft.r) for ft in report),
            tuple((lim, lim.normals, lim.offsets) for lim in ctl.limits),
        )
        nfault = len(report) if full else 0
        fi = np.zeros((nfault, NFI), dtype=np.int64)
        ffl = np.zeros((nfault, NFF))
        fp = np.zeros((nfault, NFP), dtype=np.int64)
        for s, ft in enumerate(report[:nfault]):
            m = ft.gm.m
            kv, dk = ft.out.measure(ft.term.kind)
            scr = np.zeros(m)
            fi[s, F_M] = m
            ffl[s, F_KP], ffl[s, F_KD], ffl[s, F_SCALE] = ft.kp, ft.kd, ft.term.scale
            ffl[s, F_W] = p.gain * ft.term.scale
            for col, arr, size, dtype in (
                (F_GPTR, ft.gm.ptr, len(ft.gm.ptr), np.int64), (F_GDIMS, ft.gm.dims, len(ft.gm.dims), np.int64),
                (F_BLOCK, ft.out.block, 4 * m + 4 * m * nv, np.float64), (F_K, kv, m, np.float64),
                (F_DK, dk, m * nv, np.float64), (F_WH, ft.Wh, m * m, np.float64), (F_W_, ft.W, m * m, np.float64),
                (F_J, ft.J, m * nv, np.float64), (F_R, ft.r, m, np.float64), (F_SCR, scr, m, np.float64),
            ):  # fmt: skip
                fp[s, col] = _address(keep, arr, dtype, size)
        lims = ctl.limits if full else []
        li = np.zeros((len(lims), NLI), dtype=np.int64)
        lf = np.zeros((len(lims), NLF))
        lp = np.zeros((len(lims), NLP), dtype=np.int64)
        for s, lim in enumerate(lims):
            k = len(lim.normals)
            if k != lim.rows:
                raise NotPlanned
            li[s, L_BODY], li[s, L_K] = lim.body, k
            lf[s, L_MARGIN] = lim.margin
            lp[s, L_N] = _address(keep, lim.normals, np.float64, 2 * k)
            lp[s, L_OFFS] = _address(keep, lim.offsets, np.float64, k)
        jb, bb = ctl.joint_bounds, ctl.base_bound
        base = full and bb is not None
        #: f at q, written by the build when :attr:`full`
        self.fault_f = np.zeros(1)
        passive = np.flatnonzero(ctl._passive).astype(np.int64) if ctl._any_passive else np.zeros(0, np.int64)
        buffers = dict(
            fi=fi, ffl=ffl, fp=fp, fault_f=self.fault_f, xmat=wb.data.xmat, li=li, lf=lf, lp=lp, jcom=ctl._jcom,
            jb_qadr=jb.qadr, jb_dofs=jb.dofs, jb_lower=jb.lower, jb_upper=jb.upper, jb_lower_in=jb.lower_in,
            jb_upper_in=jb.upper_in, jb_vmax=jb.vmax, passive=np.ascontiguousarray(passive),
        )  # fmt: skip
        return dict(
            buffers=buffers, full=int(full), nfault=nfault, fault_qp=int(bool(faults) and full),
            base=int(base), free_dof=int(wb.free_dof), free_body=int(max(wb.free_body, 0)),
            base_T=bb.T if base else 1.0, base_lin=bb.linear if base else 0.0, base_ang=bb.angular if base else 0.0,
            ncom=len(lims), com_T=ctl.T, com_c2=ctl.c2, com_omega=p.com_limit_omega,
            nj=len(jb.dofs) if full else 0, jb_T=jb.T, jb_c=jb.c, jb_omega=jb.omega, npassive=len(passive),
        )  # fmt: skip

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
        faults, report, lims = self._watched
        if len(ctl.faults) != len(faults) or any(a is not b for a, b in zip(ctl.faults, faults)):
            return False
        for ft, W, Wh, J, r in report:
            if ft.W is not W or ft.Wh is not Wh or ft.J is not J or ft.r is not r:
                return False
        for lim, normals, offsets in lims:
            if lim.normals is not normals or lim.offsets is not offsets:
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


__all__ = ["NotPlanned", "StepPlan"]
