"""A run says whether it worked: the verdict function, the start check, the tolerance, and the
four runs that used to end `completed: true`, exit 0 (issue 6 §2), through the real CLI process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp
import ftqp.experiment.run as runmod
from ftqp.cli.main import main
from ftqp.control.controllers import ControllerParams, MeasureTerm, make_controller
from ftqp.errors import RunFailed
from ftqp.experiment.build import build
from ftqp.experiment.build.arm import start_check
from ftqp.experiment.config import load_config
from ftqp.experiment.verdict import verdict
from ftqp.measures.weights import normalized
from ftqp.model.kinematics import FrameTask, exp_rotation
from ftqp.trajectory.paths import Path3
from tests.conftest import PLANAR, ROOT

LINE = {"frame": "ee", "track": ["x", "y"], "path": {"type": "line", "start": [2.0, -1.9, 0.0], "duration": 5.0}}


def _config(tmp_path: Path, name: str = "run.yaml", **over) -> Path:
    cfg = {
        "robot": str(PLANAR),
        "task": LINE,
        "measure": {"kind": "torque", "weights": "normalized"},
        "plots": {"enabled": False},
    }
    cfg.update(over)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(cfg))
    return p


def _line(start, end, duration=5.0) -> dict:
    return {**LINE, "path": {"type": "line", "start": list(start), "end": list(end), "duration": duration}}


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    return subprocess.run(
        [sys.executable, "-m", "ftqp.cli.main", *args], capture_output=True, text=True, timeout=600, env=env
    )


def _tail(text: str) -> list[str]:
    """The verdict block: the lines from the last 'verdict:' line to the end."""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    k = max(i for i, ln in enumerate(lines) if ln.startswith("verdict:"))
    return lines[k:]


# -- the verdict function -----------------------------------------------------------------------------


def _task(**errors) -> dict:
    """The ``tasks`` entry of a run with one hard frame task, its errors replaced by `errors`."""
    return {"tasks": {"task": {"type": "frame", "hard": True, "weight": None, "max_position_error": 1e-4,
                               "max_rotation_error": None, **errors}}}  # fmt: skip


GOOD = {
    "completed": True,
    "reason": None,
    "steps": 101,
    "tolerance": 0.01,
    **_task(),
    "tolerance_exceeded_at": None,
    "start_check": {"sigma_min": 0.4, "singular_threshold": 1e-3},
    "max_limit_violation": 0.0,
    "infeasible_steps": 0,
    "min_task_velocity_scale": 1.0,
    "solver_failures": 0,
    "rate_cap_source": "model",
    "uncapped_joints": [],
    "velocity_limit_exceeded": None,
}


def test_verdict_ok_when_nothing_is_wrong():
    assert verdict(GOOD) == ("ok", [])
    # a CoM on the shrunk polygon's edge, within the tolerance, is inside
    assert verdict({**GOOD, "limits": [{"margin": 0.02, "min_margin": -1e-3}]}) == ("ok", [])


@pytest.mark.parametrize(
    "change, words",
    [
        ({"completed": False, "reason": "interrupted (KeyboardInterrupt)", "steps": 7}, ["stopped early", "7 steps"]),
        ({"completed": False, "reason": "RunFailed: bad rates"}, ["stopped early", "RunFailed"]),
        (
            {**_task(max_position_error=0.0125), "tolerance_exceeded_at": {"t": 1.5, "task": "task"}},
            ["position error 0.0125 m", "tolerance 0.01 m", "t = 1.5 s"],
        ),
        (_task(max_rotation_error=0.02), ["rotation error 0.02 rad", "tolerance 0.01 rad"]),
        ({"start_check": {"sigma_min": 5.98e-4, "singular_threshold": 1e-3}}, ["singular", "0.000598", "0.001"]),
        ({"max_limit_violation": 0.2}, ["left its limits", "0.2"]),
        ({"max_limit_violation": 1e-3}, ["left its limits", "0.001"]),  # kinematic: 1e-9 slack
        (
            {"limits": [{"type": "com_support", "margin": 0.02, "min_margin": -0.03}]},
            ["com_support 0", "shrunk by its margin 0.02 m", "by up to 0.03 m"],
        ),
        ({"max_limit_violation": 0.02, "plant": {"type": "mujoco"}}, ["left its limits", "0.02"]),  # > tolerance
    ],
)
def test_verdict_failed(change, words):
    v, reasons = verdict({**GOOD, **change})
    assert v == "failed" and len(reasons) == 1
    for w in words:
        assert w in reasons[0], reasons


@pytest.mark.parametrize(
    "change, words",
    [
        ({"infeasible_steps": 12, "min_task_velocity_scale": 0.31}, ["12 of 101 steps", "s = 0.31"]),
        ({"infeasible_steps": 3, "solver_failures": 2}, ["3 of 101", "2 unsolved"]),
        ({"rate_cap_source": "unknown"}, ["no joint rate cap known", "rate_cap: none"]),
        ({"uncapped_joints": ["q2", "q3"]}, ["no velocity limit known for joints q2, q3"]),
        (
            {"velocity_limit_exceeded": {"joint": "joint2", "rate": 3.1, "limit": 2.175, "t": 0.5}},
            ["joint2 at 3.1 > 2.17", "t = 0.5 s"],
        ),
        (  # a servo lagging a limit it is driven against, within the tolerance
            {"max_limit_violation": 1.15e-3, "plant": {"type": "mujoco"}},
            ["servo passed a joint limit by up to 0.00115", "tolerance 0.01"],
        ),
    ],
)
def test_verdict_degraded(change, words):
    v, reasons = verdict({**GOOD, **change})
    assert v == "degraded" and len(reasons) == 1
    for w in words:
        assert w in reasons[0], reasons


def test_verdict_tolerance_is_inclusive_and_failures_come_first():
    assert verdict({**GOOD, **_task(max_position_error=0.01)})[0] == "ok"
    v, reasons = verdict({**GOOD, "rate_cap_source": "unknown", **_task(max_position_error=0.5), "infeasible_steps": 1})
    assert v == "failed" and len(reasons) == 3
    assert "position error" in reasons[0] and "steps scaled" in reasons[1] and "rate cap" in reasons[2]
    # a summary of an explicit `rate_cap: none` run records no cap reason
    assert verdict({**GOOD, "rate_cap_source": "none"}) == ("ok", [])


# -- the four cases of issue 6 §2, through `python -m ftqp.cli.main run` --------------------------------------


def test_line_partly_outside_the_workspace_fails(tmp_path):
    """(a) planar3 reaches 3 m; the line ends 3.55 m away: the arm cannot follow it."""
    cfg = _config(tmp_path, task=_line([2.0, -1.9, 0.0], [3.0, -1.9, 0.0]), controller={"rate_cap": "none"})
    # the premise, from the robot file and the path the run follows: the start within reach, the end not
    reach = sum(j["a"] for j in yaml.safe_load(PLANAR.read_text())["joints"])  # links along x at q = 0
    path = build(load_config(cfg)).arm.path
    start, end = path.sample(0.0)[0], path.sample(path.duration)[0]
    assert np.linalg.norm(start) < reach < np.linalg.norm(end) - 0.5, (reach, start, end)
    out = tmp_path / "out"
    proc = _cli("run", str(cfg), "--out", str(out), "--no-progress")
    assert proc.returncode == 1, proc.stderr
    tail = _tail(proc.stdout)
    assert tail[0] == "verdict: failed"
    assert any("position error" in t and "exceeded the tolerance 0.01 m" in t for t in tail[1:]), tail
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is True and s["verdict"] == "failed"
    assert s["max_position_error"] > 1.0 and s["tolerance_exceeded_at"]["t"] > 0
    # ftqp.run returns the failed summary, it does not raise
    s2 = ftqp.run(cfg, tmp_path / "again", horizon=2.0, progress=False)
    assert s2["verdict"] == "failed" and s2["verdict_reasons"][0].startswith("position error")
    assert s2["tolerance_exceeded_at"] == s["tolerance_exceeded_at"]


def test_singular_start_is_reported(tmp_path):
    """(b) q = (0, 0.001, 0): the arm stretched out, task Jacobian nearly singular; the first
    steps command hundreds of rad/s. planar3 has no velocity limits, so nothing caps them: the
    verdict says the start is singular and that no cap was known."""
    cfg = _config(tmp_path, task=_line([3.0, 0.0, 0.0], [2.0, -1.0, 0.0]), initial={"q": [0.0, 0.001, 0.0]})
    out = tmp_path / "out"
    proc = _cli("run", str(cfg), "--out", str(out), "--no-progress")
    assert proc.returncode == 1, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    smin = s["start_check"]["sigma_min"]
    assert 0 < smin < 1e-3 and s["infeasible_steps"] == 0
    assert s["peak_joint_rate"] > 100.0 and s["rate_caps"] is None and s["rate_cap_source"] == "unknown"
    tail = _tail(proc.stdout)
    assert tail[0] == "verdict: failed"
    singular = [t for t in tail if "singular" in t]
    assert singular and f"{smin:.3g}" in singular[0] and "singular_threshold 0.001" in singular[0]
    assert any("no joint rate cap known" in t for t in tail)
    assert "no joint rate cap known" in proc.stderr  # the warning, once
    assert proc.stderr.count("no joint rate cap known") == 1


def test_singular_threshold_is_a_config_key(tmp_path):
    cfg = _config(
        tmp_path,
        task=_line([3.0, 0.0, 0.0], [2.9, -0.1, 0.0], 1.0),
        initial={"q": [0.0, 0.001, 0.0]},
        singular_threshold=0.0,
        tolerance=10.0,
        controller={"rate_cap": "none"},
        horizon=0.05,
    )
    s = ftqp.run(cfg, tmp_path / "out", progress=False)
    assert not any("singular" in r for r in s["verdict_reasons"])
    assert s["verdict"] == "ok" and s["tolerance"] == 10.0


def test_start_off_the_path_is_refused(tmp_path):
    """(c) an explicit initial q whose hand is 3.25 m from the path's start."""
    cfg = _config(tmp_path, task=_line([2.0, -1.9, 0.0], [-2.0, -1.9, 0.0]), initial={"q": [0.0, 0.5, 0.5]})
    out = tmp_path / "out"
    proc = _cli("run", str(cfg), "--out", str(out), "--no-progress")
    assert proc.returncode == 2
    err = " ".join(proc.stderr.split())
    assert "field 'initial.q'" in err and str(cfg) in err
    assert "3.248 m from the path's start position [2.0, -1.9, 0.0]" in err and "tolerance 0.01" in err
    assert "Traceback" not in proc.stderr and not (out / "summary.json").exists()


