"""Rate caps by default (issue 6 §3): velocity limits read from DH, URDF and MJCF; a config's
``rate_cap`` absent/null = the model's limits, ``none`` = no caps, a number = every joint; the
same semantics in all three controllers; the caps recorded in the summary."""

from __future__ import annotations

import copy
import json
import logging
import pickle
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp
from ftqp.control.controllers import ControllerParams, MeasureTerm, make_controller
from ftqp.errors import ConfigError, RobotError
from ftqp.experiment.build import build
from ftqp.experiment.config import load_config
from ftqp.measures.weights import normalized
from ftqp.model.kinematics import FrameTask
from ftqp.model.robot import robot_from_xml
from ftqp.trajectory.paths import Path3
from tests.conftest import PANDA, PLANAR, ROOT

FRANKA = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]


def _dh(tmp_path: Path, limits: list) -> Path:
    d = yaml.safe_load(PLANAR.read_text())
    for j, v in zip(d["joints"], limits):
        if v is not None:
            j["velocity_limit"] = v
    p = tmp_path / "arm.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


# -- where the limits come from ----------------------------------------------------------------------


def test_dh_velocity_limit_per_joint(tmp_path):
    robot = ftqp.load_robot(_dh(tmp_path, [1.5, None, 2.0]))
    np.testing.assert_array_equal(robot.velocity_limit, [1.5, np.inf, 2.0])
    # copies and pickles rebuild from the model: the limits live in it
    np.testing.assert_array_equal(copy.deepcopy(robot).velocity_limit, robot.velocity_limit)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(robot)).velocity_limit, robot.velocity_limit)


@pytest.mark.parametrize("bad", [0.0, -1.0, ".inf"])
def test_dh_velocity_limit_must_be_positive_and_finite(tmp_path, bad):
    p = _dh(tmp_path, [None, 1.0])
    p.write_text(p.read_text().replace("velocity_limit: 1.0", f"velocity_limit: {bad}"))
    with pytest.raises(ConfigError) as info:
        ftqp.load_robot(p)
    assert info.value.field == "joints.1.velocity_limit" and str(p) in str(info.value)


URDF = """<robot name="two">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><mass value="0.5"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"><inertial><mass value="0.1"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="1.25"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="1 0 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.2" effort="10" velocity="0.3"/></joint>
  <joint name="fixed_tool" type="fixed"><parent link="l3"/><child link="tool"/>
    <limit effort="1" velocity="9"/></joint>
</robot>
"""


def test_urdf_limit_velocity(tmp_path):
    p = tmp_path / "two.urdf"
    p.write_text(URDF)
    robot = ftqp.load_robot(p)
    assert robot.joint_names == ["j1", "j2", "j3"]
    np.testing.assert_array_equal(robot.velocity_limit, [1.25, np.inf, 0.3])  # continuous j2: none given


def test_example_robot_data_panda_urdf_limits():
    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data not installed")
    robot = ftqp.load_robot("example-robot-data:panda")
    arm = [robot.joint_names.index(f"panda_joint{i}") for i in range(1, 8)]
    np.testing.assert_array_equal(robot.velocity_limit[arm], FRANKA)


def _mjcf(extra: str, actuators: str = "") -> str:
    return f"""<mujoco><worldbody>
      <body name="a"><joint name="j1" axis="0 0 1"/><geom size="0.1" mass="1" pos="0.5 0 0"/>
        <body name="b" pos="1 0 0"><joint name="j2" axis="0 0 1"/><geom size="0.1" mass="1" pos="0.5 0 0"/>
          <site name="ee" pos="1 0 0"/></body></body></worldbody>
      <actuator>{actuators}</actuator>{extra}</mujoco>"""


