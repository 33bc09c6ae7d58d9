"""The compiled whole-body step: the task, term and limit objects of a
:class:`~ftqp.control.wholebody.WholeBodyController` as data for :mod:`ftqp.control.assembly_kernels`.

The typed :class:`~ftqp.control.tasks.base.Task` and limit objects stay the user-facing
description; :class:`CompiledStep` reads them into record arrays once (at ``reset``) and then
builds each step's QP in one compiled call, the same QP as the reference build
(:meth:`~ftqp.control.wholebody.WholeBodyController.build_reference`, tested to 1e-10 in
``tests/control/test_wholebody_compiled.py``).

Known task types (:data:`COMPILED_TASKS`: ``frame``, ``contact``, ``relative_frame``, ``com``,
``joint``, ``posture``; exactly these classes, not subclasses) and ``com_support`` limits are
compiled. Any other **soft** task (e.g. a wrapped ``mink.Task``) runs through its own
``update(q, t)`` after the compiled call and adds ``w JᵀJ`` and ``−w Jᵀv`` (u coordinates) to the
cost. Another hard task or limit type, or a MuJoCo library whose C entry points cannot be found,
makes :func:`compile_step` return None: the controller then uses the reference build.

Per step in Python: the path references (``path.sample(t)``) of the frame tasks that follow a
path, an identity check of every target, gain ``K`` and ``weight`` (one replaced after ``reset``
is taken up at the next step; targets that are float64 arrays are read in place), and the task
errors copied back to the task objects.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ftqp import mjc
from ftqp.control import assembly_kernels as ak
from ftqp.control.limits.com_support import ComSupport
from ftqp.control.tasks.com import ComTask
from ftqp.control.tasks.contact import ContactTask
from ftqp.control.tasks.frame import FrameTask
from ftqp.control.tasks.joint import JointTask
from ftqp.control.tasks.posture import PostureTask
from ftqp.control.tasks.relative_frame import RelativeFrameTask
from ftqp.errors import InputError
from ftqp.measures.kinds import measure_kind

#: task classes the kernel computes (exact types: a subclass may change update)
COMPILED_TASKS = {
    FrameTask: ak.T_FRAME,
    ContactTask: ak.T_FRAME,
    RelativeFrameTask: ak.T_RELATIVE,
    ComTask: ak.T_COM,
    JointTask: ak.T_JOINT,
    PostureTask: ak.T_POSTURE,
}

_SYMBOLS = (
    "mj_kinematics",
    "mj_comPos",
    "mj_jacSite",
    "mj_jacBody",
    "mj_jacSubtreeCom",
    "mj_differentiatePos",
    "mju_mat2Quat",
    "mju_quat2Vel",
)


def mujoco_addresses() -> dict[str, int]:
    """C addresses of the MuJoCo functions the kernel calls, from the library the Python bindings
    load (:func:`ftqp.mjc.address`; {} when one cannot be found)."""
    found = {name: mjc.address(name) for name in _SYMBOLS}
    return found if all(found.values()) else {}


def _addr(a: np.ndarray) -> int:
    return int(a.ctypes.data)


def _f64(a, n: int) -> np.ndarray:
    """`a` itself when it is a C-contiguous float64 array of n numbers (read in place), else a copy."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous and a.size == n:
        return a
    out = np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1))
    if out.size != n:
        raise InputError(f"expected {n} numbers, got {out.size}")
    return out


def compile_step(ctrl) -> CompiledStep | None:
    """A :class:`CompiledStep` for controller `ctrl` (after its reset), or None when a hard task
    or a limit has a type the kernel does not know or MuJoCo's C entry points are not reachable."""
    if not mujoco_addresses():
        return None
    if any(type(t) not in COMPILED_TASKS for t in ctrl.hard):
        return None
    if any(type(lim) is not ComSupport for lim in ctrl.limits):
        return None
    m, d = ctrl.wb.model, ctrl.wb.data
    if not (getattr(m, "_address", 0) and getattr(d, "_address", 0)):
        return None
    return CompiledStep(ctrl)


