"""Physics and joint failures in tasks: (whole-body) runs on a fixed-base robot (the dual arm).

What each test proves is in its docstring.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest
import yaml

from ftqp.cli.main import main
from ftqp.errors import ConfigError, InputError
from ftqp.experiment.build import FailureEvent, build, make_plant
from ftqp.experiment.config import load_config, step_count
from ftqp.experiment.loop import FAILURE_METRICS, Run
from ftqp.experiment.run import run
from ftqp.measures.jointwise import jointwise
from ftqp.model.robot import Robot
from ftqp.sim.plants import MujocoPlant
from tests.conftest import ROOT
from tests.helpers.runs import run_steps

CONFIGS = ROOT / "configs"


def _write(tmp_path, **extra):
    raw = yaml.safe_load((CONFIGS / "dual_arm_carry.yaml").read_text())
    raw["robot"] = str(CONFIGS / "robots" / "dual_arm.xml")
    raw.update(extra)
    p = tmp_path / "da.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def _setup(**plant):
    cfg = load_config(CONFIGS / "dual_arm_carry.yaml")
    cfg.plant.type = "mujoco"
    for k, v in plant.items():
        setattr(cfg.plant, k, v)
    return cfg, build(cfg)


def WholeBodyFailureRun(setup, plant, events=(), *, horizon: float, steps: int, settle_timeout: float = 30.0) -> Run:
    """The run loop of `setup` on `plant` with `events`, over `horizon` s (`steps` rows)."""
    setup.plant, setup.horizon, setup.steps = plant, float(horizon), int(steps)
    return Run(setup, list(events), settle_timeout=settle_timeout)


def _hard_error(rec, ctrl) -> float:
    return max(float(rec.errors(t.name)[:, 0].max()) for t in ctrl.hard)


def test_physics_tracks_as_kinematic():
    """Slice A, 1: on the fixed-base dual arm the mujoco run (1 ms physics, servo reference = the
    controller's qvel, errors measured on the plant's state) keeps each hard task's error within
    max(2× the kinematic run's, 1e-3 m) over the first 1.5 s (the start transient and the
    trapezoid's acceleration phase); the recorded rates are the plant's measured ones."""
    cfg, phys_setup = _setup()
    kin_setup = build(load_config(CONFIGS / "dual_arm_carry.yaml"))
    T = 1.5
    steps = step_count(cfg, T)
    kin = run_steps(kin_setup, steps).rec
    fr = WholeBodyFailureRun(phys_setup, make_plant(cfg, phys_setup.robot), (), horizon=T, steps=steps).finish()
    assert isinstance(fr.plant, MujocoPlant)
    phys = fr.rec
    assert phys.rows == kin.rows == steps
    ek, ep = _hard_error(kin, kin_setup.controller), _hard_error(phys, phys_setup.controller)
    assert 0 < ep <= max(2 * ek, 1e-3), (ep, ek)
    np.testing.assert_array_equal(phys.qd[0], 0.0)  # a physics run starts at rest
    assert not np.allclose(phys.qd[1:], kin.qd[1:], atol=1e-6)  # measured, not commanded


def _moved(setup, k=30):
    c, q = setup.controller, setup.q0.copy()
    for i in range(k):
        q = setup.wb.integrate(q, c.step(q, i * setup.config.dt), setup.config.dt)
    return q


def test_fail_joint_compiled_equals_reference_and_fixes_the_dof():
    """Slice A, 2: WholeBodyController.fail_joint: the compiled build and build_reference give the
    same QP (1e-10) with the failed dofs' bounds fixed (free_swinging: the measured rate; locked:
    0), and the compiled and the reference step the same u, whose failed entries are exactly
    those rates while the hard rows still hold; the measure runs over the remaining joints (W's
    row and column of each failed joint zeroed, the config's W untouched)."""
    setups = [build(load_config(CONFIGS / "dual_arm_carry.yaml")) for _ in range(2)]
    ref = setups[1].controller
    ref.compiled, ref._plan = False, None
    q = _moved(setups[0])
    np.testing.assert_allclose(q, _moved(setups[1]), rtol=0, atol=1e-9)  # the same run, either build
    qd = np.random.default_rng(3).normal(scale=0.2, size=setups[0].wb.nv)
    wb = setups[0].wb
    W0 = setups[0].terms[0].W.copy()
    for s in setups:
        s.controller.fail_joint("left_elbow_joint", "free_swinging")
        s.controller.fail_joint("right_shoulder_pitch_joint", "locked")
    comp = setups[0].controller
    assert comp._plan is not None
    i = wb.joint_dof[wb.joint_index("left_elbow_joint")]
    j = wb.joint_dof[wb.joint_index("right_shoulder_pitch_joint")]
    t = 0.3
    a = comp.build(q, t, qd)
    a = {k: np.array(getattr(a, k)) for k in ("H", "c", "A", "b", "G", "h", "lb", "ub")}
    b = comp.build_reference(q, t, qd)
    for k, v in a.items():
        np.testing.assert_allclose(v, getattr(b, k), rtol=0, atol=1e-10, err_msg=k)
    assert a["lb"][i] == a["ub"][i] == qd[i] and a["lb"][j] == a["ub"][j] == 0.0
    u1, u2 = comp.step(q, t, qd), ref.step(q, t, qd)
    np.testing.assert_allclose(u1, u2, rtol=0, atol=1e-9)
    assert u1[i] == qd[i] and u1[j] == 0.0 and comp.info.s == 1.0
    qp = comp.qp
    assert np.max(np.abs(qp.A @ u1 - qp.b)) < 1e-8
    # the measure over the remaining joints
    names = comp._gm[comp._report[0].joints][0].names
    W = comp._report[0].W
    for name in ("left_elbow_joint", "right_shoulder_pitch_joint"):
        k = names.index(name)
        assert not W[k].any() and not W[:, k].any()
    np.testing.assert_array_equal(setups[0].terms[0].W, W0)
    jw = jointwise(setups[0].robot, q)
    g = jw.g[[setups[0].robot.joint_names.index(n) for n in names]]
    assert comp.info.f == pytest.approx(float(g @ W @ g), rel=1e-10)
    assert comp.info.f < float(g @ W0 @ g)


def test_fail_joint_refuses_bad_arguments():
    """fail_joint: an unknown joint (listing the joints), a bad mode, a second failure of one joint,
    and a free-swinging failure stepped without measured rates are InputErrors."""
    c = build(load_config(CONFIGS / "dual_arm_carry.yaml")).controller
    with pytest.raises(InputError, match=r"unknown joint 'elbow'.*left_shoulder_pitch_joint"):
        c.fail_joint("elbow")
    with pytest.raises(InputError, match="free_swinging, locked"):
        c.fail_joint("left_elbow_joint", "melted")
    c.fail_joint("left_elbow_joint")
    with pytest.raises(InputError, match="already failed"):
        c.fail_joint("left_elbow_joint", "locked")
    with pytest.raises(InputError, match="needs the measured rates"):
        c.step(c.q0, 0.0)


@pytest.mark.parametrize("joint", ["left_shoulder_pitch_joint", "left_elbow_joint", "right_wrist_pitch_joint"])
def test_hold_from_rest_first_acceleration_is_a(joint):
    """Slice A, 2: hold, zero damping, a failure at t = 0 (the arms at rest): the failed joint's
    first acceleration in the physics equals the measure a_i (22) at that configuration to 1e-6
    relative. The dual arm's joints carry motor armature (G1 values) and the plant keeps the
    failed joint's rotor attached, so the physics is a_i with M_ii + armature
    (``Robot(armature=True)``), and so is ``predicted_acceleration`` (the robot as loaded, without
    the rotor, would predict 1.9 % more on the shoulder pitch and twice as much on a wrist)."""
    cfg, setup = _setup()
    ev = FailureEvent(joint, 0.0, "free_swinging", 0.0, 0.0, "hold")
    fr = WholeBodyFailureRun(
        setup, make_plant(cfg, setup.robot), [ev], horizon=0.02, steps=3, settle_timeout=0.05
    ).finish()
    m = fr.metrics()[0]
    i = setup.robot.joint_names.index(joint)
    with_rotor = Robot(model=setup.robot.model, name="dual arm with rotors", armature=True)
    a = jointwise(with_rotor, setup.q0).a[i]
    assert m["predicted_acceleration"] == pytest.approx(a, rel=1e-12)
    assert abs(jointwise(setup.robot, setup.q0).a[i] - a) > 1e-3 * abs(a)  # the rotor matters here
    assert abs(m["first_acceleration"] - a) <= 1e-6 * max(1.0, abs(a)), (m["first_acceleration"], a)
    assert m["settle_time"] is None and m["task_completed"] is False


@pytest.mark.parametrize("joint", ["left_elbow_joint", "right_shoulder_roll_joint"])
def test_hold_with_damping_settles_at_predicted_swing(joint):
    """Slice A, 2: hold with critical damping: the failed joint settles at θ̂ (38–39) to 1e-3 rad,
    and the peak displacement of the hands is at least the settled one."""
    cfg, setup = _setup()
    robot = setup.robot
    i = robot.joint_names.index(joint)
    jw = jointwise(robot, setup.q0)
    plant = make_plant(cfg, robot)
    plant.reset(setup.q0)
    M = np.zeros((robot.nq, robot.nq))
    mujoco.mj_fullM(plant.model, plant.data, M)
    b = 2.0 * math.sqrt(M[i, i] * max(math.hypot(jw.g[i], jw.dg[i, i]), 1e-9))
    ev = FailureEvent(joint, 0.0, "free_swinging", b, 0.0, "hold")
    fr = WholeBodyFailureRun(setup, plant, [ev], horizon=0.02, steps=3, settle_timeout=60.0).finish()
    m = fr.metrics()[0]
    assert m["settle_time"] is not None
    assert abs(m["settled_angle"] - jw.swing[i]) <= 1e-3, (m["settled_angle"], jw.swing[i])
    assert m["peak_ee_displacement"] >= m["settled_ee_displacement"] > 0


def test_continue_passes_the_measured_rate_and_brake_locks():
    """continue: after the detection the controller's qvel at the failed dof is the plant's measured
    rate (a passive disturbance) and the other dofs track; brake_then_continue: the failed joint
    stops and stays, and the hands keep within the tolerance on the remaining joints."""
    cfg, setup = _setup()
    joint = "left_elbow_joint"
    i = setup.robot.joint_names.index(joint)
    ev = FailureEvent(joint, 0.5, "free_swinging", 5.0, 0.0, "continue")
    fr = WholeBodyFailureRun(setup, make_plant(cfg, setup.robot), [ev], horizon=0.8, steps=81, settle_timeout=0.3)
    fr.run_to(0.6)
    q, qd = fr.plant.q, fr.plant.qd
    u = fr.ctrl.step(q, 0.6, qd=qd)
    assert fr.ctrl.failed_joints == {joint: "free_swinging"}
    assert u[i] == qd[i] != 0.0
    cfg, setup = _setup()
    ev = FailureEvent(joint, 0.5, "free_swinging", 0.0, 0.0, "brake_then_continue")
    fr = WholeBodyFailureRun(setup, make_plant(cfg, setup.robot), [ev], horizon=1.0, steps=101, settle_timeout=0.5)
    fr.finish()
    rec = fr.rec
    after = rec.t[: rec.rows] >= 0.5 + 1e-9
    assert np.ptp(rec.q[: rec.rows][after, i]) < 1e-9 and np.abs(rec.qd[: rec.rows][after, i]).max() < 1e-6
    m = fr.metrics()[0]
    assert m["task_completed"] is True and m["max_task_error_after"] < cfg.tolerance


def test_failure_run_writes_summary_plots_and_csv(tmp_path, capsys):
    """The CLI on a tasks: config: --plant mujoco --fail JOINT@T --response hold writes
    summary.json with plant and failures[] (every metric of issue 8 §3), the failure plot and
    trajectory rows past the horizon while the joint settles; the run leaves its path: exit 1."""
    p = _write(tmp_path, settle_timeout=0.3)
    out = tmp_path / "o"
    args = ["run", str(p), "--plant", "mujoco", "--fail", "left_elbow_joint@0.2", "--horizon", "0.4"]
    code = main([*args, "--response", "hold", "--out", str(out), "--no-progress"])
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["plant"]["type"] == "mujoco" and s["plant"]["timestep"] == 0.001
    (f,) = s["failures"]
    assert set(FAILURE_METRICS) <= set(f) and f["joint"] == "left_elbow_joint" and f["at"] == pytest.approx(0.2)
    assert f["task_completed"] is False and f["peak_ee_displacement"] > 0
    assert (out / "failure_left_elbow_joint.png").stat().st_size > 1000
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) - 1 == s["steps"] == 51  # t = 0 … 0.5 s: 0.2 s failure + 0.3 s settle timeout
    assert "verdict: failed" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("failure", "field", "says"),
    [
        ({"joint": "elbow", "at": 0.2}, "failures.0.joint", "unknown joint 'elbow'; allowed: the joints of"),
        ({"joint": "left_elbow_joint", "at": 9.0}, "failures.0.at", "past the run's horizon of 4 s"),
        ({"joint": "left_elbow_joint", "at": 0.2, "response": "pray"}, "failures.0.response", "hold"),
        ({"joint": "left_elbow_joint", "at": -1.0}, "failures.0.at", "greater than or equal to 0"),
    ],
)
def test_bad_failures_name_file_and_field(tmp_path, failure, field, says):
    """A failure of a joint not in the robot (the joints listed), past the horizon, with an unknown
    response or a negative time: a ConfigError naming the file and the field, nothing run."""
    p = _write(tmp_path, plant={"type": "mujoco"}, failures=[failure])
    with pytest.raises(ConfigError) as ei:
        run(p, tmp_path / "o", progress=False, plots=False)
    msg = str(ei.value)
    assert str(p) in msg and field in msg and says in msg, msg


