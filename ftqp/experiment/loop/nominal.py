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

When the controller's step itself compiles (:mod:`ftqp.control.compiled_step`: the arm QP with
DAQP or minimum norm on a position path), :func:`step_period` does the whole period in one call:
the step (timed with ``clock_gettime(CLOCK_MONOTONIC)``, the clock of ``time.perf_counter_ns``,
for the row's step time), then :func:`period`; the run falls back to the Python step whenever
the compiled step does not cover it (:func:`ftqp.control.compiled_step.control` returns 1).
"""

from __future__ import annotations

import ctypes
import math

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ftqp.control import compiled_step, fused
from ftqp.control.controllers import Controller
from ftqp.measures.kernels import _f1, _f2, _i1, _voidptr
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


_CLOCK: list[int] = []
_MONOTONIC = 1  # Linux's CLOCK_MONOTONIC


def _clock() -> int:
    """The address of libc's ``clock_gettime`` (0: not found; no compiled step then)."""
    if not _CLOCK:
        try:
            _CLOCK.append(int(ctypes.cast(ctypes.CDLL(None).clock_gettime, ctypes.c_void_p).value or 0))
        except (OSError, AttributeError):
            _CLOCK.append(0)
    return _CLOCK[0]


@intrinsic
def _clock_gettime(typingctx, fn, clk, ts):
    """``int clock_gettime(int clk, struct timespec* ts)`` at address `fn` (`ts`: 2 int64)."""
    sig = types.intp(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(i32, [i32, cgutils.voidptr_t])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        rc = builder.call(fptr, [builder.trunc(args[1], i32), builder.inttoptr(args[2], cgutils.voidptr_t)])
        return builder.sext(rc, ir.IntType(64))

    return sig, codegen


@nb.njit(**_OPTS)
def step_period(c, step, table, fns, servo, k, t, q_ref, clock):
    """The controller's step (:func:`ftqp.control.compiled_step.control` on record `c` and its step
    record `step`) and then :func:`period`; 0: done; 1: the step is not covered (nothing done: the
    run takes the Python step); 2: the step is done (q̇ in the plan's buffer) but the period is not
    (q_ref not finite: the Python loop reports it). `clock`: [clock_gettime, 4 int64 of scratch]."""
    ts = _i1(clock.ctypes.data + 8, 4)
    _clock_gettime(clock[0], _MONOTONIC, clock.ctypes.data + 8)
    if compiled_step.control(c, step, t) != 0:
        return 1
    _clock_gettime(clock[0], _MONOTONIC, clock.ctypes.data + 24)
    us = ((ts[2] - ts[0]) * 1000000000 + (ts[3] - ts[1])) * 1e-3
    s = step[0]
    qd = _f1(c[0].qd, c[0].n)
    if period(
        table, fns, servo, k, t, s.task_error, s.position_error, s.rotation_error, s.f, 1.0, False, False, us, qd,
        q_ref,
    ):  # fmt: skip
        return 2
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
    step = compiled_step.plan(ctrl, plant._qpos) if _clock() else None
    clock = np.zeros(5, dtype=np.int64)
    clock[0] = _clock()
    out = (table.array, fns, plant._servo.array, step, clock)
    run._nominal = (rec.t, ctrl, out, table)  # the table keeps the buffers it points at alive
    return out


def compiled(fast) -> bool:
    """Whether the run's fast path `fast` (:func:`fast_path`) takes the compiled step now
    (:data:`ftqp.control.compiled_step.ENABLED` and :data:`ftqp.control.fused.ENABLED`)."""
    return fast[3] is not None and compiled_step.ENABLED and fused.ENABLED and fast[3].valid()


__all__ = ["NOMINAL_TABLE", "compiled", "fast_path", "period", "step_period"]
