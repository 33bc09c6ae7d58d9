"""The rotation maths (exp map, rotation error) live in one module, ftqp.model.kinematics."""

from __future__ import annotations

import math

import numpy as np

from ftqp.bench import step as bench_step_module
from ftqp.model.kinematics import exp_rotation, rotation_error

# -- one copy of the rotation maths ----------------------------------------------------------------


def test_rotation_maths_have_one_home():
    import ftqp.trajectory.paths as tasks

    for name in ("rotvec", "exp_rot"):
        assert not hasattr(tasks, name)
    assert not hasattr(bench_step_module, "_rotation")
    rng = np.random.default_rng(2)
    for _ in range(20):
        v = rng.normal(size=3)
        v *= rng.uniform(0.0, 3.1) / np.linalg.norm(v)
        R = exp_rotation(v)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(rotation_error(R, np.eye(3)), v, atol=1e-12)
        R0 = exp_rotation(rng.normal(size=3))
        np.testing.assert_allclose(rotation_error(R @ R0, R0), v, atol=1e-12)  # world frame: R_d Rᵀ
    np.testing.assert_array_equal(exp_rotation(np.zeros(3)), np.eye(3))
    np.testing.assert_allclose(exp_rotation([0, 0, math.pi / 2]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
