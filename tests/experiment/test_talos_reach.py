"""configs/talos_reach.yaml: the humanoid whole-body reach on a real model, example-robot-data's
Talos (talos_reduced.urdf, floating base). Needs the ``robots`` extra; without it the config must
fail with an error that says to install ``ftqp[robots]`` (tested here in both cases)."""

from __future__ import annotations

import importlib.metadata as metadata
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from ftqp.cli.main import main
from ftqp.errors import ConfigError
from ftqp.experiment.build import build
from ftqp.experiment.config import load_config
from ftqp.experiment.run import run
from tests.conftest import ROOT
from tests.helpers.runs import run_steps

CONFIG = ROOT / "configs" / "talos_reach.yaml"
HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())
needs_erd = pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")
ARM = [f"arm_right_{i}_joint" for i in range(1, 8)]


def _no_erd(monkeypatch):
    """Make example-robot-data look absent (importlib.metadata, as ftqp's loader asks)."""
    real = metadata.distribution

    def distribution(name):
        if name == "example-robot-data":
            raise metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(metadata, "distribution", distribution)


def test_without_example_robot_data_the_config_says_install_the_extra(monkeypatch, capsys, tmp_path):
    _no_erd(monkeypatch)
    with pytest.raises(ConfigError) as ei:
        load_config(CONFIG)
    e = ei.value
    assert e.field == "robot.path" and e.file == str(CONFIG)
    assert "pip install 'ftqp[robots]'" in str(e) and "not installed" in str(e)
    assert main(["run", "talos_reach", "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "pip install 'ftqp[robots]'" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_the_description_says_it_needs_the_robots_extra():
    from ftqp.files.shipped import describe_configs

    rows = {name: text for name, text, _ in describe_configs()}
    assert "ftqp[robots]" in rows["talos_reach"]


@needs_erd
def test_unknown_example_robot_data_name_names_the_field(tmp_path):
    raw = yaml.safe_load(CONFIG.read_text())
    raw["robot"]["path"] = "example-robot-data:talos_reduce"
    p = tmp_path / "t.yaml"
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    assert ei.value.field == "robot.path" and "talos_reduced" in str(ei.value)  # a close name


@needs_erd
def test_start_is_half_sitting_with_flat_soles_on_the_ground():
    """The start is the SRDF's half_sitting but for the ankle rolls (0, so the soles are level)
    and the base height (so they stand on z = 0); the CoM starts inside the shrunk polygon, whose
    corners are the sole corners placed by their frame."""
    setup = build(load_config(CONFIG))
    wb, ctrl, q0 = setup.wb, setup.controller, setup.q0
    assert (wb.nq, wb.nv, len(wb.joint_names)) == (39, 38, 32)
    from ftqp.model.urdf import example_robot_data_urdf

    srdf = example_robot_data_urdf("talos_reduced").parents[1] / "srdf" / "talos.srdf"
    state = next(g for g in ET.parse(srdf).getroot().iter("group_state") if g.get("name") == "half_sitting")
    values = {j.get("name"): [float(x) for x in j.get("value").split()] for j in state.iter("joint")}
    for name, (v,) in ((n, v) for n, v in values.items() if n != "root_joint"):
        expect = 0.0 if name in ("leg_left_6_joint", "leg_right_6_joint") else v
        assert q0[wb.joint_qpos[wb.joint_index(name)]] == expect, name
    others = set(wb.joint_names) - set(values)
    assert others == {"gripper_left_joint", "gripper_right_joint"}
    assert q0[:7].tolist() == [0.0, 0.0, 1.01927218, 1.0, 0.0, 0.0, 0.0]
    assert values["root_joint"][2] == pytest.approx(q0[2], abs=1e-5)
    wb.kinematics(q0)
    d, m = wb.data, wb.model
    for sole in ("left_sole_link", "right_sole_link"):
        b = m.body(sole).id
        np.testing.assert_allclose(d.xmat[b].reshape(3, 3), np.eye(3), atol=1e-12)
        assert abs(d.xpos[b][2]) < 1e-8
    lim = ctrl.limits[0]
    # the hull of the two soles' corners: 4 outer corners, each sole 0.21 m x 0.13 m
    hull = lim.hull
    assert hull.shape == (4, 2)
    x0 = d.xpos[m.body("left_sole_link").id][0]
    np.testing.assert_allclose(np.sort(np.unique(np.round(hull[:, 0], 9))), [x0 - 0.105, x0 + 0.105], atol=1e-9)
    np.testing.assert_allclose(np.sort(np.unique(np.round(hull[:, 1], 9))), [-0.15, 0.15], atol=1e-9)
    assert lim.inside_margin() > 0.05  # CoM about 8 cm inside the 2 cm-shrunk polygon
    # the hand's line starts where the hand is
    start = ctrl.task("right_hand").path.sample(0.0)[0]
    assert np.linalg.norm(d.xpos[m.body("wrist_right_ft_tool_link").id] - start) < 1e-7
    assert setup.initial["method"] == "given"


@needs_erd
def test_short_run_holds_the_soles_and_tracks_the_hand():
    setup = build(load_config(CONFIG))
    r = run_steps(setup, 100)  # 0.5 s of the 2 s line
    rec = r.rec
    assert r.failure is None and rec.rows == 100
    for foot in ("left_foot", "right_foot"):
        e = rec.errors(foot)
        assert e[:, 0].max() < 1e-5 and e[:, 1].max() < 1e-5, foot
    assert rec.errors("right_hand")[:, 0].max() < 1e-3
    assert not rec.stuck.any() and not rec.infeasible.any()
    assert rec.com_margin.min() > 0.0
    assert rec.f[-1] < rec.f[0]  # the fault term is lowering the arm's criterion already
    tool = setup.wb.model.body("wrist_right_ft_tool_link").id
    setup.wb.kinematics(rec.q[-1])
    moved = setup.wb.data.xpos[tool] - setup.controller.task("right_hand").path.sample(0.0)[0]
    assert np.linalg.norm(moved) > 0.02  # the hand did move along the line


@needs_erd
def test_fault_term_lowers_the_arm_criterion_against_minimum_norm(tmp_path):
    """The full 2 s run (about 1 s of compute), qp and minimum_norm from the same start: both
    verdicts ok, soles within 1e-5 m, and the fault term lowers the right arm's torque criterion
    (mean and final) well below minimum norm's."""
    out = {}
    for typ in ("qp", "minimum_norm"):
        raw = yaml.safe_load(CONFIG.read_text())
        raw["controller"]["type"] = typ
        p = tmp_path / f"talos_{typ}.yaml"
        p.write_text(yaml.safe_dump(raw))
        out[typ] = run(p, tmp_path / typ, progress=False, plots=False)
    for typ, s in out.items():
        assert s["completed"] and s["verdict"] == "ok", (typ, s["verdict_reasons"])
        assert s["steps"] == 401 and s["stuck_steps"] == 0
        assert s["max_contact_drift"] < 1e-5
        assert s["tasks"]["right_hand"]["max_position_error"] < 1e-3
        assert s["limits"][0]["min_margin"] > 0.0
        assert s["measure"][0]["joints"] == ARM
        assert s["velocity_limit_exceeded"] is None
    qp, mn = out["qp"], out["minimum_norm"]
    f0 = [np.genfromtxt(tmp_path / typ / "trajectory.csv", delimiter=",", names=True)["f"][0] for typ in out]
    assert f0[0] == pytest.approx(f0[1], rel=1e-12)  # the same start
    assert mn["final_criterion"] > f0[1]  # minimum norm lets the reach raise it ...
    assert qp["mean_criterion"] < 0.5 * mn["mean_criterion"]
    assert qp["final_criterion"] < 0.5 * mn["final_criterion"]


@needs_erd
def test_measuring_every_joint_is_refused_the_legs_carry_the_soles():
    cfg = load_config(CONFIG)
    cfg.terms[0].joints = None  # every hinge: the legs too
    with pytest.raises(ConfigError) as ei:
        build(cfg)
    assert ei.value.field == "measure.joints" and "'leg_left_1_joint' moves body 'left_sole_link'" in str(ei.value)


@needs_erd
def test_talos_stands_on_the_torque_plant_from_the_first_step(tmp_path):
    """configs/talos_reach_physics.yaml: the sole boxes the plant adds from the contacts' points
    carry Talos from t = 0 (its base starts 0.1 mm low: a sole exactly on a soft floor has no
    contact at the first step and the legs would jump), the legs stay quiet, nothing falls."""
    from ftqp.experiment.loop.run import Run

    setup = build("talos_reach_physics", horizon=0.05)
    r = Run(setup).finish()
    assert any("sole box" in a for a in r.plant.added) and r.fell_at is None
    legs = [setup.wb.dof_names.index(n) for n in setup.wb.dof_names if n.startswith("leg_")]
    # rad/s: the controller's own motion (the reach and the fault term start at once) stays below
    # 0.8; started exactly on the floor a leg jumped to 6.9 rad/s in the first step
    assert np.max(np.abs(r.rec.qd[1 : r.rec.rows][:, legs])) < 1.0
    floor = r.plant.contact_forces()  # both soles on the floor, carrying the robot
    weight = float(setup.wb.model.body_subtreemass[0]) * 9.81
    assert set(floor) == {"left_sole_link", "right_sole_link"}
    assert sum(f[2] for f in floor.values()) == pytest.approx(weight, rel=0.15)  # moving: 7 % over at 0.05 s
    assert r.ctrl.info.forces[:, 2].min() >= 1.0 - 1e-9
