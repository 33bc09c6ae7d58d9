"""Issue 8: plants in runs, joint failures mid-task, responses, failure metrics, sweeps.

What each test proves is in its docstring.
"""

from __future__ import annotations

import copy
import csv
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from ftqp.cli.main import main
from ftqp.errors import ConfigError, InputError
from ftqp.experiment import config as fl
from ftqp.experiment import loop as loopmod
from ftqp.experiment.build import FailureEvent, build, make_plant
from ftqp.experiment.config import load_config, step_count
from ftqp.experiment.loop import Run, wrap_angle
from ftqp.experiment.run import run
from ftqp.experiment.sweep import failure_sweep, fresh_failure_run, sweep_times
from ftqp.measures.jointwise import jointwise
from ftqp.sim.plants import KinematicPlant, MujocoPlant
from tests.conftest import ROOT

CONFIGS = [p for p in sorted((ROOT / "configs").glob("*.yaml")) if "tasks" not in yaml.safe_load(p.read_text())]


def _write(tmp_path: Path, base: str, **extra) -> Path:
    raw = yaml.safe_load((ROOT / "configs" / f"{base}.yaml").read_text())
    for k in ("robot", "task"):
        if isinstance(raw[k], str):
            raw[k] = str((ROOT / "configs" / raw[k]).resolve())
    raw.update(extra)
    p = tmp_path / f"{base}_x.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


# -- config -------------------------------------------------------------------------------------------
def test_plant_and_failure_keys_parse(tmp_path):
    """The schema of issue 8: plant {type, timestep, servo {kp, kd}}, failures, settle_timeout."""
    p = _write(
        tmp_path,
        "fig6",
        plant={"type": "mujoco", "timestep": 0.002, "servo": {"kp": 1000.0, "kd": [1.0, 2.0, 3.0]}},
        failures=[{"joint": "q2", "at": 4.25, "mode": "free_swinging", "damping": 0.5, "response": "continue"}],
        settle_timeout=5.0,
    )
    cfg = load_config(p)
    assert cfg.plant.type == "mujoco" and cfg.plant.timestep == 0.002
    assert cfg.plant.servo.kp == 1000.0 and cfg.plant.servo.kd == [1.0, 2.0, 3.0]
    f = cfg.failures[0]
    assert (f.joint, f.at, f.mode, f.damping, f.detect_delay, f.response) == (
        "q2",
        4.25,
        "free_swinging",
        0.5,
        0.0,
        "continue",
    )
    assert cfg.settle_timeout == 5.0
    assert load_config(ROOT / "configs" / "fig6.yaml").plant.type == "kinematic"
    assert load_config(ROOT / "configs" / "fig6.yaml").settle_timeout == 30.0


def test_config_errors_name_file_field_and_allowed(tmp_path):
    """dt not a multiple of the timestep names both fields; free_swinging on the kinematic plant,
    an unknown response and an unknown joint (listing the joints) are ConfigErrors naming the field."""
    p = _write(tmp_path, "fig6", dt=0.0125, plant={"type": "mujoco", "timestep": 0.001})
    with pytest.raises(ConfigError) as e:
        load_config(p)
    msg = str(e.value)
    assert "plant.timestep" in msg and "dt" in msg and str(p) in msg
    p = _write(tmp_path, "fig6", failures=[{"joint": "q2", "at": 1.0}])
    with pytest.raises(ConfigError, match=r"failures\.0\.mode.*kinematic plant"):
        build(load_config(p))  # when the run is built, where the robot is known (before any step)
    p = _write(tmp_path, "fig6", plant={"type": "mujoco"}, failures=[{"joint": "q2", "at": 1.0, "response": "pray"}])
    with pytest.raises(ConfigError, match="hold") as e:
        load_config(p)
    assert "response" in str(e.value)
    p = _write(tmp_path, "fig6", plant={"type": "mujoco"}, failures=[{"joint": "elbow", "at": 1.0}])
    with pytest.raises(ConfigError, match=r"failures\.0\.joint.*q1, q2, q3"):
        run(p, tmp_path / "o", progress=False, plots=False)
    with pytest.raises(InputError, match="JOINT@TIME"):
        fl.parse_fail("q2-4")
    assert fl.parse_fail("q2@4.25") == ("q2", 4.25)


def test_wrap_angle():
    """θ̂'s convention (−π, π]."""
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(0.3) == 0.3


# -- the loop -----------------------------------------------------------------------------------------
def FailureRun(setup, plant, events=(), *, horizon: float, steps: int, settle_timeout: float = 30.0) -> Run:
    """The run loop of `setup` on `plant` with `events`, over `horizon` s (`steps` rows)."""
    setup.plant, setup.horizon, setup.steps = plant, float(horizon), int(steps)
    return Run(setup, list(events), settle_timeout=settle_timeout)


