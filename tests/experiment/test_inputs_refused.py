"""Inputs refused clearly (issue 6 §5): each error names the file, the field or element, and what is
allowed; the CLI answers with exit 2 and one line, never "internal error"."""

from __future__ import annotations

import json
import os
import re
import shutil
import warnings
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp
from ftqp.cli.main import main
from ftqp.errors import ConfigError, InvalidFrame, RobotError
from ftqp.experiment.build.robot import load_config_robot
from ftqp.experiment.config import RunConfig, load_config, step_count
from ftqp.model.kinematics import FrameTask
from ftqp.model.robot import FloatingBase, robot_from_xml
from ftqp.model.urdf import urdf_base
from ftqp.schema import load_yaml_text
from tests.conftest import ROOT

HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())
AS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

INERTIA = '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'


def _link(name: str, inertia: str = INERTIA, mass: float = 1.0) -> str:
    return f'<link name="{name}"><inertial><mass value="{mass}"/><origin xyz="0 0 0.25"/>{inertia}</inertial></link>'


def _joint(name: str, parent: str, child: str, kind: str = "revolute", extra: str = "", z: float = 0.5) -> str:
    limit = '<limit lower="-1" upper="1" effort="10" velocity="2"/>' if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 {z}"/><axis xyz="0 1 0"/>{limit}{extra}</joint>'
    )


def _urdf(*parts: str, name: str = "r") -> str:
    return f'<robot name="{name}">' + "".join(parts) + "</robot>"


def _arm_urdf(extra_links: str = "", extra_joints: str = "", inertia: str = INERTIA) -> str:
    """base -> l1 -> l2 (one leaf) plus whatever is added."""
    return _urdf(
        '<link name="base"/>',
        _link("l1", inertia),
        _link("l2"),
        extra_links,
        _joint("j1", "base", "l1"),
        _joint("j2", "l1", "l2"),
        extra_joints,
    )


def _write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def _run_config(tmp_path: Path, robot, name: str = "run.yaml", **over) -> Path:
    shutil.copy(ROOT / "tasks/horizontal_line.yaml", tmp_path / "task.yaml")
    if robot is None:
        robot = str(ROOT / "configs/robots/planar3.yaml")
    raw = {"robot": robot, "task": "task.yaml", "dt": 0.01, "measure": {"kind": "torque"}, **over}
    return _write(tmp_path, name, yaml.safe_dump(raw, sort_keys=False))


def _cli_error(capsys, argv) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "internal error" not in err, err
    return " ".join(err.split())


# -- 1. duplicate keys -----------------------------------------------------------------------------


def test_duplicate_key_in_a_run_config_names_file_line_and_key(tmp_path, capsys):
    cfg = _run_config(tmp_path, None)
    text = cfg.read_text() + "dt: 0.02\n"
    cfg.write_text(text)
    line = text.splitlines().index("dt: 0.02") + 1
    with pytest.raises(ConfigError) as info:
        load_config(cfg)
    msg = str(info.value)
    assert str(cfg) in msg and f"duplicate key 'dt' at line {line}" in msg and "first given at line 3" in msg
    assert "duplicate key 'dt'" in _cli_error(capsys, ["run", str(cfg), "--out", str(tmp_path / "o")])


def test_duplicate_key_in_a_task_file_nested_mapping(tmp_path):
    task = _write(
        tmp_path,
        "task.yaml",
        "frame: ee\ntrack: [x, y]\npath:\n  type: line\n  start: [0, 0, 0]\n  end: [1, 0, 0]\n"
        "  duration: 1.0\n  duration: 2.0\n",
    )
    with pytest.raises(ConfigError, match=r"duplicate key 'duration' at line 8.*first given at line 7") as info:
        ftqp.trajectory.paths.load_task(task)
    assert str(task) in str(info.value)


def test_duplicate_key_in_a_dh_robot_flow_mapping(tmp_path):
    text = (ROOT / "configs/robots/planar3.yaml").read_text()
    text = text.replace("link: {mass: 1.0,", "link: {mass: 1.0, mass: 2.0,", 1)
    robot = _write(tmp_path, "planar.yaml", text)
    with pytest.raises(ConfigError, match=r"duplicate key 'mass'") as info:
        ftqp.load_robot(robot)
    assert str(robot) in str(info.value)


