"""The acceleration level in the one pipeline (issue 14 §§1–3): ``controller: {level: acceleration}``
on the torque plant, its fields checked at parse and build, its runs through :func:`ftqp.run` with
their summary (contacts, torques, base, fall), its CSV columns, failures as events, and the
floating-base refusal of the velocity level whose advice works."""

from __future__ import annotations

import csv
import math
import os
import re

import numpy as np
import pytest
import yaml

from ftqp.errors import ConfigError
from ftqp.experiment.build import build
from ftqp.experiment.build.plant import FLOATING_REFUSED
from ftqp.experiment.config import apply_overrides, load_config, parse_config
from ftqp.experiment.loop import Run
from ftqp.experiment.run import run
from ftqp.experiment.verdict import verdict
from ftqp.sim.torque_plant import TorquePlant
from tests.conftest import ROOT

#: the subprocesses get a fresh HOME but the suite's numba cache (ftqp._numba_cache set it when the
#: suite imported ftqp): with a HOME of their own they would compile every kernel again (~20 s each)
NUMBA_CACHE = {k: v for k, v in os.environ.items() if k == "NUMBA_CACHE_DIR"}

CONFIGS = ROOT / "configs"


def _raw(name: str) -> dict:
    raw = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
    raw["robot"]["path"] = str(CONFIGS / "robots" / "humanoid.xml")
    return raw