@pytest.mark.parametrize("config", CONFIGS, ids=[c.stem for c in CONFIGS])
def test_physics_tracks_as_kinematic(config):
    """Issue 8 §1: without failures the mujoco run's max task error is at most max(2× the
    kinematic run's, 1e-3 m) on every shipped arm config (first 1.5 s: the start transient and,
    on the trapezoidal profiles, the acceleration phase)."""
    cfg = load_config(config)
    setup = build(cfg)
    T = 1.5
    steps = step_count(cfg, T)
    ctrl = setup.controller
    kin = FailureRun(setup, KinematicPlant(setup.robot), (), horizon=T, steps=steps).finish()
    setup.controller = copy.deepcopy(ctrl)
    cfg.plant.type = "mujoco"
    phys = FailureRun(setup, make_plant(cfg, setup.robot), (), horizon=T, steps=steps).finish()
    assert isinstance(kin.plant, KinematicPlant) and isinstance(phys.plant, MujocoPlant)
    ek = float(np.max(kin.rec.view("position_error")))
    ep = float(np.max(phys.rec.view("position_error")))
    assert ep <= max(2 * ek, 1e-3), (config.stem, ep, ek)


def _setup(base="fig6", **plant):
    cfg = load_config(ROOT / "configs" / f"{base}.yaml")
    cfg.plant.type = "mujoco"
    for k, v in plant.items():
        setattr(cfg.plant, k, v)
    return cfg, build(cfg)


@pytest.mark.parametrize("joint", ["q1", "q2", "q3"])
def test_hold_from_rest_first_acceleration_is_a(joint):
    """Issue 8 §3: hold, zero damping, a failure at t = 0 (the arm at rest): the first acceleration
    equals the measure a_i (22) at the failure configuration to 1e-6 relative."""
    cfg, setup = _setup()
    ev = FailureEvent(joint, 0.0, "free_swinging", 0.0, 0.0, "hold")
    fr = FailureRun(setup, make_plant(cfg, setup.robot), [ev], horizon=0.02, steps=3, settle_timeout=0.05).finish()
    m = fr.metrics()[0]
    a = jointwise(setup.robot, setup.q0).a[setup.robot.joint_names.index(joint)]
    assert m["predicted_acceleration"] == pytest.approx(a, rel=1e-12)
    assert abs(m["first_acceleration"] - a) <= 1e-6 * max(1.0, abs(a))
    assert m["settle_time"] is None  # undamped: still swinging at the timeout
    assert m["task_completed"] is False


@pytest.mark.parametrize("joint", ["q1", "q2", "q3"])
def test_hold_with_damping_settles_at_predicted_swing(joint):
    """Issue 8 §3: with damping (critical, ratio 1 at the equilibrium) the failed joint
    settles at θ̂ (38–39) to 1e-3 rad; the settled end-effector displacement is where the arm
    rests, and the peak at least that."""
    cfg, setup = _setup()
    robot = setup.robot
    i = robot.joint_names.index(joint)
    jw = jointwise(robot, setup.q0)
    plant = make_plant(cfg, robot)
    assert isinstance(plant, MujocoPlant)
    plant.reset(setup.q0)
    M = np.zeros((robot.nq, robot.nq))
    mujoco.mj_fullM(plant.model, plant.data, M)
    k = math.hypot(jw.g[i], jw.dg[i, i])
    b = 2.0 * math.sqrt(M[i, i] * max(k, 1e-9))
    ev = FailureEvent(joint, 0.0, "free_swinging", b, 0.0, "hold")
    fr = FailureRun(setup, plant, [ev], horizon=0.02, steps=3, settle_timeout=60.0).finish()
    m = fr.metrics()[0]
    assert m["settle_time"] is not None
    assert abs(m["settled_angle"] - jw.swing[i]) <= 1e-3, (m["settled_angle"], jw.swing[i])
    assert m["predicted_swing"] == pytest.approx(jw.swing[i], rel=1e-12)
    assert m["peak_ee_displacement"] >= m["settled_ee_displacement"] - 1e-12


