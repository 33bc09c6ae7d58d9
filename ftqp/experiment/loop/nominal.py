"""A control period before any failure, after the controller's step, in one compiled call.

Before a failure (no failure scheduled or under way) :meth:`ftqp.experiment.loop.run.Run.step`
on the mujoco plant with an arm controller is: the controller's step (Python: it stays there),
then the row of the period and the plant's period. :func:`period` does the second part with no
Python in between, the same operations in the same order as the Python loop, so every number is
the same bit for bit:

1. the row k (``Run._record``): t_k, q_k, q̇_k (the measured state at t_k: MuJoCo's ``qpos``,
   ``qvel``, which the controller's step does not touch), the step's task errors, criterion f,
   scale s, infeasible, stuck, the step's wall time, and per task its (position, rotation) error
   (the arm controllers: every task is the one tracked frame);
2. the plant's period (:meth:`ftqp.sim.plants.MujocoPlant.advance` with q_ref, q̇_k): the servo
   reference r ← q_ref, h·q̇_k, (K_d q̇_k)·on, then ``nsub`` physics steps
   (:func:`ftqp.sim.hold.servo_steps`);
3. the next period's reference, in place: q_ref ← q_ref + dt·q̇_k (``Run._ref``, nq = nv).

:func:`fast_path` says whether a run can take it (and builds the record once per run and records
buffer); anything else (a failure scheduled, the kinematic or torque plant, the whole-body
controller, ``com_support`` limits, nq ≠ nv, :data:`ftqp.sim.hold.ENABLED` False) stays in Python.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftqp.control.controllers import Controller
from ftqp.measures.kernels import _f1, _f2, _voidptr
from ftqp.measures.tables import Buffer, TableSpec, Value
from ftqp.sim import hold
from ftqp.sim.plants import MujocoPlant, _c_entry, steps_per_period

_OPTS = dict(cache=True, fastmath=False, nogil=True)
F8, I8, B1 = np.float64, np.int64, np.bool_


def _rows(d):
    return (d["cap"],)


def _rows_n(d):
    return (d["cap"], d["n"])


#: The record :func:`period` reads: the run's record columns (``cap`` rows) and the plant's buffers
NOMINAL_TABLE = TableSpec(
    "nominal",
    (
        Value("n", I8, "joints (nq = nv)"),
        Value("cap", I8, "rows of the record's columns"),
        Value("ntask", I8, "tasks (columns of err)"),
        Value("nsub", I8, "physics steps per control period"),
        Value("h", F8, "physics timestep (s)"),
        Value("dt", F8, "control period (s)"),
        Buffer("qpos", F8, lambda d: (d["n"],), "MjData.qpos (q_k)"),
        Buffer("qvel", F8, lambda d: (d["n"],), "MjData.qvel (q̇_k, measured)"),
        Buffer("ref", F8, lambda d: (d["n"],), "out: the servo reference r"),
        Buffer("hqd", F8, lambda d: (d["n"],), "out: h·q̇_ref"),
        Buffer("kdqd", F8, lambda d: (d["n"],), "out: K_d·q̇_ref where servoed"),
        Buffer("kd", F8, lambda d: (d["n"],), "K_d"),
        Buffer("on", F8, lambda d: (d["n"],), "1 for servoed joints"),
        Buffer("t", F8, _rows, "out: records.t"),
        Buffer("q", F8, _rows_n, "out: records.q"),
        Buffer("qd", F8, _rows_n, "out: records.qd"),
        Buffer("task_error", F8, _rows, "out"),
        Buffer("position_error", F8, _rows, "out"),
        Buffer("rotation_error", F8, _rows, "out"),
        Buffer("f", F8, _rows, "out"),
        Buffer("s", F8, _rows, "out"),
        Buffer("infeasible", B1, _rows, "out"),
        Buffer("stuck", B1, _rows, "out"),
        Buffer("step_us", F8, _rows, "out"),
        Buffer("err", F8, lambda d: (d["cap"] * d["ntask"] * 2,), "out: records.err (cap, ntask, 2)"),
    ),
)


@nb.njit(**_OPTS)
def _b1(addr, n):
    return nb.carray(_voidptr(addr), (n,), dtype=np.bool_)


@nb.njit(**_OPTS)
def period(table, fns, servo, k, t, te, pe, re, f, s, infeasible, stuck, us, qd, q_ref):
    """Row k and the plant's control period (see the module docstring); 0, or 1 (nothing done)
    when the step q̇ or q_ref is not finite (the Python loop reports it)."""
    r = table[0]
    n, cap, nt = r.n, r.cap, r.ntask
    for i in range(n):
        if not (math.isfinite(q_ref[i]) and math.isfinite(qd[i])):
            return 1
    qpos, qvel = _f1(r.qpos, n), _f1(r.qvel, n)
    rq, rqd = _f2(r.q, cap, n), _f2(r.qd, cap, n)
    _f1(r.t, cap)[k] = t
    for j in range(n):
        rq[k, j] = qpos[j]
        rqd[k, j] = qvel[j]
    _f1(r.task_error, cap)[k] = te
    _f1(r.position_error, cap)[k] = pe
    _f1(r.rotation_error, cap)[k] = re
    _f1(r.f, cap)[k] = f
    _f1(r.s, cap)[k] = s
    _b1(r.infeasible, cap)[k] = infeasible
    _b1(r.stuck, cap)[k] = stuck
    _f1(r.step_us, cap)[k] = us
    if nt:
        err = _f2(r.err, cap, 2 * nt)
        for j in range(nt):
            err[k, 2 * j] = pe
            err[k, 2 * j + 1] = re
    ref, hqd, kdqd = _f1(r.ref, n), _f1(r.hqd, n), _f1(r.kdqd, n)
    kd, on = _f1(r.kd, n), _f1(r.on, n)
    h, dt = r.h, r.dt
    for i in range(n):
        ref[i] = q_ref[i]
        hqd[i] = qd[i] * h
        kdqd[i] = qd[i] * kd[i]
        kdqd[i] = kdqd[i] * on[i]
    hold.servo_steps(fns, servo, r.nsub)
    for i in range(n):
        q_ref[i] = q_ref[i] + dt * qd[i]
    return 0


def fast_path(run):
    """The record for :func:`period` if `run` can take the compiled nominal period now (see the
    module docstring), else None; built once per record buffer (``rec.reserve`` reallocates)."""
    plant, ctrl, rec = run.plant, run.ctrl, run.rec
    cached = run._nominal
    if cached is not None and cached[0] is rec.t and cached[1] is ctrl and hold.ENABLED and not run.live:
        return cached[2]  # the same record buffers, plant and controller: still eligible
    if run.live or run.torque or not hold.ENABLED or not run._flat:
        return None
    if not (isinstance(plant, MujocoPlant) and isinstance(ctrl, Controller)) or getattr(ctrl, "limits", ()):
        return None
    if any(t.source is not None for t in run.setup.tasks) or plant._locked.any() or hasattr(ctrl.info, "stuck"):
        return None
    fns = plant._cfns
    if fns is None:
        fns = plant._cfns = _c_entry(plant.model, plant.data)
    if not fns.size:
        return None
    n = plant.nv
    table = NOMINAL_TABLE.build(
        {
            "qpos": plant._qpos, "qvel": plant._qvel, "ref": plant._r, "hqd": plant._hqd,
            "kdqd": plant._kdqd_on, "kd": plant.kd, "on": plant._on,
            "t": rec.t, "q": rec.q, "qd": rec.qd, "task_error": rec.task_error,
            "position_error": rec.position_error, "rotation_error": rec.rotation_error, "f": rec.f,
            "s": rec.s, "infeasible": rec.infeasible, "stuck": rec.stuck, "step_us": rec.step_us,
            "err": rec.err.reshape(-1),
        },
        n=n, cap=rec.capacity, ntask=rec.err.shape[1], nsub=steps_per_period(run.dt, plant.timestep),
        h=plant.timestep, dt=run.dt,
    )  # fmt: skip
    out = (table.array, fns, plant._servo.array)
    run._nominal = (rec.t, ctrl, out, table)  # the table keeps the buffers it points at alive
    return out


__all__ = ["NOMINAL_TABLE", "fast_path", "period"]
