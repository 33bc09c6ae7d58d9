"""Humanoid joint failures at the torque level (issue 15): the failure enters the controller's
own dynamics, and the run reports what it cost.

Independent truth: the paper's a_i (22) from ``ftqp.jointwise`` (with the motor rotors, as
MuJoCo's M has them) against MuJoCo's forward dynamics of the failed joint, and the base height
of the recorded trajectory against the run's ``fell``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp
from ftqp.experiment.build.setup import build
from ftqp.experiment.config.run import parse_config
from ftqp.experiment.contacts import TORQUE_FAILURE_METRICS, failure_aftermath
from ftqp.experiment.loop.run import Run
from ftqp.experiment.verdict import failure_story, verdict

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"


def _stand(tmp_path, failures, horizon=0.5, settle=0.3, contact=None):
    raw = yaml.safe_load((CONFIGS / "humanoid_stand.yaml").read_text())
    raw.update(horizon=horizon, failures=failures, settle_timeout=settle)
    if contact is not None:
        raw["plant"]["contact"] = contact
    return build(parse_config(raw, tmp_path / "f.yaml", CONFIGS))


def test_hold_from_rest_first_acceleration_is_the_measure_s_a_i(tmp_path):
    """response hold, the elbow failing free-swinging while the humanoid stands still: the
    controller brakes the base and every joint off the soles' chains, so the physics gives the
    failed joint the measure's a_i (after 1 s of standing: the soles have settled into the floor).
    MuJoCo's contacts are soft: at the failure the QP's forces
    change at once, the floor's only as the soles press in, and the legs take a first step of
    ~1 rad/s² — so the physics' first acceleration agrees with a_i to 2e-5 relative with the
    stiffest contact (solref 0.002 s, solimp 0.999–0.9999) and 1e-3 with the default stiff one
    (the controller's own v̇ is a_i to 1e-9: tests/control/test_acceleration_qp.py)."""
    setup = _stand(
        tmp_path,
        [{"joint": "right_elbow_joint", "at": 1.0, "response": "hold"}],
        horizon=1.0,
        settle=0.02,
        contact={"solref": [0.002, 1.0], "solimp": [0.999, 0.9999, 0.001]},
    )
    r = Run(setup).finish()
    (m,) = r.metrics()
    robot = ftqp.Robot(model=setup.robot.model, name="humanoid with rotors", armature=True)
    a = ftqp.jointwise(robot, r.live[0].q_on).a[robot.joint_names.index("right_elbow_joint")]
    assert m["predicted_acceleration"] == pytest.approx(a, rel=1e-9)
    assert m["first_acceleration"] == pytest.approx(a, rel=2e-5)
    assert r.ctrl.holding and r.held_at == pytest.approx(1.0)


@pytest.mark.parametrize("delay", [0.0, 0.02])
def test_detection_delays_run_and_the_failed_torque_is_zero_after_detection(tmp_path, delay):
    setup = _stand(tmp_path, [{"joint": "right_elbow_joint", "at": 0.2, "detect_delay": delay}], horizon=0.3)
    r = Run(setup).finish()
    dof = int(setup.wb.joint_dof[setup.wb.joint_index("right_elbow_joint")])
    k_det = round((0.2 + delay) / setup.config.dt)
    assert np.all(np.abs(r.rec.tau[k_det + 1 : r.rec.rows, dof]) <= 1e-12)
    assert r.ctrl.failed_joints == {"right_elbow_joint": "free_swinging"}
    (a,) = failure_aftermath(setup, r, r.metrics())
    assert set(TORQUE_FAILURE_METRICS) <= set(a)
    assert a["fell"] is False and a["max_slip_after"] >= 0.0


def test_a_stance_knee_failure_reports_fell_consistent_with_the_base_height(tmp_path):
    """A knee failing free-swinging in double support: the robot stays up or falls, and ``fell``
    says which: it agrees with the recorded base height against ``fall_height``; a fall ends the
    run (its window ends with it) and the verdict tells the story first."""
    setup = _stand(tmp_path, [{"joint": "left_knee_joint", "at": 0.1}], horizon=0.2, settle=1.5)
    r = Run(setup).finish()
    z = r.rec.q[: r.rec.rows, setup.wb.free_qpos + 2]
    dropped = bool(z[0] - z.min() > setup.config.plant.fall_height)
    assert (r.fell_at is not None) >= dropped  # a drop is a fall (a body touching the floor is one too)
    (a,) = failure_aftermath(setup, r, r.metrics())
    assert a["fell"] is (r.fell_at is not None)
    if r.fell_at is not None:
        assert r.live[0].t_end is not None and r.rec.t[r.rec.rows - 1] <= r.fell_at + 1e-9
    line = failure_story(a)
    assert line.startswith("left_knee_joint failed free-swinging at 0.1 s; the robot ")
    assert ("fell at" in line) is (r.fell_at is not None)
    summary = {"failures": [a], "fell": a["fell"], "fell_at": a["fell_at"]}
    assert verdict(summary)[1][0] == line


def test_locked_and_brake_then_continue_stop_the_joint(tmp_path):
    setup = _stand(
        tmp_path,
        [
            {"joint": "left_elbow_joint", "at": 0.1, "mode": "locked"},
            {"joint": "right_elbow_joint", "at": 0.1, "response": "brake_then_continue", "detect_delay": 0.01},
        ],
        horizon=0.25,
    )
    r = Run(setup).finish()
    wb = setup.wb
    for j in ("left_elbow_joint", "right_elbow_joint"):
        dof = int(wb.joint_dof[wb.joint_index(j)])
        k = round(0.12 / setup.config.dt)
        assert np.all(np.abs(r.rec.qd[k : r.rec.rows, dof]) < 1e-9), j
    assert r.ctrl.failed_joints == {"left_elbow_joint": "locked", "right_elbow_joint": "locked"}
    assert r.fell_at is None


def test_sweeps_and_campaigns_take_acceleration_level_configs(tmp_path):
    """A campaign over humanoid_stand's elbow at the torque level: each row is what a fresh run
    with that failure gives (the campaign's cached setups are copies made before any step: a copy
    that lost its fault term ran the QP as minimum norm), qp and minimum_norm differ, and the rows
    carry the torque metrics; the sweep's CSV has their columns."""
    from ftqp.experiment.build.plant import FailureEvent
    from ftqp.experiment.campaign.execute import clear_cache, sweep_runner
    from ftqp.experiment.campaign.schema import load_campaign
    from ftqp.experiment.campaign.spec import groups
    from ftqp.experiment.sweep import fresh_failure_run, write_sweep

    c = tmp_path / "c.yaml"
    c.write_text(
        yaml.safe_dump(
            {
                "configs": [str(CONFIGS / "humanoid_stand.yaml")],
                "vary": {"controller.type": ["qp", "minimum_norm"], "horizon": [0.25], "settle_timeout": [0.05]},
                "failures": {"joints": ["right_elbow_joint"], "times": [0.2], "responses": ["continue"]},
                "plant": {"type": "mujoco", "actuation": "torque", "timestep": 0.001},
            }
        )
    )
    clear_cache()
    rows = {}
    for g in groups(list(load_campaign(c).runs())):
        (row,) = sweep_runner(g)
        rows[g.first.override_dict["controller.type"]] = row
    assert rows["qp"]["first_acceleration"] != rows["minimum_norm"]["first_acceleration"]
    raw = yaml.safe_load((CONFIGS / "humanoid_stand.yaml").read_text())
    raw.update(horizon=0.25, settle_timeout=0.05)
    cfg = parse_config(raw, tmp_path / "s.yaml", CONFIGS)
    for ctrl in ("qp", "minimum_norm"):
        ev = FailureEvent("right_elbow_joint", 0.2, response="continue")
        fresh = fresh_failure_run(cfg.model_copy(deep=True), ev, ctrl).metrics()[0]
        assert rows[ctrl]["first_acceleration"] == pytest.approx(fresh["first_acceleration"], rel=1e-9, abs=1e-9)
        assert rows[ctrl]["fell"] is False and rows[ctrl]["max_slip_after"] is not None
    paths = write_sweep(list(rows.values()), tmp_path)
    header = paths["csv"].read_text().splitlines()[0].split(",")
    assert {"fell", "min_com_margin_after", "max_slip_after", "peak_torque_fraction_after"} <= set(header)
    assert "| fell |" in paths["md"].read_text()


@pytest.mark.parametrize("joint", ["right_elbow_joint", "right_shoulder_roll_joint"])
def test_hold_with_critical_damping_settles_at_the_predicted_swing(tmp_path, joint):
    """response hold after 1 s of standing, the failed arm joint critically damped: the physics
    settles it at the measure's θ̂ (38–39) to 1e-3 rad (measured: 3.9e-5 and 9.3e-6 rad), the
    robot standing still on its soles meanwhile."""
    import math

    import mujoco

    from ftqp.experiment.build.plant import FailureEvent

    setup = _stand(tmp_path, [], horizon=1.0, settle=8.0)
    r = Run(setup)
    r.run_to(1.0)
    q = r.plant.q
    robot = ftqp.Robot(model=setup.robot.model, name="humanoid with rotors", armature=True)
    i = robot.joint_names.index(joint)
    jw = ftqp.jointwise(robot, q)
    dof = int(setup.wb.joint_dof[setup.wb.joint_index(joint)])
    d = mujoco.MjData(robot.model)
    d.qpos[:] = q
    mujoco.mj_forward(robot.model, d)
    M = np.zeros((robot.nv, robot.nv))
    mujoco.mj_fullM(robot.model, d, M)
    b = 2.0 * math.sqrt(M[dof, dof] * max(math.hypot(jw.g[i], jw.dg[i, dof]), 1e-9))
    r.add(FailureEvent(joint, 1.0, "free_swinging", b, 0.0, "hold"))
    r.finish()
    (m,) = r.metrics()
    assert m["settle_time"] is not None and r.fell_at is None
    assert abs(m["settled_angle"] - m["predicted_swing"]) <= 1e-3, (m["settled_angle"], m["predicted_swing"])
    assert m["predicted_swing"] == pytest.approx(jw.swing[i], rel=1e-9)
