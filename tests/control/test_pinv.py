"""The closed-form steps' J⁺ products (ftqp.control.controllers._Pinv): into buffers made once,
with the bits of the allocating numpy form they replace (np.linalg.solve on [v, J g])."""

from __future__ import annotations

import numpy as np
import pytest

from ftqp.control.controllers import _Pinv


def _allocating(J, v, g):
    rhs = np.empty((J.shape[0], 2 if g is not None else 1))
    rhs[:, 0] = v
    if g is not None:
        rhs[:, 1] = J @ g
    y = np.linalg.solve(J @ J.T, rhs)
    return J.T @ y[:, 0], None if g is None else g - J.T @ y[:, 1]


@pytest.mark.parametrize(("m", "n"), [(2, 3), (3, 7), (6, 7), (6, 6)])
def test_same_bits_as_the_allocating_form_into_the_same_buffers(m, n):
    rng = np.random.default_rng(m * 10 + n)
    pinv = _Pinv(m, n)
    for _ in range(20):
        J, v, g = rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=n)
        part, null = pinv.apply(J, v, g)
        ref_part, ref_null = _allocating(J, v, g)
        assert part.tobytes() == ref_part.tobytes() and null.tobytes() == ref_null.tobytes()
        assert part is pinv.part and null is pinv.null  # no new arrays: the buffers made once
        only, none = pinv.apply(J, v, None)
        assert none is None and only is pinv.part and only.tobytes() == _allocating(J, v, None)[0].tobytes()
        np.testing.assert_allclose(J @ only, v, atol=1e-10)  # J J⁺ v = v
        np.testing.assert_allclose(J @ ref_null, 0.0, atol=1e-10)  # (1 − J⁺J) g is in the null space


def test_singular_jjt_falls_back_to_the_pseudoinverse():
    J = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])  # rank 1: J Jᵀ singular
    v, g = np.array([1.0, 2.0]), np.array([0.5, -1.0, 2.0])
    part, null = _Pinv(2, 3).apply(J, v, g)
    Jp = np.linalg.pinv(J, rcond=1e-12)
    np.testing.assert_allclose(part, Jp @ v, rtol=1e-14)
    np.testing.assert_allclose(null, g - Jp @ (J @ g), rtol=1e-14)
    np.testing.assert_allclose(part, [1.0, 0.0, 0.0], atol=1e-14)
