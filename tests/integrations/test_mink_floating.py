"""FaultToleranceTask on floating mink models: the measures of an arm taken on the whole tree.

The truth used here is MuJoCo's own: at rest the torque measure g of the measured joints is
``qfrc_bias`` at their dofs, and the Jacobian's columns are central differences along mink's
``Configuration.integrate`` (``mj_integratePos``)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import mink
import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.integrations.mink import FaultToleranceTask
from ftqp.measures.general import jointwise_general
from ftqp.model.urdf import _strip_urdf_meshes, example_robot_data_urdf
from tests.conftest import ROOT

HUMANOID = ROOT / "configs/robots/humanoid.xml"
ARM = [
    f"left_{n}_joint"
    for n in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_yaw", "wrist_pitch", "wrist_roll")
]
G1_ARM = [
    f"left_{n}_joint"
    for n in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw")
]


def _welded_arm(spec: mujoco.MjSpec, keep: list[str], name: str) -> ftqp.Robot:
    """The fixed-base ftqp robot of the joints `keep` (every other joint, the free one included, welded)."""
    for j in list(spec.joints):
        if j.name not in keep:
            spec.delete(j)
    for group in (spec.equalities, spec.actuators, spec.keys):
        for e in list(group):
            spec.delete(e)
    for n in list(spec.numerics):
        if n.name.startswith("velocity_limit:") and n.name.split(":", 1)[1] not in keep:
            spec.delete(n)
    return ftqp.Robot(spec.compile(), name)


def _humanoid():
    """(floating mink model, arm joints, welded ftqp arm, velocity limits, feet, hand, standing q)."""
    model = mujoco.MjModel.from_xml_path(str(HUMANOID))
    vmax = {}
    for i in range(model.nnumeric):
        name = model.numeric(i).name
        if name.startswith("velocity_limit:"):
            vmax[name.split(":", 1)[1]] = float(model.numeric(i).data[0])
    arm = _welded_arm(mujoco.MjSpec.from_file(str(HUMANOID)), ARM, "humanoid_left_arm")
    feet = [("left_foot", "site"), ("right_foot", "site")]
    return model, ARM, arm, vmax, feet, ("left_hand", "site"), model.key("stand").qpos.copy()


def _g1():
    """The same for example-robot-data's G1 (29 dof), meshes stripped, a free joint at the pelvis."""
    try:
        urdf = example_robot_data_urdf("g1_29dof_rev_1_0")
    except ftqp.ConfigError:
        pytest.skip("example-robot-data is not installed")
    text = _strip_urdf_meshes(urdf.read_text())
    spec = mujoco.MjSpec.from_string(text)
    spec.worldbody.first_body().add_freejoint()
    model = spec.compile()
    arm = _welded_arm(mujoco.MjSpec.from_string(text), G1_ARM, "g1_left_arm")
    vmax = {
        j.get("name"): float(j.find("limit").get("velocity"))
        for j in ET.parse(urdf).getroot().iter("joint")
        if j.get("type") in ("revolute", "continuous") and j.find("limit") is not None
    }
    q = model.qpos0.copy()
    q[2] = 0.78
    adr = {model.joint(j).name: model.jnt_qposadr[j] for j in range(model.njnt)}
    for side in ("left", "right"):  # knees bent, as standing
        q[adr[f"{side}_hip_pitch_joint"]], q[adr[f"{side}_knee_joint"]] = -0.3, 0.6
        q[adr[f"{side}_ankle_pitch_joint"]] = -0.3
    q[adr["left_shoulder_pitch_joint"]], q[adr["left_shoulder_roll_joint"]] = -0.4, 0.3
    q[adr["left_elbow_joint"]] = 0.3
    feet = [("left_ankle_roll_link", "body"), ("right_ankle_roll_link", "body")]
    return model, G1_ARM, arm, vmax, feet, ("left_wrist_yaw_link", "body"), q


MODELS = {"humanoid": _humanoid, "g1": _g1}


