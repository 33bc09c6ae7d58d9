"""Robot with free (floating base) and ball joints (issue 7 §1) and ``ftqp.jointwise`` on the
general kernel (§2).

* the shipped humanoid loads floating (nq 35, nv 34), its names and address maps, keyframes;
* integrate/difference round trip; check_q refuses non-unit quaternions;
* per-dof bounds: free dofs never get a position or velocity limit;
* jointwise(robot, q, joints=arm) equals jointwise_general and central differences along
  robot.integrate; a floating URDF (inline biped; Talos when example-robot-data is there);
* base="fixed" welds; copies and pickles keep the base;
* fixed arms: ftqp.jointwise equals the retired arm kernel's numbers (recorded from commit
  8d4fb8a, tests/model/data/arm_kernel_reference.json) to 1e-12.
"""

from __future__ import annotations

import copy
import json
import pickle
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import ftqp
from ftqp.measures.general import jointwise_general
from ftqp.model.robot import QUAT_TOL
from tests.conftest import ROOT

HUMANOID = ROOT / "configs" / "robots" / "humanoid.xml"
RIGHT_ARM = [
    f"right_{j}_joint"
    for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_yaw", "wrist_pitch", "wrist_roll")
]

try:
    metadata.distribution("example-robot-data")
    HAVE_ERD = True
except metadata.PackageNotFoundError:
    HAVE_ERD = False


@pytest.fixture(scope="module")
def humanoid():
    return ftqp.load_robot(HUMANOID)


def _random_q(robot, rng):
    """A configuration: the stand keyframe moved by a random velocity (base and joints)."""
    q = robot.keyframe("stand")
    return robot.integrate(q, rng.normal(scale=0.4, size=robot.nv), 1.0)


