"""Bad input gets a clear error naming the file and the field; the CLI never ends in a traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp
from ftqp.cli.main import main
from ftqp.measures.weights import check_weights, focus, normalized, weights_matrix
from tests.conftest import PLANAR


def _planar_dict() -> dict:
    return yaml.safe_load(PLANAR.read_text())


def _write(tmp_path: Path, data, name="robot.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _expect(tmp_path, data, field: str | None, *words: str):
    path = _write(tmp_path, data)
    with pytest.raises(ftqp.ConfigError) as info:
        ftqp.load_robot(path)
    msg = str(info.value)
    assert str(path) in msg
    if field is not None:
        assert info.value.field == field, msg
        assert f"'{field}'" in msg
    for w in words:
        assert w in msg, msg
    return msg


def test_malformed_yaml_names_file_and_line(tmp_path):
    _expect(tmp_path, "name: x\njoints: [\n  - {a: 1\n", None, "not valid YAML", "line")


def test_not_a_mapping(tmp_path):
    _expect(tmp_path, "- 1\n- 2\n", None, "mapping")


def test_unknown_top_level_key_lists_allowed(tmp_path):
    d = _planar_dict()
    d["gravityy"] = [0, 0, -9.81]
    _expect(tmp_path, d, "gravityy", "unknown key", "gravity", "joints")


def test_unknown_joint_key_lists_allowed(tmp_path):
    d = _planar_dict()
    d["joints"][1]["lenght"] = 1.0
    _expect(tmp_path, d, "joints.1.lenght", "unknown key", "alpha", "theta", "limits")


def test_unknown_link_key(tmp_path):
    d = _planar_dict()
    d["joints"][0]["link"]["centre"] = [0, 0, 0]
    _expect(tmp_path, d, "joints.0.link.centre", "unknown key", "mass", "com", "inertia")


def test_missing_mass(tmp_path):
    d = _planar_dict()
    del d["joints"][2]["link"]["mass"]
    _expect(tmp_path, d, "joints.2.link.mass", "missing")


def test_negative_mass(tmp_path):
    d = _planar_dict()
    d["joints"][0]["link"]["mass"] = -1.0
    _expect(tmp_path, d, "joints.0.link.mass", "greater than 0")


def test_non_physical_inertia(tmp_path):
    d = _planar_dict()
    d["joints"][1]["link"]["inertia"] = [0.01, 0.01, 1.0, 0, 0, 0]  # 0.01 + 0.01 < 1
    _expect(tmp_path, d, "joints.1.link.inertia", "triangle inequality")
    d["joints"][1]["link"]["inertia"] = [1.0, 1.0, 1.0, 2.0, 0, 0]  # indefinite
    _expect(tmp_path, d, "joints.1.link.inertia", "positive semidefinite")


def test_bad_joint_type_lists_allowed(tmp_path):
    d = _planar_dict()
    d["joints"][0]["type"] = "spherical"
    _expect(tmp_path, d, "joints.0.type", "revolute", "prismatic")


def test_bad_limits(tmp_path):
    d = _planar_dict()
    d["joints"][0]["limits"] = [1.0, -1.0]
    _expect(tmp_path, d, "joints.0.limits", "lower < upper")


def test_duplicate_joint_names(tmp_path):
    d = _planar_dict()
    d["joints"][1]["name"] = "q1"
    _expect(tmp_path, d, None, "unique", "q1")


def test_missing_file_and_unknown_suffix(tmp_path):
    with pytest.raises(ftqp.ConfigError, match="does not exist"):
        ftqp.load_robot(tmp_path / "nope.yaml")
    p = _write(tmp_path, "x", "robot.txt")
    with pytest.raises(ftqp.ConfigError, match=r"\.yaml.*\.xml.*\.urdf"):
        ftqp.load_robot(p)


def test_broken_mjcf_names_file(tmp_path):
    p = _write(tmp_path, "<mujoco><worldbody><body><joint type='hinge'/></body></worldbody>", "r.xml")
    with pytest.raises(ftqp.ConfigError, match=str(p)):
        ftqp.load_robot(p)


def test_a_ball_joint_loads_and_a_robot_of_only_ball_joints_is_refused(tmp_path):
    xml = """<mujoco><worldbody><body name="b"><joint name="shoulder" type="ball"/>
    <inertial pos="0 0 -0.5" mass="1" diaginertia="0.1 0.1 0.1"/></body></worldbody></mujoco>"""
    with pytest.raises(ftqp.RobotError, match="no hinge or slide joint"):
        ftqp.load_robot(_write(tmp_path, xml, "ball.xml"))
    elbow = xml.replace(
        "</body></worldbody>",
        '<body pos="0 0 -1"><joint name="elbow" axis="0 1 0"/><inertial pos="0 0 -0.5" mass="1" '
        'diaginertia="0.1 0.1 0.1"/></body></body></worldbody>',
    )
    robot = ftqp.load_robot(_write(tmp_path, elbow, "arm.xml"))
    assert (robot.nq, robot.nv, robot.base) == (5, 4, "fixed")
    assert robot.qpos_names == ["shoulder_qw", "shoulder_qx", "shoulder_qy", "shoulder_qz", "elbow"]
    assert robot.dof_names == ["shoulder_wx", "shoulder_wy", "shoulder_wz", "elbow"]
    assert robot.joint_names == ["elbow"] and robot.joint_qpos.tolist() == [4] and robot.joint_dof.tolist() == [3]


def test_urdf_with_missing_meshes_loads(tmp_path):
    urdf = """<robot name="two">
      <link name="base"/>
      <link name="l1"><inertial><origin xyz="0 0 0.2"/><mass value="2"/>
        <inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
        <visual><geometry><mesh filename="package://nowhere/l1.stl"/></geometry></visual>
        <collision><geometry><mesh filename="package://nowhere/l1.stl"/></geometry></collision></link>
      <link name="l2"><inertial><origin xyz="0.1 0 0.1"/><mass value="1"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
        <visual><geometry><mesh filename="meshes/missing.dae"/></geometry></visual></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
        <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
      <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/>
        <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.3" effort="1" velocity="1"/></joint>
    </robot>"""
    robot = ftqp.load_robot(_write(tmp_path, urdf, "two.urdf"))
    assert robot.joint_names == ["j1", "j2"]
    np.testing.assert_allclose(robot.lower, [-2.0, -0.1])
    jw = ftqp.jointwise(robot, [0.3, 0.1])
    # slide j2 along x: g = M2 z·ĝ with z horizontal at q1=0.3 tilted: nonzero; revolute: finite
    assert np.all(np.isfinite(jw.g)) and abs(jw.g[1]) > 0


@pytest.fixture(scope="module")
def planar():
    return ftqp.load_robot(PLANAR)


def test_q_wrong_length_or_nan(planar):
    with pytest.raises(ftqp.InputError, match=r"3 entries.*q1, q2, q3"):
        ftqp.jointwise(planar, [0.1, 0.2])
    with pytest.raises(ftqp.InputError, match=r"non-finite.*q2"):
        ftqp.jointwise(planar, [0.1, np.nan, 0.2])
    with pytest.raises(ftqp.InputError, match="non-finite"):
        ftqp.jointwise(planar, np.array([0.1, 0.2, np.inf]))  # the fast path checks too
    with pytest.raises(ftqp.InputError, match="shape"):
        ftqp.jointwise_batch(planar, np.zeros((4, 2)))


def test_weights_errors(planar):
    with pytest.raises(ftqp.WeightsError, match=r"3×3"):
        check_weights(np.eye(2), 3)
    with pytest.raises(ftqp.WeightsError, match="symmetric"):
        check_weights([[1, 2, 0], [0, 1, 0], [0, 0, 1]], 3)
    with pytest.raises(ftqp.WeightsError, match="positive semidefinite"):
        check_weights(np.diag([1.0, -1.0, 1.0]), 3)
    with pytest.raises(ftqp.WeightsError, match=r"unknown joint 'q9'.*q1, q2, q3"):
        focus(planar, ["q9"])
    with pytest.raises(ftqp.WeightsError, match="unknown weights preset"):
        weights_matrix(planar, "normalised")
    with pytest.raises(ftqp.WeightsError, match="unknown measure kind"):
        weights_matrix(planar, "identity", kind="jerk")


def test_eq46_normalized_weights(planar):
    """τ_max found numerically over the joint ranges gives eq 46: diag(1/81, 1/16, 1)."""
    np.testing.assert_allclose(np.diag(normalized(planar, "torque")), [1 / 81, 1 / 16, 1.0], rtol=1e-9)
    W = normalized(planar, "torque")
    assert np.count_nonzero(W - np.diag(np.diag(W))) == 0


def test_eq47_focus_and_criterion_gradient(planar):
    W = weights_matrix(planar, {"focus": ["q2"]})
    np.testing.assert_array_equal(W, np.diag([0.0, 1.0, 0.0]))
    from ftqp.measures.weights import criterion

    q = np.array([0.3, -1.1, 0.4])
    jw = ftqp.jointwise(planar, q)
    f, grad = criterion(jw.g, jw.dg, W)
    assert f == pytest.approx(jw.g[1] ** 2, rel=1e-14)
    np.testing.assert_allclose(grad, 2 * jw.g[1] * jw.dg[1], rtol=1e-13)


# ---- CLI ---------------------------------------------------------------------------------------


def test_cli_measure_table_and_json(capsys):
    assert main(["measure", str(PLANAR), "--q", "0,0,0"]) == 0
    assert "q1" in capsys.readouterr().out
    assert main(["measure", str(PLANAR), "--q", "-0.3,0.2,-0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("g", "dg", "mii", "dmii", "a", "da", "swing", "dswing"):
        assert key in out
    assert np.array(out["dg"]).shape == (3, 3)
    np.testing.assert_allclose(out["g"], ftqp.jointwise(ftqp.load_robot(PLANAR), [-0.3, 0.2, -0.5]).g)


@pytest.mark.parametrize(
    "argv, words",
    [
        (["measure", "missing.yaml", "--q", "0"], ["missing.yaml", "does not exist"]),
        (["measure", str(PLANAR), "--q", "0,0"], ["3 entries"]),
        (["measure", str(PLANAR), "--q", "a,b,c"], ["comma-separated numbers"]),
        (["measure", str(PLANAR), "--q", "0,nan,0"], ["non-finite"]),
        (["measure", str(PLANAR), "--q", "0,0,0", "--weights", "focus:q7"], ["unknown joint 'q7'"]),
    ],
)
def test_cli_errors_are_one_clear_line(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.startswith("error:")
    for w in words:
        assert w in err


def test_cli_process_never_prints_a_traceback(tmp_path):
    bad = _write(tmp_path, "name: [unclosed\n")
    proc = subprocess.run(
        [sys.executable, "-m", "ftqp.cli.main", "measure", str(bad), "--q", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and str(bad) in proc.stderr
