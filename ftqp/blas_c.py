"""numpy's own BLAS and LAPACK, called from compiled code by address: the same routines numpy's
``matmul`` and ``linalg`` call (the OpenBLAS numpy ships, ``numpy.libs/libscipy_openblas64_*``,
ILP64), so a compiled loop that calls them with numpy's arguments gets numpy's bits (its kernels'
FMA and blocking are not a plain loop's).

:func:`addresses` finds ``cblas_dsyrk``, ``cblas_dgemv`` and LAPACK's ``dgesv`` in the library
numpy's linalg module has loaded (None when it cannot: callers keep numpy); one intrinsic per call
shape numpy uses: :func:`syrk_upper` (``J @ J.T``), :func:`gemv_row_t` (a transposed C-order
matrix times a vector), :func:`gemv_col_t` (a C-order matrix times a vector), :func:`call8`
(``dgesv_``, every argument by pointer).
"""

from __future__ import annotations

import ctypes

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

ROW_MAJOR, COL_MAJOR, NO_TRANS, TRANS, UPPER = 101, 102, 111, 112, 121  # cblas.h's enums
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
def syrk_upper(typingctx, fn, n, k, a, c):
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
def gemv_row_t(typingctx, fn, m, n, a, x, y):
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
def call8(typingctx, fn, a0, a1, a2, a3, a4, a5, a6, a7):
    """``void fn(void*, ×8)`` at address `fn` (LAPACK's ``dgesv_``: every argument by pointer)."""
    sig = types.void(*([types.intp] * 9))

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp] * 8)
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), [_vp(builder, x) for x in args[1:]])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def gemv_col_t(typingctx, fn, m, n, a, x, y):
    """``cblas_dgemv(ColMajor, Trans, n, m, 1.0, a, n, x, 1, 0.0, y, 1)`` at address `fn`: y ← a x
    for a C-order m × n matrix `a`, as numpy's matmul calls it (``C @ v``, C C-contiguous)."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        i32, i64, dbl, vp = ir.IntType(32), ir.IntType(64), ir.DoubleType(), cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [i32, i32, i64, i64, dbl, vp, i64, vp, i64, dbl, vp, i64])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        one = ir.Constant(i64, 1)
        builder.call(
            f,
            [ir.Constant(i32, COL_MAJOR), ir.Constant(i32, TRANS), args[2], args[1], ir.Constant(dbl, 1.0),
             _vp(builder, args[3]), args[2], _vp(builder, args[4]), one, ir.Constant(dbl, 0.0),
             _vp(builder, args[5]), one],
        )  # fmt: skip
        return context.get_dummy_value()

    return sig, codegen


__all__ = ["addresses", "call8", "gemv_col_t", "gemv_row_t", "syrk_upper"]
