"""Edge cases found in review: small robots tracking rotation, the scale of infeasible steps,
orientation targets, buffer sizes, degenerate normalisation, frozen parameters."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ftqp
from ftqp.control.controllers import ControllerParams, MeasureTerm, make_controller
from ftqp.control.qp import StepQP
from ftqp.measures.weights import criterion, normalized
from ftqp.model.kinematics import FrameTask
from ftqp.model.robot import robot_from_xml
from tests.conftest import PANDA

TWO_LINK = """<mujoco><option gravity="0 -9.81 0"/><worldbody>
<body name="l1"><joint name="j1" type="hinge" axis="0 0 1"/><inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.1 0.1"/>
<body name="l2" pos="1 0 0"><joint name="j2" type="hinge" axis="0 0 1"/><inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.1 0.1"/>
<site name="ee" pos="1 0 0"/></body></body></worldbody></mujoco>"""

VERTICAL_AXES = """<mujoco><option gravity="0 0 -9.81"/><worldbody>
<body name="a"><joint name="a" type="hinge" axis="0 0 1"/><inertial pos="0.3 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="b" pos="0.5 0 0"><joint name="b" type="hinge" axis="0 0 1"/><inertial pos="0.3 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<site name="ee" pos="0.5 0 0"/></body></body></worldbody></mujoco>"""


class Fixed:
    def __init__(self, pos, rot=None):
        self.pos, self.rot = np.asarray(pos, float), rot

    def sample(self, t):
        return self.pos, np.zeros(3), self.rot, None if self.rot is None else np.zeros(3)


def test_two_joint_robot_tracking_rotation_gets_the_right_error():
    """n = 2 with a rotation axis tracked: the kernel's scratch slots must not overlap."""
    robot = robot_from_xml(TWO_LINK, ee_frame="ee")
    task = FrameTask(robot, "ee", ["x", "rz"])
    q = np.array([0.3, 0.4])
    task.update(q)
    target = task.position() + np.array([0.1, 0.0, 0.0])
    ctrl = make_controller(
        robot, task, Fixed(target, task.rotation()), [], ControllerParams(cost="none", feedback_gain=1.0)
    )
    qp = ctrl.build(q, 0.0)
    np.testing.assert_allclose(qp.b, [0.1, 0.0], atol=1e-14)
    assert ctrl.info.task_error == pytest.approx(0.1, rel=1e-12)


@pytest.mark.parametrize("scale", [1.0, 1e2, 1e4])
def test_scaled_step_finds_the_largest_feasible_fraction(scale):
    """J q̇ = s v needs q̇1 = 1000 s / scale·…: the largest feasible s is 0.9 whatever the rate scale."""
    robot = robot_from_xml(TWO_LINK, ee_frame="ee")
    task = FrameTask(robot, "ee", ["x"])
    ctrl = make_controller(robot, task, Fixed([0, 0, 0]), [], ControllerParams(cost="none"))
    qp = StepQP.empty(2, 1)
    qp.A[:] = [[1.0 / scale, 0.0]]
    qp.b[:] = [1.0]
    qp.lb[:] = [-0.9 * scale, -1.0]
    qp.ub[:] = [0.9 * scale, 1.0]
    x, s = ctrl._scaled_step(qp)
    assert s == pytest.approx(0.9, abs=1e-6)
    np.testing.assert_allclose(qp.A @ x, s * qp.b, rtol=1e-6)
    assert np.all(x <= qp.ub + 1e-12) and np.all(x >= qp.lb - 1e-12)
    assert qp.b[0] == 1.0  # restored


def test_orientation_tracked_without_a_rotation_target_is_an_error():
    robot = ftqp.load_robot(PANDA)
    task = FrameTask(robot, "ee", "pose")
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    task.update(q)
    ctrl = make_controller(robot, task, Fixed(task.position()), [], ControllerParams(cost="none"))
    with pytest.raises(ftqp.InputError, match="tracks orientation"):
        ctrl.step(q, 0.0)


def test_out_of_the_wrong_size_is_refused():
    robot = robot_from_xml(TWO_LINK, ee_frame="ee")
    with pytest.raises(ftqp.InputError, match=r"Jointwise.empty\(2\)"):
        ftqp.jointwise(robot, [0.1, 0.2], ftqp.Jointwise.empty(3))
    jw = ftqp.jointwise(robot, [0.1, 0.2])
    with pytest.raises(ftqp.WeightsError, match="one n"):
        criterion(jw.g, jw.dg, np.eye(3))


def test_normalized_weights_of_an_identically_zero_measure_is_an_error():
    robot = robot_from_xml(VERTICAL_AXES, ee_frame="ee")
    with pytest.raises(ftqp.WeightsError, match="zero for every joint"):
        normalized(robot, "swing")


def test_controller_parameters_are_frozen():
    params = ControllerParams(gain=2.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.gain = 0.0  # type: ignore[misc]
    robot = robot_from_xml(TWO_LINK, ee_frame="ee")
    task = FrameTask(robot, "ee", ["x", "y"])
    W = np.eye(2)
    a = make_controller(
        robot, task, Fixed([1.5, 0.3, 0]), [MeasureTerm("torque", W)], dataclasses.replace(params, gain=0.5)
    )
    assert a.params.gain == 0.5 and params.gain == 2.0
