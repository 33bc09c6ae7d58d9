"""DAQP's C entry point ``daqp_quadprog`` called from compiled code, exactly as ``daqp.solve`` calls it.

:class:`ftqp.solvers.daqp.DaqpBackend` calls ``daqp.solve(H, f, A, bu, bl, sense, primal_tol=1e-9)``;
the Cython wrapper (``interfaces/daqp-python/daqp.pyx`` of DAQP) lays out three structs on its
stack and calls ``daqp_quadprog(&res, &problem, &settings)`` (``include/types.h``):

* ``DAQPProblem`` ``[n, m, ms, H, f, A, bupper, blower, sense, break_points, nh, problem_type]``
  with m = n + m_eq rows (the n simple bounds first: ms = n), ``break_points`` NULL, nh = 0,
  problem_type 0 (a QP, not an AVI);
* ``DAQPSettings``: DAQP's defaults (``daqp_default_settings``) with ``primal_tol`` = 1e-9;
* ``DAQPResult`` ``[x, lam, fval, soft_slack, exitflag, iter, nodes, solve_time, setup_time]`` with
  x and lam fresh zeroed arrays.

:class:`DaqpCall` lays out the same three structs once, on this process's heap, pointing at the
backend's own ``bu``/``bl``/``sense`` buffers, the controller's H, c, A and its own x and lam;
:func:`solve` fills the bounds as the backend does, zeroes x and lam, resets the result and calls
the same C function by its address (:func:`ftqp.mjc.call3`): the same problem and settings to the
same routine, so the same bits as ``daqp.solve``. The layouts (offsets and sizes below) are the
ones of daqp 0.11.0, read off its ``daqp_quadprog`` call: any other version (or a build without
the C symbols) gets None from :meth:`DaqpCall.make` and the caller keeps ``daqp.solve``.
"""

from __future__ import annotations

import ctypes
import importlib.metadata

import numba as nb
import numpy as np

from ftqp.measures.kernels import _f1, _i1, _voidptr
from ftqp.mjc import call3

_OPTS = dict(cache=True, fastmath=False, nogil=True)

#: the daqp versions whose struct layouts this module was checked against
VERSIONS = ("0.11.0",)
#: primal_tol of :class:`ftqp.solvers.daqp.DaqpBackend`
PRIMAL_TOL = 1e-9
_RES_WORDS, _PROB_WORDS, _SET_BYTES = 8, 10, 0x88  # DAQPResult 64 B, DAQPProblem 80 B, DAQPSettings 136 B
_EXITFLAG_I4 = 8  # DAQPResult.exitflag: the int32 at byte 0x20

_FN: list[int] = []


def _quadprog() -> tuple[int, int]:
    """(address of daqp_quadprog, of daqp_default_settings) in the loaded daqp module, or (0, 0)."""
    if not _FN:
        addr = (0, 0)
        try:
            import daqp

            if importlib.metadata.version("daqp") in VERSIONS:
                lib = ctypes.CDLL(daqp.__file__)
                addr = tuple(
                    int(ctypes.cast(getattr(lib, s), ctypes.c_void_p).value or 0)
                    for s in ("daqp_quadprog", "daqp_default_settings")
                )
        except (ImportError, OSError, AttributeError, importlib.metadata.PackageNotFoundError):
            addr = (0, 0)
        _FN.extend(addr)
    return _FN[0], _FN[1]


class DaqpCall:
    """The structs of one backend's ``daqp_quadprog`` call (see the module docstring); :attr:`iv`
    holds the addresses :func:`solve` reads."""

    @classmethod
    def make(cls, backend, qp) -> DaqpCall | None:
        """The call of `backend` (a :class:`~ftqp.solvers.daqp.DaqpBackend`) on the controller's
        step QP `qp`, or None when it cannot be made (another daqp version, a symbol missing,
        a buffer not C-contiguous float64)."""
        fn, defaults = _quadprog()
        arrays = (qp.H, qp.c, qp.A, qp.b, qp.lb, qp.ub, backend.bu, backend.bl)
        if not (fn and defaults) or backend.sense.dtype != np.int32:
            return None
        if any(a.dtype != np.float64 or not a.flags.c_contiguous for a in arrays):
            return None
        if not backend.sense.flags.c_contiguous or backend.n != qp.n or backend.m != qp.m:
            return None
        return cls(backend, qp, fn, defaults)

    def __init__(self, backend, qp, fn: int, defaults: int):
        n, m = backend.n, backend.m
        self.backend, self.qp = backend, qp
        self.x = np.zeros(n)
        self.lam = np.zeros(n + m)
        self.res = np.zeros(_RES_WORDS, dtype=np.int64)
        self.prob = np.zeros(_PROB_WORDS, dtype=np.int64)
        self.settings = np.zeros(32, dtype=np.int64)  # 256 B: room past DAQPSettings' 136
        ctypes.CFUNCTYPE(None, ctypes.c_void_p)(defaults)(self.settings.ctypes.data)
        self.settings[:1].view(np.float64)[0] = PRIMAL_TOL  # DAQPSettings.primal_tol: the first field
        p32 = self.prob.view(np.int32)
        p32[0], p32[1], p32[2] = n, n + m, n  # n, m (bounds + rows), ms (simple bounds)
        self.prob[2:9] = [
            qp.H.ctypes.data, qp.c.ctypes.data, qp.A.ctypes.data,
            backend.bu.ctypes.data, backend.bl.ctypes.data, backend.sense.ctypes.data, 0,
        ]  # fmt: skip
        # words 9: nh = 0, problem_type = 0 (a QP)
        self.iv = np.array(
            [
                fn, self.res.ctypes.data, self.prob.ctypes.data, self.settings.ctypes.data,
                self.x.ctypes.data, self.lam.ctypes.data, backend.bu.ctypes.data, backend.bl.ctypes.data,
                qp.b.ctypes.data, qp.lb.ctypes.data, qp.ub.ctypes.data, n, m,
            ],
            dtype=np.int64,
        )  # fmt: skip


@nb.njit(**_OPTS)
def _i4(addr, k):
    return nb.carray(_voidptr(addr), (k,), dtype=np.int32)


@nb.njit(**_OPTS)
def solve(iv):
    """DaqpBackend.solve in compiled code (see the module docstring): the bounds into bu/bl, x and
    lam zeroed, the result reset, the call; returns DAQP's exit flag (≥ 1: solved, the minimiser
    in the x buffer, address ``iv[4]``)."""
    n, m = iv[11], iv[12]
    bu, bl = _f1(iv[6], n + m), _f1(iv[7], n + m)
    b, lb, ub = _f1(iv[8], m), _f1(iv[9], n), _f1(iv[10], n)
    for i in range(n):
        bu[i] = ub[i]
        bl[i] = lb[i]
    for i in range(m):
        bu[n + i] = b[i]
        bl[n + i] = b[i]
    x, lam = _f1(iv[4], n), _f1(iv[5], n + m)
    for i in range(n):
        x[i] = 0.0
    for i in range(n + m):
        lam[i] = 0.0
    res = _i1(iv[1], _RES_WORDS)  # [x, lam, fval, soft_slack, exitflag|iter, nodes, solve_time, setup_time]
    res[0] = iv[4]
    res[1] = iv[5]
    for j in range(2, _RES_WORDS):
        res[j] = 0
    call3(iv[0], iv[1], iv[2], iv[3])
    return _i4(iv[1], 2 * _RES_WORDS)[_EXITFLAG_I4]


__all__ = ["PRIMAL_TOL", "VERSIONS", "DaqpCall", "solve"]