def test_unique_key_loader_keeps_yaml_merge_keys_and_distinct_keys():
    assert load_yaml_text("a: &x {k: 1, j: 2}\nb:\n  <<: *x\n  k: 3\n") == {
        "a": {"k": 1, "j": 2},
        "b": {"k": 3, "j": 2},
    }
    with pytest.raises(yaml.YAMLError, match="duplicate key 'k'"):
        load_yaml_text("a: {k: 1, k: 2}")


def test_every_yaml_reader_of_ftqp_uses_the_unique_key_loader():
    offenders = []
    for py in (ROOT / "ftqp").rglob("*.py"):
        for n, line in enumerate(py.read_text().splitlines(), 1):
            if re.search(r"yaml\.(safe_load|load|full_load|unsafe_load)\(", line) and py.name != "schema.py":
                offenders.append(f"{py.relative_to(ROOT)}:{n}")
    assert not offenders, f"YAML read without ftqp.schema.read_yaml / load_yaml_text: {offenders}"


# -- 2. folders, binary, non-UTF-8 and unreadable files ---------------------------------------------

BINARY = bytes(range(256)) * 4
LATIN1 = "name: r\u00e9sum\u00e9\n".encode("latin-1")


@pytest.mark.parametrize("content", [BINARY, LATIN1, b"name: x\x00\x00\n"], ids=["binary", "latin-1", "nul"])
@pytest.mark.parametrize("name", ["run.yaml", "task.yaml", "robot.yaml", "robot.xml", "robot.urdf"])
def test_binary_or_non_utf8_file_is_an_input_error(tmp_path, capsys, name, content):
    bad = _write(tmp_path, f"bad_{name}", content)
    if name == "run.yaml":
        argv, loader = ["run", str(bad), "--out", str(tmp_path / "o")], lambda: load_config(bad)
    elif name == "task.yaml":
        cfg = _run_config(tmp_path, None, name="cfg.yaml")
        cfg.write_text(cfg.read_text().replace("task: task.yaml", f"task: {bad}"))
        argv, loader = ["run", str(cfg), "--out", str(tmp_path / "o")], lambda: load_config(cfg)
    else:
        argv, loader = ["measure", str(bad), "--q", "0,0"], lambda: ftqp.load_robot(bad)
    with pytest.raises(ConfigError) as info:
        loader()
    assert str(bad) in str(info.value) and "not a text file" in str(info.value)
    assert "not a text file" in _cli_error(capsys, argv)


@pytest.mark.parametrize("name", ["run.yaml", "task.yaml", "robot.yaml", "robot.xml", "robot.urdf"])
def test_a_folder_is_an_input_error(tmp_path, capsys, name):
    folder = tmp_path / f"bad_{name}"
    folder.mkdir()
    if name == "run.yaml":
        argv = ["run", str(folder), "--out", str(tmp_path / "o")]
    elif name == "task.yaml":
        cfg = _run_config(tmp_path, None, name="cfg.yaml")
        cfg.write_text(cfg.read_text().replace("task: task.yaml", f"task: {folder}"))
        argv = ["run", str(cfg), "--out", str(tmp_path / "o")]
    else:
        argv = ["measure", str(folder), "--q", "0,0"]
        with pytest.raises(ConfigError, match="this is a folder"):
            ftqp.load_robot(folder)
    err = _cli_error(capsys, argv)
    assert str(folder) in err and "this is a folder" in err


def _unreadable_cases(tmp_path: Path) -> list[tuple[Path, list[str]]]:
    shutil.copy(ROOT / "configs/robots/planar3.yaml", tmp_path / "robot.yaml")
    urdf = _write(tmp_path, "robot.urdf", _arm_urdf())
    xml = _write(tmp_path, "robot.xml", (ROOT / "configs/robots/panda.xml").read_text())
    cfg = _run_config(tmp_path, str(tmp_path / "robot.yaml"))
    return [
        (cfg, ["run", str(cfg), "--out", str(tmp_path / "o")]),
        (tmp_path / "task.yaml", ["run", str(cfg), "--out", str(tmp_path / "o")]),
        (tmp_path / "robot.yaml", ["measure", str(tmp_path / "robot.yaml"), "--q", "0,0,0"]),
        (urdf, ["measure", str(urdf), "--q", "0,0"]),
        (xml, ["measure", str(xml), "--q", "0,0,0,0,0,0,0"]),
    ]


