"""MuJoCo's C entry points for compiled loops: their addresses in the library the Python bindings
use, and numba intrinsics that call them (no Python between physics steps).

:func:`address` finds a function by name (``mj_step1``, ``mj_step2``, ``mj_kinematics``,
``mj_comPos``, ``mj_crb``, ``mj_rne``, ``mj_fullM``, ``mj_jacSite``, ``mj_jac``, ``mju_mat2Quat``, ...;
0 when the library or the name cannot be found: callers then keep their Python path); one
intrinsic per C signature (:func:`call2`, :func:`call3`, :func:`call_rne`, :func:`call_jac`,
:func:`call_jac_com`, :func:`call_jac_point`, :func:`call_quat2vel`, :func:`call_diffpos`), every
pointer passed as an integer address (``arr.ctypes.data`` in a compiled function). An ``MjModel`` / ``MjData`` is passed by its ``_address``. The calls are the
same C functions the bindings call, on the same structs, so a compiled loop gives the numbers of
the Python loop bit for bit; what the bindings add around a call (turning a MuJoCo error into a
Python exception) is not there, so only functions that do not raise on valid models are called.
The one room for this: the measures' kernels (``ftqp.measures.general``), the velocity and
acceleration steps (``ftqp.control``), the failure loop's held phase (``ftqp.sim.hold``) all call
MuJoCo through it.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_LIB: ctypes.CDLL | bool | None = None
_ADDR: dict[str, int] = {}


def _library():
    global _LIB
    if _LIB is None:
        _LIB = False
        here = Path(mujoco.__file__).parent
        libs = sorted(here.glob("libmujoco.so*")) + sorted(here.glob("libmujoco*.dylib"))
        if libs:
            try:
                _LIB = ctypes.CDLL(str(libs[0]))
            except OSError:
                _LIB = False
    return _LIB or None


def address(name: str) -> int:
    """The address of MuJoCo's C function `name`, or 0."""
    if name not in _ADDR:
        lib, addr = _library(), 0
        if lib is not None:
            try:
                addr = int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value or 0)
            except AttributeError:
                addr = 0
        _ADDR[name] = addr
    return _ADDR[name]


def struct_address(obj) -> int:
    """The C address of an ``MjModel`` or ``MjData`` (0 if the bindings do not expose it)."""
    return int(getattr(obj, "_address", 0) or 0)


@intrinsic
def call2(typingctx, fn, a, b):
    """``void fn(void* a, void* b)`` at address `fn` (mj_step1(m, d), mj_kinematics(m, d), ...)."""
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [cgutils.voidptr_t, cgutils.voidptr_t])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fptr, [builder.inttoptr(args[1], cgutils.voidptr_t), builder.inttoptr(args[2], cgutils.voidptr_t)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_jac(typingctx, fn, m, d, jacp, jacr, i):
    """``void fn(const mjModel*, const mjData*, mjtNum* jacp, mjtNum* jacr, int id)`` at address
    `fn` (mj_jacSite, mj_jacBody); `jacp`, `jacr` are addresses of 3×nv buffers."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, vp, vp, ir.IntType(32)])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        ptrs = [builder.inttoptr(a, vp) for a in args[1:5]]
        builder.call(fptr, [*ptrs, builder.trunc(args[5], ir.IntType(32))])
        return context.get_dummy_value()

    return sig, codegen


def _ptr(builder, x):
    return builder.inttoptr(x, cgutils.voidptr_t)


@intrinsic
def call3(typingctx, fn, a, b, c):
    """``void fn(void* a, void* b, void* c)`` at address `fn` (mj_fullM(m, d, dst))."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, vp])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fptr, [_ptr(builder, x) for x in args[1:]])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_rne(typingctx, fn, m, d, flg, result):
    """``void mj_rne(const mjModel*, mjData*, int flg_acc, mjtNum* result)`` at address `fn`."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, ir.IntType(32), vp])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        i32 = builder.trunc(args[3], ir.IntType(32))
        builder.call(fptr, [_ptr(builder, args[1]), _ptr(builder, args[2]), i32, _ptr(builder, args[4])])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_jac_com(typingctx, fn, m, d, jacp, body):
    """``void mj_jacSubtreeCom(const mjModel*, mjData*, mjtNum* jacp, int body)`` at address `fn`."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, vp, ir.IntType(32)])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        ptrs = [_ptr(builder, x) for x in args[1:4]]
        builder.call(fptr, [*ptrs, builder.trunc(args[4], ir.IntType(32))])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_jac_point(typingctx, fn, m, d, jacp, jacr, point, body):
    """``void mj_jac(const mjModel*, const mjData*, mjtNum* jacp, mjtNum* jacr, const mjtNum point[3],
    int body)`` at address `fn` (`jacr` 0: NULL, not computed)."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, vp, vp, vp, ir.IntType(32)])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        ptrs = [_ptr(builder, x) for x in args[1:6]]
        builder.call(fptr, [*ptrs, builder.trunc(args[6], ir.IntType(32))])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_quat2vel(typingctx, fn, res, quat, dt):
    """``void mju_quat2Vel(mjtNum res[3], const mjtNum quat[4], mjtNum dt)`` at address `fn`."""
    sig = types.void(types.intp, types.intp, types.intp, types.float64)

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, ir.DoubleType()])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fptr, [_ptr(builder, args[1]), _ptr(builder, args[2]), args[3]])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_diffpos(typingctx, fn, m, qvel, dt, qpos1, qpos2):
    """``void mj_differentiatePos(const mjModel*, mjtNum* qvel, mjtNum dt, const mjtNum* qpos1,
    const mjtNum* qpos2)`` at address `fn`."""
    sig = types.void(types.intp, types.intp, types.intp, types.float64, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        vp = cgutils.voidptr_t
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, ir.DoubleType(), vp, vp])
        fptr = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(
            fptr,
            [_ptr(builder, args[1]), _ptr(builder, args[2]), args[3], _ptr(builder, args[4]), _ptr(builder, args[5])],
        )
        return context.get_dummy_value()

    return sig, codegen


__all__ = [
    "address",
    "call2",
    "call3",
    "call_diffpos",
    "call_jac",
    "call_jac_com",
    "call_jac_point",
    "call_quat2vel",
    "call_rne",
    "struct_address",
]