def test_start_outside_the_joint_limits_is_refused(tmp_path):
    cfg = load_config(_config(tmp_path, task=_line([2.0, -1.9, 0.0], [1.0, -1.9, 0.0]), initial={"q": [3.5, 0, 0]}))
    with pytest.raises(ftqp.ConfigError) as info:
        build(cfg)
    assert info.value.field == "initial.q" and "q1 = 3.5 not in [-3.14159, 3.14159]" in str(info.value)
    # the start check itself, on a searched start (field `initial`)
    s = build(load_config(_config(tmp_path, "searched.yaml", task=_line([2.0, -1.9, 0.0], [1.0, -1.9, 0.0]))))
    with pytest.raises(ftqp.ConfigError) as info:
        start_check(s.config, s.arm, np.array([0.0, 3.3, 0.0]))
    assert info.value.field == "initial" and "outside the joint limits" in str(info.value)
    assert start_check(s.config, s.arm, s.q0)["position_error"] < 1e-6


def test_more_tracked_axes_than_joints_is_refused(tmp_path):
    """(d) a one-joint arm cannot follow an x-y path."""
    one = {
        "name": "one",
        "gravity": [0.0, -9.81, 0.0],
        "joints": [
            {
                "name": "q1",
                "type": "revolute",
                "a": 1.0,
                "limits": [-3.1, 3.1],
                "link": {"mass": 1.0, "com": [-0.5, 0, 0], "inertia": [1e-9, 0.083, 0.083, 0, 0, 0]},
            }
        ],
    }
    (tmp_path / "one.yaml").write_text(yaml.safe_dump(one))
    cfg = _config(tmp_path, robot="one.yaml", task=_line([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]))
    out = tmp_path / "out"
    proc = _cli("run", str(cfg), "--out", str(out), "--no-progress")
    assert proc.returncode == 2
    err = " ".join(proc.stderr.split())
    assert "field 'task.track'" in err and "tracks 2 axes (x, y)" in err and "has 1 joint" in err
    assert not (out / "summary.json").exists()
    with pytest.raises(ftqp.ConfigError) as info:
        build(load_config(cfg))
    assert info.value.field == "task.track"


