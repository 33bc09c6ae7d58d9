"""J̇v of every task type at acceleration level against central differences (issue 14 §1).

For constant v (in MuJoCo's qvel coordinates) the task velocity J(q) v along q(ε) = q ⊕ εv has
derivative J̇v at ε = 0 (the acceleration with v̇ = 0); the tasks compute it from
``mj_rnePostConstraint`` at v̇ = 0 (:class:`ftqp.control.acceleration.dynamics.RigidBodyTerms`), the
reference here is (J(q ⊕ εv) v − J(q ⊖ εv) v) / 2ε with ε = 1e-5 (truncation ~1e-10 relative).
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.control.acceleration.dynamics import RigidBodyTerms
from ftqp.control.state import WholeBodyModel
from ftqp.control.tasks import ComTask, ContactTask, FrameTask, JointTask, PostureTask, RelativeFrameTask

HUMANOID = Path(__file__).resolve().parents[2] / "configs" / "robots" / "humanoid.xml"
EPS = 1e-5
TOL = 1e-6


def _tasks():
    return [
        FrameTask("hand", "right_hand", track="pose", hard=True),
        FrameTask("torso_body", "torso_link", track="pose", weight=1.0),
        ComTask("com", axes=("x", "y", "z"), weight=1.0),
        ComTask("arm_com", axes=("x", "y", "z"), body="left_shoulder_pitch_link", weight=1.0),
        RelativeFrameTask("hands", "right_hand", "left_hand", track="pose", weight=1.0),
        ContactTask("foot", "left_foot"),
        PostureTask("posture", weight=1.0),
        JointTask("elbow", ["right_elbow_joint"], weight=1.0),
    ]


def _state(wb, seed):
    rng = np.random.default_rng(seed)
    q = wb.keyframe("stand")
    q[7:] += 0.3 * rng.standard_normal(wb.nq - 7)
    quat = np.array([1.0, *(0.3 * rng.standard_normal(3))])
    q[3:7] = quat / np.linalg.norm(quat)
    v = 2.0 * rng.standard_normal(wb.nv)
    return q, v


def _task_velocity(wb, task, q, v):
    wb.kinematics(q)
    task.update(q, 0.0)
    return task.J @ v


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_task_drift_matches_central_differences(seed):
    robot = ftqp.load_robot(HUMANOID)
    wb = WholeBodyModel(robot)
    tasks = _tasks()
    for t in tasks:
        t.bind(wb, 1.0, 0.002)
    q, v = _state(wb, seed)
    wb.kinematics(q)
    for t in tasks:
        t.reset(q)
    terms = RigidBodyTerms(wb)
    terms.compute(q, v)
    got = {}
    for t in tasks:
        t.update(q, 0.0)
        t.drift(terms)
        got[t.name] = t.jdv.copy()
    qp, qm = q.copy(), q.copy()
    mujoco.mj_integratePos(wb.model, qp, v, EPS)
    mujoco.mj_integratePos(wb.model, qm, v, -EPS)
    for t in tasks:
        fd = (_task_velocity(wb, t, qp, v) - _task_velocity(wb, t, qm, v)) / (2 * EPS)
        scale = max(1.0, float(np.max(np.abs(fd))))
        err = float(np.max(np.abs(got[t.name] - fd))) / scale
        assert err <= TOL, (t.name, err, got[t.name], fd)
        if t.type in ("posture", "joint"):
            assert not np.any(got[t.name])
        else:
            assert np.max(np.abs(fd)) > 0.1  # not a trivially zero drift


def test_terms_equal_mujoco_forward_dynamics_quantities():
    """M and h = qfrc_bias − qfrc_passive equal mj_forward's (the same model, its own data)."""
    robot = ftqp.load_robot(HUMANOID)
    wb = WholeBodyModel(robot)
    q, v = _state(wb, 5)
    terms = RigidBodyTerms(wb)
    terms.compute(q, v)
    m = wb.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    assert np.max(np.abs(M - terms.M)) <= 1e-12
    assert np.max(np.abs(d.qfrc_bias - d.qfrc_passive - terms.h)) <= 1e-10
    assert np.max(np.abs(d.qfrc_passive)) > 0.1  # damping counted
    again = copy.deepcopy(terms)
    again.compute(q, v)
    assert np.array_equal(again.h, terms.h)


def test_path_acceleration_matches_differences_of_its_velocity():
    """ẍ_ref of a trapezoid-timed polyline (a rotating one too) against central differences of
    its velocity, away from the corners (where the reference acceleration is an impulse)."""
    from ftqp.trajectory.paths import Path3, TimeLaw

    R0 = np.eye(3)
    c, s = np.cos(0.5), np.sin(0.5)
    R1 = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    path = Path3([[0, 0, 0], [0.2, 0.1, 0.0], [0.3, 0.3, 0.1]], [R0, R1, R0], law=TimeLaw(2.0, "trapezoid"))
    eps = 1e-6
    checked = 0
    for t in np.linspace(0.05, 1.95, 40):
        lin, ang = path.acceleration(t)
        _, vp, _, wp = path.sample(t + eps)
        _, vm, _, wm = path.sample(t - eps)
        if np.linalg.norm(vp - vm) / (2 * eps) > 50.0:  # straddles a corner
            continue
        assert np.allclose(lin, (vp - vm) / (2 * eps), atol=1e-5)
        assert np.allclose(ang, (wp - wm) / (2 * eps), atol=1e-5)
        checked += np.linalg.norm(lin) > 0.01
    assert checked >= 10  # the accelerating and decelerating phases were compared