def test_the_humanoid_loads_floating_with_its_names(humanoid):
    r = humanoid
    assert (r.base, r.nq, r.nv) == ("floating", 35, 34)
    assert len(r.joint_names) == 28 and r.joint_names[0] == "left_hip_yaw_joint"
    assert r.qpos_names[:7] == [f"floating_base_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    assert r.dof_names[:6] == [f"floating_base_{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
    assert r.qpos_names[7:] == r.joint_names and r.dof_names[6:] == r.joint_names
    assert len(r.qpos_names) == r.nq and len(r.dof_names) == r.nv
    assert (r.base_qpos, r.base_dof) == (0, 0)
    assert r.joint_qpos.tolist() == list(range(7, 35)) and r.joint_dof.tolist() == list(range(6, 34))
    # an explicit base="floating" on an MJCF with a free joint is the same robot
    assert ftqp.load_robot(HUMANOID, base="floating").nq == 35


def test_per_dof_bounds_never_limit_the_free_joint(humanoid):
    r = humanoid
    assert r.dof_lower.shape == r.dof_upper.shape == r.dof_velocity_limit.shape == (r.nv,)
    assert np.all(np.isinf(r.dof_lower[:6])) and np.all(np.isinf(r.dof_upper[:6]))
    assert np.all(np.isinf(r.dof_velocity_limit[:6]))
    np.testing.assert_array_equal(r.dof_lower[r.joint_dof], r.lower)
    np.testing.assert_array_equal(r.dof_upper[r.joint_dof], r.upper)
    assert np.all(np.isfinite(r.lower)) and np.all(np.isfinite(r.upper))  # 28 limited hinges
    # velocity limits per hinge from the custom numerics velocity_limit:<joint>
    assert r.velocity_limit.shape == (28,) and np.all(np.isfinite(r.velocity_limit))
    np.testing.assert_array_equal(r.dof_velocity_limit[r.joint_dof], r.velocity_limit)


def test_keyframes_and_their_error(humanoid):
    q = humanoid.keyframe("stand")
    assert q.shape == (35,) and q[3] == 1.0 and q[2] > 0.7
    humanoid.check_q(q)
    with pytest.raises(ftqp.InputError, match=r"no keyframe named 'sit'; keyframes: stand"):
        humanoid.keyframe("sit")
    dual = ftqp.load_robot(ROOT / "configs" / "robots" / "dual_arm.xml")
    assert dual.base == "fixed" and dual.keyframe("ready").shape == (dual.nq,)
    with pytest.raises(ftqp.InputError, match="keyframes: ready"):
        dual.keyframe("stand")


def test_integrate_and_difference_round_trip(humanoid):
    r = humanoid
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = _random_q(r, rng)
        v = rng.normal(size=r.nv)
        q2 = r.integrate(q, v, 1.0)
        assert abs(np.linalg.norm(q2[3:7]) - 1.0) < 1e-14
        np.testing.assert_allclose(r.difference(q, q2), v, rtol=0, atol=1e-12)
        # dt scales v; out= writes in place (also into q itself)
        np.testing.assert_allclose(r.difference(q, r.integrate(q, v, 0.01)), 0.01 * v, rtol=0, atol=1e-14)
        buf = q.copy()
        assert r.integrate(buf, v, 1.0, out=buf) is buf
        np.testing.assert_array_equal(buf, q2)
    with pytest.raises(ftqp.InputError, match="nv = 34"):
        r.integrate(q, np.zeros(35), 1.0)


def test_check_q_refuses_non_unit_quaternions(humanoid):
    q = humanoid.keyframe("stand")
    bad = q.copy()
    bad[3] = 1.0 + 10 * QUAT_TOL
    with pytest.raises(ftqp.InputError, match=r"quaternion of the joint 'floating_base'.*floating_base_qw.*unit"):
        humanoid.check_q(bad)
    with pytest.raises(ftqp.InputError, match="unit quaternion"):
        ftqp.jointwise(humanoid, bad)
    with pytest.raises(ftqp.InputError, match="unit quaternion"):
        ftqp.jointwise_batch(humanoid, bad[None, :])
    ok = q.copy()
    ok[3] = 1.0 + 0.5 * QUAT_TOL  # within the documented tolerance
    humanoid.check_q(ok)
    with pytest.raises(ftqp.InputError, match=r"nq = 35 entries \(floating_base_x"):
        humanoid.check_q(q[:28])


def test_jointwise_on_a_joint_subset_equals_the_general_kernel_and_fd(humanoid):
    r = humanoid
    rng = np.random.default_rng(2)
    q = _random_q(r, rng)
    jw = ftqp.jointwise(r, q, joints=RIGHT_ARM)
    ref = jointwise_general(r.model, q, RIGHT_ARM)
    assert jw.g.shape == (7,) and jw.dg.shape == (7, 34)
    np.testing.assert_allclose(jw.block, ref.block, rtol=0, atol=1e-14)
    # the base's rotation columns are non-zero (gravity turns relative to the arm)
    assert np.max(np.abs(jw.dg[:, 3:6])) > 1e-2
    # central differences along integrate, column k = d/de X(integrate(q, e e_k, 1))
    h = 1e-6
    for k in range(r.nv):
        e = np.zeros(r.nv)
        e[k] = h
        jp = ftqp.jointwise(r, r.integrate(q, e, 1.0), joints=RIGHT_ARM).copy()
        jm = ftqp.jointwise(r, r.integrate(q, -e, 1.0), joints=RIGHT_ARM).copy()
        for x, dx in (("g", "dg"), ("mii", "dmii"), ("a", "da")):
            fd = (getattr(jp, x) - getattr(jm, x)) / (2 * h)
            scale = max(np.max(np.abs(getattr(jw, dx))), 1e-3)
            assert np.max(np.abs(fd - getattr(jw, dx)[:, k])) <= 1e-6 * scale, (x, k)
    # default: every hinge; the subset's rows are the full result's rows
    full = ftqp.jointwise(r, q)
    rows = [r.joint_names.index(j) for j in RIGHT_ARM]
    np.testing.assert_allclose(full.dg[rows], jw.dg, rtol=0, atol=1e-14)
    batch = ftqp.jointwise_batch(r, np.stack([q, _random_q(r, rng)]), joints=RIGHT_ARM)
    assert batch.dg.shape == (2, 7, 34)
    np.testing.assert_allclose(batch[0].block, jw.block, rtol=0, atol=1e-14)
    with pytest.raises(ftqp.InputError, match="no hinge/slide joint named 'floating_base'"):
        ftqp.jointwise(r, q, joints=["floating_base"])


def test_at_rest_torque_is_mujocos_bias_force(humanoid):
    import mujoco

    r = humanoid
    q = _random_q(r, np.random.default_rng(3))
    jw = ftqp.jointwise(r, q)
    d = mujoco.MjData(r.model)
    d.qpos[:] = q
    mujoco.mj_forward(r.model, d)
    np.testing.assert_allclose(jw.g, d.qfrc_bias[r.joint_dof], rtol=0, atol=1e-9 * np.max(np.abs(jw.g)))


BIPED = """<robot name="biped">
  <link name="pelvis"><inertial><mass value="5"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="left_thigh"><inertial><origin xyz="0 0 -0.2"/><mass value="2"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="left_shin"><inertial><origin xyz="0 0 -0.2"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="right_thigh"><inertial><origin xyz="0 0 -0.2"/><mass value="2"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="right_shin"><inertial><origin xyz="0 0 -0.2"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="left_hip" type="revolute"><parent link="pelvis"/><child link="left_thigh"/><origin xyz="0 0.1 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="3"/></joint>
  <joint name="left_knee" type="revolute"><parent link="left_thigh"/><child link="left_shin"/><origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/><limit lower="0" upper="2" effort="10" velocity="4"/></joint>
  <joint name="right_hip" type="revolute"><parent link="pelvis"/><child link="right_thigh"/><origin xyz="0 -0.1 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="3"/></joint>
  <joint name="right_knee" type="revolute"><parent link="right_thigh"/><child link="right_shin"/><origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/><limit lower="0" upper="2" effort="10" velocity="4"/></joint>
</robot>"""


def test_a_floating_urdf_gets_a_free_joint_and_fixed_still_welds(tmp_path):
    path = tmp_path / "biped.urdf"
    path.write_text(BIPED)
    r = ftqp.load_robot(path, base="floating")
    assert (r.base, r.nq, r.nv) == ("floating", 11, 10)
    assert r.joint_names == ["left_hip", "left_knee", "right_hip", "right_knee"]
    assert r.velocity_limit.tolist() == [3.0, 4.0, 3.0, 4.0]  # URDF <limit velocity>, by joint
    q = r.integrate(r.neutral(), np.random.default_rng(4).normal(size=10), 1.0)
    jw = ftqp.jointwise(r, q)
    assert jw.dg.shape == (4, 10)
    np.testing.assert_allclose(jw.block, jointwise_general(r.model, q).block, rtol=0, atol=1e-14)
    fixed = ftqp.load_robot(path, base="fixed")
    assert (fixed.base, fixed.nq, fixed.nv, fixed.qpos_names) == ("fixed", 4, 4, fixed.joint_names)
    # the fixed robot's measures are the floating one's at the neutral base pose, without base columns
    q0 = r.neutral()
    q0[7:] = [0.3, 0.5, -0.2, 0.9]
    np.testing.assert_allclose(ftqp.jointwise(fixed, q0[7:]).g, ftqp.jointwise(r, q0).g, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ftqp.jointwise(fixed, q0[7:]).dg, ftqp.jointwise(r, q0).dg[:, 6:], rtol=0, atol=1e-12)
    # in a run config's robot: {path, base: floating} (RobotSpec), loaded by the config loader
    from ftqp.experiment.config import RobotSpec

    assert RobotSpec(path=str(path), base="floating").base == "floating"


@pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")
def test_talos_loads_floating():
    r = ftqp.load_robot("example-robot-data:talos_reduced", base="floating")
    assert (r.base, r.nq, r.nv) == ("floating", r.nv + 1, len(r.joint_names) + 6)
    assert r.qpos_names[:3] == ["floating_base_x", "floating_base_y", "floating_base_z"]
    q = r.integrate(r.neutral(), np.random.default_rng(5).normal(scale=0.2, size=r.nv), 1.0)
    arm = [j for j in r.joint_names if j.startswith("arm_right")]
    assert arm
    jw = ftqp.jointwise(r, q, joints=arm)
    np.testing.assert_allclose(jw.block, jointwise_general(r.model, q, arm).block, rtol=0, atol=1e-14)
    assert ftqp.load_robot("example-robot-data:talos_reduced", base="fixed").nq == len(r.joint_names)


def test_copies_and_pickles_keep_the_base(humanoid):
    q = _random_q(humanoid, np.random.default_rng(6))
    ref = ftqp.jointwise(humanoid, q, joints=RIGHT_ARM).copy()
    for c in (copy.deepcopy(humanoid), pickle.loads(pickle.dumps(humanoid))):
        assert (c.base, c.nq, c.nv, c.qpos_names) == ("floating", 35, 34, humanoid.qpos_names)
        np.testing.assert_array_equal(ftqp.jointwise(c, q, joints=RIGHT_ARM).block, ref.block)
    with pytest.raises(ftqp.RobotError, match="base='fixed' but the model has a free joint"):
        ftqp.Robot(humanoid.model, "h", base="fixed")


REFERENCE = Path(__file__).parent / "data" / "arm_kernel_reference.json"


@pytest.mark.parametrize("name", ["planar3", "k1207i", "panda"])
def test_fixed_arms_equal_the_retired_arm_kernel(name):
    ref = json.loads(REFERENCE.read_text())[name]
    robot = ftqp.load_robot(name)
    assert robot.base == "fixed" and robot.nq == robot.nv == len(robot.joint_names)
    for q, block in zip(ref["q"], ref["block"], strict=True):
        got = ftqp.jointwise(robot, np.array(q)).block
        np.testing.assert_allclose(got, block, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(block))))


