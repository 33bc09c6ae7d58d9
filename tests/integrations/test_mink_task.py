"""The measure as a mink task: the Gauss–Newton model of f inside mink.solve_ik."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mink
import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.control.selfmotion import trace
from ftqp.integrations.mink import LM_DAMPING, FaultToleranceTask
from ftqp.measures.weights import normalized
from ftqp.model.kinematics import FrameTask
from ftqp.model.urdf import _strip_urdf_meshes, example_robot_data_urdf
from tests.conftest import PANDA, ROOT


@pytest.fixture(scope="module")
def panda():
    return ftqp.load_robot(PANDA)


def test_objective_is_the_gauss_newton_model(panda):
    """mink's (H, c) of the task equal (DkᵀWDk, DkᵀWk), so mink's ½ΔqᵀHΔq + cᵀΔq is
    ½‖W½(k + DkΔq)‖² − ½f(q) = ½(f(q + Δq) − f(q)) to first order: half of f's change
    (test_objective_is_half_the_change_of_f checks it against finite differences)."""
    W = normalized(panda, "torque")
    task = FaultToleranceTask(panda, "torque", W, lm_damping=0.0)
    conf = mink.Configuration(panda.model)
    q = np.array([0.3, -0.4, 0.2, -2.1, 0.1, 1.7, 0.5])
    conf.update(q)
    H, c = task.compute_qp_objective(conf)
    jw = ftqp.jointwise(panda, q)
    np.testing.assert_allclose(H, jw.dg.T @ W @ jw.dg, rtol=1e-12, atol=1e-12 * np.abs(H).max())
    np.testing.assert_allclose(c, jw.dg.T @ W @ jw.g, rtol=1e-12, atol=1e-12 * np.abs(c).max())
    assert task.criterion(conf) == pytest.approx(float(jw.g @ W @ jw.g), rel=1e-12)


def test_objective_is_half_the_change_of_f(panda):
    """Against central differences of f itself (task.criterion at q ± εd, nothing from H or c):
    the linear term of mink's objective is half of f's directional derivative, cᵀd = ½ ∇f·d, in
    random directions; and the whole objective at Δq = hd is ½(f(q + hd) − f(q)) up to O(h²)."""
    W = normalized(panda, "torque")
    task = FaultToleranceTask(panda, "torque", W, lm_damping=0.0)
    conf = mink.Configuration(panda.model)
    q = np.array([0.3, -0.4, 0.2, -2.1, 0.1, 1.7, 0.5])
    conf.update(q)
    H, c = task.compute_qp_objective(conf)

    def f(x):
        conf.update(x)
        return task.criterion(conf)

    f0, eps = f(q), 1e-6
    for d in np.random.default_rng(3).standard_normal((4, 7)):
        d /= np.linalg.norm(d)
        slope = (f(q + eps * d) - f(q - eps * d)) / (2 * eps)
        assert abs(slope) > 1e-3 * f0  # a direction in which f changes
        assert c @ d == pytest.approx(0.5 * slope, rel=1e-6)
        errs = [abs(0.5 * h * h * d @ H @ d + h * c @ d - 0.5 * (f(q + h * d) - f0)) for h in (1e-2, 1e-3)]
        assert errs[1] <= 0.02 * errs[0], errs  # shrinks as h²: with the factor wrong it would as h


def test_default_damping_is_lambda_f_on_the_diagonal(panda):
    """The documented defaults: gain 1, λ = LM_DAMPING = 1, so mink's H = c²(DkᵀWDk + λ f I), c = c² DkᵀWk."""
    W = normalized(panda, "torque")
    cost = 30.0
    task = FaultToleranceTask(panda, "torque", W, cost=cost)
    assert task.gain == 1.0 and task.lm_damping == LM_DAMPING == 1.0
    conf = mink.Configuration(panda.model)
    q = np.array([0.3, -0.4, 0.2, -2.1, 0.1, 1.7, 0.5])
    conf.update(q)
    H, c = task.compute_qp_objective(conf)
    jw = ftqp.jointwise(panda, q)
    f = float(jw.g @ W @ jw.g)
    expected = cost**2 * (jw.dg.T @ W @ jw.dg + LM_DAMPING * f * np.eye(7))
    np.testing.assert_allclose(H, expected, rtol=1e-12, atol=1e-12 * np.abs(H).max())
    np.testing.assert_allclose(c, cost**2 * jw.dg.T @ W @ jw.g, rtol=1e-12, atol=1e-12 * np.abs(c).max())
    # the fault term alone never asks for more than 1/(2√λ) rad: scaling W or cost does not change it
    for scale in (1e-6, 1.0, 1e6):
        t = FaultToleranceTask(panda, "torque", scale * W, cost=cost)
        H, c = t.compute_qp_objective(conf)
        dq = np.linalg.solve(H, -c)
        assert np.linalg.norm(dq) <= 0.5 / np.sqrt(LM_DAMPING)
        np.testing.assert_allclose(dq, np.linalg.solve(expected, -(cost**2) * jw.dg.T @ W @ jw.g), rtol=1e-9)