@pytest.mark.skipif(AS_ROOT, reason="root reads files whatever their permissions")
def test_unreadable_file_is_an_input_error(tmp_path, capsys):
    for path, argv in _unreadable_cases(tmp_path):
        path.chmod(0)
        try:
            err = _cli_error(capsys, argv)
        finally:
            path.chmod(0o644)
        assert str(path) in err and "cannot read" in err, err


def test_unreadable_file_is_an_input_error_simulated(tmp_path, capsys, monkeypatch):
    """The same as the chmod 000 test, for any user: reading the file raises PermissionError."""
    real = Path.read_bytes
    for path, argv in _unreadable_cases(tmp_path):
        target = path.resolve()

        def deny(self, _target=target):
            if self.resolve() == _target:
                raise PermissionError(13, "Permission denied", str(self))
            return real(self)

        monkeypatch.setattr(Path, "read_bytes", deny)
        err = _cli_error(capsys, argv)
        monkeypatch.setattr(Path, "read_bytes", real)
        assert str(path) in err and "cannot read" in err and "Permission denied" in err, err


# -- 3. dt and the step count ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("dt", "words"),
    [(1e-7, ["1e+08 steps", "at most 1e+07"]), (1e-12, ["1e+13 steps", "at most 1e+07"]), (20.0, ["0.5 steps"])],
)
def test_dt_giving_too_many_or_too_few_steps_is_refused_before_the_run(tmp_path, capsys, dt, words):
    cfg = _run_config(tmp_path, None, dt=dt)
    out = tmp_path / "out"
    err = _cli_error(capsys, ["run", str(cfg), "--out", str(out)])
    assert str(cfg) in err and "field 'dt'" in err, err
    for w in words:
        assert w in err, err
    assert not out.exists()  # refused before anything was written (or allocated)


def test_step_count():
    cfg = RunConfig.model_validate({"robot": "r.yaml", "task": "t.yaml", "dt": 0.01, "measure": {"kind": "torque"}})
    assert step_count(cfg, 10.0) == 1001
    assert step_count(cfg, 0.01) == 2
    assert step_count(cfg.model_copy(update={"dt": 1e-6}), 10.0) == 10_000_001
    with pytest.raises(ConfigError, match=r"dt = 1e-07 s gives 1e\+08 steps over the horizon of 10 s") as info:
        step_count(cfg.model_copy(update={"dt": 1e-7}), 10.0)
    assert info.value.field == "dt"
    with pytest.raises(ConfigError, match="at least one step"):
        step_count(cfg, 0.005)


# -- 4. equality constraints, mimic joints, tendons -------------------------------------------------

TWO_HINGES = """<mujoco><worldbody><body name="a"><joint name="ja" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0 0 -1" size="0.05" mass="1"/>
<body name="b" pos="0 0 -1"><joint name="jb" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0 0 -1" size="0.05" mass="1"/><site name="ee" pos="0 0 -1"/></body></body>
</worldbody>{extra}</mujoco>"""


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        ('<equality><joint name="couple" joint1="jb" joint2="ja"/></equality>', ["joint 'couple'"]),
        ('<equality><joint joint1="jb" joint2="ja"/></equality>', ["joint #0 (jb, ja)"]),
        ('<equality><weld name="w" body1="b"/></equality>', ["weld 'w'"]),
    ],
)
def test_equality_constraints_are_refused_naming_the_element(tmp_path, extra, words):
    with pytest.raises(RobotError, match="equality constraints couple joints") as info:
        robot_from_xml(TWO_HINGES.format(extra=extra))
    for w in words:
        assert w in str(info.value)
    xml = _write(tmp_path, "coupled.xml", TWO_HINGES.format(extra=extra))
    with pytest.raises(RobotError, match="<equality>"):
        ftqp.load_robot(xml)


