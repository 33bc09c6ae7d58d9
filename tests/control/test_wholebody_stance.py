"""A measured joint must not carry a contact (issue 7 §2; math.md, general dofs §7): the whole-body
controller and a ``tasks:`` config refuse a fault measure on a stance leg, naming the joint and
the contact, and accept the arms with the feet held."""

import copy

import mujoco
import numpy as np
import pytest

from ftqp.control.state import WholeBodyModel
from ftqp.control.tasks import ContactTask, FrameTask
from ftqp.control.wholebody import WholeBodyController, WholeBodyMeasure, WholeBodyParams
from ftqp.errors import ConfigError, InputError
from ftqp.experiment.build import build
from ftqp.experiment.config import parse_config
from ftqp.schema import read_yaml
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"
ROBOTS = CONFIGS / "robots"


def _ctrl(wb, joints, contacts=("left_foot", "right_foot")):
    tasks = [ContactTask(f"c_{f}", f) for f in contacts] + [FrameTask("reach", "right_hand", hard=True)]
    W = np.eye(len(joints) if joints is not None else len(wb.joint_names))
    m = [WholeBodyMeasure("torque", W, None if joints is None else tuple(joints))]
    return WholeBodyController(wb, tasks, m, WholeBodyParams(solver="daqp"))


def test_controller_refuses_a_measured_stance_leg():
    wb = WholeBodyModel(mujoco.MjModel.from_xml_path(str(ROBOTS / "humanoid.xml")))
    arm = [n for n in wb.joint_names if n.startswith(("right_shoulder", "right_elbow", "right_wrist"))]
    assert len(arm) == 7
    _ctrl(wb, arm)  # the arm with both feet held: fine
    with pytest.raises(InputError, match="'left_knee_joint' moves site 'left_foot'"):
        _ctrl(wb, [*arm, "left_knee_joint"])
    with pytest.raises(InputError, match="hard contact"):
        _ctrl(wb, None)  # every joint, legs included
    _ctrl(wb, ["left_knee_joint"], contacts=("right_foot",))  # the free (swing) leg: fine
    # minimum_norm reports f on the same joints: refused alike
    with pytest.raises(InputError, match="left_knee_joint"):
        WholeBodyController(
            wb,
            [ContactTask("c", "left_foot")],
            [WholeBodyMeasure("torque", np.eye(1), ("left_knee_joint",))],
            WholeBodyParams(type="minimum_norm"),
        )


def test_config_names_the_measure_joints_field():
    raw = read_yaml(CONFIGS / "humanoid_reach.yaml", "run config")
    raw["robot"]["path"] = str(ROBOTS / "humanoid.xml")
    bad = copy.deepcopy(raw)
    bad["measure"]["joints"] = [*raw["measure"]["joints"], "right_ankle_roll_joint"]
    with pytest.raises(ConfigError) as ei:
        build(parse_config(bad, CONFIGS / "x.yaml", CONFIGS))
    assert ei.value.field == "measure.joints"
    assert "right_ankle_roll_joint" in str(ei.value) and "right_foot" in str(ei.value)
    many = copy.deepcopy(raw)
    many["measure"] = [raw["measure"], {**raw["measure"], "joints": ["left_hip_pitch_joint"]}]
    with pytest.raises(ConfigError) as ei:
        build(parse_config(many, CONFIGS / "x.yaml", CONFIGS))
    assert ei.value.field == "measure.1.joints" and "left_hip_pitch_joint" in str(ei.value)