def test_solve_ik_lowers_the_measure_while_holding_the_hand(panda):
    W = normalized(panda, "torque")
    conf = mink.Configuration(panda.model)
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    conf.update(q)
    hold = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0)
    hold.set_target_from_configuration(conf)
    fault = FaultToleranceTask(panda, "torque", W, cost=100.0)
    limits = [mink.ConfigurationLimit(panda.model)]
    f0 = fault.criterion(conf)
    dt = 0.01
    fs = []
    for _ in range(200):
        v = mink.solve_ik(conf, [fault], dt, "daqp", limits=limits, damping=1e-3, constraints=[hold])
        conf.integrate_inplace(v, dt)
        fs.append(fault.criterion(conf))
    # it walks down to the minimum of f over the self-motion that holds the hand
    task = FrameTask(panda, "ee", "pose")
    task.update(q)
    P = trace(task, task.position(), task.rotation(), q0=q, step=0.02)
    B = ftqp.jointwise_batch(panda, P)
    f_self = np.einsum("mi,ij,mj->m", B.g, W, B.g)
    assert f_self.min() < 0.8 * f0  # there is something to gain
    assert fs[-1] <= f_self.min() * (1 + 1e-3)
    assert np.all(np.diff(fs) <= 1e-12)
    assert np.linalg.norm(hold.compute_error(conf)) < 1e-3


def test_joint_names_must_exist_in_the_mink_model(panda):
    planar = ftqp.load_robot(ROOT / "configs/robots/planar3.yaml")
    task = FaultToleranceTask(planar, "torque", np.eye(3))
    conf = mink.Configuration(panda.model)
    with pytest.raises(ftqp.InputError, match="no joint 'q1'"):
        task.compute_error(conf)
    with pytest.raises(ftqp.InputError, match="W is zero"):
        FaultToleranceTask(planar, "torque", np.zeros((3, 3)))


# -- as a mink user meets it: real arms, URDF velocity limits, the hand a mink equality constraint --


def _erd_urdf(name: str) -> Path:
    try:
        return example_robot_data_urdf(name)
    except ftqp.ConfigError:
        pytest.skip("example-robot-data is not installed")


def _urdf_velocity_limits(urdf: Path) -> dict[str, float]:
    """joint name → the URDF's <limit velocity=...> (rad/s)."""
    root = ET.parse(urdf).getroot()
    return {
        j.get("name"): float(j.find("limit").get("velocity"))
        for j in root.iter("joint")
        if j.get("type") in ("revolute", "continuous", "prismatic") and j.find("limit") is not None
    }


def _arm(urdf: Path, keep) -> ftqp.Robot:
    """The ftqp robot of the joints `keep(name)` selects (the others welded) of a URDF."""
    spec = mujoco.MjSpec.from_string(_strip_urdf_meshes(urdf.read_text()))
    for j in list(spec.joints):
        if not keep(j.name):
            spec.delete(j)
    for e in list(spec.equalities):  # mimic joints of the removed fingers
        spec.delete(e)
    return ftqp.Robot(spec.compile(), urdf.stem)


class _PositionHold(mink.Task):
    """A body's world position, held as a mink equality constraint (3 rows; orientation free)."""

    def __init__(self, body: str):
        super().__init__(cost=np.ones(3))
        self.body, self.target = body, None

    def set_target_from_configuration(self, conf: mink.Configuration) -> None:
        self.target = conf.get_transform_frame_to_world(self.body, "body").translation().copy()

    def compute_error(self, conf: mink.Configuration) -> np.ndarray:
        return conf.get_transform_frame_to_world(self.body, "body").translation() - self.target

    def compute_jacobian(self, conf: mink.Configuration) -> np.ndarray:
        jac = np.zeros((3, conf.model.nv))
        mujoco.mj_jacBody(conf.model, conf.data, jac, None, conf.model.body(self.body).id)
        return jac


# (robot, arm joints, hand body, hold: 6D pose or 3D position, start of the arm joints)
REAL_ARMS = {
    "xarm7": ("xarm7", None, "link7", 6, [1.01, -0.93, 1.6, 1.57, -0.88, 0.46, -2.07]),
    "ur5": ("ur5_robot", None, "wrist_3_link", 3, [0.47, 1.01, 0.19, 1.91, 1.39, -2.19]),
    "baxter": ("baxter", "left_", "left_wrist", 6, [0.55, -0.45, 1.86, 1.87, -2.13, 1.18, -2.0]),
}