def test_tendons_load_with_a_warning():
    xml = TWO_HINGES.format(extra='<tendon><fixed name="t1"><joint joint="ja" coef="1"/></fixed></tendon>')
    with pytest.warns(UserWarning, match=r"1 tendon\(s\) \(t1\).*ignore"):
        robot = robot_from_xml(xml)
    assert robot.joint_names == ["ja", "jb"]


def _gripper_urdf() -> str:
    """An arm whose two fingers are coupled by <mimic> (as panda.urdf), and a chained mimic."""
    return _urdf(
        '<link name="base"/>',
        _link("l1"),
        _link("hand"),
        _link("left"),
        _link("right"),
        _link("right_tip"),
        _joint("j1", "base", "l1"),
        _joint("j2", "l1", "hand"),
        _joint("finger1", "hand", "left", "prismatic", z=0.1),
        _joint("finger2", "hand", "right", "prismatic", '<mimic joint="finger1" multiplier="1" offset="0"/>', z=0.1),
        _joint("finger3", "right", "right_tip", "revolute", '<mimic joint="finger2" multiplier="2"/>', z=0.05),
    )


def test_urdf_mimic_followers_are_welded_with_a_warning(tmp_path):
    path = _write(tmp_path, "gripper.urdf", _gripper_urdf())
    with pytest.warns(UserWarning, match=r"joints finger2, finger3 mimic other joints.*not commanded and not measured"):
        robot = ftqp.load_robot(path)
    assert robot.joint_names == ["j1", "j2", "finger1"]
    assert robot.model.neq == 0
    jw = ftqp.jointwise(robot, np.array([0.3, -0.2, 0.01]))
    assert jw.g.shape == (3,) and np.all(np.isfinite(jw.g))
    # the followers' links still weigh on the arm: the same as a model with those joints fixed
    fixed = _gripper_urdf().replace('name="finger2" type="prismatic"', 'name="finger2" type="fixed"')
    fixed = fixed.replace('name="finger3" type="revolute"', 'name="finger3" type="fixed"')
    ref = ftqp.load_robot(_write(tmp_path, "fixed.urdf", fixed))
    np.testing.assert_allclose(jw.g, ftqp.jointwise(ref, np.array([0.3, -0.2, 0.01])).g, rtol=1e-12, atol=1e-12)


# -- 5. URDF compiler options ---------------------------------------------------------------------

UNBALANCED = '<inertia ixx="0.01" iyy="0.01" izz="0.05" ixy="0" ixz="0" iyz="0"/>'


def test_an_inertia_mujoco_refuses_says_which_option_fixes_it(tmp_path):
    path = _write(tmp_path, "unbalanced.urdf", _arm_urdf(inertia=UNBALANCED))
    with pytest.raises(ConfigError) as info:
        ftqp.load_robot(path)
    msg = str(info.value)
    assert str(path) in msg and "A + B >= C" in msg and "set compiler: {balanceinertia: true}" in msg
    robot = ftqp.load_robot(path, compiler={"balanceinertia": True})
    assert robot.nq == 2


def test_boundmass_reaches_mujoco(tmp_path):
    zero = '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
    text = _urdf(
        '<link name="base"/>', _link("l1"), _link("l2", zero, 0.0), _joint("j1", "base", "l1"), _joint("j2", "l1", "l2")
    )
    path = _write(tmp_path, "massless.urdf", text)
    with pytest.raises(ConfigError, match=r"boundmass: 1e-4, boundinertia: 1e-6"):
        ftqp.load_robot(path)
    robot = ftqp.load_robot(path, compiler={"boundmass": 1e-3, "boundinertia": 1e-6})
    assert robot.body_mass[-1] == pytest.approx(1e-3)


def test_fusestatic_false_keeps_fixed_links_as_frames(tmp_path):
    path = _write(tmp_path, "tool.urdf", _arm_urdf('<link name="tool"/>', _joint("jt", "l2", "tool", "fixed")))
    assert "tool" not in ftqp.load_robot(path).frame_names()
    robot = ftqp.load_robot(path, compiler={"fusestatic": False})
    assert "tool" in robot.frame_names() and robot.ee_frame == "tool"