def _write(tmp_path, raw, name="cfg.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw))
    return path


def test_humanoid_stand_stands_through_ftqp_run(tmp_path):
    """1 s of configs/humanoid_stand.yaml through ftqp.run: verdict ok; the summary's contacts (QP
    normal forces at least f_min, tangential ratio within μ, MuJoCo's floor force on each sole,
    slip and lift per point), torques within their limits, base drift, no fall, the torque plant
    and what it added; the CSV's τ, normal-force and floor-force columns."""
    s = run("humanoid_stand", tmp_path / "hs", horizon=1.0, progress=False, plots=False)
    assert s["completed"] and s["verdict"] == "ok", s["verdict_reasons"]
    assert s["steps"] == 1001 and s["dt"] == 0.001  # dt = plant.timestep by default at this level
    assert s["controller"]["level"] == "acceleration" and s["controller"]["type"] == "minimum_norm"
    assert s["plant"]["actuation"] == "torque" and s["plant"]["control_dt"] == 0.001
    assert s["plant"]["added"] == ["floor: a plane at z = 0"]
    assert set(s["contacts"]) == {"left_foot", "right_foot"}
    for c in s["contacts"].values():
        assert c["points_from"] == "box" and len(c["points"]) == 4 and c["mu"] == 1.0
        assert c["min_normal_force"] >= c["f_min"] - 1e-6
        assert c["max_tangential_ratio"] <= c["mu"] + 1e-6
        assert c["min_measured_normal_force"] > 5.0  # never off the floor
        assert c["max_slip"] < 1e-4 and c["max_lift"] < 1e-4 and not c["lifted_off"]
    assert 0.0 < s["max_torque_fraction"] <= 1.0 and not s["torque_limit_exceeded"] and s["torque_limited"]
    assert set(s["torques"]) == {n for n in s["joint_names"]}  # every hinge of the humanoid has a motor
    assert s["base"]["max_drift"] < 1e-3 and s["base"]["max_drop"] < 1e-3
    assert s["fell"] is False and s["fell_at"] is None and s["fall_height"] == 0.25
    assert s["stuck_steps"] == 0 and s["step_us_p50"] > 0
    with open(tmp_path / "hs" / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    assert len(data) == 1001
    tau = [i for i, c in enumerate(head) if c.startswith("tau_")]
    fn = [i for i, c in enumerate(head) if c.startswith("fn_")]
    fz = [head.index(f"contact_force_{n}_z") for n in ("left_foot", "right_foot")]
    assert len(tau) == s["nv"] and head[tau[0]] == "tau_" + s["dof_names"][0] and len(fn) == 8
    assert np.all(data[:, tau[:6]] == 0.0)  # the floating base is unactuated: τ exactly 0 there
    assert data[:, fn].min() >= 1.0 - 1e-6
    # the floor carries the robot: MuJoCo's summed normal forces ≈ m g once settled
    mass = 9.81 * float(np.sum(build("humanoid_stand").wb.model.body_mass))
    assert abs(data[-1, fz].sum() - mass) < 0.02 * mass


def test_fall_is_detected_and_fails_the_verdict(tmp_path):
    """A robot started 0.3 m in the air with no contact task (only a posture task) falls: ``fell``
    with its time, and the verdict fails naming it."""
    raw = _raw("humanoid_stand")
    raw["initial"] = {"q": {"floating_base_z": 1.1}}
    raw["tasks"] = [{"type": "posture", "name": "posture", "weight": 1.0}]
    raw["measure"] = {"kind": "torque", "weights": "normalized", "joints": ["right_elbow_joint"]}
    raw["plant"]["fall_height"] = 0.05
    s = run(_write(tmp_path, raw), tmp_path / "out", horizon=1.0, progress=False, plots=False)
    assert s["fell"] is True and 0.0 < s["fell_at"] <= 1.0 and "fall_height = 0.05" in s["fell_reason"]
    assert s["verdict"] == "failed" and any("the robot fell" in r for r in s["verdict_reasons"])


def test_verdict_of_torque_runs():
    assert verdict({"fell": True, "fell_at": 0.5, "fell_reason": "x"})[0] == "failed"
    v, why = verdict({"torque_limited": False})
    assert v == "degraded" and "no torque limit" in why[0]
    assert verdict({"fell": False, "torque_limited": True, "torque_limit_exceeded": False}) == ("ok", [])


def test_floating_base_refusal_names_controller_level_and_its_advice_works(tmp_path):
    """issue 13 §4: physics asked for on a floating base at the velocity level is refused at
    ``controller.level``; doing what the message says (set the level, leave out the fields it
    names) gives a torque run that works."""
    raw = _raw("humanoid_reach")
    raw["plant"] = {"type": "mujoco"}
    path = _write(tmp_path, raw)
    with pytest.raises(ConfigError) as ei:
        build(load_config(path))
    msg = str(ei.value)
    assert ei.value.field == "controller.level" and str(path) in msg
    field = r"(?:controller|tasks)\.[\w.]+"
    advice = re.search(
        rf"controller\.level: acceleration and leave out the velocity level's ({field}(?:, {field})*)", msg
    )
    assert advice and advice.group(1) == "controller.cost, controller.feedback_gain", msg
    for fld in advice.group(1).split(", "):
        section, key = fld.split(".")
        del raw[section][key]
    assert "leave out" not in FLOATING_REFUSED
    raw["controller"]["level"] = "acceleration"
    s = run(_write(tmp_path, raw, "followed.yaml"), tmp_path / "out", horizon=0.05, progress=False, plots=False)
    assert s["completed"] and s["verdict"] != "failed", s["verdict_reasons"]
    assert s["plant"]["actuation"] == "torque" and s["controller"]["level"] == "acceleration"
    assert s["plant"]["control_dt"] == 0.005 and s["plant"]["timestep"] == 0.001  # zero-order hold at dt
    assert s["fell"] is False and s["max_hard_position_error"] < 0.01


#: (change to configs/humanoid_stand.yaml, the field the error names, a phrase of its message)
BAD = [
    ({"tasks.0.points": []}, "tasks.0.points", "at least one point"),
    ({"tasks.0.points": [[0.0, 0.0]]}, "tasks.0.points", "3 finite numbers"),
    ({"tasks.0.mu": 0.0}, "tasks.0.mu", "greater than 0"),
    ({"tasks.0.mu": -0.5}, "tasks.0.mu", "greater than 0"),
    ({"tasks.0.f_min": -1.0}, "tasks.0.f_min", "greater than or equal to 0"),
    ({"tasks.0.faces": 3}, "tasks.0.faces", "greater than or equal to 4"),
    ({"tasks.0.sites": []}, "tasks.0.sites", "empty list"),
    ({"tasks.0.points": [[0, 0, 0]], "tasks.0.sites": ["left_foot_c0"]}, "tasks.0", "points or sites, not both"),
    ({"tasks.0.kp": 10.0}, "tasks.0", "a contact has no kp"),
    ({"tasks.3.kp": -1.0}, "tasks.3.kp", "greater than or equal to 0"),
    ({"tasks.3.feedback_gain": 5.0}, "tasks.3.feedback_gain", "belongs to controller.level: velocity"),
    ({"controller.feedback_gain": 5.0}, "controller.feedback_gain", "belongs to controller.level: velocity"),
    ({"controller.cost": "gauss_newton"}, "controller.cost", "belongs to controller.level: velocity"),
    ({"controller.rate_cap": 2.0}, "controller.rate_cap", "belongs to controller.level: velocity"),
    ({"controller.type": "gradient_projection"}, "controller.type", "allowed at controller.level acceleration: qp"),
    ({"controller.reg_force": 0.0}, "controller.reg_force", "greater than 0"),
    ({"controller.level": "torque"}, "controller.level", "'velocity' or 'acceleration'"),
    ({"plant.type": "kinematic"}, "plant.type", "needs plant: {type: mujoco}"),
    ({"plant.actuation": "servo"}, "plant.actuation", "allowed: actuation: torque"),
    ({"plant.servo": {"kp": 10.0}}, "plant.servo", "belongs to plant.actuation: servo"),
    ({"plant.joint_limits": True}, "plant.joint_limits", "belongs to plant.actuation: servo"),
    ({"plant.contact": {"solref": [0.004]}}, "plant.contact.solref", "2 finite numbers"),
    ({"plant.contact": {"cone": "round"}}, "plant.contact.cone", "pyramidal"),
    ({"plant.fall_height": 0.0}, "plant.fall_height", "greater than 0"),
    ({"failures": [{"joint": "right_elbow_joint", "at": 0.5, "response": "brake"}]}, "failures.0.response",
     "hold"),
    # the velocity level refuses the acceleration level's fields
    ({"controller.level": "velocity", "controller.type": "qp", "controller.kp": 5.0}, "controller.kp",
     "belongs to controller.level: acceleration"),
    ({"controller.level": "velocity", "tasks.3.kd": 5.0}, "tasks.3.kd", "belongs to controller.level: acceleration"),
    ({"controller.level": "velocity", "tasks.0.mu": 0.5}, "tasks.0.mu", "belongs to controller.level: acceleration"),
    ({"controller.level": "velocity", "tasks.0.f_min": 2.0}, "tasks.0.f_min", "belongs to controller.level: acceleration"),
    ({"controller.level": "velocity", "plant.actuation": "torque"}, "plant.actuation", "needs torques"),
    ({"controller.level": "velocity", "plant.contact": {"condim": 4}}, "plant.contact",
     "belongs to plant.actuation: torque"),
    ({"controller.level": "velocity", "plant.fall_height": 0.3}, "plant.fall_height",
     "belongs to plant.actuation: torque"),
]  # fmt: skip


def _set(raw: dict, dotted: str, value) -> None:
    *head, last = dotted.split(".")
    obj = raw
    for k in head:
        obj = obj[int(k)] if isinstance(obj, list) else obj[k]
    if isinstance(obj, list):
        obj[int(last)] = value
    else:
        obj[last] = value


@pytest.mark.parametrize(("change", "field", "says"), BAD, ids=[b[1] + ":" + str(list(b[0].values())[-1]) for b in BAD])
def test_bad_acceleration_inputs_are_errors_at_their_field(tmp_path, change, field, says):
    raw = _raw("humanoid_stand")
    if change.get("controller.level") == "velocity":  # the velocity level's own plant
        raw["plant"] = {"type": "mujoco"}
    for k, v in change.items():
        _set(raw, k, v)
    path = _write(tmp_path, raw)
    with pytest.raises(ConfigError) as ei:
        parse_config(raw, path, CONFIGS)
    assert ei.value.field == field and says in str(ei.value) and str(path) in str(ei.value), str(ei.value)


@pytest.mark.parametrize(
    ("change", "field", "says"),
    [
        # a 6D contact on a body with no collision box and no points: nowhere to put forces
        ({"tasks.0.frame": "pelvis"}, "tasks.0.points", "has no points"),
        ({"tasks.0.sites": ["right_foot_c0"]}, "tasks.0.sites", "is not on the body"),
        ({"tasks.0.sites": ["nowhere"]}, "tasks.0.sites", "no site named 'nowhere'"),
    ],
)
def test_contact_points_are_checked_against_the_model(tmp_path, change, field, says):
    raw = _raw("humanoid_stand")
    for k, v in change.items():
        _set(raw, k, v)
    path = _write(tmp_path, raw)
    with pytest.raises(ConfigError) as ei:
        build(parse_config(raw, path, CONFIGS))
    assert ei.value.field == field and says in str(ei.value) and str(path) in str(ei.value), str(ei.value)


def test_contact_fields_reach_the_controller_and_plant_contact_the_plant():
    cfg = load_config("humanoid_stand")
    cfg.tasks[0].mu, cfg.tasks[0].f_min, cfg.tasks[0].faces = 0.6, 2.0, 8
    cfg.tasks[0].sites = [f"left_foot_c{i}" for i in range(4)]
    cfg.tasks[3].kp, cfg.tasks[3].kd = 50.0, 3.0
    cfg.controller.contact_gain = 20.0
    cfg.plant.contact.solref = [0.01, 1.0]
    s = build(cfg)
    left = s.controller.points[0]
    assert (left.mu, left.f_min, left.faces, left.source, left.k) == (0.6, 2.0, 8, "sites", 4)
    assert s.controller.gains["posture"] == (50.0, 3.0) and s.controller.gains["left_foot"] == (0.0, 20.0)
    assert s.controller.gains["com"] == (100.0, 20.0)  # the defaults: kp 100, critically damped
    assert isinstance(s.plant, TorquePlant) and s.plant.settings.solref == (0.01, 1.0)
    assert s.plant.control_dt == s.plant.timestep == 0.001


def test_plant_override_to_kinematic_is_refused_at_the_acceleration_level():
    cfg = load_config("humanoid_stand")
    with pytest.raises(ConfigError) as ei:
        apply_overrides(cfg, plant="kinematic")
    assert ei.value.field == "plant.type" and "needs plant: {type: mujoco}" in str(ei.value)


def test_velocity_configs_keep_their_defaults():
    cfg = load_config("humanoid_reach")
    assert cfg.controller.level == "velocity" and cfg.plant.type == "kinematic" and cfg.dt == 0.005


def test_free_swinging_failure_at_the_acceleration_level(tmp_path):
    """A failure is an event of the one loop at this level too: the plant zeroes the joint's τ at
    the onset, the controller is told at detection (``fail_joint(name, mode, damping)``: the joint
    leaves its actuated set, τ exactly 0 from then on) and the failure's metrics are reported."""
    raw = _raw("humanoid_reach_physics")
    raw["failures"] = [{"joint": "right_elbow_joint", "at": 0.05, "damping": 2.0, "detect_delay": 0.01}]
    raw["settle_timeout"] = 0.2
    cfg = parse_config(raw, tmp_path / "f.yaml", CONFIGS)
    assert cfg.failures[0].response == "continue"  # the default at this level: the tasks go on
    setup = build(cfg, horizon=0.1)
    r = Run(setup)
    r.finish()
    dof = int(setup.wb.joint_dof[setup.wb.joint_names.index("right_elbow_joint")])
    k_on, k_det = round(0.05 / cfg.dt), round(0.06 / cfg.dt)
    assert r.ctrl.failed_joints == {"right_elbow_joint": "free_swinging"}
    assert np.any(r.rec.tau[:k_on, dof] != 0.0) and np.all(r.rec.tau[k_det + 1 : r.rec.rows, dof] == 0.0)
    assert r.plant.failures["right_elbow_joint"].mode == "free_swinging"
    assert r.plant.model.dof_damping[dof] == 2.0
    (m,) = r.metrics()
    assert m["joint"] == "right_elbow_joint" and m["mode"] == "free_swinging" and math.isclose(m["at"], 0.05)
    assert m["first_acceleration"] is not None and m["predicted_acceleration"] is not None  # a_i, base held
    from ftqp.experiment.contacts import failure_aftermath

    (a,) = failure_aftermath(setup, r, r.metrics())  # what summary.json's failures[] holds at this level
    assert a["fell"] is (r.fell_at is not None) and a["demoted_tasks"] == ["right_hand"]
    assert a["scaled_fraction"] is not None and a["peak_torque_fraction_after"] <= 1.0 + 1e-9


def test_locked_failure_at_the_acceleration_level(tmp_path):
    raw = _raw("humanoid_reach_physics")
    raw["failures"] = [{"joint": "right_elbow_joint", "at": 0.03, "mode": "locked"}]
    setup = build(parse_config(raw, tmp_path / "f.yaml", CONFIGS), horizon=0.08)
    r = Run(setup).finish()
    dof = int(setup.wb.joint_dof[setup.wb.joint_names.index("right_elbow_joint")])
    k_on = round(0.03 / setup.config.dt)
    assert r.ctrl.failed_joints == {"right_elbow_joint": "locked"}
    assert np.all(np.abs(r.rec.qd[k_on + 1 : r.rec.rows, dof]) < 1e-9)  # held by the plant's brake
    assert r.metrics()[0]["mode"] == "locked"


def test_cli_runs_a_torque_config_with_its_table_and_plots(tmp_path):
    """``ftqp run humanoid_stand`` prints the torque run's rows and draws its normal-force and
    torque-fraction plots."""
    import subprocess
    import sys

    out = tmp_path / "o"
    p = subprocess.run(
        [sys.executable, "-m", "ftqp.cli", "run", "humanoid_stand", "--out", str(out), "--horizon", "0.05",
         "--no-progress"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "COLUMNS": "200", **NUMBA_CACHE},
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    rows = {
        cells[0].strip(): cells[1].strip()
        for line in p.stdout.splitlines()
        if len(cells := line.strip("│ ").split("│")) == 2
    }
    assert rows["controller"] == "minimum_norm (acceleration level), solver daqp" and rows["fell"] == "no"
    assert 0 < float(rows["max |τ| / limit"]) <= 1 and "verdict: ok" in p.stdout
    for name in ("normal_forces.png", "torque_fractions.png"):
        assert (out / name).is_file() and (out / name).read_bytes()[:4] == b"\x89PNG"


def test_fail_option_defaults_to_continue_at_the_acceleration_level():
    """``--fail`` without ``--response`` at this level: ``continue`` (the tasks go on);
    ``--response hold`` is taken (the controller brakes every other joint: issue 15)."""
    cfg = load_config("humanoid_stand")
    apply_overrides(cfg, fail=["right_elbow_joint@0.5"])
    assert cfg.failures[0].response == "continue"
    cfg = load_config("humanoid_stand")
    apply_overrides(cfg, fail=["right_elbow_joint@0.5"], response="hold")
    assert cfg.failures[0].response == "hold"


def test_failure_events_with_a_hold_build_at_the_acceleration_level():
    """Events given to build (a sweep's) are checked as the config's failures are; a hold is a
    response of this level too."""
    from ftqp.experiment.build.plant import FailureEvent

    setup = build("humanoid_stand", horizon=0.1, events=[FailureEvent("right_elbow_joint", 0.05, response="hold")])
    assert setup.events[0].response == "hold"


def test_robot_without_torque_limits_warns_and_degrades(tmp_path, caplog):
    """issue 14 §4: an acceleration-level run on a model without torque limits (panda.xml has no
    actuators: τ through qfrc_applied, unbounded) says so in a warning and a degraded verdict."""
    raw = {
        "robot": str(CONFIGS / "robots" / "panda.xml"),
        "horizon": 0.05,
        "initial": {"q": [0, 0, 0, -1.5, 0, 1.5, 0.7]},
        "tasks": [
            {"type": "frame", "name": "hand", "frame": None, "hard": True, "track": "position"},
            {"type": "posture", "name": "posture", "weight": 0.1},
        ],
        "measure": {"kind": "torque", "weights": "identity"},
        "controller": {"level": "acceleration"},
    }
    with caplog.at_level("WARNING"):
        s = run(_write(tmp_path, raw), tmp_path / "o", progress=False, plots=False)
    assert any("no torque limits on 7 actuated joint(s)" in r.message for r in caplog.records)
    assert s["torque_limited"] is False and s["plant"]["torque_path"] == "applied"
    assert s["verdict"] == "degraded" and any("no torque limit known" in r for r in s["verdict_reasons"])
    assert all(t["fraction"] is None for t in s["torques"].values())


def test_fixed_base_arms_at_the_acceleration_level(tmp_path):
    """A fixed-base tasks: run (dual_arm_carry) at this level: no base, no contacts, a floor added;
    the controller at dt = 10 ms held over 10 physics steps; the hands within the tolerance."""
    raw = yaml.safe_load((CONFIGS / "dual_arm_carry.yaml").read_text())
    raw["robot"] = str(CONFIGS / "robots" / "dual_arm.xml")
    raw["controller"] = {"level": "acceleration", "type": "qp", "gain": 5.0, "solver": "daqp"}
    s = run(_write(tmp_path, raw), tmp_path / "o", horizon=0.3, progress=False, plots=False)
    assert s["completed"] and s["verdict"] != "failed", s["verdict_reasons"]
    assert s["base"] is None and s["contacts"] == {} and s["plant"]["control_dt"] == 0.01
    assert s["max_hard_position_error"] < s["tolerance"] and 0 < s["max_torque_fraction"] <= 1.0


#: K_p of the acceleration level's arm tasks below: (2π · 50 Hz)², the closed-loop bandwidth of the
#: velocity level's joint servo in the same plant (ftqp.sim.plants.BANDWIDTH_HZ)
SERVO_KP = (2 * math.pi * 50.0) ** 2


@pytest.mark.parametrize("name, kp", [("fig6", SERVO_KP), ("dual_arm_carry", None)])
def test_fixed_base_arms_track_in_physics_as_well_as_the_velocity_level(tmp_path, name, kp):
    """Issue 14 §4: a fixed-base arm at the acceleration level, no contacts, on the torque plant at
    the physics rate (dt = timestep = 1 ms), tracks the shipped path within max(2× the velocity
    level's max error in its own physics plant, 1e-3 m), over the whole path. fig6 starts from rest
    into a constant-velocity line: a PD task needs the servo's bandwidth (K_p = SERVO_KP) to catch
    it as fast as the velocity level's servo does (K_p 100 lags 14 mm); both start where the
    velocity run's start search put the arm."""
    import copy

    raw = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
    raw["robot"] = str(CONFIGS / raw["robot"])
    if "task" in raw:
        raw["task"] = str((CONFIGS / raw["task"]).resolve())
    vel = copy.deepcopy(raw)
    vel["plant"] = {"type": "mujoco"}
    sv = run(_write(tmp_path, vel, "vel.yaml"), tmp_path / "vel", progress=False, plots=False)
    assert sv["completed"]
    rows = np.genfromtxt(tmp_path / "vel" / "trajectory.csv", delimiter=",", names=True, max_rows=1)
    acc = copy.deepcopy(raw)
    acc["initial"] = {"q": [float(rows[c]) for c in rows.dtype.names if c.startswith("q_")]}  # qpos order
    acc["controller"] = {"level": "acceleration", "type": "qp", "solver": "daqp", **({"kp": kp} if kp else {})}
    acc["plant"] = {"type": "mujoco", "actuation": "torque", "timestep": 0.001}
    acc["dt"] = 0.001
    sa = run(_write(tmp_path, acc, "acc.yaml"), tmp_path / "acc", progress=False, plots=False)
    assert sa["completed"] and sa["verdict"] != "failed", sa["verdict_reasons"]
    e_vel, e_acc = sv["max_hard_position_error"], sa["max_hard_position_error"]
    assert e_acc <= max(2.0 * e_vel, 1e-3), (e_acc, e_vel)
