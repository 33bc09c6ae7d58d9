"""The torque plant's row of a control period (:meth:`ftqp.experiment.loop.run.Run._step_torque`)
in one compiled call.

After the plant's period (it called the controller at its first physics step), row k of the
records gets, besides the controller's scalars (t_k, the errors, f, s, infeasible, stuck, the
step's wall time, per task its two errors; Python hands them in):

1. τ_k, the controller's generalised forces (``info.tau``);
2. per contact point i of the QP, with the normal n of its contact this step
   (:meth:`~ftqp.control.acceleration.contacts.ContactPoints.normal_forces`,
   :meth:`~ftqp.control.acceleration.contacts.ContactPoints.tangential_ratio`):
   f_n = n·f_i and ‖f_i − f_n n‖ / f_n (inf where f_n ≤ 0);
3. per contact body, the world-frame force MuJoCo's floor exerts on it
   (:meth:`ftqp.sim.torque_plant.TorquePlant.contact_forces`): Σ over its floor contacts of
   ±Fᵀ f (``mj_contactForce``'s f in the contact frame F; − when the floor is geom2), 0 when the
   body does not touch the floor;
4. the fall check (``Run._check_fall``): the base more than ``fall_height`` below its start
   (code 1), or a body other than a contact's touching the floor (code 2 + its id).

The arithmetic is the Python loop's, with the 3 × 3 and k × 3 products as loops (numpy's BLAS sums
them in its own order: the same numbers to ~1e-16 relative). :func:`record` builds the record
once per controller and record buffer (``rec.reserve`` reallocates); a run without it (MuJoCo's
``mj_contactForce`` not found) keeps the Python row.
"""

from __future__ import annotations

import math

import mujoco
import numba as nb
import numpy as np

from ftqp import mjc
from ftqp.measures.kernels import _f1, _f2, _i1, _i2, _voidptr
from ftqp.measures.tables import Buffer, TableSpec, Value

_OPTS = dict(cache=True, fastmath=False, nogil=True)
#: False: every torque run keeps the Python row (``Run._step_torque_python``; for comparisons)
ENABLED = True
F8, I8, B1 = np.float64, np.int64, np.bool_


def _sz(*names):
    return lambda d: tuple(d[n] if isinstance(n, str) else n for n in names)


#: The record :func:`row` reads: the run's record columns (``cap`` rows), the controller's
#: contact point sets, the plant's model and data
TORQUE_ROW_TABLE = TableSpec(
    "torque_row",
    (
        Value("cap", I8, "rows of the record's columns"), Value("nv", I8), Value("ntask", I8),
        Value("npts", I8, "contact points of the QP"), Value("ncs", I8, "contact point sets"),
        Value("ncb", I8, "contact bodies (columns of contact_force / 3)"), Value("nbody", I8, "the plant's bodies"),
        Value("floor", I8, "the floor geom (-1: none)"), Value("base", I8, "1: the base's drop is checked"),
        Value("base_qadr", I8, "qpos address of the base's z"), Value("base0", F8, "the base's z at the start"),
        Value("fall_height", F8), Value("cforce", I8, "mj_contactForce"), Value("model", I8), Value("data", I8),
        Buffer("t", F8, _sz("cap")), Buffer("task_error", F8, _sz("cap")),
        Buffer("position_error", F8, _sz("cap")), Buffer("rotation_error", F8, _sz("cap")),
        Buffer("f", F8, _sz("cap")), Buffer("s", F8, _sz("cap")), Buffer("infeasible", B1, _sz("cap")),
        Buffer("stuck", B1, _sz("cap")), Buffer("step_us", F8, _sz("cap")),
        Buffer("err", F8, _sz("cap", "ntask", 2)), Buffer("errs", F8, _sz("ntask", 2), "in: row k's task errors"),
        Buffer("tau", F8, _sz("cap", "nv")), Buffer("normal_force", F8, _sz("cap", "npts")),
        Buffer("friction_ratio", F8, _sz("cap", "npts")), Buffer("contact_force", F8, _sz("cap", "ncb", 3)),
        Buffer("sets", I8, _sz("ncs", 3), "per contact point set: points, first point, its normal's address"),
        Buffer("body_col", I8, _sz("nbody"), "contact body column of each plant body (-1: none)"),
        Buffer("allowed", I8, _sz("nbody"), "1: a contact's body (may touch the floor)"),
        Buffer("geom_body", I8, _sz("ngeom"), "the plant's geom_bodyid"), Value("ngeom", I8),
        Buffer("qpos", F8, _sz("nq"), "the plant's qpos"), Value("nq", I8),
        Buffer("f6", F8, _sz(6), "scratch: one contact's force"),
    ),
)  # fmt: skip