@pytest.mark.parametrize(
    ("compiler", "field", "words"),
    [
        ({"balanceinertias": True}, "compiler.balanceinertias", ["unknown compiler option", "balanceinertia", "angle"]),
        ({"boundmass": -1}, "compiler.boundmass", ["a number >= 0"]),
        ({"boundinertia": "small"}, "compiler.boundinertia", ["a number >= 0"]),
        ({"balanceinertia": "yes"}, "compiler.balanceinertia", ["true | false"]),
        ({"angle": "degree"}, "compiler.angle", ["radian"]),
    ],
)
def test_bad_compiler_options_list_what_is_allowed(tmp_path, compiler, field, words):
    path = _write(tmp_path, "arm.urdf", _arm_urdf())
    with pytest.raises(ConfigError) as info:
        ftqp.load_robot(path, compiler=compiler)
    assert info.value.field == field and str(path) in str(info.value)
    for w in words:
        assert w in str(info.value)
    cfg = _run_config(tmp_path, {"path": str(path), "compiler": compiler})
    with pytest.raises(ConfigError) as info:
        load_config(cfg)
    assert str(cfg) in str(info.value) and info.value.field.startswith("robot.compiler")
    for w in words:
        assert w in str(info.value)


def test_compiler_options_are_for_urdf_only():
    with pytest.raises(ConfigError, match="URDF files only") as info:
        ftqp.load_robot(ROOT / "configs/robots/panda.xml", compiler={"balanceinertia": True})
    assert info.value.field == "compiler"


def test_robot_mapping_in_a_run_config(tmp_path):
    path = _write(tmp_path, "unbalanced.urdf", _arm_urdf(inertia=UNBALANCED))
    cfg = load_config(_run_config(tmp_path, {"path": "unbalanced.urdf", "compiler": {"balanceinertia": True}}))
    assert cfg.robot_path == path.resolve() and cfg.robot_options == {"compiler": {"balanceinertia": True}}
    assert load_config_robot(cfg).nq == 2
    # YAML reads 1e-4 (no dot) as a string: still a number here
    text = "robot: {path: unbalanced.urdf, compiler: {balanceinertia: true, boundmass: 1e-4, boundinertia: 1e-6}}\n"
    raw = _run_config(tmp_path, None).read_text().split("\n", 1)[1]
    cfg = load_config(_write(tmp_path, "mapping.yaml", text + raw))
    assert load_config_robot(cfg).nq == 2
    cfg = load_config(_run_config(tmp_path, {"path": "unbalanced.urdf"}))
    with pytest.raises(ConfigError, match="balanceinertia: true"):
        load_config_robot(cfg)
    with pytest.raises(ConfigError, match="unknown key; allowed keys here: path, compiler, base") as info:
        load_config(_run_config(tmp_path, {"path": "unbalanced.urdf", "fixed": True}))
    assert info.value.field == "robot.fixed"
    with pytest.raises(ConfigError) as info:
        load_config(_run_config(tmp_path, {"path": "unbalanced.urdf", "base": "welded"}))
    assert info.value.field == "robot.base" and "'fixed' or 'floating'" in str(info.value)
    with pytest.raises(ConfigError, match=r"a file path or a mapping \{path, compiler, base\}") as info:
        load_config(_run_config(tmp_path, 3))
    assert info.value.field == "robot"


# -- 6. the default frame of a tree with several leaves --------------------------------------------


def _two_leaves_urdf() -> str:
    return _arm_urdf(_link("l3"), _joint("j3", "l1", "l3"))


