"""A position-only path's sample in compiled code: :meth:`ftqp.trajectory.paths.Path3.sample` of a
:class:`~ftqp.trajectory.paths.Path3` without rotations, with its :class:`~ftqp.trajectory.paths.TimeLaw`.

:func:`layout` puts the path's per-segment constants (the ones :meth:`Path3._precompute` keeps as
Python floats and lists) into one float64 array; :func:`sample_into` evaluates, per step, the
same expressions in the same order as ``TimeLaw.__call__``, ``Path3._locate`` (``bisect_right``
over the cumulative lengths, the zero-length segments skipped) and ``Path3.sample`` (``a_k + u d_k``,
``d_k u̇``; the first or last point at rest outside the path), so the reference is the Python
sample's bit for bit. A path with rotations, a subclass or another time law gets None from
:func:`layout` (its sample stays in Python).

The array: ``[T, ta, td, v, total, nseg, cum (nseg+1), len (nseg), skip (nseg), a (3 nseg),
d (3 nseg), first point (3), last point (3)]``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ftqp.trajectory.paths import Path3, TimeLaw

_OPTS = dict(cache=True, fastmath=False, nogil=True)


def layout(path) -> np.ndarray | None:
    """The array :func:`sample_into` reads for `path`, or None when it is not covered (see the
    module docstring)."""
    if type(path) is not Path3 or type(path.law) is not TimeLaw or path._C is not None:
        return None
    law, nseg = path.law, path._nseg
    parts = [
        [law.T, law.ta, law.td, law.v, path.total, float(nseg)],
        path._cum,
        path._len,
        [float(k) for k in path._skip],
        np.concatenate(path._a),
        np.concatenate(path._d),
        path.points[0],
        path.points[-1],
    ]
    return np.ascontiguousarray(np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in parts]))


@nb.njit(**_OPTS)
def sample_into(p, t, ref):
    """The desired position and velocity at time t into ``ref[0:3]``, ``ref[3:6]`` (see the module docstring)."""
    T, ta, td, v, total = p[0], p[1], p[2], p[3], p[4]
    nseg = int(p[5])
    cum, lens, skip = 6, 7 + nseg, 7 + 2 * nseg
    a, d = 7 + 3 * nseg, 7 + 6 * nseg
    first, last = 7 + 9 * nseg, 10 + 9 * nseg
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
        o = first if (total == 0.0 or sigma <= 0.0) else last
        for i in range(3):
            ref[i] = p[o + i]
            ref[3 + i] = 0.0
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
    for i in range(3):
        di = p[d + 3 * k + i]
        ref[i] = p[a + 3 * k + i] + u * di
        ref[3 + i] = di * rate


__all__ = ["layout", "sample_into"]
