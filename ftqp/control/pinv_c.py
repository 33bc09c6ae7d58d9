"""The minimum-norm step's J⁺v (:meth:`ftqp.control.controllers._Pinv.apply` without a gradient) in
compiled code, through numpy's own BLAS and LAPACK: the same routines numpy calls, by address.

``_Pinv.apply(J, v, None)`` is three numpy calls; each goes to the OpenBLAS numpy ships
(``numpy.libs/libscipy_openblas64_*``, ILP64), whose kernels (FMA, blocking) give bits a plain
loop does not. :func:`particular` calls the same functions with the arguments numpy passes
(``numpy/_core/src/umath/matmul.c.src``, ``numpy/linalg/umath_linalg.cpp``), so the same bits:

1. ``JJᵀ = J @ J.T`` (J m × n, C-contiguous; matmul's matrix-times-its-transpose case):
   ``cblas_dsyrk(RowMajor, Upper, NoTrans, m, n, 1, J, n, 0, JJᵀ, m)``, then the upper triangle
   copied to the lower one;
2. ``solve(JJᵀ, [v])`` (the gufunc of ``np.linalg.solve``): JJᵀ and v copied into Fortran-order
   work buffers (JJᵀ is symmetric: its C-order copy is the same), ``dgesv(m, 1, A, m, ipiv, B,
   m, info)``; info ≠ 0 (singular: numpy raises, ``_Pinv`` then uses ``pinv``) is returned as is;
3. ``J.T @ y`` (matmul's matrix-vector case, J.T not C-blasable: row-major, transposed):
   ``cblas_dgemv(RowMajor, Trans, m, n, 1, J, n, y, 1, 0, out, 1)``.

:func:`addresses` finds the three functions in the OpenBLAS library numpy's linalg module has
loaded (None when it cannot: the caller keeps numpy). Only m, n ≥ 2 take these paths in matmul
(a 1 in the core dimensions is matmul's special case): the caller checks.
"""

from __future__ import annotations

import ctypes

import numba as nb
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ftqp.measures.kernels import _f1, _f2, _i1

_OPTS = dict(cache=True, fastmath=False, nogil=True)
ROW_MAJOR, NO_TRANS, TRANS, UPPER = 101, 111, 112, 121  # cblas.h's enums
_NAMES = ("scipy_cblas_dsyrk64_", "scipy_cblas_dgemv64_", "scipy_dgesv_64_")
_FOUND: list[int] = []


def _openblas() -> str | None:
    """The path of the OpenBLAS numpy's linalg module loaded (from this process's memory map)."""
    import numpy.linalg._umath_linalg  # noqa: F401  (loads it)

    try:
        with open("/proc/self/maps") as f:
            for line in f:
                path = line.rsplit(None, 1)[-1]
                if "libscipy_openblas64_" in path and path.endswith(".so"):
                    return path
    except OSError:
        return None
    return None


def addresses() -> tuple[int, int, int] | None:
    """(dsyrk, dgemv, dgesv) of numpy's OpenBLAS, or None."""
    if not _FOUND:
        addr = (0, 0, 0)
        path = _openblas()
        if path is not None:
            try:
                lib = ctypes.CDLL(path)
                addr = tuple(int(ctypes.cast(getattr(lib, s), ctypes.c_void_p).value or 0) for s in _NAMES)
            except (OSError, AttributeError):
                addr = (0, 0, 0)
        _FOUND.extend(addr)
    return tuple(_FOUND) if all(_FOUND) else None


def _vp(builder, x):
    return builder.inttoptr(x, cgutils.voidptr_t)


@intrinsic
def _syrk(typingctx, fn, n, k, a, c):
    """``cblas_dsyrk(RowMajor, Upper, NoTrans, n, k, 1.0, a, k, 0.0, c, n)`` at address `fn`."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        i32, i64, dbl, vp = ir.IntType(32), ir.IntType(64), ir.DoubleType(), cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [i32, i32, i32, i64, i64, dbl, vp, i64, dbl, vp, i64])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        n_, k_ = args[1], args[2]
        c32 = lambda v: ir.Constant(i32, v)  # noqa: E731
        builder.call(
            f,
            [c32(ROW_MAJOR), c32(UPPER), c32(NO_TRANS), n_, k_, ir.Constant(dbl, 1.0), _vp(builder, args[3]), k_,
             ir.Constant(dbl, 0.0), _vp(builder, args[4]), n_],
        )  # fmt: skip
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _gemv_t(typingctx, fn, m, n, a, x, y):
    """``cblas_dgemv(RowMajor, Trans, m, n, 1.0, a, n, x, 1, 0.0, y, 1)`` at address `fn`."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        i32, i64, dbl, vp = ir.IntType(32), ir.IntType(64), ir.DoubleType(), cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [i32, i32, i64, i64, dbl, vp, i64, vp, i64, dbl, vp, i64])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        one = ir.Constant(i64, 1)
        builder.call(
            f,
            [ir.Constant(i32, ROW_MAJOR), ir.Constant(i32, TRANS), args[1], args[2], ir.Constant(dbl, 1.0),
             _vp(builder, args[3]), args[2], _vp(builder, args[4]), one, ir.Constant(dbl, 0.0),
             _vp(builder, args[5]), one],
        )  # fmt: skip
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call8(typingctx, fn, a0, a1, a2, a3, a4, a5, a6, a7):
    """``void fn(void*, ×8)`` at address `fn` (LAPACK's ``dgesv_``: every argument by pointer)."""
    sig = types.void(*([types.intp] * 9))

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp] * 8)
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), [_vp(builder, x) for x in args[1:]])
        return context.get_dummy_value()

    return sig, codegen


#: scratch words :func:`particular` needs for m rows (float64 words, in one buffer)
def scratch_size(m: int) -> int:
    """Length of the float64 scratch buffer :func:`particular` takes for m rows."""
    return m * m + m + m + 4  # A (m×m), B (m), ipiv (m int64), [N, NRHS, LDA|LDB, INFO] int64


@nb.njit(**_OPTS)
def particular(fns, J_addr, m, n, v, JJt_addr, y_addr, out, work_addr):
    """out ← J⁺v = Jᵀ (JJᵀ)⁻¹ v as ``_Pinv.apply`` computes it (see the module docstring), JJᵀ in
    its buffer, the solution in y (m × 1); returns LAPACK's info (0: solved; else `out` unset)."""
    JJt = _f2(JJt_addr, m, m)
    _syrk(fns[0], m, n, J_addr, JJt_addr)
    for i in range(m):
        for j in range(i + 1, m):
            JJt[j, i] = JJt[i, j]
    w = _f1(work_addr, m * m + 2 * m + 4)
    for i in range(m):
        for j in range(m):
            w[i * m + j] = JJt[i, j]
        w[m * m + i] = v[i]
    ints = _i1(work_addr + 8 * (m * m + 2 * m), 4)
    ints[0], ints[1], ints[2], ints[3] = m, 1, m, 0
    base = work_addr + 8 * (m * m + 2 * m)
    a, b, ipiv = work_addr, work_addr + 8 * m * m, work_addr + 8 * (m * m + m)
    _call8(fns[2], base, base + 8, a, base + 16, ipiv, b, base + 16, base + 24)
    info = ints[3]
    if info != 0:
        return info
    y = _f1(y_addr, m)
    for i in range(m):
        y[i] = w[m * m + i]
    _gemv_t(fns[1], m, n, J_addr, y_addr, out.ctypes.data)
    return 0


__all__ = ["addresses", "particular", "scratch_size"]
