"""Every analytic Jacobian of :func:`ftqp.jointwise` (dg, dmii, da, dswing) against central
finite differences of the values, on seeded random robots: serial DH arms and branched MJCF
trees (and a few URDF trees), revolute/prismatic mixed, 2–12 joints, random gravity directions,
with and without payloads.

Error measure (per Jacobian, per configuration):

    err(D) = max_ij |D_fd − D|_ij / max(1, max_ij |D|_ij)

i.e. relative to the largest entry, absolute when the entries are below 1 (units: N m/rad,
kg m², rad/s² per rad, rad/rad; the same for slides per metre). Central differences with
h = 1e-6 have truncation error ~h²·|X'''| and rounding error ~1e-16·|X|/h ~ 1e-10·|X|.
Tolerance: 1e-6.

Swing angles are atan2 values: configurations where any |swing| is within 1e-3 of π (the
branch cut, where the finite difference would jump by 2π) are resampled.
"""

from __future__ import annotations

import numpy as np
import pytest

import ftqp
from tests.helpers.robots_random import random_dh_robot, random_q, random_tree_robot, random_urdf_robot, worst_errors

H = 1e-6
TOL = 1e-6
N_SEEDS = 30  # per family: 60 robots in all
N_Q = 3  # configurations per robot
KEYS = ("g", "mii", "a", "swing")

#: worst error seen per Jacobian over the whole module (printed at the end with ``-s``)
WORST, _record, _print_worst = worst_errors("[test_jacobians] worst FD error, max|D_fd-D|/max(1,max|D|)", "d{}")


def fd_jacobians(robot, q: np.ndarray, h: float = H) -> dict[str, np.ndarray]:
    """Central finite differences of g, mii, a, swing: out[k][i, j] ≈ ∂k_i/∂q_j."""
    n = robot.nq
    out = {k: np.zeros((n, n)) for k in KEYS}
    for j in range(n):
        qp = q.copy()
        qm = q.copy()
        qp[j] += h
        qm[j] -= h
        jp = ftqp.jointwise(robot, qp)
        jm = ftqp.jointwise(robot, qm)
        for k in KEYS:
            out[k][:, j] = (getattr(jp, k) - getattr(jm, k)) / (2.0 * h)
    return out


def jacobian_error(d_fd: np.ndarray, d: np.ndarray) -> float:
    return float(np.max(np.abs(d_fd - d)) / max(1.0, float(np.max(np.abs(d)))))


def safe_q(robot, rng, margin: float = 1e-3, tries: int = 200) -> np.ndarray:
    """A random q with every swing angle at least `margin` away from ±π."""
    for _ in range(tries):
        q = random_q(robot, rng)
        if np.all(np.pi - np.abs(ftqp.jointwise(robot, q).swing) > margin):
            return q
    raise RuntimeError("no configuration away from the swing branch cut found")


def _family_kwargs(seed: int) -> dict:
    """Spread the seeds over sizes 2..12 and three prismatic/slide mixes."""
    return {"n": 2 + seed % 11, "mix": (0.0, 0.3, 0.7)[seed % 3]}


def check_robot_jacobians(robot, rng) -> dict[str, float]:
    errs = {}
    for _ in range(N_Q):
        q = safe_q(robot, rng)
        jw = ftqp.jointwise(robot, q)
        fd = fd_jacobians(robot, q)
        for k in KEYS:
            err = jacobian_error(fd[k], getattr(jw, "d" + k))
            _record(k, err)
            errs[k] = max(errs.get(k, 0.0), err)
        # slides have no swing angle: value and gradient row are exactly zero
        slides = robot.jtype == 1
        assert np.all(jw.swing[slides] == 0.0)
        assert np.all(jw.dswing[slides] == 0.0)
    return errs


@pytest.mark.parametrize("seed", range(N_SEEDS))
def test_jacobians_random_dh(seed, tmp_path):
    rng = np.random.default_rng([1, seed])
    kw = _family_kwargs(seed)
    rr = random_dh_robot(rng, tmp_path, tag=str(seed), n=kw["n"], prismatic_prob=kw["mix"], payload=bool(seed % 2))
    errs = check_robot_jacobians(rr.robot, rng)
    assert max(errs.values()) <= TOL, (rr, errs)


@pytest.mark.parametrize("seed", range(N_SEEDS))
def test_jacobians_random_tree(seed):
    rng = np.random.default_rng([2, seed])
    kw = _family_kwargs(seed)
    rr = random_tree_robot(rng, tag=str(seed), n=kw["n"], slide_prob=kw["mix"])
    errs = check_robot_jacobians(rr.robot, rng)
    assert max(errs.values()) <= TOL, (rr, errs)


