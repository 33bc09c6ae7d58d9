"""What a ``tasks:`` (whole-body) run writes besides its data: plots, progress, and a clear refusal of
the physics options it does not have yet."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import yaml

from ftqp.errors import ConfigError
from ftqp.experiment.run import run
from tests.conftest import ROOT

#: the subprocesses get a fresh HOME but the suite's numba cache (ftqp._numba_cache set it when the
#: suite imported ftqp): with a HOME of their own they would compile every kernel again (~20 s each)
NUMBA_CACHE = {k: v for k, v in os.environ.items() if k == "NUMBA_CACHE_DIR"}

CONFIGS = ROOT / "configs"
PLOTS = ("criterion.png", "task_errors.png", "joint_rates.png", "com_margin.png")


def _png(path) -> bool:
    return path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_humanoid_run_draws_its_plots_and_lists_them(tmp_path, capsys):
    s = run(CONFIGS / "humanoid_reach.yaml", tmp_path / "hr", horizon=0.1, progress=True)
    assert s["completed"] and s["verdict"] == "ok", s["verdict_reasons"]
    for name in PLOTS:
        assert _png(tmp_path / "hr" / name), name
        assert s["files"][name.removesuffix(".png") + "_plot"] == str(tmp_path / "hr" / name)
    # stderr is not a terminal under capsys: a line at every 10 % of the 21 steps
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("humanoid_reach: ")]
    assert len(err) == 10 and err[-1].startswith("humanoid_reach: 100% (21/21 steps, "), err


def test_no_com_support_no_com_plot_and_plots_can_be_turned_off(tmp_path, capsys):
    s = run(CONFIGS / "dual_arm_carry.yaml", tmp_path / "da", horizon=0.05, progress=False)
    assert s["verdict"] == "ok"
    assert all(_png(tmp_path / "da" / n) for n in PLOTS[:3]) and not (tmp_path / "da" / PLOTS[3]).exists()
    assert capsys.readouterr().err == ""  # progress off
    off = run(CONFIGS / "dual_arm_carry.yaml", tmp_path / "off", horizon=0.05, progress=False, plots=False)
    assert not any((tmp_path / "off" / n).exists() for n in PLOTS) and "criterion_plot" not in off["files"]
    raw = yaml.safe_load((CONFIGS / "dual_arm_carry.yaml").read_text())
    raw["plots"] = {"enabled": False}
    raw["robot"] = str(CONFIGS / "robots" / "dual_arm.xml")
    (tmp_path / "cfg.yaml").write_text(yaml.safe_dump(raw))
    run(tmp_path / "cfg.yaml", tmp_path / "cfg", horizon=0.05, progress=False)
    assert not any((tmp_path / "cfg" / n).exists() for n in PLOTS)


@pytest.mark.parametrize(
    ("change", "field", "says"),
    [
        ({"plant": {"type": "mujoco"}}, "controller.level", "set controller.level: acceleration"),
        (
            {"failures": [{"joint": "right_elbow_joint", "at": 0.5, "mode": "locked"}]},
            "controller.level",
            "no contact forces to keep",
        ),
    ],
)
def test_physics_options_are_refused_for_tasks_runs(tmp_path, change, field, says):
    """A floating-base tasks: run is kinematic: asking it for physics or failures is an error naming the
    field, not a silent kinematic run (fixed-base tasks: runs have both: tests/experiment/test_wholebody_physics.py)."""
    raw = yaml.safe_load((CONFIGS / "humanoid_reach.yaml").read_text())
    raw["robot"]["path"] = str(CONFIGS / "robots" / "humanoid.xml")
    raw.update(change)
    path = tmp_path / "hr.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as ei:
        run(path, tmp_path / "out", progress=False)
    assert ei.value.field == field and says in str(ei.value) and str(path) in str(ei.value)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "option", [["--plant", "mujoco"], ["--plant", "mujoco", "--fail", "right_elbow_joint@0.5", "--response", "hold"]]
)
def test_cli_physics_overrides_on_a_tasks_run_exit_2(tmp_path, option):
    p = subprocess.run(
        [sys.executable, "-m", "ftqp.cli", "run", "humanoid_reach", "--out", str(tmp_path / "o"), *option],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "COLUMNS": "200", **NUMBA_CACHE},
        timeout=120,
    )
    assert p.returncode == 2, p.stderr
    said = " ".join(p.stderr.split())  # the CLI wraps its message at the terminal's width
    assert "set controller.level: acceleration" in said and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


def test_base_tilt_in_the_summary_is_the_base_z_axis_angle(tmp_path):
    """max_base_tilt / final_base_tilt: the angle of the floating base's z axis from world z (rad),
    checked against MuJoCo's quaternion-to-matrix on every row of trajectory.csv."""
    import mujoco
    import numpy as np

    s = run(CONFIGS / "humanoid_reach.yaml", tmp_path / "hr", horizon=0.4, progress=False, plots=False)
    d = np.loadtxt(tmp_path / "hr" / "trajectory.csv", delimiter=",", skiprows=1)
    tilt = []
    for quat in d[:, 4:8]:
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, quat / np.linalg.norm(quat))
        tilt.append(np.arccos(np.clip(R[8], -1.0, 1.0)))
    assert s["max_base_tilt"] == pytest.approx(max(tilt), abs=1e-12)
    assert s["final_base_tilt"] == pytest.approx(tilt[-1], abs=1e-12) and s["max_base_tilt"] > 1e-4
    fixed = run(CONFIGS / "dual_arm_carry.yaml", tmp_path / "da", horizon=0.05, progress=False, plots=False)
    assert fixed["max_base_tilt"] is None and fixed["min_com_margin"] is None


def test_an_interrupt_while_drawing_keeps_the_summary(tmp_path, monkeypatch):
    """Ctrl-C while the pictures are drawn: every step was computed, so trajectory.csv and
    summary.json are in the output folder (written before the pictures), and the interrupt goes on."""
    import json

    import ftqp.viz.wholebody_plots as wp

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(wp, "write_wholebody_plots", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(CONFIGS / "dual_arm_carry.yaml", tmp_path / "da", horizon=0.05, progress=False)
    s = json.loads((tmp_path / "da" / "summary.json").read_text())
    assert s["completed"] and s["steps"] == 6 and (tmp_path / "da" / "trajectory.csv").is_file()