def test_weights_on_a_joint_subset():
    from ftqp.measures.weights import weights_matrix

    panda = ftqp.load_robot("panda")
    full = np.diag(weights_matrix(panda, "normalized"))
    sub = weights_matrix(panda, "normalized", joints=["joint2", "joint4"])
    w = full[[1, 3]]
    np.testing.assert_allclose(sub, np.diag(w / w.max()), rtol=1e-12)
    np.testing.assert_array_equal(weights_matrix(panda, "normalized", joints=panda.joint_names), np.diag(full))
    assert weights_matrix(panda, {"focus": ["joint4"]}, joints=["joint2", "joint4"]).tolist() == [[0, 0], [0, 1]]
    assert weights_matrix(panda, [1, 2], joints=["joint2", "joint4"]).tolist() == [[1, 0], [0, 2]]
    with pytest.raises(ftqp.WeightsError, match=r"focus: joints \['joint1'\] are not measured"):
        weights_matrix(panda, {"focus": ["joint1"]}, joints=["joint2", "joint4"])
    with pytest.raises(ftqp.WeightsError, match="2×2"):
        weights_matrix(panda, np.eye(3), joints=["joint2", "joint4"])


def test_normalized_weights_on_a_floating_base_use_the_base_fixed_at_qpos0(tmp_path):
    from ftqp.measures.weights import weights_matrix

    path = tmp_path / "biped.urdf"
    path.write_text(BIPED)
    r = ftqp.load_robot(path, base="floating")
    fixed = ftqp.load_robot(path, base="fixed")
    legs = ["left_hip", "left_knee"]
    W = weights_matrix(r, "normalized", joints=legs)
    np.testing.assert_allclose(W, weights_matrix(fixed, "normalized", joints=legs), rtol=1e-12)
    assert W.shape == (2, 2) and W.max() == 1.0
    assert weights_matrix(r, "identity").shape == (4, 4)  # default: every hinge