def test_mjcf_custom_numeric_and_velocity_actuator():
    r = robot_from_xml(_mjcf('<custom><numeric name="velocity_limit:j2" data="1.5"/></custom>'))
    np.testing.assert_array_equal(r.velocity_limit, [np.inf, 1.5])
    # a velocity actuator's ctrlrange: the smaller end; a position actuator says nothing
    acts = '<velocity joint="j1" kv="5" ctrlrange="-2 3"/><position joint="j2" kp="10" ctrlrange="-1 1"/>'
    np.testing.assert_array_equal(robot_from_xml(_mjcf("", acts)).velocity_limit, [2.0, np.inf])
    # the numeric wins over the actuator
    both = robot_from_xml(
        _mjcf(
            '<custom><numeric name="velocity_limit:j1" data="0.7"/></custom>', '<velocity joint="j1" ctrlrange="-2 2"/>'
        )
    )
    np.testing.assert_array_equal(both.velocity_limit, [0.7, np.inf])


def test_mjcf_bad_velocity_numerics_are_errors():
    with pytest.raises(RobotError, match=r"velocity_limit:j9' names no joint; joints: j1, j2"):
        robot_from_xml(_mjcf('<custom><numeric name="velocity_limit:j9" data="1"/></custom>'))
    with pytest.raises(RobotError, match="one number > 0"):
        robot_from_xml(_mjcf('<custom><numeric name="velocity_limit:j1" data="1 2"/></custom>'))
    with pytest.raises(RobotError, match="one number > 0"):
        robot_from_xml(_mjcf('<custom><numeric name="velocity_limit:j1" data="0"/></custom>'))


def test_shipped_robots_velocity_limits():
    np.testing.assert_array_equal(ftqp.load_robot(PANDA).velocity_limit, FRANKA)
    np.testing.assert_array_equal(ftqp.load_robot(ROOT / "configs/robots/k1207i.yaml").velocity_limit, np.ones(7))
    assert np.all(np.isinf(ftqp.load_robot(PLANAR).velocity_limit))  # the paper's arm: none given


def test_paper_configs_keep_their_rates():
    """The uncapped figures say so; Fig. 8 keeps its 1 rad/s."""
    for stem in ("fig5", "fig6", "fig9_min", "fig10_T6.5", "fig10_T3.25", "fig11_max"):
        assert load_config(ROOT / f"configs/{stem}.yaml").controller.rate_cap == "none", stem
    assert load_config(ROOT / "configs/fig8.yaml").controller.rate_cap == 1.0


# -- what a config's rate_cap means ---------------------------------------------------------------


def _panda_config(tmp_path: Path, name="panda.yaml", **controller) -> Path:
    cfg = {
        "robot": str(PANDA),
        "task": {
            "frame": "ee",
            "track": "position",
            "path": {"type": "line", "start": [0.5, -0.2, 0.4], "end": [0.5, 0.3, 0.4], "duration": 0.2},
        },
        "measure": {"kind": "torque", "weights": "identity"},
        "initial": {"search": "best", "samples": 8},
        "controller": controller,
        "plots": {"enabled": False},
    }
    p = tmp_path / name
    p.write_text(yaml.safe_dump(cfg))
    return p


def test_absent_rate_cap_means_the_models_limits(tmp_path):
    s = build(load_config(_panda_config(tmp_path)))
    assert s.rate_cap_source == "model" and s.params.rate_cap == tuple(FRANKA)
    np.testing.assert_array_equal(s.rate_caps, FRANKA)
    q = s.q0.copy()
    qp = s.controller.build(q, 0.0)
    # far from the joint limits the QP box is the velocity limits themselves
    far = (q - s.robot.lower > 0.1) & (s.robot.upper - q > 0.1)
    assert far.sum() >= 4
    np.testing.assert_array_equal(qp.ub[far], np.array(FRANKA)[far])
    np.testing.assert_array_equal(qp.lb[far], -np.array(FRANKA)[far])
    assert np.all(qp.ub <= np.array(FRANKA)) and np.all(qp.lb >= -np.array(FRANKA))


