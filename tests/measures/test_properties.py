"""Property-based checks (hypothesis) of the small mathematical pieces everything relies on."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftqp.measures import kernels
from ftqp.measures.weights import check_weights, criterion
from ftqp.model.dh import check_inertia
from ftqp.model.kinematics import exp_rotation, rotation_error

unit = st.floats(-1.0, 1.0, allow_nan=False)
quats = st.tuples(unit, unit, unit, unit).filter(lambda v: 1e-3 < np.linalg.norm(v))


def _rot(v) -> np.ndarray:
    w, x, y, z = np.asarray(v) / np.linalg.norm(v)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@settings(max_examples=300, deadline=None)
@given(quats, quats)
def test_rotation_log_compiled_equals_python_and_inverts_exp(a, b):
    Rd, R = _rot(a), _rot(b)
    v = rotation_error(Rd, R)
    out = np.zeros(3)
    kernels.rotation_vector(np.ascontiguousarray(Rd @ R.T).reshape(9), out)
    angle = np.linalg.norm(v)
    assert angle <= np.pi + 1e-12
    if angle < np.pi - 1e-6:  # at exactly π the axis sign is arbitrary
        np.testing.assert_allclose(out, v, atol=1e-9)
    np.testing.assert_allclose(exp_rotation(v) @ R, Rd, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 8), st.integers(0, 2**31 - 1))
def test_criterion_and_gradient(n, seed):
    """f = kᵀWk and ∇f = 2DkᵀWk for PSD W, against the definition (2, 3)."""
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(n, rng.integers(1, n + 1)))
    W = check_weights(B @ B.T, n)
    k, dk = rng.normal(size=n), rng.normal(size=(n, n))
    f, g = criterion(k, dk, W)
    assert f >= -1e-12
    np.testing.assert_allclose(f, k @ W @ k, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g, 2 * dk.T @ W @ k, rtol=1e-11, atol=1e-11)


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.floats(1e-4, 10.0)] * 3), quats)
def test_physical_inertias_pass_and_rotations_keep_them_physical(moments, q):
    """Principal moments obeying the triangle inequality, in any orientation, are accepted;
    breaking the inequality is refused."""
    a, b, c = sorted(moments)
    R = _rot(q)
    if a + b >= c:
        check_inertia(R @ np.diag([a, b, c]) @ R.T)
    else:
        try:
            check_inertia(R @ np.diag([a, b, c]) @ R.T)
        except ValueError as exc:
            assert "triangle" in str(exc)
        else:
            assert a + b >= c - 1e-9 * c  # within the checker's tolerance
