"""An arm controller's whole control step in one compiled call: :meth:`QPController.step` with DAQP
and :meth:`MinimumNorm.step` (:mod:`ftqp.control.controllers`) where every part has a compiled twin.

Per step, in the Python step's order and with the same kernels and C routines (so the same bits):

1. the path's sample at t into the reference (:func:`ftqp.trajectory.path_kernels.sample_into`:
   a :class:`~ftqp.trajectory.paths.Path3`, with or without rotations);
2. the kinematics chain at the measured q (:func:`ftqp.control.fused.kinematics`: MuJoCo's
   kinematics, the measures, the Jacobian, :func:`ftqp.measures.kernels.assemble`);
3. ``_restrict`` and ``_fixed``: nothing to do (covered only while no joint has failed);
4. the step: QP — the bounds and ``daqp_quadprog`` (:func:`ftqp.solvers.daqp_c.solve`), then
   :func:`ftqp.measures.kernels.accept` at the controller's tolerance; minimum norm — J⁺v through
   numpy's own BLAS/LAPACK (:func:`ftqp.control.pinv_c.particular`), then with rate caps
   :func:`~ftqp.measures.kernels.box_scale`.

:func:`control` returns 0 with q̇ in the plan's buffer, or 1 when the step is not one it covers:
q not finite, DAQP not solved or its solution not accepted (the scaled step), a singular JJᵀ (the
``pinv`` fallback), a capped minimum-norm step scaled, a non-finite q̇. The caller then runs the
Python step from the same state: every buffer the compiled call wrote is written again by it, and
nothing the Python step reads first (the controller's carried state, the failed joints) was
touched, so it gives the Python numbers. :func:`plan` builds the record (:data:`CONTROL_TABLE`)
once per controller, or returns None when the controller is not covered (another solver or
controller type, a path of another class, failed joints, m or n below 2 for
minimum norm, a buffer or C symbol not reachable); :data:`ENABLED` (and
:data:`ftqp.control.fused.ENABLED`) False keeps the Python step.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftqp import blas_c
from ftqp.control import fused, pinv_c
from ftqp.control.controllers import MinimumNorm, QPController
from ftqp.measures import kernels
from ftqp.measures.general_kernels import N_DIMS, N_GPTR
from ftqp.measures.kernels import _f1, _f2, _i1
from ftqp.measures.tables import Buffer, TableSpec, Value
from ftqp.solvers import daqp_c
from ftqp.trajectory import path_kernels

_OPTS = dict(cache=True, fastmath=False, nogil=True)
F8, I8 = np.float64, np.int64
KIND_QP, KIND_MN = 0, 1
#: False: the Python step (with :data:`ftqp.control.fused.ENABLED`, the failure-loop benchmark's
#: "python" mode turns it off)
ENABLED = True


def _n(d):
    return (d["n"],)


#: The record :func:`control` reads (built by :func:`plan`)
CONTROL_TABLE = TableSpec(
    "control",
    (
        Value("n", I8, "joints"),
        Value("m", I8, "tracked axes"),
        Value("kind", I8, "KIND_QP (DAQP) or KIND_MN (minimum norm)"),
        Value("capped", I8, "minimum norm: 1 if rate caps are set (box_scale)"),
        Value("tol", F8, "QP: accept's tolerance, 1e3 × the controller's"),
        Value("npath", I8, "length of the path's layout"),
        Value("nblock", I8, "length of the measures block"),
        Buffer("path", F8, lambda d: (d["npath"],), "path_kernels.layout of the controller's path"),
        Buffer("ref", F8, lambda d: (18,), "the controller's reference (_ref)"),
        Buffer("iv", I8, lambda d: (fused.N_SLOTS,), "fused.slots of the controller"),
        Buffer("ws_ptr", I8, lambda d: (N_GPTR,), "the measures workspace's pointers"),
        Buffer("ws_dims", I8, lambda d: (N_DIMS,), "the measures workspace's sizes"),
        Buffer("block", F8, lambda d: (d["nblock"],), "the measures block (Jointwise)"),
        Buffer("ctrl_q", F8, _n, "the controller's q (_q)"),
        Buffer("q", F8, _n, "in: the measured q (the plant's qpos)"),
        Buffer("qd", F8, _n, "out: the step q̇"),
        Buffer("A", F8, lambda d: (d["m"], d["n"]), "the step QP's A (J on the tracked axes)"),
        Buffer("b", F8, lambda d: (d["m"],), "the step QP's b (v)"),
        Buffer("lb", F8, _n),
        Buffer("ub", F8, _n),
        Buffer("caps", F8, _n, "per-joint rate caps"),
        Buffer("daqp", I8, lambda d: (13,), "QP: DaqpCall.iv"),
        Buffer("x", F8, _n, "QP: DAQP's solution buffer"),
        Buffer("blas", I8, lambda d: (3,), "blas_c.addresses (minimum norm, a path with rotations)"),
        Buffer("JJt", F8, lambda d: (d["m"], d["m"])),
        Buffer("y", F8, lambda d: (d["m"],), "(JJᵀ)⁻¹ v"),
        Buffer("work", F8, lambda d: (pinv_c.scratch_size(d["m"]),), "dgesv's buffers"),
    ),
)


class ControlPlan:
    """The built record (:attr:`array`, to :func:`control`) and what it points at, kept alive."""

    def __init__(self, ctrl, table, keep):
        self.ctrl, self.table, self.array, self._keep = ctrl, table, table.array, keep
        self.qd = table.buffer("qd")
        self._path = ctrl.path

    def valid(self) -> bool:
        """Still the controller it was laid out for: the same path, and still no failed joint."""
        return self.ctrl.path is self._path and not len(self.ctrl._fidx)


def plan(ctrl, q: np.ndarray) -> ControlPlan | None:
    """The plan of `ctrl` with the measured q read from buffer `q` (MuJoCo's qpos of the plant),
    or None when `ctrl` is not covered (see the module docstring)."""
    kind = KIND_QP if type(ctrl) is QPController else KIND_MN if type(ctrl) is MinimumNorm else -1
    if kind < 0 or len(ctrl._fidx):
        return None
    path = path_kernels.layout(ctrl.path)
    iv = fused.slots(ctrl)
    n, m = ctrl.robot.nq, ctrl.task.m
    if path is None or iv is None or ctrl.robot.nv != n or ctrl.robot._quats:
        return None
    rot = path[6] != 0.0
    if ctrl.task.has_rot and not rot:  # the Python step raises (no rotation to track)
        return None
    qp = ctrl.qp
    keep = {"daqp": np.zeros(13, dtype=np.int64), "x": np.zeros(n), "blas": np.zeros(3, dtype=np.int64)}
    if rot or kind == KIND_MN:
        fns = blas_c.addresses()
        if fns is None:
            return None
        keep["blas"][:] = fns
    if kind == KIND_QP:
        from ftqp.solvers.daqp import DaqpBackend

        if type(ctrl.backend) is not DaqpBackend:
            return None
        call = daqp_c.DaqpCall.make(ctrl.backend, qp)
        if call is None:
            return None
        keep["daqp"], keep["x"], keep["call"] = call.iv, call.x, call
    elif m < 2 or n < 2:
        return None
    table = CONTROL_TABLE.build(
        {
            "path": path, "ref": ctrl._ref, "iv": iv, "ws_ptr": ctrl._ws.ptr, "ws_dims": ctrl._ws.dims,
            "block": ctrl._jw.block, "ctrl_q": ctrl._q, "q": q, "qd": np.zeros(n), "A": qp.A, "b": qp.b,
            "lb": qp.lb, "ub": qp.ub, "caps": ctrl.caps, "daqp": keep["daqp"], "x": keep["x"],
            "blas": keep["blas"], "JJt": np.zeros((m, m)), "y": np.zeros((m, 1)),
            "work": np.zeros(pinv_c.scratch_size(m)),
        },
        n=n, m=m, kind=kind, capped=0 if ctrl.params.rate_cap is None else 1,
        tol=1e3 * ctrl._tol if kind == KIND_QP else 0.0, npath=path.size, nblock=ctrl._jw.block.size,
    )  # fmt: skip
    return ControlPlan(ctrl, table, keep)


@nb.njit(**_OPTS)
def control(c, step, t):
    """One control step at time t (see the module docstring): 0 (q̇ in the ``qd`` buffer) or 1 (not
    covered: run the Python step)."""
    r = c[0]
    n, m = r.n, r.m
    ref = _f1(r.ref, 18)
    blas = _i1(r.blas, 3)
    path_kernels.sample_into(_f1(r.path, r.npath), t, ref, blas[1])
    q = _f1(r.q, n)
    iv, ws_ptr, ws_dims = _i1(r.iv, fused.N_SLOTS), _i1(r.ws_ptr, N_GPTR), _i1(r.ws_dims, N_DIMS)
    if fused.kinematics(iv, ws_ptr, ws_dims, q, _f1(r.block, r.nblock), _f1(r.ctrl_q, n), step) != 0:
        return 1
    qd = _f1(r.qd, n)
    A, b = _f2(r.A, m, n), _f1(r.b, m)
    if r.kind == KIND_QP:
        if daqp_c.solve(_i1(r.daqp, 13)) < 1:
            return 1
        x = _f1(r.x, n)
        if not kernels.accept(A, b, _f1(r.lb, n), _f1(r.ub, n), x, r.tol, r.tol):
            return 1
        for i in range(n):
            qd[i] = x[i]
    else:
        if pinv_c.particular(blas, r.A, m, n, b, r.JJt, r.y, qd, r.work) != 0:
            return 1
        if r.capped and kernels.box_scale(qd, _f1(r.caps, n)) < 1.0:
            return 1
    for i in range(n):
        if not math.isfinite(qd[i]):
            return 1
    return 0


__all__ = ["CONTROL_TABLE", "ENABLED", "KIND_MN", "KIND_QP", "ControlPlan", "control", "plan"]