def _true_g(model: mujoco.MjModel, q: np.ndarray, joints: list[str]) -> np.ndarray:
    """Gravity torques of the joints at rest: MuJoCo's qfrc_bias at their dofs (the whole tree)."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    return np.array([data.qfrc_bias[model.jnt_dofadr[model.joint(j).id]] for j in joints])


def _rolled(q: np.ndarray, angle: float = 0.3) -> np.ndarray:
    q = q.copy()
    q[3:7] = [np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0]  # pelvis rolled about world x
    return q


def _tilt_deg(conf: mink.Configuration) -> float:
    R = conf.get_transform_frame_to_world("pelvis", "body").rotation().as_matrix()
    return float(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))


def _tasks(model, arm, joints, W):
    """The task built three ways: from the welded ftqp arm, from the MjModel, from a Configuration."""
    return [
        FaultToleranceTask(arm, "torque", W),
        FaultToleranceTask(model, "torque", W, joints=joints),
        FaultToleranceTask(mink.Configuration(model), "torque", W, joints=joints),
    ]


@pytest.mark.parametrize("which", list(MODELS))
def test_error_and_jacobian_are_the_whole_trees(which):
    """e, J (all nv columns, the base's included) equal jointwise_general, and J equals central
    differences of e along mink's own Configuration.integrate (mj_integratePos) to 1e-6."""
    model, joints, arm, _, _, _, q_stand = MODELS[which]()
    rng = np.random.default_rng(7)
    W = np.diag(rng.uniform(0.5, 2.0, len(joints)))
    for q in (q_stand, _rolled(q_stand), _rolled(q_stand, -0.7)):
        conf = mink.Configuration(model)
        conf.update(q)
        ref = jointwise_general(model, q, joints)
        for task in _tasks(model, arm, joints, W):
            e, J = task.compute_error(conf), task.compute_jacobian(conf)
            assert J.shape == (len(joints), model.nv)
            np.testing.assert_allclose(e, task.W_half @ ref.g, rtol=1e-12, atol=1e-12 * np.abs(e).max())
            np.testing.assert_allclose(J, task.W_half @ ref.dg, rtol=1e-12, atol=1e-12 * np.abs(J).max())
            np.testing.assert_allclose(task.criterion(conf), ref.g @ W @ ref.g, rtol=1e-12)
        task = _tasks(model, arm, joints, W)[1]
        probe = mink.Configuration(model)
        fd = np.zeros_like(J)
        h = 1e-6
        for k in range(model.nv):
            dv = np.zeros(model.nv)
            dv[k] = h
            probe.update(conf.integrate(dv, 1.0))
            ep = task.compute_error(probe)
            probe.update(conf.integrate(-dv, 1.0))
            fd[:, k] = (ep - task.compute_error(probe)) / (2 * h)
        assert np.abs(fd - J).max() <= 1e-6 * np.abs(J).max()
        base = np.abs(J[:, 3:6]).max()
        assert base > 0.1 * np.abs(J).max()  # the base's rotations turn gravity relative to the arm
        assert np.abs(J[:, 0:3]).max() <= 1e-9 * np.abs(J).max()  # its translations do not


@pytest.mark.parametrize("which", list(MODELS))
def test_rolled_pelvis_gives_the_true_arm_value(which):
    """With the pelvis rolled 0.3 rad, f is the arm's true value (MuJoCo's qfrc_bias), not the
    upright one the fixed-base arm would report."""
    model, joints, arm, _, _, _, q = MODELS[which]()
    W = np.eye(len(joints))
    qr = _rolled(q)
    g_up, g_rolled = _true_g(model, q, joints), _true_g(model, qr, joints)
    assert abs(g_rolled @ g_rolled - g_up @ g_up) > 0.05 * (g_up @ g_up)  # the roll matters
    conf = mink.Configuration(model)
    conf.update(qr)
    for task in _tasks(model, arm, joints, W):
        assert task.criterion(conf) == pytest.approx(float(g_rolled @ g_rolled), rel=1e-9)


@pytest.mark.parametrize("which", list(MODELS))
def test_closed_loop_lowers_the_true_measure_with_feet_and_hand_held(which):
    """100 mink.solve_ik steps: both feet and the hand as equality constraints, ConfigurationLimit,
    VelocityLimit (the model's limits, capped at 3 rad/s: with the G1 motor limits of 20-37 rad/s the
    first step is 0.28 rad and its linearisation moves a foot 1.1 mm), the fault task and a soft
    upright-pelvis orientation task:
    the true f (qfrc_bias) falls at every step to a fraction of its start, the feet and hand hold
    (< 1e-3 m), no rate exceeds its limit and the pelvis stays within 2° of upright."""
    model, joints, arm, vmax, feet, hand, q = MODELS[which]()
    names = {model.joint(j).name for j in range(model.njnt)}
    vmax = {j: min(v, 3.0) for j, v in vmax.items() if j in names}
    W = np.eye(len(joints))
    conf = mink.Configuration(model)
    conf.update(q)
    fault = FaultToleranceTask(arm, "torque", W)
    upright = mink.FrameTask("pelvis", "body", position_cost=0.0, orientation_cost=3.0)
    held = [mink.FrameTask(n, t, position_cost=1.0, orientation_cost=1.0) for n, t in [*feet, hand]]
    for t in [upright, *held]:
        t.set_target_from_configuration(conf)
    start = [conf.get_transform_frame_to_world(n, t).translation().copy() for n, t in [*feet, hand]]
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, vmax)]
    vadr = [model.jnt_dofadr[model.joint(j).id] for j in vmax]
    limit = np.array(list(vmax.values()))
    g0 = _true_g(model, conf.q, joints)
    fs = [float(g0 @ g0)]
    dt = 0.01
    for _ in range(100):
        v = mink.solve_ik(conf, [fault, upright], dt, "daqp", limits=limits, constraints=held)
        assert np.all(np.abs(v[vadr]) <= limit * (1 + 1e-9))
        conf.integrate_inplace(v, dt)
        g = _true_g(model, conf.q, joints)
        fs.append(float(g @ g))
        for (n, t), p in zip([*feet, hand], start, strict=True):
            assert np.linalg.norm(conf.get_transform_frame_to_world(n, t).translation() - p) < 1e-3
    assert fault.criterion(conf) == pytest.approx(fs[-1], rel=1e-9)
    assert np.all(np.diff(fs) <= 1e-9 * fs[0])
    assert fs[-1] < 0.2 * fs[0]
    assert _tilt_deg(conf) < 2.0


