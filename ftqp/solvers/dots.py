"""Row dot products four rows at a time, for the compiled step kernels.

A dot product summed in order is one chain of dependent additions: each waits for the last. Four
rows summed side by side are four independent chains, so the processor overlaps them; each row's
sum is still s = s₀ + X_i0 x_0 + X_i1 x_1 + … in index order, the same number as the one-row loop
(``s = s0; for j: s += X[i, j] * x[j]``) bit for bit. :func:`rows4` gives rows i … i + 3 of X x
over the first n columns from the starts s0 … s3; :func:`cols4` the same for columns of X (Xᵀx, rows
of X contiguous); :func:`residuals_into` the residuals X x − rhs of m rows.
"""

from __future__ import annotations

import numba as nb

_OPTS = dict(cache=True, fastmath=False, nogil=True)


@nb.njit(**_OPTS)
def rows4(X, i, x, n, s0, s1, s2, s3):
    """(s0 + Σ_{j<n} X[i, j] x[j], … for rows i + 1, i + 2, i + 3), each summed in j's order."""
    for j in range(n):
        xj = x[j]
        s0 += X[i, j] * xj
        s1 += X[i + 1, j] * xj
        s2 += X[i + 2, j] * xj
        s3 += X[i + 3, j] * xj
    return s0, s1, s2, s3


@nb.njit(**_OPTS)
def rows4_sub(X, i, Y, j, n, s0, s1, s2, s3):
    """(s0 − X[i, 0] Y[j, 0] − X[i, 1] Y[j, 1] − …, … for rows i + 1 … i + 3 of X) over k < n, each
    term subtracted in k's order (a Cholesky factor's rows against its row j)."""
    for k in range(n):
        yk = Y[j, k]
        s0 -= X[i, k] * yk
        s1 -= X[i + 1, k] * yk
        s2 -= X[i + 2, k] * yk
        s3 -= X[i + 3, k] * yk
    return s0, s1, s2, s3


@nb.njit(**_OPTS)
def cols4(X, i, x, n):
    """(Σ_{k<n} X[k, i] x[k], … for columns i + 1, i + 2, i + 3), each summed in k's order from 0."""
    s0 = s1 = s2 = s3 = 0.0
    for k in range(n):
        xk = x[k]
        s0 += X[k, i] * xk
        s1 += X[k, i + 1] * xk
        s2 += X[k, i + 2] * xk
        s3 += X[k, i + 3] * xk
    return s0, s1, s2, s3


@nb.njit(**_OPTS)
def residuals_into(X, m, x, n, rhs, out):
    """out[i] = −rhs[i] + Σ_{j<n} X[i, j] x[j] for i < m (summed from −rhs[i] in j's order), four
    rows at a time."""
    i = 0
    while i + 4 <= m:
        out[i], out[i + 1], out[i + 2], out[i + 3] = rows4(X, i, x, n, -rhs[i], -rhs[i + 1], -rhs[i + 2], -rhs[i + 3])
        i += 4
    while i < m:
        s = -rhs[i]
        for j in range(n):
            s += X[i, j] * x[j]
        out[i] = s
        i += 1


__all__ = ["cols4", "residuals_into", "rows4", "rows4_sub"]