def test_none_disables_and_a_number_caps_every_joint(tmp_path):
    s = build(load_config(_panda_config(tmp_path, rate_cap="none")))
    assert s.rate_cap_source == "none" and s.rate_caps is None and s.params.rate_cap is None
    qp = s.controller.build(s.q0, 0.0)
    far = (s.q0 - s.robot.lower > 0.1) & (s.robot.upper - s.q0 > 0.1)
    assert np.all(qp.ub[far] > 5.0)  # only the joint limits: (q_max − q)/dt
    s = build(load_config(_panda_config(tmp_path, rate_cap=0.5)))
    assert s.rate_cap_source == "config" and s.params.rate_cap == 0.5
    np.testing.assert_array_equal(s.rate_caps, np.full(7, 0.5))
    np.testing.assert_array_equal(s.controller.build(s.q0, 0.0).ub[far], 0.5)


@pytest.mark.parametrize("bad", [-1.0, 0.0, "fast", ".nan"])
def test_bad_rate_cap_is_a_config_error(tmp_path, bad):
    p = _panda_config(tmp_path)
    p.write_text(p.read_text().replace("controller: {}", f"controller: {{rate_cap: {bad}}}"))
    with pytest.raises(ConfigError) as info:
        load_config(p)
    assert info.value.field == "controller.rate_cap" and str(p) in str(info.value)


def test_no_cap_known_warns_once(tmp_path, caplog):
    cfg = {
        "robot": str(PLANAR),
        "task": str(ROOT / "tasks/horizontal_line.yaml"),
        "measure": {"kind": "torque", "weights": "normalized"},
    }
    p = tmp_path / "planar.yaml"
    p.write_text(yaml.safe_dump(cfg))
    with caplog.at_level(logging.WARNING, logger="ftqp.experiment.build"):
        s = build(load_config(p))
    assert s.rate_cap_source == "unknown" and s.rate_caps is None
    hits = [r for r in caplog.records if "no joint rate cap known" in r.getMessage()]
    assert len(hits) == 1 and "planar3" in hits[0].getMessage()


def test_caps_hold_in_a_run_and_scaled_steps_degrade_it(tmp_path):
    """0.5 m in 0.2 s: far beyond the Panda's joint speeds. With the default caps every joint
    stays within its limit and the task velocity is scaled (degraded); uncapped, the rates
    exceed the limits (also degraded, saying which joint)."""
    s = ftqp.run(_panda_config(tmp_path), tmp_path / "capped", progress=False)
    assert s["rate_caps"] == FRANKA and s["rate_cap_source"] == "model" and s["velocity_limits"] == FRANKA
    header = (tmp_path / "capped/trajectory.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(tmp_path / "capped/trajectory.csv", delimiter=",", skiprows=1)
    qd = data[:, [header.index(f"qd_joint{i}") for i in range(1, 8)]]
    assert np.all(np.abs(qd) <= np.array(FRANKA) + 1e-9)
    assert s["infeasible_steps"] > 0 and s["velocity_limit_exceeded"] is None
    assert s["verdict"] in ("degraded", "failed")
    assert any("steps scaled the commanded task velocity" in r for r in s["verdict_reasons"])

    s = ftqp.run(_panda_config(tmp_path, "free.yaml", rate_cap="none"), tmp_path / "free", progress=False)
    over = s["velocity_limit_exceeded"]
    assert s["rate_caps"] is None and over is not None and over["rate"] > over["limit"]
    assert over["limit"] == FRANKA[int(over["joint"][-1]) - 1]
    assert any("exceeded the model's velocity limit" in r and over["joint"] in r for r in s["verdict_reasons"])


def test_partly_known_limits_are_recorded_as_strict_json(tmp_path):
    robot = _dh(tmp_path, [2.0, None, None])
    cfg = {
        "robot": str(robot),
        "task": str(ROOT / "tasks/horizontal_line.yaml"),
        "measure": {"kind": "torque", "weights": "normalized"},
        "plots": {"enabled": False},
    }
    p = tmp_path / "part.yaml"
    p.write_text(yaml.safe_dump(cfg))
    s = ftqp.run(p, tmp_path / "out", horizon=0.2, progress=False)

    def strict(text):
        raise ValueError(f"not strict JSON: {text}")

    on_disk = json.loads((tmp_path / "out/summary.json").read_text(), parse_constant=strict)
    assert on_disk["rate_caps"] == [2.0, None, None] and on_disk["velocity_limits"] == [2.0, None, None]
    assert on_disk["uncapped_joints"] == ["q2", "q3"] and on_disk["controller"]["rate_cap"] == [2.0, None, None]
    assert s["verdict"] == "degraded"
    assert s["verdict_reasons"] == ["no velocity limit known for joints q2, q3: they ran uncapped"]


# -- the same caps in every controller ------------------------------------------------------------------


def _controller(type_: str, rate_cap):
    robot = ftqp.load_robot(PANDA)
    task = FrameTask(robot, "ee", "position")
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.7])
    task.update(q)
    p0 = task.position()
    # 3 m/s along y: no joint-rate cap of the Panda allows it
    path = Path3([p0, p0 + np.array([0.0, 0.6, 0.0])], duration=0.2)
    terms = [MeasureTerm("torque", normalized(robot, "torque"))]
    return make_controller(robot, task, path, terms, ControllerParams(type=type_, rate_cap=rate_cap, gain=5.0)), q


