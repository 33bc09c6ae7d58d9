"""A path's sample in compiled code: :meth:`ftqp.trajectory.paths.Path3.sample` of a
:class:`~ftqp.trajectory.paths.Path3` with its :class:`~ftqp.trajectory.paths.TimeLaw`.

:func:`layout` puts the path's per-segment constants (the ones :meth:`Path3._precompute` keeps as
Python floats and lists) into one float64 array; :func:`sample_into` evaluates, per step, the
same expressions in the same order as ``TimeLaw.__call__``, ``Path3._locate`` (``bisect_right``
over the cumulative lengths, the zero-length segments skipped) and ``Path3.sample`` (``a_k + u d_k``,
``d_k u̇``; the first or last point at rest outside the path), so the reference is the Python
sample's bit for bit. With rotations the sample is ``C_k @ (1, u, u̇, sin uθ_k, 1 − cos uθ_k)``,
numpy's matrix-vector product: here numpy's own ``cblas_dgemv`` with matmul's arguments
(:func:`ftqp.blas_c.gemv_col_t`), ``math.sin``/``math.cos`` libm's as in Python; the whole
18-vector (position, velocity, R row-major, ω) is the reference. A subclass or another time law
gets None from :func:`layout` (its sample stays in Python), and so does a path with rotations
when numpy's BLAS cannot be reached.

The array: ``[T, ta, td, v, total, nseg, rot, cum (nseg+1), len (nseg), skip (nseg), a (3 nseg),
d (3 nseg), first point (3), last point (3)]``, then with rotations (``rot`` = 1) ``[θ (nseg),
C (18 × 5 per segment), first R (9), last R (9), coefficients (5, scratch)]``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ftqp.blas_c import gemv_col_t
from ftqp.trajectory.paths import Path3, TimeLaw

_OPTS = dict(cache=True, fastmath=False, nogil=True)


def layout(path) -> np.ndarray | None:
    """The array :func:`sample_into` reads for `path`, or None when it is not covered (see the
    module docstring)."""
    if type(path) is not Path3 or type(path.law) is not TimeLaw:
        return None
    law, nseg = path.law, path._nseg
    parts = [
        [law.T, law.ta, law.td, law.v, path.total, float(nseg), 0.0 if path._C is None else 1.0],
        path._cum,
        path._len,
        [float(k) for k in path._skip],
        np.concatenate(path._a),
        np.concatenate(path._d),
        path.points[0],
        path.points[-1],
    ]
    if path._C is not None:
        parts += [path._theta, np.concatenate([C.ravel() for C in path._C]), path.rotations[0], path.rotations[-1]]
        parts += [np.zeros(5)]
    return np.ascontiguousarray(np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in parts]))


@nb.njit(**_OPTS)
def sample_into(p, t, ref, gemv):
    """The desired position and velocity at time t into ``ref[0:3]``, ``ref[3:6]``, with rotations
    also R (row-major) and ω into ``ref[6:15]``, ``ref[15:18]`` (see the module docstring; `gemv`:
    the address of numpy's ``cblas_dgemv``, read only with rotations)."""
    T, ta, td, v, total = p[0], p[1], p[2], p[3], p[4]
    nseg = int(p[5])
    rot = p[6] != 0.0
    cum, lens, skip = 7, 8 + nseg, 8 + 2 * nseg
    a, d = 8 + 3 * nseg, 8 + 6 * nseg
    first, last = 8 + 9 * nseg, 11 + 9 * nseg
    theta, C = 14 + 9 * nseg, 14 + 10 * nseg
    rfirst = C + 90 * nseg
    coef = rfirst + 18
    # TimeLaw.__call__
    if t < 0.0:
        sigma, sigma_dot = 0.0, 0.0
    elif t >= T:
        sigma, sigma_dot = 1.0, 0.0
    elif t < ta:
        sigma, sigma_dot = 0.5 * v * t * t / ta, v * t / ta
    elif t > T - td:
        r = T - t
        sigma, sigma_dot = 1.0 - 0.5 * v * r * r / td, v * r / td
    else:
        sigma, sigma_dot = v * (t - 0.5 * ta), v
    if total == 0.0 or (sigma_dot == 0.0 and (sigma <= 0.0 or sigma >= 1.0)):  # Path3._end
        at_first = total == 0.0 or sigma <= 0.0
        o = first if at_first else last
        for i in range(3):
            ref[i] = p[o + i]
            ref[3 + i] = 0.0
        if rot:
            o = rfirst if at_first else rfirst + 9
            for i in range(9):
                ref[6 + i] = p[o + i]
            for i in range(3):
                ref[15 + i] = 0.0
        return
    ell = sigma * total
    # Path3._locate: bisect_right(cum, ell) - 1, then the segment that starts there
    if nseg > 1:
        k = 0
        while k < nseg + 1 and p[cum + k] <= ell:
            k += 1
        k -= 1
    else:
        k = 0
    k = int(p[skip + (0 if k < 0 else (k if k < nseg else nseg - 1))])
    L = p[lens + k]
    u = 0.0 if L == 0.0 else (ell - p[cum + k]) / L
    u = 0.0 if u < 0.0 else (u if u < 1.0 else 1.0)
    rate = sigma_dot * total / L if L > 0.0 else 0.0
    if rot:
        ut = u * p[theta + k]
        c = p[coef : coef + 5]
        c[0], c[1], c[2], c[3], c[4] = 1.0, u, rate, math.sin(ut), 1.0 - math.cos(ut)
        for i in range(18):
            ref[i] = 0.0
        base = p.ctypes.data
        gemv_col_t(gemv, 18, 5, base + 8 * (C + 90 * k), base + 8 * coef, ref.ctypes.data)
        return
    for i in range(3):
        di = p[d + 3 * k + i]
        ref[i] = p[a + 3 * k + i] + u * di
        ref[3 + i] = di * rate


__all__ = ["layout", "sample_into"]