def test_failure_sweep_takes_a_tasks_config():
    """Issue 13 §4: failure-sweep branches tasks: runs on a fixed-base robot as it does arm runs,
    under both controllers, each branch equal to a fresh run with that failure (1e-9); the paper's
    gradient projection is refused there, naming its rule."""
    from ftqp.experiment.sweep import failure_sweep, fresh_failure_run

    cfg = load_config(CONFIGS / "dual_arm_carry.yaml")
    cfg.settle_timeout = 0.4
    rows = failure_sweep(cfg, "left_elbow_joint", [0.5, 1.0], controllers=("qp", "minimum_norm"), horizon=1.2)
    assert [(r["controller"], r["time"]) for r in rows] == [
        ("qp", 0.5), ("qp", 1.0), ("minimum_norm", 0.5), ("minimum_norm", 1.0),
    ]  # fmt: skip
    for r in rows:
        assert r["peak_ee_displacement"] > 1e-3 and set(FAILURE_METRICS) <= set(r)
    fresh = fresh_failure_run(cfg, FailureEvent("left_elbow_joint", 1.0), "minimum_norm", horizon=1.2).metrics()[0]
    for k in ("peak_ee_displacement", "settled_ee_displacement", "first_acceleration", "settled_angle"):
        assert rows[3][k] == pytest.approx(fresh[k], rel=1e-9, abs=1e-12), k
    with pytest.raises(ConfigError, match=r"field 'controller.type'.*gradient_projection.*one hard frame task"):
        failure_sweep(cfg, "left_elbow_joint", 2, controllers=("gradient_projection",))