@pytest.mark.parametrize("type_", ["qp", "gradient_projection", "minimum_norm"])
def test_per_joint_caps_hold_in_every_controller(type_):
    ctrl, q = _controller(type_, tuple(FRANKA))
    caps = np.array(FRANKA)
    scaled = 0
    for k in range(10):
        qd = ctrl.step(q, 0.01 * k)
        assert np.all(np.abs(qd) <= caps + 1e-9), (type_, k, qd)
        scaled += ctrl.info.infeasible
        if ctrl.info.infeasible:
            assert 0.0 <= ctrl.info.s < 1.0
        q = q + 0.01 * qd
    assert scaled > 0 and ctrl.infeasible_steps == scaled


def test_minimum_norm_scalar_cap_is_per_joint_and_gradient_projection_keeps_the_norm_cap():
    ctrl, q = _controller("minimum_norm", 1.0)
    qd = ctrl.step(q, 0.0)
    assert np.max(np.abs(qd)) == pytest.approx(1.0) and ctrl.info.s < 1.0
    # gradient projection reads one number as the Fig. 8 bound on ‖q̇‖: the particular solution
    # alone exceeds it here, so the step is J⁺v, flagged infeasible (documented behaviour)
    ctrl, q = _controller("gradient_projection", 1.0)
    qd = ctrl.step(q, 0.0)
    assert ctrl.info.infeasible and np.linalg.norm(qd) > 1.0
    # on the Fig. 8 config the norm cap holds at every step
    s = build(load_config(ROOT / "configs/fig8.yaml"))
    robot, task, path, terms = s.robot, s.arm.task, s.arm.path, s.terms
    gp = make_controller(robot, task, path, terms, ControllerParams(type="gradient_projection", rate_cap=1.0, gain=30))
    q = s.q0.copy()
    for k in range(100):
        qd = gp.step(q, 0.01 * k)
        assert np.linalg.norm(qd) <= 1.0 + 1e-9
        q = q + 0.01 * qd


def test_controller_params_rate_cap_forms():
    assert ControllerParams(rate_cap=[1.0, 2.0]).rate_cap == (1.0, 2.0)
    assert ControllerParams(rate_cap=np.array([1.0, np.inf])).rate_cap == (1.0, np.inf)
    for bad in ([1.0, np.nan], [1.0, 0.0], -1.0, np.inf, []):
        with pytest.raises(ConfigError, match=r"controller\.rate_cap"):
            ControllerParams(rate_cap=bad)
    robot = ftqp.load_robot(PANDA)
    task = FrameTask(robot, "ee", "position")
    path = Path3([[0.5, 0, 0.4], [0.5, 0.1, 0.4]], duration=1.0)
    with pytest.raises(ConfigError, match="rate_cap has 2 entries; the robot has 7 joints"):
        make_controller(robot, task, path, [], ControllerParams(rate_cap=(1.0, 2.0)))