def test_several_leaves_and_no_frame_named_lists_the_candidates_when_a_frame_is_needed(tmp_path):
    path = _write(tmp_path, "tree.urdf", _two_leaves_urdf())
    robot = ftqp.load_robot(path)  # loading needs no frame
    assert robot.ee_frame is None and robot.nq == 3
    with pytest.raises(InvalidFrame, match=r"several leaves.*candidates: l2, l3"):
        FrameTask(robot, None, "position")
    assert FrameTask(robot, "l3", "position").frame == "l3"
    # in a run whose task names no frame: a ConfigError at the task's frame field
    task = {"track": ["x", "z"], "path": {"type": "line", "start": [0, 0, 1], "end": [0.1, 0, 1], "duration": 1.0}}
    cfg = _run_config(tmp_path, str(path), task=task)
    with pytest.raises(ConfigError, match=r"candidates: l2, l3") as info:
        ftqp.experiment.build.build(cfg)
    assert info.value.field == "task.frame"


def test_a_site_called_ee_or_a_single_leaf_is_the_default_frame(tmp_path):
    assert ftqp.load_robot(_write(tmp_path, "arm.urdf", _arm_urdf())).ee_frame == "l2"
    assert robot_from_xml(TWO_HINGES.format(extra="")).ee_frame == "ee"


# -- 7. floating-base URDFs ------------------------------------------------------------------------


def _legged_urdf() -> str:
    return _urdf(
        _link("trunk"),
        _link("left_thigh"),
        _link("left_calf"),
        _link("right_thigh"),
        _link("right_calf"),
        _joint("left_hip", "trunk", "left_thigh"),
        _joint("left_knee", "left_thigh", "left_calf"),
        _joint("right_hip", "trunk", "right_thigh"),
        _joint("right_knee", "right_thigh", "right_calf"),
    )


def test_a_floating_base_urdf_loads_only_when_the_base_is_said(tmp_path):
    path = _write(tmp_path, "biped.urdf", _legged_urdf())
    with pytest.raises(FloatingBase, match=r"floating-base robot \(its base 'trunk' carries 2 legs") as info:
        ftqp.load_robot(path)
    assert str(path) in str(info.value) and 'base="fixed"' in str(info.value) and 'base="floating"' in str(info.value)
    floating = ftqp.load_robot(path, base="floating")
    assert (floating.nq, floating.nv, floating.base) == (11, 10, "floating")
    assert floating.joint_names == ["left_hip", "left_knee", "right_hip", "right_knee"]
    robot = ftqp.load_robot(path, base="fixed")
    assert robot.nq == 4 and robot.base == "fixed"
    with pytest.raises(ftqp.InputError, match="base must be one of fixed, floating"):
        ftqp.load_robot(path, base="free")
    # in a run config: the field robot, then base: fixed under robot
    with pytest.raises(ConfigError, match="floating-base robot") as info:
        load_config_robot(load_config(_run_config(tmp_path, str(path))))
    assert info.value.field == "robot"
    assert load_config_robot(load_config(_run_config(tmp_path, {"path": str(path), "base": "fixed"}))).nq == 4


def test_floating_base_rule():
    import xml.etree.ElementTree as ET

    def kind(text):
        return urdf_base(ET.fromstring(text))[0]

    assert kind(_legged_urdf()) == "floating"
    assert kind(_arm_urdf()) == "fixed"
    assert kind(_two_leaves_urdf()) == "fixed"  # branches without leg words: a hand, a gripper
    # one leg word on one branch only is not a pair of legs
    assert kind(_arm_urdf(_link("leg_rest"), _joint("j3", "l1", "leg_rest"))) == "fixed"
    # a root link called world is a mounting, whatever the names
    world = _legged_urdf().replace(">", '><link name="world"/>' + _joint("mount", "world", "trunk", "fixed"), 1)
    assert kind(world) == "fixed"
    # a floating joint declares a floating base; rotors fly
    floating = world.replace('name="mount" type="fixed"', 'name="mount" type="floating"')
    assert kind(floating) == "floating"
    drone = _urdf(_link("body"), _link("rotor_0"), _joint("spin0", "body", "rotor_0", "continuous"))
    assert kind(drone) == "floating"


def test_a_urdf_floating_joint_is_welded_with_base_fixed(tmp_path):
    text = _arm_urdf().replace('<link name="base"/>', '<link name="world"/><link name="base"/>')
    text = text.replace("</robot>", _joint("free", "world", "base", "floating") + "</robot>")
    path = _write(tmp_path, "floating.urdf", text)
    with pytest.raises(FloatingBase, match="joint 'free' is of type floating"):
        ftqp.load_robot(path)
    assert ftqp.load_robot(path, base="fixed").joint_names == ["j1", "j2"]