@nb.njit(**_OPTS)
def _b1(addr, n):
    return nb.carray(_voidptr(addr), (n,), dtype=np.bool_)


@nb.njit(**_OPTS)
def row(table, k, scalars, flags, tau, forces, ncon, geom, frame, stride, check):
    """Row k (the module text): `scalars` (t, task_error, position_error, rotation_error, f, s,
    step_us), `flags` (infeasible, stuck), the table's ``errs``, τ, the QP's contact `forces`
    (P × 3), then the floor's forces on the contact bodies from the plant's `ncon` contacts
    (``geom`` and ``frame``: the address of contact 0's fields, `stride` bytes apart). Returns the
    fall check's code when `check` (0: standing; module text), else 0."""
    r = table[0]
    cap, nv, nt = r.cap, r.nv, r.ntask
    _f1(r.t, cap)[k] = scalars[0]
    _f1(r.task_error, cap)[k] = scalars[1]
    _f1(r.position_error, cap)[k] = scalars[2]
    _f1(r.rotation_error, cap)[k] = scalars[3]
    _f1(r.f, cap)[k] = scalars[4]
    _f1(r.s, cap)[k] = scalars[5]
    _b1(r.infeasible, cap)[k] = flags[0]
    _b1(r.stuck, cap)[k] = flags[1]
    _f1(r.step_us, cap)[k] = scalars[6]
    if nt:
        err = _f2(r.err, cap, 2 * nt)
        errs = _f1(r.errs, 2 * nt)
        for j in range(2 * nt):
            err[k, j] = errs[j]
    rt = _f2(r.tau, cap, nv)
    for j in range(nv):
        rt[k, j] = tau[j]
    npts = r.npts
    if npts:
        fn_rows = _f2(r.normal_force, cap, npts)
        fr_rows = _f2(r.friction_ratio, cap, npts)
        sets = _i2(r.sets, r.ncs, 3)
        for s in range(r.ncs):
            kp, off = sets[s, 0], sets[s, 1]
            n = _f1(sets[s, 2], 3)
            for i in range(off, off + kp):
                F = forces[i]
                fn = F[0] * n[0] + F[1] * n[1] + F[2] * n[2]
                e0 = F[0] - fn * n[0]
                e1 = F[1] - fn * n[1]
                e2 = F[2] - fn * n[2]
                ft = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
                fn_rows[k, i] = fn
                fr_rows[k, i] = ft / fn if fn > 0 else np.inf
    ncb = r.ncb
    floor = r.floor
    geom_body = _i1(r.geom_body, r.ngeom)
    if ncb:
        cf = _f2(r.contact_force, cap, 3 * ncb)
        for j in range(3 * ncb):
            cf[k, j] = 0.0
        body_col = _i1(r.body_col, r.nbody)
        f6 = _f1(r.f6, 6)
        for i in range(ncon):
            g = nb.carray(_voidptr(geom + i * stride), (2,), dtype=np.int32)
            g1, g2 = g[0], g[1]
            if g2 == floor:
                body, sign = geom_body[g1], -1.0
            else:
                body, sign = geom_body[g2], 1.0
            col = body_col[body]
            if col < 0:
                continue
            mjc.call_rne(r.cforce, r.model, r.data, i, f6.ctypes.data)
            fr = nb.carray(_voidptr(frame + i * stride), (9,), dtype=np.float64)
            for a in range(3):
                w = fr[a] * f6[0] + fr[3 + a] * f6[1] + fr[6 + a] * f6[2]
                if sign < 0:
                    w = -w
                cf[k, 3 * col + a] += w
    if not check:
        return 0
    if r.base and r.base0 - _f1(r.qpos, r.nq)[r.base_qadr] > r.fall_height:
        return 1
    if floor < 0:
        return 0
    allowed = _i1(r.allowed, r.nbody)
    for i in range(ncon):
        g = nb.carray(_voidptr(geom + i * stride), (2,), dtype=np.int32)
        g1, g2 = g[0], g[1]
        if g1 != floor and g2 != floor:
            continue
        body = geom_body[g2 if g1 == floor else g1]
        if not allowed[body]:
            return 2 + body
    return 0