def test_ok_run_prints_its_verdict_last_and_exits_0(tmp_path, capsys):
    cfg = _config(tmp_path, task=_line([2.0, -1.9, 0.0], [1.0, -1.9, 0.0]), controller={"rate_cap": 2.0})
    assert main(["run", str(cfg), "--out", str(tmp_path / "out"), "--no-progress", "--horizon", "0.5"]) == 0
    assert _tail(capsys.readouterr().out) == ["verdict: ok"]
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["verdict"] == "ok" and s["verdict_reasons"] == [] and s["rate_caps"] == [2.0, 2.0, 2.0]


def test_degraded_run_exits_0(tmp_path, capsys):
    """Tracking held, no cap known: degraded, exit status 0; each reason is one line."""
    cfg = _config(tmp_path, task=_line([2.0, -1.9, 0.0], [1.0, -1.9, 0.0]))
    assert main(["run", str(cfg), "--out", str(tmp_path / "out"), "--no-progress", "--horizon", "0.5"]) == 0
    tail = _tail(capsys.readouterr().out)
    assert tail[0] == "verdict: degraded" and len(tail) == 2
    assert tail[1].startswith("  - no joint rate cap known") and tail[1].endswith("to run uncapped on purpose)")


# -- tolerance: position and rotation apart ---------------------------------------------------------


