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

:func:`ftqp.blas_c.addresses` finds the three functions (None when it cannot: the caller keeps
numpy). Only m, n ≥ 2 take these paths in matmul (a 1 in the core dimensions is matmul's special
case): the caller checks.
"""

from __future__ import annotations

import numba as nb

from ftqp.blas_c import call8, gemv_row_t, syrk_upper
from ftqp.measures.kernels import _f1, _f2, _i1

_OPTS = dict(cache=True, fastmath=False, nogil=True)


def scratch_size(m: int) -> int:
    """Length of the float64 scratch buffer :func:`particular` takes for m rows."""
    return m * m + m + m + 4  # A (m×m), B (m), ipiv (m int64), [N, NRHS, LDA|LDB, INFO] int64


@nb.njit(**_OPTS)
def particular(fns, J_addr, m, n, v, JJt_addr, y_addr, out, work_addr):
    """out ← J⁺v = Jᵀ (JJᵀ)⁻¹ v as ``_Pinv.apply`` computes it (see the module docstring), JJᵀ in
    its buffer, the solution in y (m × 1); returns LAPACK's info (0: solved; else `out` unset)."""
    JJt = _f2(JJt_addr, m, m)
    syrk_upper(fns[0], m, n, J_addr, JJt_addr)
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
    call8(fns[2], base, base + 8, a, base + 16, ipiv, b, base + 16, base + 24)
    info = ints[3]
    if info != 0:
        return info
    y = _f1(y_addr, m)
    for i in range(m):
        y[i] = w[m * m + i]
    gemv_row_t(fns[1], m, n, J_addr, y_addr, out.ctypes.data)
    return 0


__all__ = ["particular", "scratch_size"]