@nb.njit(**_OPTS)
def margin(offsets, m, prod):
    """min_i (d_i − m − n_iᵀc) of a ``com_support`` limit (:meth:`ComSupport.inside_margin
    <ftqp.control.limits.com_support.ComSupport.inside_margin>`) from its offsets d, margin m and
    the products n_iᵀc (numpy's, computed by the caller)."""
    out = np.inf
    for i in range(offsets.shape[0]):
        x = offsets[i] - m - prod[i]
        if x < out:
            out = x
    return out


def record(run):
    """The record of :func:`row` for `run` now (its controller, its record buffers), made once per
    (controller, record buffer) pair; None when MuJoCo's ``mj_contactForce`` cannot be called."""
    ctrl, rec = run.ctrl, run.rec
    cached = run._torque_row
    if cached is not None and cached[0] is rec.t and cached[1] is ctrl:
        return cached[2]
    fn = mjc.address("mj_contactForce")
    plant = run.plant
    m, d = plant.model, plant.data
    maddr, daddr = mjc.struct_address(m), mjc.struct_address(d)
    if not (fn and maddr and daddr):
        return None
    points = ctrl.points
    keep = []
    sets = np.zeros((len(points), 3), dtype=np.int64)
    off = 0
    for s, cp in enumerate(points):
        n = cp.n
        if n.dtype != np.float64 or not n.flags.c_contiguous or n.size != 3:
            return None
        keep.append(n)
        sets[s] = (cp.k, off, n.ctypes.data)
        off += cp.k
    names = run._contact_body_names
    body_col = np.full(m.nbody, -1, dtype=np.int64)
    allowed = np.zeros(m.nbody, dtype=np.int64)
    for b in range(m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        if name in names:  # contact_forces() keys the bodies by name
            body_col[b] = names.index(name)
        allowed[b] = int(b in run._contact_bodies)
    ntask = rec.err.shape[1]
    errs = np.zeros((ntask, 2))
    wb = run.setup.wb
    base = run._base0 is not None
    table = TORQUE_ROW_TABLE.build(
        {
            "t": rec.t, "task_error": rec.task_error, "position_error": rec.position_error,
            "rotation_error": rec.rotation_error, "f": rec.f, "s": rec.s, "infeasible": rec.infeasible,
            "stuck": rec.stuck, "step_us": rec.step_us, "err": rec.err, "errs": errs, "tau": rec.tau,
            "normal_force": rec.normal_force, "friction_ratio": rec.friction_ratio,
            "contact_force": rec.contact_force, "sets": sets, "body_col": body_col, "allowed": allowed,
            "geom_body": np.ascontiguousarray(m.geom_bodyid, dtype=np.int64), "qpos": d.qpos, "f6": np.zeros(6),
        },
        cap=rec.capacity, nv=rec.tau.shape[1], ntask=ntask, npts=rec.normal_force.shape[1], ncs=len(points),
        ncb=rec.contact_force.shape[1] // 3, nbody=m.nbody, floor=plant.floor, base=int(base),
        base_qadr=wb.free_qpos + 2 if base else 0, base0=run._base0 if base else 0.0,
        fall_height=run._fall_height, cforce=fn, model=maddr, data=daddr, ngeom=m.ngeom, nq=m.nq,
    )  # fmt: skip
    out = (table.array, errs.reshape(-1), np.zeros(7), np.zeros(2, dtype=np.bool_))
    run._torque_row = (rec.t, ctrl, out, table, keep)
    return out


__all__ = ["ENABLED", "TORQUE_ROW_TABLE", "margin", "record", "row"]
