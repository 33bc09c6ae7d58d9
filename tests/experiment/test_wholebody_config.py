"""``tasks:`` configs: the schema's errors, the ``task:`` twin equality, and the shipped
whole-body configs in closed loop (humanoid: contacts, CoM support, fault term vs minimum_norm)."""

import copy

import numpy as np
import pytest

from ftqp.errors import ConfigError
from ftqp.experiment.build import build
from ftqp.experiment.config import parse_config
from ftqp.schema import read_yaml
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"


def _raw(name):
    return read_yaml(CONFIGS / name, "run config")


def _twin(name: str, steps: int):
    """(arm setup, tasks setup) of a shipped task: config and its tasks: twin from the same q0."""
    raw = _raw(name)
    arm = build(parse_config(raw, CONFIGS / name, CONFIGS))
    task_file = (CONFIGS / raw["task"]).resolve()
    traw = read_yaml(task_file, "task")
    # plots.torque_joint (fig10) draws an arm plot a tasks: run has not: refused there, left out here
    twin = {k: v for k, v in raw.items() if k not in ("task", "initial", "plots")}
    twin["initial"] = {"q": arm.q0.tolist()}
    twin["tasks"] = [
        {
            "type": "frame",
            "name": "ee",
            "hard": True,
            "frame": traw["frame"],
            "track": traw["track"],
            "path": traw["path"],
        }
    ]
    wb = build(parse_config(twin, CONFIGS / name, CONFIGS))
    return arm, wb


@pytest.mark.parametrize("name", ["fig5.yaml", "fig10_T3.25.yaml"])
def test_one_hard_frame_task_equals_the_task_twin(name):
    arm, wb = _twin(name, 200)
    dt = arm.config.dt
    qa, qw = arm.q0.copy(), wb.q0.copy()
    assert np.array_equal(qa, qw)
    worst = 0.0
    for k in range(200):
        t = k * dt
        va = arm.controller.step(qa, t)
        vw = wb.controller.step(qw, t)
        worst = max(worst, float(np.max(np.abs(va - vw))))
        qa = qa + dt * va
        qw = wb.wb.integrate(qw, vw, dt)
        assert np.max(np.abs(qa - qw)) < 1e-9, (name, k)
        assert wb.controller.info.f == pytest.approx(arm.controller.info.f, rel=1e-9, abs=1e-12)
    assert worst < 1e-7


def _humanoid(**controller):
    raw = _raw("humanoid_reach.yaml")
    raw["controller"] = {**raw["controller"], **controller}
    return parse_config(raw, CONFIGS / "humanoid_reach.yaml", CONFIGS)


def test_config_errors_name_the_task_field():
    base = _raw("humanoid_reach.yaml")

    def err(mut):
        raw = copy.deepcopy(base)
        mut(raw)
        with pytest.raises(ConfigError) as ei:
            parse_config(raw, CONFIGS / "x.yaml", CONFIGS)
        return ei.value

    e = err(lambda r: r["tasks"][2].pop("frame"))
    assert e.field == "tasks.2.frame"
    e = err(lambda r: r["tasks"][3].update(type="bogus"))
    assert e.field == "tasks.3.type" and "frame, relative_frame, com, posture, joint, contact" in str(e)
    e = err(lambda r: r["tasks"][0].update(weight=1.0))
    assert e.field.startswith("tasks.0") and "always hard" in str(e)
    e = err(lambda r: r["tasks"][3].pop("weight"))
    assert e.field.startswith("tasks.3") and "hard: true or a weight" in str(e)
    e = err(lambda r: r["tasks"].append(dict(r["tasks"][0])))
    assert "unique" in str(e)
    e = err(lambda r: r.update(task="../tasks/horizontal_line.yaml"))
    assert "exactly one of" in str(e)
    with pytest.raises(ConfigError) as ei:
        build(_humanoid(type="gradient_projection"))
    assert ei.value.field == "controller.type" and "one hard frame task following a path" in str(ei.value)
    raw = copy.deepcopy(base)
    raw["initial"] = {"keyframe": "crouch"}
    with pytest.raises(ConfigError) as ei:
        build(parse_config(raw, CONFIGS / "x.yaml", CONFIGS))
    assert ei.value.field == "initial.keyframe" and "stand" in str(ei.value)


def test_humanoid_reach_closed_loop(tmp_path):
    """Both feet in 6D contact, the right hand on a line, com_support, torque measure on the right
    arm: contacts within 1e-6 m, CoM inside the (shrunk) polygon, hand within tolerance, and the
    fault term lowers the criterion against minimum_norm (the same QP without it)."""
    from ftqp.experiment.run import run

    out = {}
    for typ in ("qp", "minimum_norm"):
        raw = _raw("humanoid_reach.yaml")
        raw["controller"]["type"] = typ
        path = tmp_path / f"hr_{typ}.yaml"
        import yaml

        raw["robot"]["path"] = str(CONFIGS / "robots" / "humanoid.xml")
        path.write_text(yaml.safe_dump(raw))
        out[typ] = run(path, tmp_path / typ, progress=False, plots=False)
    for typ, s in out.items():
        assert s["completed"] and s["verdict"] == "ok", (typ, s["verdict_reasons"])
        assert s["max_contact_drift"] < 1e-6
        for foot in ("left_foot", "right_foot"):
            assert s["tasks"][foot]["max_position_error"] < 1e-6
            assert s["tasks"][foot]["max_rotation_error"] < 1e-5
        assert s["limits"][0]["min_margin"] > -1e-6  # CoM within the 2 cm-shrunk polygon
        assert s["tasks"]["right_hand"]["max_position_error"] < 1e-3
        assert s["stuck_steps"] == 0 and s["nq"] == 35 and s["nv"] == 34
    assert out["qp"]["mean_criterion"] < 0.8 * out["minimum_norm"]["mean_criterion"]
    assert out["qp"]["final_criterion"] < out["minimum_norm"]["final_criterion"]
    # CSV: q per position coordinate, qd per velocity coordinate
    header = (tmp_path / "qp" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[1:8] == [f"q_floating_base_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    assert header[36:42] == [f"qd_floating_base_{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
    data = np.loadtxt(tmp_path / "qp" / "trajectory.csv", delimiter=",", skiprows=1)
    quat = data[:, 4:8]
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-9)  # q advanced by mj_integratePos


def test_dual_arm_carry_runs_and_lowers_the_criterion(tmp_path):
    from ftqp.experiment.run import run

    s = run(CONFIGS / "dual_arm_carry.yaml", tmp_path / "qp", progress=False, plots=False)
    assert s["verdict"] == "ok", s["verdict_reasons"]
    raw = _raw("dual_arm_carry.yaml")
    raw["controller"]["type"] = "minimum_norm"
    raw["robot"] = str(CONFIGS / "robots" / "dual_arm.xml")
    import yaml

    p = tmp_path / "mn.yaml"
    p.write_text(yaml.safe_dump(raw))
    mn = run(p, tmp_path / "mn", progress=False, plots=False)
    for r in (s, mn):
        assert r["tasks"]["left_hand"]["max_position_error"] < 1e-3
        assert r["tasks"]["right_hand"]["max_position_error"] < 1e-3
    assert s["mean_criterion"] < mn["mean_criterion"]