def test_kinematic_plant_locked_failure(tmp_path):
    """A locked failure needs no physics: on the kinematic plant the joint stops at its failure and the
    two hands carry on with the other 13 joints within the tolerance (verdict ok, task completed)."""
    failure = {"joint": "left_elbow_joint", "at": 0.3, "mode": "locked", "response": "brake_then_continue"}
    p = _write(tmp_path, failures=[failure])
    s = run(p, tmp_path / "o", horizon=0.6, progress=False, plots=False)
    assert s["plant"] == {"type": "kinematic"} and s["verdict"] == "ok", s["verdict_reasons"]
    (f,) = s["failures"]
    assert f["task_completed"] is True and f["max_task_error_after"] < s["tolerance"]
    data = np.genfromtxt(tmp_path / "o" / "trajectory.csv", delimiter=",", names=True)
    after = data["t"] >= 0.3 - 1e-9
    assert np.ptp(data["q_left_elbow_joint"][after]) == 0.0 and np.ptp(data["q_left_elbow_joint"]) > 0


def test_failed_controller_copies_step_the_same():
    """A controller told of a failure keeps it through deepcopy and pickle (what a failure branch
    forks): the copies' compiled steps equal the original's bit for bit, failed dof included."""
    import copy
    import pickle

    s = build(load_config(CONFIGS / "dual_arm_carry.yaml"))
    c = s.controller
    q = _moved(s, 10)
    c.fail_joint("left_elbow_joint", "free_swinging")
    qd = np.full(s.wb.nv, 0.05)
    copies = [copy.deepcopy(c), pickle.loads(pickle.dumps(c))]
    u = c.step(q, 0.1, qd)
    for other in copies:
        assert other.failed_joints == {"left_elbow_joint": "free_swinging"} and other._plan is not None
        np.testing.assert_array_equal(other.step(q, 0.1, qd), u)
        assert other.info.f == c.info.f
