"""Bounds on v̇ over the control period (``docs/math.md`` § "Acceleration level" 4), checked by
integrating each step's own v̇ the way MuJoCo does (v ← v + dt v̇, q ← q ⊕ dt v): joint limits,
the base velocity limit and the CoM support polygon hold at every step while a task pushes
against them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftqp
from ftqp.control.acceleration import AccelerationController, AccelerationParams
from ftqp.control.limits import ComSupport
from ftqp.control.tasks import ComTask, ContactTask, JointTask, PostureTask

HUMANOID = Path(__file__).resolve().parents[2] / "configs" / "robots" / "humanoid.xml"
DT = 0.005


@pytest.fixture(scope="module")
def robot():
    return ftqp.load_robot(HUMANOID)


def _run(robot, ctl, steps):
    q = robot.keyframe("stand")
    v = np.zeros(robot.nv)
    ctl.reset(q)
    for k in range(steps):
        ctl.step(q, v, DT * k)
        v = v + DT * ctl.info.vdot
        q = robot.integrate(q, v, DT)
        yield q, v


def _feet(com=True):
    """The two soles, and (the rest of the body needs a task: the regularisation alone does not
    balance it) the CoM held and a light posture."""
    feet = [ContactTask("left_foot", "left_foot"), ContactTask("right_foot", "right_foot")]
    if com:
        feet += [ComTask("com_hold", axes=("x", "y", "z"), weight=10.0), PostureTask("rest", weight=0.01)]
    return feet


@pytest.mark.parametrize("margin", [0.0, 1e-3])
def test_joint_position_limit_holds_against_a_task_beyond_it(robot, margin):
    """The elbow driven 1 rad past its lower limit comes to rest `limit_margin` inside it (the
    damped approach aims there; it does not overshoot) and never passes the limit."""
    i = robot.joint_names.index("right_elbow_joint")
    lo = robot.lower[i]
    tasks = [*_feet(), JointTask("elbow", ["right_elbow_joint"], targets=[lo - 1.0], weight=10.0, kp=400.0)]
    ctl = AccelerationController(robot, tasks, params=AccelerationParams(dt=DT, limit_margin=margin))
    qadr = robot.joint_qpos[i]
    path = [q[qadr] for q, _ in _run(robot, ctl, 300)]
    assert min(path) >= lo + margin - 1e-9
    assert path[-1] <= lo + margin + 1e-5  # it got there


def test_joint_velocity_limit_holds(robot):
    i = robot.joint_names.index("right_elbow_joint")
    dof = robot.joint_dof[i]
    tasks = [*_feet(), JointTask("elbow", ["right_elbow_joint"], targets=[-2.5], weight=10.0, kp=4e4, kd=0.0)]
    ctl = AccelerationController(robot, tasks, params=AccelerationParams(dt=DT))
    ctl.joint_bounds.vmax[i] = 2.0  # rad/s
    fastest = max(abs(v[dof]) for _, v in _run(robot, ctl, 60))
    assert fastest <= 2.0 + 1e-9
    assert fastest >= 1.99  # the bound was active


def test_base_velocity_limit_holds(robot):
    tasks = [
        *_feet(com=False),
        ComTask("com", axes=("x", "y", "z"), target=[0.1, 0.0, 0.55], weight=10.0, kp=400.0),
        PostureTask("posture", weight=0.01),
    ]
    params = AccelerationParams(dt=DT, base_velocity_limit=(0.05, 0.5))
    ctl = AccelerationController(robot, tasks, params=params)
    worst_lin = worst_ang = 0.0
    q = robot.keyframe("stand")
    for q_next, v in _run(robot, ctl, 60):
        ctl.wb.kinematics(q)  # the base frame of the step that produced v
        R = ctl.wb.base_rotation()
        worst_lin = max(worst_lin, float(np.max(np.abs(R.T @ v[:3]))))
        worst_ang = max(worst_ang, float(np.max(np.abs(v[3:6]))))
        q = q_next
    assert worst_lin <= 0.05 + 1e-9
    assert worst_lin >= 0.049
    assert worst_ang <= 0.5 + 1e-9


def test_com_support_holds_while_the_com_is_pulled_outside(robot):
    sites = [f"{s}_foot_c{i}" for s in ("left", "right") for i in range(4)]
    support = ComSupport(sites=sites, margin=0.02)
    tasks = [
        *_feet(com=False),
        ComTask("com", axes=("x", "y"), target=[0.4, 0.0], weight=10.0, kp=100.0),
        PostureTask("posture", weight=0.01),
    ]
    ctl = AccelerationController(robot, tasks, params=AccelerationParams(dt=DT), limits=[support])
    margins = []
    for q, _ in _run(robot, ctl, 300):
        ctl.wb.kinematics(q)
        margins.append(support.inside_margin())
    assert min(margins) >= -1e-4  # second-order rows, exact up to the CoM's curvature over a step
    assert margins[-1] <= 2e-3  # pressed against the shrunk polygon's edge (ω = 5/s: ~1.5 s to get there)
    assert ctl.stuck_steps == 0
