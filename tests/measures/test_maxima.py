"""One multi-start maximiser (ftqp.measures.maxima) behind the per-joint maxima (eq 46), the global
maximum of f_k = kᵀWk and the mixed criterion Σ s_t f_t."""

from __future__ import annotations

import numpy as np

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


def test_global_max_is_mixed_max_of_one_term():
    robot = ftqp.load_robot(PLANAR)
    W = normalized(robot, "torque")
    a = global_max(robot, "torque", W, samples=256, starts=4)
    b = mixed_max(robot, [MeasureTerm("torque", W)], samples=256, starts=4)
    assert a.value == b.value and np.array_equal(a.q, b.q)


def test_jointwise_max_bounds_every_sampled_measure():
    robot = ftqp.load_robot(PLANAR)
    kmax = jointwise_max(robot, "torque")
    lo, hi = robot.joint_ranges()
    Q = np.random.default_rng(7).uniform(lo, hi, size=(2048, robot.nq))
    g = ftqp.jointwise_batch(robot, Q).g
    assert np.all(kmax >= np.abs(g).max(axis=0) - 1e-9)
    assert np.all(kmax > 0)