# -- 8. example-robot-data names -------------------------------------------------------------------


@pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")
def test_example_robot_data_ambiguous_and_close_names():
    with pytest.raises(ConfigError) as info:
        ftqp.load_robot("example-robot-data:anymal")
    msg = str(info.value)
    assert "ambiguous" in msg
    assert "example-robot-data:anymal_b_simple_description/robots/anymal" in msg
    assert "example-robot-data:anymal_c_simple_description/urdf/anymal" in msg
    with pytest.raises(ConfigError, match=r"depth_camera_front_camera.*set compiler: \{balanceinertia: true\}"):
        ftqp.load_robot("example-robot-data:anymal_c_simple_description/urdf/anymal", base="fixed")
    with pytest.raises(ConfigError, match=r"'hatch'.*zero or negative: set compiler: \{boundinertia: 1e-6"):
        ftqp.load_robot(
            "example-robot-data:anymal_c_simple_description/urdf/anymal",
            base="fixed",
            compiler={"balanceinertia": True},
        )
    robot = ftqp.load_robot(
        "example-robot-data:anymal_c_simple_description/urdf/anymal",
        base="fixed",
        compiler={"balanceinertia": True, "boundinertia": 1e-6},
    )
    assert robot.nq == 12
    with pytest.raises(ConfigError, match=r"no robot 'g1'; close names: g1_29dof_rev_1_0, g1_29dof_with_hand_rev_1_0"):
        ftqp.load_robot("example-robot-data:g1")
    with pytest.raises(ConfigError, match=r"no robot 'pandas'; close names: panda"):
        ftqp.load_robot("example-robot-data:pandas")


# -- 9. the free joint of an unnamed body ----------------------------------------------------------

FREE = """<mujoco><worldbody><body pos="0 0 1"><freejoint/><geom type="sphere" size="0.1" mass="1"/>
<body name="arm"><joint name="j" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0 0 -1" size="0.05" mass="1"/>
</body></body></worldbody></mujoco>"""


def test_an_mjcf_free_joint_is_a_floating_base_and_two_are_refused_by_body(tmp_path):
    robot = robot_from_xml(FREE)
    assert (robot.base, robot.nq, robot.nv, robot.joint_names) == ("floating", 8, 7, ["j"])
    assert robot.qpos_names[:7] == [f"floating_base_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    two = FREE.replace(
        "</worldbody>",
        '<body name="torso" pos="1 0 1"><freejoint/><geom type="sphere" size="0.1" mass="1"/></body></worldbody>',
    )
    with pytest.raises(
        RobotError,
        match=r"2 free joints \(joint #0 of unnamed body #1 \(child of 'world'\), joint #2 of body 'torso'\)",
    ):
        robot_from_xml(two)
    path = _write(tmp_path, "free.xml", FREE)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = ftqp.load_robot(path, base="fixed")
    assert robot.joint_names == ["j"]


def test_cli_measure_takes_base_and_compiler(tmp_path, capsys):
    legged = _write(tmp_path, "biped.urdf", _legged_urdf())
    assert "--base fixed" in _cli_error(capsys, ["measure", str(legged), "--q", "0,0,0,0"])
    assert main(["measure", str(legged), "--q", "0,0,0,0", "--base", "fixed", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["g"]) == 4
    unbalanced = _write(tmp_path, "unbalanced.urdf", _arm_urdf(inertia=UNBALANCED))
    assert "--compiler balanceinertia=true" in _cli_error(capsys, ["measure", str(unbalanced), "--q", "0,0"])
    argv = ["measure", str(unbalanced), "--q", "0,0", "--compiler", "balanceinertia=true,boundmass=1e-4"]
    assert main(argv) == 0
    capsys.readouterr()
    assert "KEY=VALUE" in _cli_error(capsys, ["measure", str(unbalanced), "--q", "0,0", "--compiler", "balanceinertia"])