def test_brake_then_continue_locks_joint_and_task_goes_on():
    """brake_then_continue: from the detection on the failed joint does not move (braked, locked),
    the controller tracks with the other two joints, and the metrics say so."""
    cfg, setup = _setup()
    ev = FailureEvent("q3", 0.5, "free_swinging", 0.0, 0.05, "brake_then_continue")
    fr = FailureRun(setup, make_plant(cfg, setup.robot), [ev], horizon=1.5, steps=step_count(cfg, 1.5)).finish()
    rec = fr.rec
    t, q = rec.view("t"), rec.view("q")
    after = t >= 0.56
    assert np.ptp(q[after, 2]) < 1e-9
    assert setup.controller.failed_joints == {"q3": "locked"}
    m = fr.metrics()[0]
    assert m["settle_time"] == pytest.approx(0.05, abs=0.011)
    assert m["max_task_error_after"] < 0.05


def test_continue_passes_the_measured_rate():
    """continue: the controller keeps the free-swinging joint out of the decision variable and
    returns its measured rate for it; the other joints compensate J_i q̇_i."""
    cfg, setup = _setup()
    ev = FailureEvent("q3", 0.3, "free_swinging", 0.0, 0.0, "continue")
    fr = FailureRun(setup, make_plant(cfg, setup.robot), [ev], horizon=1.0, steps=step_count(cfg, 1.0))
    fr.run_to(0.6)
    ctrl = fr.ctrl
    assert ctrl.failed_joints == {"q3": "free_swinging"}
    q, qd = fr.plant.q, fr.plant.qd
    out = ctrl.step(q, fr.k * fr.dt, qd=qd)
    assert out[2] == qd[2]
    A = ctrl.qp.A
    assert np.all(A[:, 2] == 0.0)
    with pytest.raises(InputError, match="measured rates"):
        ctrl.step(q, fr.k * fr.dt)


# -- controller API -----------------------------------------------------------------------------------
@pytest.mark.parametrize("ctype", ["qp", "gradient_projection", "minimum_norm"])
def test_fail_joint_every_controller(ctype):
    """Controller.fail_joint: locked → that joint's rate is 0 and the rest still meets J q̇ = v;
    free_swinging → its rate is the measured one and J q̇ = v with it; the measure is W restricted
    (the failed joint's term gone); unknown joints and modes are InputErrors listing what is allowed."""
    cfg = load_config(ROOT / "configs" / "fig5.yaml")
    cfg.controller.type = ctype
    setup = build(cfg)
    ctrl, q = setup.controller, setup.q0
    full = ctrl.step(q, 0.3)
    v = ctrl.qp.b.copy()
    J = ctrl.qp.A.copy()
    f_all = ctrl.info.f
    spare = copy.deepcopy(ctrl)
    ctrl.fail_joint("q1", "locked")
    x = ctrl.step(q, 0.3)
    assert x[0] == 0.0
    np.testing.assert_allclose(J @ x, v, atol=1e-8)
    assert ctrl.info.f <= f_all + 1e-12
    c2 = copy.deepcopy(ctrl)
    assert c2.failed_joints == {"q1": "locked"}
    np.testing.assert_array_equal(c2.step(q, 0.3), x)
    spare.fail_joint("q2", "free_swinging")
    qd = np.array([0.0, 0.2, 0.0])
    x = spare.step(q, 0.3, qd=qd)
    assert x[1] == 0.2
    np.testing.assert_allclose(J @ x, v, atol=1e-8)
    assert not np.allclose(x, full)
    with pytest.raises(InputError, match="q1, q2, q3"):
        ctrl.fail_joint("elbow")
    with pytest.raises(InputError, match="free_swinging, locked"):
        ctrl.fail_joint("q3", "broken")


def test_fail_joint_restricts_the_measure():
    """The measure after fail_joint is kᵀWk over the remaining joints (rows/columns of W zeroed)."""
    cfg = load_config(ROOT / "configs" / "fig5.yaml")
    setup = build(cfg)
    ctrl, q = setup.controller, setup.q0
    ctrl.step(q, 0.0)
    term = ctrl.terms[0]
    jw = jointwise(setup.robot, q)
    k = {"torque": jw.g, "acceleration": jw.a, "swing": jw.swing}[term.kind]
    W = term.W.copy()
    assert ctrl.info.f == pytest.approx(term.scale * k @ W @ k, rel=1e-9)
    ctrl.fail_joint("q3", "locked")
    ctrl.step(q, 0.0)
    W[2, :] = W[:, 2] = 0.0
    assert ctrl.info.f == pytest.approx(term.scale * k @ W @ k, rel=1e-9, abs=1e-15)