def test_position_and_rotation_errors_are_measured_apart():
    """The step kernel reports ‖e‖ of the tracked position axes (m) and rotation axes (rad)
    separately; task_error stays their combined norm."""
    robot = ftqp.load_robot(ROOT / "configs/robots/panda.xml")
    task = FrameTask(robot, "ee", "pose")
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.7])
    task.update(q)
    p0, R0 = task.position(), task.rotation()
    R_d = exp_rotation([0.0, 0.0, 0.1]) @ R0  # 0.1 rad about world z
    p_d = p0 + np.array([0.03, 0.04, 0.0])  # 0.05 m away
    path = Path3([p_d, p_d], [R_d, R_d], duration=1.0)
    ctrl = make_controller(
        robot, task, path, [MeasureTerm("torque", normalized(robot, "torque"))], ControllerParams(rate_cap=None)
    )
    ctrl.step(q, 0.0)
    info = ctrl.info
    assert info.position_error == pytest.approx(0.05, abs=1e-12)
    assert info.rotation_error == pytest.approx(0.1, abs=1e-9)
    assert info.task_error == pytest.approx(np.hypot(0.05, 0.1), abs=1e-9)


def test_rotation_tolerance_in_a_pose_run(tmp_path):
    """A K-1207i pose run records both errors; a tolerance below its rotation error fails it on
    the rotation axes (rad), not the position ones."""
    cfg = yaml.safe_load((ROOT / "configs/fig10_T3.25.yaml").read_text())
    cfg["robot"] = str(ROOT / "configs/robots/k1207i.yaml")
    cfg["task"] = str(ROOT / "tasks/k1207i_line_T3.25.yaml")
    cfg["plots"] = {"enabled": False}
    (tmp_path / "pose.yaml").write_text(yaml.safe_dump(cfg))
    s = ftqp.run(tmp_path / "pose.yaml", tmp_path / "a", horizon=1.0, progress=False)
    pe, re = s["max_position_error"], s["max_rotation_error"]
    assert s["verdict"] == "ok" and 0 < re < 1e-3 and 0 < pe < 1e-3
    assert abs(np.log(re / pe)) > 0.1  # the two differ: a tolerance between them fails one only
    cfg["tolerance"] = float(np.sqrt(pe * re))
    (tmp_path / "tight.yaml").write_text(yaml.safe_dump(cfg))
    s2 = ftqp.run(tmp_path / "tight.yaml", tmp_path / "b", horizon=1.0, progress=False)
    assert s2["verdict"] == "failed"
    which = "rotation" if re > pe else "position"
    assert len(s2["verdict_reasons"]) == 1 and s2["verdict_reasons"][0].startswith(f"{which} error")