def test_inputs_refused():
    model = mujoco.MjModel.from_xml_path(str(HUMANOID))
    with pytest.raises(ftqp.InputError, match="no joint 'nope'"):
        FaultToleranceTask(model, "torque", np.eye(1), joints=["nope"])
    with pytest.raises(ftqp.InputError):  # W must match the joints
        FaultToleranceTask(model, "torque", np.eye(3), joints=ARM)
    free = model.joint(0).name
    task = FaultToleranceTask(model, "torque", np.eye(1), joints=[free])
    conf = mink.Configuration(model)
    with pytest.raises(ftqp.InputError, match="only hinge and slide"):
        task.compute_error(conf)
    with pytest.raises(ftqp.InputError, match="expected an ftqp Robot"):
        FaultToleranceTask("humanoid", "torque", np.eye(7))
    every = FaultToleranceTask(model, "torque", np.eye(model.njnt - 1))  # default: every hinge
    assert every.joint_names == [model.joint(j).name for j in range(1, model.njnt)]
    assert every.compute_jacobian(conf).shape == (model.njnt - 1, model.nv)


def test_mink_page_floating_snippet(monkeypatch, tmp_path):
    """The mink guide page's second FaultToleranceTask block (after the first, as a reader runs them): the feet and hand
    hold, the true f of the arm falls to a fraction, the pelvis stays within 1° of upright."""
    section = (ROOT / "docs/guide/mink.md").read_text()  # the mink guide page (was the README's Python section)
    blocks = [b for b in re.findall(r"```python\n(.*?)```", section, re.S) if "FaultToleranceTask" in b]
    assert len(blocks) == 2 and 'resolve_robot("humanoid")' in blocks[1]
    monkeypatch.chdir(tmp_path)  # shipped names: the blocks run from any folder
    ns: dict = {}
    exec(compile(blocks[0], "docs/guide/mink.md (mink block 1)", "exec"), ns)
    model = mujoco.MjModel.from_xml_path(str(HUMANOID))
    q0 = model.key("stand").qpos.copy()
    probe = mink.Configuration(model)
    probe.update(q0)
    sites = [probe.get_transform_frame_to_world(s, "site").translation().copy() for s in ("left_foot", "right_foot")]
    exec(compile(blocks[1], "docs/guide/mink.md (mink block 2)", "exec"), ns)
    conf, arm = ns["configuration"], ns["arm"]
    g0, g1 = _true_g(model, q0, arm), _true_g(model, conf.q, arm)
    assert g1 @ g1 < 0.2 * (g0 @ g0)
    assert ns["fault"].criterion(conf) == pytest.approx(float(g1 @ g1), rel=1e-9)
    for s, p in zip(("left_foot", "right_foot"), sites, strict=True):
        assert np.linalg.norm(conf.get_transform_frame_to_world(s, "site").translation() - p) < 1e-3
    assert _tilt_deg(conf) < 1.0