@pytest.mark.filterwarnings("ignore:.*mimic other joints")
@pytest.mark.parametrize("name", list(REAL_ARMS))
def test_real_arm_settles_with_the_hand_held(name):
    """The defaults settle: on the real model with its URDF velocity limits, ConfigurationLimit and the
    hand as an equality constraint, 300 steps come to rest, f drops, the hand holds, no rate exceeds
    its limit (with lm_damping=0 these starts chatter at the velocity limit to the end)."""
    erd_name, prefix, hand_body, hold_dims, q_arm = REAL_ARMS[name]
    urdf = _erd_urdf(erd_name)
    model = ftqp.load_robot(urdf).model  # the whole robot (Baxter: both arms, head, grippers)
    arm = _arm(urdf, lambda j: j.startswith(prefix)) if prefix else ftqp.load_robot(urdf)
    names = {model.joint(j).name for j in range(model.njnt)}  # mimic fingers are welded by load_robot
    vmax = {j: v for j, v in _urdf_velocity_limits(urdf).items() if j in names}
    conf = mink.Configuration(model)
    q = conf.q.copy()
    qadr = [model.jnt_qposadr[model.joint(j).id] for j in arm.joint_names]
    vadr = [model.jnt_dofadr[model.joint(j).id] for j in arm.joint_names]
    q[qadr] = q_arm
    conf.update(q)
    if hold_dims == 6:
        hand = mink.FrameTask(hand_body, "body", position_cost=1.0, orientation_cost=1.0)
    else:  # UR5: 6 joints, no redundancy for a 6D hand
        hand = _PositionHold(hand_body)
    hand.set_target_from_configuration(conf)
    start = conf.get_transform_frame_to_world(hand_body, "body")
    fault = FaultToleranceTask(arm, "torque", np.eye(arm.nq), cost=100.0)  # defaults: gain, lm_damping
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, vmax)]
    limit = np.array([vmax[j] for j in arm.joint_names])
    f0 = fault.criterion(conf)
    dt = 0.01
    rates = []
    for _ in range(300):
        v = mink.solve_ik(conf, [fault], dt, "daqp", limits=limits, constraints=[hand])
        conf.integrate_inplace(v, dt)
        assert np.all(np.abs(v[vadr]) <= limit * (1 + 1e-9))
        now = conf.get_transform_frame_to_world(hand_body, "body")
        assert np.linalg.norm(now.translation() - start.translation()) < 1e-3  # m
        if hold_dims == 6:
            assert np.linalg.norm((start.rotation().inverse() @ now.rotation()).log()) < 1e-3  # rad
        rates.append(np.linalg.norm(v))
    assert max(rates[-20:]) < 1e-3  # at rest (rad/s)
    assert max(rates) > 1.0  # it did move
    assert fault.criterion(conf) < 0.95 * f0


def test_mink_page_snippet_runs_and_settles(monkeypatch, tmp_path):
    """The mink guide page's first FaultToleranceTask block, run verbatim: no NoSolutionFound, rates within the limits, the hand
    held, f lower, the arm at rest at the end."""
    section = (ROOT / "docs/guide/mink.md").read_text()  # the mink guide page (was the README's Python section)
    blocks = [b for b in re.findall(r"```python\n(.*?)```", section, re.S) if "FaultToleranceTask" in b]
    assert len(blocks) == 2, "two FaultToleranceTask blocks on docs/guide/mink.md: an arm, a floating model"
    code = blocks[0]
    monkeypatch.chdir(tmp_path)  # a shipped name: the block runs from any folder
    ns: dict = {}
    steps = []
    real_solve = mink.solve_ik

    def recording_solve(configuration, *args, **kwargs):
        v = real_solve(configuration, *args, **kwargs)
        steps.append((configuration.q.copy(), v.copy()))
        return v

    monkeypatch.setattr(mink, "solve_ik", recording_solve)
    exec(compile(code, "docs/guide/mink.md (mink block)", "exec"), ns)
    conf, fault, hand, robot = ns["configuration"], ns["fault"], ns["hand"], ns["robot"]
    assert len(steps) >= 100
    limit = np.array([ns["velocity"][j] for j in robot.joint_names])
    assert all(np.all(np.abs(v) <= limit * (1 + 1e-9)) for _, v in steps)
    assert np.linalg.norm(hand.compute_error(conf)) < 1e-3
    probe = mink.Configuration(robot.model)
    probe.update(steps[0][0])
    assert fault.criterion(conf) < 0.99 * fault.criterion(probe)
    assert np.linalg.norm(steps[-1][1]) < 1e-3