def test_tolerance_must_be_positive(tmp_path):
    with pytest.raises(ftqp.ConfigError) as info:
        load_config(_config(tmp_path, tolerance=0.0))
    assert info.value.field == "tolerance"


# -- stopping early ----------------------------------------------------------------------------------


def _patch_step(monkeypatch, after: int, exc: BaseException):
    real = runmod.build

    def patched(config, *args, **kw):
        setup = real(config, *args, **kw)
        inner, calls = setup.controller.step, [0]

        def step(q, t, qd=None):
            if calls[0] == after:
                raise exc
            calls[0] += 1
            return inner(q, t, qd=qd)

        setup.controller.step = step
        return setup

    monkeypatch.setattr(runmod, "build", patched)


def test_interrupted_run_fails_and_cli_exits_130(tmp_path, monkeypatch, capsys):
    _patch_step(monkeypatch, 5, KeyboardInterrupt())
    rc = main(["run", str(ROOT / "configs/fig8.yaml"), "--out", str(tmp_path), "--no-progress"])
    assert rc == 130
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["completed"] is False and s["verdict"] == "failed"
    assert "stopped early after 5 steps" in s["verdict_reasons"][0]
    err = capsys.readouterr().err
    assert "verdict: failed" in err and "stopped early" in err


def test_error_mid_run_fails_with_exit_1(tmp_path, monkeypatch, capsys):
    _patch_step(monkeypatch, 4, RunFailed("the controller returned invalid joint rates"))
    rc = main(["run", str(ROOT / "configs/fig8.yaml"), "--out", str(tmp_path), "--no-progress"])
    assert rc == 1
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["completed"] is False and s["verdict"] == "failed" and "RunFailed" in s["verdict_reasons"][0]
    err = capsys.readouterr().err
    assert "invalid joint rates" in err and "verdict: failed" in err and "Traceback" not in err


def test_verdict_judges_hard_joint_space_tasks_of_a_wholebody_run():
    """A hard joint or posture task (max_joint_error, rad or m) is judged like the frame-like ones;
    a soft one is not."""
    tasks = {"hand": {"hard": True, "max_position_error": 1e-4, "max_rotation_error": None}}
    hard = {"elbow": {"hard": True, "max_joint_error": 0.5}}
    soft = {"posture": {"hard": False, "max_joint_error": 0.5}}
    assert verdict({**GOOD, "tasks": {**tasks, **soft}}) == ("ok", [])
    v, reasons = verdict({**GOOD, "tasks": {**tasks, **hard}})
    assert v == "failed" and len(reasons) == 1
    assert "task 'elbow'" in reasons[0] and "joint error 0.5 rad or m" in reasons[0]


def test_branch_verdict_reads_the_velocity_limits_as_the_summary_does():
    """branch_verdict's velocity-limit check (no peaks computed) is the summary's, exceeded or not."""
    from ftqp.experiment.loop import Run
    from ftqp.experiment.summary import _rates, _velocity_limit_exceeded

    cfg = load_config(ROOT / "configs" / "fig6.yaml")
    cfg.plant.type = "mujoco"
    setup = build(cfg, None)
    run = Run(setup, ())
    run.run_to(0.5)
    rec = run.rec
    assert _velocity_limit_exceeded(setup, rec) == _rates(setup, rec)["velocity_limit_exceeded"]
    rec.qd[3, setup.wb.joint_dof[1]] = 1e3  # far over the model's limit
    over = _velocity_limit_exceeded(setup, rec)
    if np.isfinite(np.asarray(setup.wb.velocity_limit, dtype=float)).any():
        assert over is not None and over["steps_over"] == 1
    assert over == _rates(setup, rec)["velocity_limit_exceeded"]
