"""One multi-start maximiser (ftqp.measures.maxima) behind the per-joint maxima (eq 46), the global
maximum of f_k = kᵀWk and the mixed criterion Σ s_t f_t."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

import ftqp
from ftqp.control.controllers import MeasureTerm
from ftqp.measures.maxima import multistart_max
from ftqp.measures.weights import criterion_values, global_max, jointwise_max, mixed_max, normalized
from tests.conftest import PLANAR


def test_multistart_max_finds_a_known_maximum_inside_the_box():
    robot = ftqp.load_robot(PLANAR)
    lo, hi = robot.joint_ranges()
    peak = 0.5 * (lo + hi) + 0.1 * (hi - lo)

    def bump(q):
        d = q - peak
        return -float(d @ d), -2.0 * d

    best = multistart_max(robot, bump, lambda Q: -np.sum((Q - peak) ** 2, axis=1), samples=64, starts=3, seed=1)
    assert abs(best.value) < 1e-10
    assert np.allclose(best.q, peak, atol=1e-5)


def test_mixed_max_is_the_criterion_at_its_point_and_beats_a_fresh_sample():
    robot = ftqp.load_robot(PLANAR)
    terms = [MeasureTerm("torque", normalized(robot, "torque")), MeasureTerm("swing", normalized(robot, "swing"), 0.5)]
    best = mixed_max(robot, terms, samples=256, starts=4)
    assert np.isclose(best.value, criterion_values(robot, terms, best.q[None, :])[0], rtol=1e-12)
    lo, hi = robot.joint_ranges()
    Q = np.random.default_rng(99).uniform(lo, hi, size=(2048, robot.nq))
    assert best.value >= criterion_values(robot, terms, Q).max() - 1e-9


def test_global_max_is_the_maximum_found_by_brute_force():
    """global_max against an independent search: f on a 41³ grid over planar3's joint ranges,
    refined by L-BFGS-B from the best grid point on values alone (criterion_values, numerical
    gradient), gives the same maximum; the returned q is inside the ranges and f there is the
    returned value."""
    robot = ftqp.load_robot(PLANAR)
    W = normalized(robot, "torque")
    terms = [MeasureTerm("torque", W)]
    best = global_max(robot, "torque", W, samples=256, starts=4)
    lo, hi = robot.joint_ranges()
    axes = [np.linspace(a, b, 41) for a, b in zip(lo, hi)]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, robot.nq)
    f = criterion_values(robot, terms, Q)
    res = minimize(
        lambda q: -criterion_values(robot, terms, q[None, :])[0],
        Q[int(np.argmax(f))],
        bounds=list(zip(lo, hi)),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    truth = max(float(f.max()), -float(res.fun))
    assert best.value == pytest.approx(truth, rel=1e-9)
    assert np.all(best.q >= lo) and np.all(best.q <= hi)
    assert best.value == pytest.approx(criterion_values(robot, terms, best.q[None, :])[0], rel=1e-12)


def test_jointwise_max_bounds_every_sampled_measure():
    robot = ftqp.load_robot(PLANAR)
    kmax = jointwise_max(robot, "torque")
    lo, hi = robot.joint_ranges()
    Q = np.random.default_rng(7).uniform(lo, hi, size=(2048, robot.nq))
    g = ftqp.jointwise_batch(robot, Q).g
    assert np.all(kmax >= np.abs(g).max(axis=0) - 1e-9)
    assert np.all(kmax > 0)
