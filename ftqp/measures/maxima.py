"""One multi-start maximiser over the joint ranges, for every maximum ftqp needs.

The per-joint maxima k_max,i of the normalised weights (eq 46), the global maximum of a criterion
f_k = kᵀWk (eq 3, for the normalised plots of Figs 5–6) and of a mixed criterion Σ s_t f_t all take
the same three steps: a seeded uniform sample of the joint ranges, the best few of it as starts, each
refined by L-BFGS-B with the analytic gradient; the best start or refined point wins (a start can
beat its own local search where the swing measure jumps at ±π).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize


@dataclass(frozen=True)
class Maximum:
    """A global maximum found by :func:`multistart_max`: the value and the configuration q."""

    value: float
    q: np.ndarray


def multistart_max(
    robot,
    fun: Callable[[np.ndarray], tuple[float, np.ndarray]],
    batch_values: Callable[[np.ndarray], np.ndarray],
    *,
    samples: int,
    starts: int,
    seed: int,
) -> Maximum:
    """The maximum of ``fun`` over ``robot.joint_ranges()``.

    ``fun(q)`` returns the value and its gradient at one configuration; ``batch_values(Q)`` the values
    at the rows of Q (to rank the seeded sample of `samples` configurations, drawn with
    ``numpy.random.default_rng(seed)``); the best `starts` of them are refined by L-BFGS-B.
    """
    lo, hi = robot.joint_ranges()
    rng = np.random.default_rng(seed)
    Q = rng.uniform(lo, hi, size=(samples, robot.nq))
    st = Q[np.argsort(-batch_values(Q))[:starts]]

    def neg(q):
        f, g = fun(q)
        return -f, -g

    bounds = list(zip(lo, hi))
    best = Maximum(-np.inf, np.array(st[0]))
    for q0 in st:
        f0 = float(fun(q0)[0])
        if f0 > best.value:
            best = Maximum(f0, np.array(q0))
        res = minimize(neg, q0, jac=True, method="L-BFGS-B", bounds=bounds)
        if -res.fun > best.value:
            best = Maximum(float(-res.fun), np.array(res.x))
    return best