@pytest.mark.parametrize("seed", range(6))
def test_jacobians_random_urdf(seed, tmp_path):
    rng = np.random.default_rng([7, seed])
    rr = random_urdf_robot(rng, tmp_path, tag=str(seed), n=3 + seed)
    errs = check_robot_jacobians(rr.robot, rng)
    assert max(errs.values()) <= TOL, (rr, errs)


def test_random_robots_cover_the_brief(tmp_path):
    """The seeds above really cover 2..12 joints, both joint types, multi-joint bodies and payloads."""
    sizes, types, two_joint_bodies, payloads = set(), set(), 0, 0
    for seed in range(N_SEEDS):
        kw = _family_kwargs(seed)
        rng = np.random.default_rng([1, seed])
        rr = random_dh_robot(rng, tmp_path, tag=str(seed), n=kw["n"], prismatic_prob=kw["mix"], payload=bool(seed % 2))
        sizes.add(rr.robot.nq)
        types.update(rr.robot.jtype.tolist())
        payloads += "payload" in rr.params
        rng = np.random.default_rng([2, seed])
        rt = random_tree_robot(rng, tag=str(seed), n=kw["n"], slide_prob=kw["mix"])
        sizes.add(rt.robot.nq)
        types.update(rt.robot.jtype.tolist())
        two_joint_bodies += int(np.any(rt.robot.model.body_jntnum > 1))
    assert sizes == set(range(2, 13))
    assert types == {0, 1}
    assert two_joint_bodies >= 5
    assert payloads >= 5


def test_fd_on_planar3():
    """The shipped paper arm, at a few configurations."""
    robot = ftqp.load_robot("configs/robots/planar3.yaml")
    rng = np.random.default_rng(3)
    errs = check_robot_jacobians(robot, rng)
    assert max(errs.values()) <= TOL, errs


# ---------------------------------------------------------------------------------------------
# jointwise_batch
# ---------------------------------------------------------------------------------------------

_FIELDS = ("g", "dg", "mii", "dmii", "a", "da", "swing", "dswing")


@pytest.mark.parametrize("kind", ["dh", "mjcf"])
def test_batch_equals_jointwise_rows(kind, tmp_path):
    rng = np.random.default_rng([4, kind == "dh"])
    if kind == "dh":
        robot = random_dh_robot(rng, tmp_path, n=7, payload=True).robot
    else:
        robot = random_tree_robot(rng, n=9).robot
    Q = np.array([random_q(robot, rng) for _ in range(6)])
    batch = ftqp.jointwise_batch(robot, Q)
    assert len(batch) == Q.shape[0]
    n = robot.nq
    for f in _FIELDS:
        arr = getattr(batch, f)
        assert arr.shape == ((6, n) if f in ("g", "mii", "a", "swing") else (6, n, n))
    for k, q in enumerate(Q):
        jw = ftqp.jointwise(robot, q)
        for f in _FIELDS:
            np.testing.assert_array_equal(getattr(batch, f)[k], getattr(jw, f), err_msg=f"row {k} field {f}")


def test_batch_item_is_a_jointwise(tmp_path):
    """``batch[k]`` is the :class:`ftqp.Jointwise` of row k (``JointwiseBatch.__getitem__``)."""
    rng = np.random.default_rng(5)
    robot = random_tree_robot(rng, n=4).robot
    Q = np.array([random_q(robot, rng) for _ in range(3)])
    batch = ftqp.jointwise_batch(robot, Q)
    for k, q in enumerate(Q):
        item = batch[k]
        jw = ftqp.jointwise(robot, q)
        for f in _FIELDS:
            np.testing.assert_array_equal(getattr(item, f), getattr(jw, f), err_msg=f"row {k} field {f}")


def test_jointwise_out_buffer_reuse(tmp_path):
    """Reusing an ``out`` buffer gives the same numbers as fresh calls."""
    rng = np.random.default_rng(6)
    robot = random_dh_robot(rng, tmp_path, n=6).robot
    out = ftqp.Jointwise.empty(robot.nq)
    for _ in range(3):
        q = random_q(robot, rng)
        res = ftqp.jointwise(robot, q, out=out)
        assert res is out
        fresh = ftqp.jointwise(robot, q)
        np.testing.assert_array_equal(out.block, fresh.block)
