"""Path3.sample gives the same positions and velocities as the straightforward implementation, as
fresh arrays each call."""

from __future__ import annotations

import math

import numpy as np

from ftqp.model.kinematics import exp_rotation, rotation_error
from ftqp.trajectory.paths import Path3, TimeLaw

# -- Path3.sample: same outputs as the straightforward implementation ------------------------------------


class _ReferencePath:
    """The previous Path3.sample, step by step (rotation vector per segment, Rodrigues per call)."""

    def __init__(self, points, rotations, law):
        self.P = np.array(points, float)
        self.R = None if rotations is None else [np.array(R, float) for R in rotations]
        self.law = law
        seg = np.linalg.norm(np.diff(self.P, axis=0), axis=1)
        self.w = None if self.R is None else [rotation_error(b, a) for a, b in zip(self.R[:-1], self.R[1:])]
        ang = np.zeros(len(seg)) if self.w is None else np.linalg.norm(self.w, axis=1)
        self.L = seg if seg.sum() > 0 else ang
        self.cum = np.concatenate([[0.0], np.cumsum(self.L)])
        self.total = float(self.cum[-1])

    def locate(self, ell):
        n = len(self.L)
        k = min(max(int(np.searchsorted(self.cum, ell, side="right")) - 1, 0), n - 1)
        while k < n - 1 and self.L[k] == 0.0:
            k += 1
        u = 0.0 if self.L[k] == 0.0 else (ell - self.cum[k]) / self.L[k]
        return k, min(max(u, 0.0), 1.0)

    def sample(self, t):
        s, sd = self.law(float(t))
        R = self.R
        if self.total == 0.0 or sd == 0.0:
            if self.total == 0.0 or s <= 0.0:
                return self.P[0], np.zeros(3), None if R is None else R[0], None if R is None else np.zeros(3)
            if s >= 1.0:
                return self.P[-1], np.zeros(3), None if R is None else R[-1], None if R is None else np.zeros(3)
        k, u = self.locate(s * self.total)
        a, b, L = self.P[k], self.P[k + 1], self.L[k]
        rate = sd * self.total / L if L > 0 else 0.0
        pos, vel = a + u * (b - a), (b - a) * rate
        if R is None:
            return pos, vel, None, None
        return pos, vel, exp_rotation(u * self.w[k]) @ R[k], self.w[k] * rate


def _paths():
    rng = np.random.default_rng(7)
    out = []
    for trial in range(24):
        n = int(rng.integers(2, 6))
        pts = rng.normal(size=(n, 3))
        rots = [exp_rotation(rng.normal(size=3) * rng.uniform(0.0, 1.0)) for _ in range(n)]
        if trial % 4 == 1:  # a zero-length segment (rotation held on it)
            pts[1] = pts[0]
            rots[1] = rots[0]
        if trial % 5 == 2:  # orientation held on a moving segment
            rots[-1] = rots[-2]
        law = TimeLaw(7.0) if trial % 2 else TimeLaw(7.0, "trapezoid", rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4))
        out.append((pts, None if trial % 3 == 0 else rots, law))
    near_pi = exp_rotation([0.0, 0.0, math.pi - 1e-3])
    out.append((np.zeros((3, 3)), [np.eye(3), exp_rotation([0.3, 0.1, 0.0]), near_pi], TimeLaw(4.0, "trapezoid")))
    out.append((np.zeros((2, 3)), [np.eye(3), np.eye(3)], TimeLaw(2.0)))
    out.append((np.zeros((2, 3)), None, TimeLaw(2.0)))
    out.append(([[0, 0, 0], [1, 0, 0]], [np.eye(3), near_pi], TimeLaw(3.0)))
    return out


def test_path_sample_matches_reference_implementation():
    rng = np.random.default_rng(11)
    for points, rots, law in _paths():
        fast, ref = Path3(points, rots, law), _ReferencePath(points, rots, law)
        T = law.T
        joints = [T * c / ref.total for c in ref.cum] if ref.total else []
        ts = np.concatenate([rng.uniform(-1.0, T + 1.0, 200), [0.0, T, 1e-300, T - 1e-12, law.ta, T - law.td], joints])
        for t in ts:
            got, want = fast.sample(t), ref.sample(t)
            for x, y in zip(got, want):
                assert (x is None) == (y is None)
                if x is not None:
                    assert x.shape == y.shape
                    np.testing.assert_allclose(x, y, rtol=0, atol=1e-12, err_msg=f"t = {t}")


def test_path_samples_are_fresh_arrays():
    R1 = exp_rotation([0.2, -0.1, 0.4])
    for rots in (None, [np.eye(3), R1]):
        path = Path3([[0, 0, 0], [1, 2, 0]], rots, TimeLaw(2.0))
        for t in (-1.0, 0.7, 2.0):
            first = [None if x is None else x.copy() for x in path.sample(t)]
            for x in path.sample(t):
                if x is not None:
                    x[...] = np.nan  # a caller may modify what it gets
            for x, y in zip(path.sample(t), first):
                assert (x is None and y is None) or np.array_equal(x, y)
    np.testing.assert_array_equal(path.points, [[0, 0, 0], [1, 2, 0]])
    np.testing.assert_array_equal(path.rotations[1], R1)