class CompiledStep:
    """Record arrays and buffers of one controller's compiled step (see the module text)."""

    def __init__(self, ctrl):
        wb, qp, prm = ctrl.wb, ctrl.qp, ctrl.params
        nv = wb.nv
        self.ctrl = ctrl
        self._keep: list = []
        fns = mujoco_addresses()
        self.ctx = ctx = np.zeros(1, dtype=ak.CTX)
        c = ctx[0]
        c["mj_m"], c["mj_d"] = wb.model._address, wb.data._address
        for field, name in (
            ("fn_kinematics", "mj_kinematics"),
            ("fn_compos", "mj_comPos"),
            ("fn_jacsite", "mj_jacSite"),
            ("fn_jacbody", "mj_jacBody"),
            ("fn_jacsubtreecom", "mj_jacSubtreeCom"),
            ("fn_differentiatepos", "mj_differentiatePos"),
            ("fn_mat2quat", "mju_mat2Quat"),
            ("fn_quat2vel", "mju_quat2Vel"),
        ):
            c[field] = fns[name]
        data = wb.data
        for field in ("qpos", "xpos", "xmat", "site_xpos", "site_xmat", "subtree_com"):
            arr = getattr(data, field)
            if arr.dtype != np.float64 or not arr.flags.c_contiguous:
                raise RuntimeError(f"internal: MjData.{field} must be C-contiguous float64")
            self._keep.append(arr)
            c[field] = _addr(arr) if arr.size else 0
        c["nbody"], c["nsite"] = wb.model.nbody, wb.model.nsite
        c["nq"], c["nv"], c["m"], c["p"] = wb.nq, nv, qp.m, qp.p
        c["free_dof"], c["free_body"] = wb.free_dof, wb.free_body
        for field in ("H", "c", "A", "b", "G", "h", "lb", "ub"):
            c[field] = self._buf(getattr(qp, field))
        # -- tasks: hard (contacts first, as the rows of A), then the compiled soft ones ----------
        compiled = list(ctrl.hard) + [t for t in ctrl.soft if type(t) in COMPILED_TASKS]
        self.python_soft = [t for t in ctrl.soft if type(t) not in COMPILED_TASKS]
        self.tasks_list = compiled
        self.tasks = np.zeros(max(len(compiled), 1), dtype=ak.TASK)
        self.err = np.zeros((max(len(compiled), 1), 3))
        self._paths: list = []  # (index, task, buffer) of frame tasks following a path
        row = 0
        for i, t in enumerate(compiled):
            r = self.tasks[i]
            r["kind"] = COMPILED_TASKS[type(t)]
            r["hard"] = 1 if t.hard else 0
            r["rows"] = t.rows
            r["K"] = t.K
            r["weight"] = 0.0 if t.hard else t.weight
            if t.J.shape != (t.rows, nv) or not (t.J.flags.c_contiguous and t.v.flags.c_contiguous):
                raise RuntimeError(f"internal: task '{t.name}' buffers must be C-contiguous (rows, nv) and (rows,)")
            r["J"], r["v"] = self._buf(t.J), self._buf(t.v)
            if t.hard:
                r["row"] = row
                row += t.rows
            self._task_fields(t, r)
        if row != qp.m:
            raise RuntimeError("internal: hard task rows do not match the QP")
        #: (task index, task, attribute) of every attribute a reference is read from, and the
        #: object each held when it was read (an identity check per step)
        self._watch = []
        for i, t in enumerate(compiled):
            if type(t) in (FrameTask, ContactTask):
                attrs = ("path", "target")
            else:
                attrs = ("targets",) if type(t) is JointTask else ("target",)
            # a weight or gain changed after reset is taken up as a target is (the reference reads them each step)
            self._watch += [(i, t, a) for a in (*attrs, "K", "weight")]
        self._seen: list = [None] * len(self._watch)
        self._task_keep: list = [[] for _ in compiled]
        for i in range(len(compiled)):
            self._refresh(i)
        c["ntask"] = len(compiled)
        # errors: per task (task, row of err, 0 frame-like / 1 com / 2 joint-space, its errors dict)
        self._err_rows = []
        for i, t in enumerate(compiled):
            code = 2 if t.error_kind != "frame" else (1 if COMPILED_TASKS[type(t)] == ak.T_COM else 0)
            self._err_rows.append((t, i, code, t.hard and t.error_kind == "frame", t.errors()))
        self._errors_dict = {t.name: None for t in ctrl.tasks}
        for t, _i, _c, _h, d in self._err_rows:
            self._errors_dict[t.name] = d
        # -- scratch ------------------------------------------------------------------------------
        for field, shape in (
            ("jac_a", (6, nv)),
            ("jac_b", (6, nv)),
            ("j6", (6, nv)),
            ("jcom", (3, nv)),
            ("diff", (nv,)),
            ("grad", (nv,)),
            ("small", (32,)),
        ):
            c[field] = self._buf(np.zeros(shape))
        c["err"] = self._buf(self.err)
        # -- fault-measure terms ------------------------------------------------------------------
        gm_keys = list(ctrl._gm)
        self.gms = np.zeros(max(len(gm_keys), 1), dtype=ak.GM)
        for g, key in enumerate(gm_keys):
            gm, out = ctrl._gm[key]
            if gm.data is not wb.data:
                raise RuntimeError("internal: the measures must share the controller's MjData")
            rec = self.gms[g]
            rec["ptr"], rec["dims"] = self._buf(gm.ptr), self._buf(gm.dims)
            rec["block"], rec["size"] = self._buf(out.block), out.block.size
        cost_terms = {id(term) for term in ctrl.measures}  # a subset of the reported terms
        terms = list(ctrl._report)
        self.terms = np.zeros(max(len(terms), 1), dtype=ak.TERM)
        maxm = 1
        for it, term in enumerate(terms):
            gm, out = ctrl._gm[term.joints]
            mm = gm.m
            spec = measure_kind(term.kind, InputError)
            rec = self.terms[it]
            rec["gm"] = gm_keys.index(term.joints)
            rec["m"] = mm
            rec["voff"] = spec.slot * mm
            rec["joff"] = 4 * mm + spec.slot * mm * nv
            rec["W"] = self._buf(np.ascontiguousarray(term.W, dtype=float))
            rec["scale"] = term.scale
            rec["cost"] = 1 if id(term) in cost_terms else 0  # 0: reported only (minimum_norm)
            maxm = max(maxm, mm)
        if len(cost_terms - {id(t) for t in terms}):
            raise RuntimeError("internal: every cost term is a reported term")
        c["ngm"], c["nterm"], c["maxm"] = len(gm_keys), len(terms), maxm
        c["dscr"] = self._buf(np.zeros((maxm, nv)))
        c["wd"] = self._buf(np.zeros((maxm, nv)))
        c["wk"] = self._buf(np.zeros(maxm))
        c["ncost"] = len(ctrl.measures)
        c["cost"] = {"none": ak.COST_NONE, "gradient": ak.COST_GRADIENT, "gauss_newton": ak.COST_GAUSS_NEWTON}[prm.cost]
        c["sign"], c["gain"], c["dt"], c["damping"] = ctrl.sign, prm.gain, prm.dt, prm.damping
        # -- bounds -------------------------------------------------------------------------------
        jpl, cap = ctrl.box[0], ctrl.box[1]
        c["njoint"] = len(wb.joint_dof)
        for field, arr in (
            ("jdof", jpl.dofs),
            ("jqpos", jpl.qadr),
            ("lower", jpl.lower),
            ("upper", jpl.upper),
            ("caps", cap.caps),
        ):
            arr = np.asarray(arr)
            want = np.int64 if field in ("jdof", "jqpos") else np.float64
            if arr.dtype != want or not arr.flags.c_contiguous:
                raise RuntimeError(f"internal: bound array {field} must be C-contiguous {want.__name__}")
            c[field] = self._buf(arr) if arr.size else self._buf(np.zeros(1, dtype=want))
        if len(ctrl.box) > 2:
            c["has_base_limit"] = 1
            c["base_limit"] = self._buf(ctrl.box[2].lim)
        else:
            c["base_limit"] = self._buf(np.zeros(6))
        # -- com_support rows ---------------------------------------------------------------------
        self.lims = np.zeros(max(len(ctrl.limits), 1), dtype=ak.LIMIT)
        r = 0
        for il, lim in enumerate(ctrl.limits):
            rec = self.lims[il]
            rec["body"], rec["row"], rec["rows"], rec["margin"] = lim.body, r, lim.rows, lim.margin
            rec["normals"] = self._buf(np.ascontiguousarray(lim.normals, dtype=float))
            rec["offsets"] = self._buf(np.ascontiguousarray(lim.offsets, dtype=float))
            r += lim.rows
        c["nlim"] = len(ctrl.limits)
        #: (index, limit, (margin, normals, offsets) as read): a margin or polygon replaced after reset is taken up
        self._lim_seen = [(il, lim, (lim.margin, lim.normals, lim.offsets)) for il, lim in enumerate(ctrl.limits)]
        if r != qp.p:
            raise RuntimeError("internal: com_support rows do not match the QP")
        # -- daqp: the kernel fills the backend's buffers ------------------------------------------
        self.backend = ctrl.backend
        self.daqp = hasattr(self.backend, "solve_loaded")
        if self.daqp:
            self.h_prev = np.full((nv, nv), np.nan)
            c["h_prev"] = self._buf(self.h_prev)
            self.backend.prepare(nv, qp.m, qp.p)
            self._bind_daqp()
        c["tol"] = ctrl._tol
        self.qp = qp

    def _bind_daqp(self) -> None:
        """Point the kernel at the daqp backend's current buffers."""
        be, c = self.backend, self.ctx[0]
        c["daqp"] = 1
        c["daqp_M"] = self._buf(be.M) if be.M.size else self._buf(np.zeros(self.ctrl.wb.nv))
        c["daqp_bu"], c["daqp_bl"] = self._buf(be.bu), self._buf(be.bl)
        self._daqp_M = be.M

    def _buf(self, a: np.ndarray) -> int:
        if not a.flags.c_contiguous:
            raise RuntimeError("internal: kernel buffers must be C-contiguous")
        self._keep.append(a)
        return _addr(a) if a.size else _addr(np.zeros(1))

    def _task_fields(self, t, r) -> None:
        kind = r["kind"]
        obj_site = mujoco.mjtObj.mjOBJ_SITE
        if kind in (ak.T_FRAME, ak.T_RELATIVE):
            a = t.point if kind == ak.T_FRAME else t.a
            r["site_a"], r["id_a"] = (1 if a.obj == obj_site else 0), a.id
            if kind == ak.T_RELATIVE:
                r["site_b"], r["id_b"] = (1 if t.b.obj == obj_site else 0), t.b.id
            r["axes"][: t.rows] = t.axes
            r["has_rot"] = 1 if t.has_rot else 0
        elif kind == ak.T_COM:
            r["body"] = t.body
            r["axes"][: t.rows] = t.axes
        elif kind == ak.T_JOINT:
            qadr = np.ascontiguousarray(t.qadr, dtype=np.int64)
            dadr = np.ascontiguousarray(t.dadr, dtype=np.int64)
            r["qadr"], r["dadr"] = self._buf(qadr), self._buf(dadr)
        else:  # posture
            r["dadr"] = self._buf(np.ascontiguousarray(t.dofs, dtype=np.int64))

    # -- references --------------------------------------------------------------------------------

    def _refresh(self, i: int) -> None:
        """Point task i's reference fields at its current target (or its path buffer); its gain and weight."""
        self._point(i)
        t, r = self.tasks_list[i], self.tasks[i]
        r["K"] = float(t.K)
        if not t.hard:
            if not (t.weight is not None and math.isfinite(t.weight) and t.weight > 0):
                raise InputError(f"task '{t.name}': a soft task needs a weight > 0, got {t.weight}")
            r["weight"] = float(t.weight)
        for j, (k, t, attr) in enumerate(self._watch):
            if k == i:
                self._seen[j] = getattr(t, attr)

    def _point(self, i: int) -> None:
        t = self.tasks_list[i]
        r = self.tasks[i]
        keep = self._task_keep[i] = []  # what the addresses point into, while they are in use
        kind = r["kind"]
        if kind == ak.T_FRAME:
            if t.path is not None:
                buf = np.zeros(18)
                buf[3:12] = np.eye(3).reshape(9)
                keep.append(buf)
                r["pos_d"], r["rot_d"], r["ff"] = _addr(buf), _addr(buf) + 24, _addr(buf) + 96
                self._paths = [(j, tt, b) for j, tt, b in self._paths if j != i] + [(i, t, buf)]
                return
            self._paths = [(j, tt, b) for j, tt, b in self._paths if j != i]
            pos, rot = t.target
            if rot is None and t.has_rot:
                raise InputError(f"task '{t.name}' tracks rotation axes but its target gives no rotation")
            pos = _f64(pos, 3)
            rot = np.eye(3) if rot is None else _f64(rot, 9)
            ff = np.zeros(6)
            keep += [pos, rot, ff]
            r["pos_d"], r["rot_d"], r["ff"] = _addr(pos), _addr(rot), _addr(ff)
        elif kind == ak.T_RELATIVE:
            pos, rot = t.target
            pos = _f64(pos, 3)
            rot = np.eye(3) if rot is None else _f64(rot, 9)
            keep += [pos, rot]
            r["pos_d"], r["rot_d"] = _addr(pos), _addr(rot)
        elif kind == ak.T_COM:
            tgt = _f64(t.target, t.rows)
            keep.append(tgt)
            r["pos_d"] = _addr(tgt)
        elif kind == ak.T_JOINT:
            tgt = _f64(t.targets, t.rows)
            keep.append(tgt)
            r["pos_d"] = _addr(tgt)
        else:
            tgt = _f64(t.target, self.ctrl.wb.nq)
            keep.append(tgt)
            r["pos_d"] = _addr(tgt)

    def _refresh_limit(self, j: int, il: int, lim) -> None:
        """A com_support limit's margin or polygon replaced after reset (same number of edges)."""
        rec = self.lims[il]
        if len(lim.normals) != rec["rows"] or len(lim.offsets) != rec["rows"]:
            raise InputError(
                f"com_support limit {il}: its polygon now has {len(lim.normals)} edges, {rec['rows']} at reset; "
                "call the controller's reset to rebuild the step"
            )
        if not (math.isfinite(lim.margin) and lim.margin >= 0):
            raise InputError(f"com_support limit {il}: margin must be a number >= 0 (m), got {lim.margin}")
        rec["margin"] = float(lim.margin)
        rec["normals"] = self._buf(np.ascontiguousarray(lim.normals, dtype=float))
        rec["offsets"] = self._buf(np.ascontiguousarray(lim.offsets, dtype=float))
        self._lim_seen[j] = (il, lim, (lim.margin, lim.normals, lim.offsets))

    # -- the step ----------------------------------------------------------------------------------

    def build(self, q: np.ndarray, t: float):
        """The step QP at (q, t) into the controller's :class:`~ftqp.control.qp.WholeBodyQP`."""
        seen = self._seen
        for j, (i, task, attr) in enumerate(self._watch):
            if getattr(task, attr) is not seen[j]:
                self._refresh(i)
        for _, task, buf in self._paths:
            pos, vel, rot, omega = task.path.sample(t)
            if rot is None and task.has_rot:
                raise InputError(f"task '{task.name}' tracks rotation axes but its path gives no rotation at t = {t}")
            buf[0:3] = pos
            buf[12:15] = vel
            if rot is not None:
                buf[3:12] = np.ravel(rot)
            if omega is not None:
                buf[15:18] = omega
            else:
                buf[15:18] = 0.0
        for j, (il, lim, seen) in enumerate(self._lim_seen):
            if lim.margin is not seen[0] or lim.normals is not seen[1] or lim.offsets is not seen[2]:
                self._refresh_limit(j, il, lim)
        if ak.assemble(self.ctx, self.tasks, self.gms, self.terms, self.lims, q) != 0:
            raise InputError(f"q has non-finite entries: {np.asarray(q).tolist()}")
        qp = self.qp
        if self.python_soft:
            wb = self.ctrl.wb
            for task in self.python_soft:
                task.update(q, t)
                wb.to_u_jacobian(task.J)
                qp.H += task.weight * (task.J.T @ task.J)
                qp.c -= task.weight * (task.J.T @ task.v)
        vals = self.err.tolist()
        for task, i, code, _, d in self._err_rows:
            pe, re, je = vals[i]
            if code == 0:
                task.position_error = d["position_error"] = pe
                task.rotation_error = d["rotation_error"] = re
            elif code == 1:
                task.position_error = d["position_error"] = pe
            else:
                task.joint_error = d["joint_error"] = je
        return qp

    @property
    def f(self) -> float:
        """The fault measure f at the q of the last build."""
        return float(self.ctx[0]["f"])

    def solve(self) -> np.ndarray | None:
        """The backend's solution of the QP just built (daqp: from the buffers the kernel filled)."""
        if self.daqp:
            be = self.backend
            if be.M is not self._daqp_M:  # used for another problem shape since: load the QP itself
                x = be.solve(self.qp)
                self._bind_daqp()
                return x
            changed = bool(self.ctx[0]["h_changed"]) or bool(self.python_soft)
            return be.solve_loaded(self.qp.H, self.qp.c, changed)
        return self.backend.solve(self.qp)

    def errors(self, info) -> None:
        """The step record's errors: per task (the compiled tasks' dicts are updated in place each
        step) and the largest position / rotation error over the hard frame-like tasks."""
        pe = re = 0.0
        for task, _, _, hard_frame, _ in self._err_rows:
            if hard_frame:
                if task.position_error > pe:
                    pe = task.position_error
                if task.rotation_error > re:
                    re = task.rotation_error
        errors = info.errors
        if errors is not self._errors_dict:
            errors.clear()
            errors.update(self._errors_dict)
            self._errors_dict = errors
        for task in self.python_soft:
            errors[task.name] = task.errors()
        info.position_error, info.rotation_error = pe, re
        info.task_error = math.hypot(pe, re)

    def fix_bounds(self, dofs: np.ndarray, rates: np.ndarray) -> None:
        """lb = ub = `rates` at `dofs` in the QP just built and in daqp's bound buffers (failed
        joints: :meth:`~ftqp.control.wholebody.WholeBodyController.fail_joint`)."""
        qp = self.qp
        for k in range(len(dofs)):
            d, r = int(dofs[k]), float(rates[k])
            qp.lb[d] = qp.ub[d] = r
            if self.daqp:
                self.backend.bu[d] = self.backend.bl[d] = r

    def finish(self, x: np.ndarray, out: np.ndarray) -> bool:
        """Residual check, clip and qvel = T x (:func:`ftqp.control.assembly_kernels.finish`)."""
        return bool(ak.finish(self.ctx, x, out))


__all__ = ["COMPILED_TASKS", "CompiledStep", "compile_step", "mujoco_addresses"]