# -- runs, summary, CLI ---------------------------------------------------------------------------------
def test_failure_run_summary_and_exit_code(tmp_path, capsys):
    """ftqp run --plant mujoco --fail: summary.json's failures (every field of §3, strict JSON), the
    failure plot, and exit 1 when the arm leaves its path (a hold of a moving arm here)."""
    out = tmp_path / "run"
    p = _write(tmp_path, "fig6", settle_timeout=1.0)
    args = ["run", str(p), "--out", str(out), "--horizon", "0.5", "--no-progress", "--plant", "mujoco"]
    code = main([*args, "--fail", "q2@0.25", "--response", "hold", "--damping", "0.0"])
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["verdict"] == "failed" and s["plant"]["type"] == "mujoco"
    (f,) = s["failures"]
    for key in loopmod.METRICS:
        assert key in f
    assert f["joint"] == "q2" and f["at"] == pytest.approx(0.25) and f["response"] == "hold"
    assert f["peak_ee_displacement"] > 0.01 and f["task_completed"] is False
    assert (out / "failure_q2.png").exists()
    assert s["t_end"] >= 0.25 + 1.0 - 0.011


def test_physics_run_without_failures_cli(tmp_path):
    """ftqp run --plant mujoco without failures: verdict ok, no failures listed, plant recorded."""
    out = tmp_path / "run"
    assert main(["run", "fig6", "--out", str(out), "--horizon", "0.5", "--no-progress", "--plant", "mujoco"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["failures"] == [] and s["plant"]["timestep"] == 0.001 and s["plant"]["joint_limits"] is False


def test_kinematic_locked_failure(tmp_path):
    """The kinematic plant takes locked failures: the joint stops at its failure, hold stops all."""
    p = _write(tmp_path, "fig5", failures=[{"joint": "q2", "at": 0.2, "mode": "locked"}], settle_timeout=0.6)
    s = run(p, tmp_path / "o", horizon=0.5, progress=False, plots=False)
    (f,) = s["failures"]
    assert f["first_acceleration"] is None and f["settle_time"] == 0.0 and f["settled_angle"] == 0.0
    assert f["peak_ee_displacement"] == 0.0


# -- sweeps -------------------------------------------------------------------------------------------
def test_sweep_times():
    assert sweep_times(10.0, 4) == [1.25, 3.75, 6.25, 8.75]
    with pytest.raises(InputError):
        sweep_times(10.0, 0)


@pytest.mark.parametrize("response", ["hold", "continue"])
def test_sweep_branch_equals_fresh_run(response):
    """Issue 8 §4: each branch (from a snapshot of the plant and a copy of the controller) equals a
    fresh run with that failure, every metric to 1e-9 relative."""
    cfg = load_config(ROOT / "configs" / "fig6.yaml")
    cfg.settle_timeout = 1.0
    rows = failure_sweep(cfg, "q2", [0.3, 0.55], controllers=["qp"], response=response, horizon=1.0)
    assert [r["time"] for r in rows] == pytest.approx([0.3, 0.55])
    for r in rows:
        fr = fresh_failure_run(cfg, FailureEvent("q2", r["time"], response=response), "qp", horizon=1.0)
        m = fr.metrics()[0]
        for key in loopmod.METRICS:
            if key in ("joint", "at", "mode", "response"):
                continue
            a, b = r[key], m[key]
            if isinstance(a, float):
                assert b == pytest.approx(a, rel=1e-9, abs=1e-12), key
            else:
                assert a == b, key


def test_failure_sweep_cli(tmp_path):
    """ftqp failure-sweep writes sweep.csv (controller, joint, time, every metric, verdict), the
    Markdown table and the plot; a failed verdict is a result (exit 0)."""
    p = _write(tmp_path, "fig6", horizon=1.0, settle_timeout=0.5)
    out = tmp_path / "sweep"
    code = main(["failure-sweep", str(p), "--joint", "q2", "--times", "2", "--out", str(out), "--no-progress"])
    assert code == 0
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    assert {"controller", "joint", "time", "verdict", "peak_ee_displacement", "predicted_swing"} <= set(rows[0])
    assert {r["controller"] for r in rows} == {"qp", "minimum_norm"}
    assert [float(r["time"]) for r in rows[:2]] == pytest.approx([0.25, 0.75])
    assert "median" in (out / "sweep.md").read_text()
    assert (out / "sweep.png").stat().st_size > 1000


def test_bench_physics_cli(tmp_path, capsys):
    """ftqp bench physics: the Markdown table (µs per physics step) and its JSON, for one robot."""
    robot = str(ROOT / "configs" / "robots" / "planar3.yaml")
    code = main(["bench", "physics", robot, "--number", "50", "--repeat", "2", "--out", str(tmp_path)])
    assert code == 0
    text = capsys.readouterr().out
    assert "physics step" in text and "planar3" in text
    r = json.loads((tmp_path / "physics.json").read_text())
    (row,) = r["results"]
    assert row["us_per_step"] > 0 and r["settings"]["steps"] == 50
