"""Closed-loop runs: every shipped config, output files, interruption, inverse-dynamics torques, CLI."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp.experiment.run as runmod
from ftqp.cli.main import main
from ftqp.errors import RunFailed
from ftqp.experiment.outputs import columns
from ftqp.experiment.run import run
from ftqp.experiment.torques import joint_torques
from ftqp.measures.jointwise import jointwise
from tests.conftest import ROOT
from tests.helpers.runs import patch_step

CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
#: the single-task (task:) configs; the whole-body (tasks:) ones: tests/test_wholebody_config.py
ARM_CONFIGS = [p for p in CONFIGS if "tasks" not in yaml.safe_load(p.read_text())]

SUMMARY_KEYS = {
    "worst_normalized_criterion",
    "mean_normalized_criterion",
    "peak_joint_rate",
    "peak_joint_rate_norm",
    "max_task_error",
    "infeasible_steps",
    "steps",
    "step_us_p50",
    "step_us_p99",
    "controller",
    "solver",
    "versions",
    "config",
    "machine",
    "completed",
    "reason",
}


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float).reshape(len(rows) - 1, len(rows[0]))


def test_paper_configs_shipped():
    names = {p.stem for p in CONFIGS}
    assert {"fig5", "fig6", "fig8", "fig9_min", "fig10_T6.5", "fig10_T3.25", "fig11_max"} <= names


@pytest.mark.parametrize("config", ARM_CONFIGS, ids=lambda p: p.stem)
def test_every_config_runs(config, tmp_path):
    s = run(config, tmp_path, horizon=0.3, progress=False, plots=False)
    assert SUMMARY_KEYS <= set(s)
    assert s["completed"] is True and s["reason"] is None
    assert s["steps"] == 31 and s["infeasible_steps"] == 0
    assert s["paper"], "every shipped config quotes the paper"
    for k in ("numpy", "mujoco", "qpsolvers", "ftqp"):
        assert s["versions"][k]
    assert s["machine"]["cores"] >= 1
    names = s["joint_names"]
    header, data = read_csv(tmp_path / "trajectory.csv")
    from ftqp.experiment.build import build

    assert header == columns(build(config))
    assert header[: 1 + 2 * len(names)] == ["t"] + [f"q_{j}" for j in names] + [f"qd_{j}" for j in names]
    assert data.shape == (31, len(header))
    col = {c: data[:, i] for i, c in enumerate(header)}
    # explicit Euler, q_{k+1} = q_k + dt q̇_k
    Q = data[:, 1 : 1 + len(names)]
    QD = data[:, 1 + len(names) : 1 + 2 * len(names)]
    np.testing.assert_allclose(Q[1:], Q[:-1] + 0.01 * QD[:-1], atol=1e-9)
    np.testing.assert_allclose(col["f_normalized"], col["f"] / s["criterion_global_max"], rtol=1e-9)
    assert np.max(col["f_normalized"]) == pytest.approx(s["worst_normalized_criterion"], rel=1e-9)
    assert np.max(np.abs(QD)) == pytest.approx(s["peak_joint_rate"], rel=1e-9)
    assert s["max_task_error"] < 1e-2
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["steps"] == 31 and on_disk["completed"] is True


def test_plots_written(tmp_path):
    s = run(ROOT / "configs" / "fig9_min.yaml", tmp_path, horizon=0.2, progress=False)
    for key in ("criterion_plot", "joint_rates_plot", "snapshots_plot", "torque_plot"):
        f = Path(s["files"][key])
        assert f.exists() and f.read_bytes()[:4] == b"\x89PNG", key
    # the k1207i path runs along y: plots against distance; gravity -x is the picture's vertical
    from ftqp.experiment.build import build
    from ftqp.experiment.records import Records
    from ftqp.viz.run_plots import abscissa, projection

    setup = build(ROOT / "configs" / "fig9_min.yaml")
    rec = Records(2, setup.robot.nq, setup.robot.nv, 3)
    rec.rows = 2
    rec.x[:] = [[-0.678, 0.6, 0.65], [-0.678, 0.5, 0.65]]
    assert abscissa(setup, rec)[1].startswith("distance")
    assert projection(setup, rec) == ((1, 0), False)


def test_default_out_dir(tmp_path, monkeypatch):
    raw = yaml.safe_load((ROOT / "configs" / "fig9_min.yaml").read_text())
    raw["robot"] = str(ROOT / "configs" / "robots" / "k1207i.yaml")
    raw["task"] = str(ROOT / "tasks" / "k1207i_line_T13.yaml")
    cfg = tmp_path / "mine.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    monkeypatch.chdir(tmp_path)
    s = run(cfg, horizon=0.05, progress=False, plots=False)
    assert Path(s["out"]) == Path("results") / "mine"
    assert (tmp_path / "results" / "mine" / "trajectory.csv").exists()


def test_interrupted_run_writes_rows_so_far(tmp_path, monkeypatch):
    patch_step(monkeypatch, 7, KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        run(ROOT / "configs" / "fig8.yaml", tmp_path, progress=False)
    header, data = read_csv(tmp_path / "trajectory.csv")
    assert data.shape[0] == 7 and header[0] == "t"
    np.testing.assert_allclose(data[:, 0], np.arange(7) * 0.01)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["completed"] is False and "KeyboardInterrupt" in s["reason"] and s["steps"] == 7
    assert s["worst_normalized_criterion"] > 0


def test_failed_run_writes_rows_and_reason(tmp_path, monkeypatch):
    patch_step(monkeypatch, 3, RuntimeError("solver exploded"))
    with pytest.raises(RuntimeError, match="exploded"):
        run(ROOT / "configs" / "fig6.yaml", tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["completed"] is False and s["reason"] == "RuntimeError: solver exploded" and s["steps"] == 3
    assert read_csv(tmp_path / "trajectory.csv")[1].shape[0] == 3


def test_interrupt_before_first_step(tmp_path, monkeypatch):
    patch_step(monkeypatch, 0, KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        run(ROOT / "configs" / "fig6.yaml", tmp_path, progress=False)
    header, _ = read_csv(tmp_path / "trajectory.csv")
    assert header[0] == "t"
    assert json.loads((tmp_path / "summary.json").read_text())["steps"] == 0


def test_non_finite_rates_stop_the_run(tmp_path, monkeypatch):
    real = runmod.build

    def build(config, *args, **kw):
        setup = real(config, *args, **kw)
        setup.controller.step = lambda q, t, qd=None: np.full_like(q, np.nan)
        return setup

    monkeypatch.setattr(runmod, "build", build)
    with pytest.raises(RunFailed, match="invalid joint rates"):
        run(ROOT / "configs" / "fig6.yaml", tmp_path, progress=False)
    assert json.loads((tmp_path / "summary.json").read_text())["completed"] is False


def test_joint_torques_at_rest_equal_gravity_torques(tmp_path):
    """A hold (zero-length path) under minimum-norm control: q̇ ≈ 0, so τ = g (the measure)."""
    cfg = {
        "robot": str(ROOT / "configs" / "robots" / "k1207i.yaml"),
        "task": {
            "track": "position",
            "path": {"type": "line", "start": [-0.678, 0.3, 0.65], "end": [-0.678, 0.3, 0.65], "duration": 1.0},
        },
        "initial": {"search": "best", "samples": 5},
        "measure": {"kind": "torque", "weights": "identity"},
        "controller": {"type": "minimum_norm", "cost": "none"},
        "paper": "test",
    }
    p = tmp_path / "hold.yaml"
    p.write_text(yaml.safe_dump(cfg))
    s = run(p, tmp_path / "out", horizon=0.05, progress=False, plots=False)
    header, data = read_csv(tmp_path / "out" / "trajectory.csv")
    names = s["joint_names"]
    q = data[0, 1 : 1 + len(names)]
    tau = data[0, [header.index(f"tau_{j}") for j in names]]
    assert s["peak_joint_rate"] < 1e-6
    from ftqp import load_robot

    np.testing.assert_allclose(tau, jointwise(load_robot(cfg["robot"]), q).g, atol=1e-6)


def test_joint_torques_match_mass_matrix():
    """τ = M(q) q̈ + c(q, q̇) + g(q) on the planar arm, with q̈ the central difference of q̇."""
    from ftqp import load_robot

    robot = load_robot(ROOT / "configs" / "robots" / "planar3.yaml")
    t = np.linspace(0, 1, 101)
    q = np.column_stack([np.sin(t), 0.5 * t**2, np.cos(2 * t)])
    qd = np.gradient(q, t, axis=0)
    tau, taug = joint_torques(robot, q, qd, t[1] - t[0])
    import mujoco

    m, d = robot.model, robot.data
    k = 50
    d.qpos[:], d.qvel[:] = q[k], qd[k]
    mujoco.mj_forward(m, d)
    M = np.zeros((3, 3))
    mujoco.mj_fullM(m, d, M)
    qacc = (qd[k + 1] - qd[k - 1]) / (2 * (t[1] - t[0]))
    np.testing.assert_allclose(tau[k], M @ qacc + d.qfrc_bias, atol=1e-9)
    np.testing.assert_allclose(taug[k], jointwise(robot, q[k]).g, atol=1e-9)


def test_cli_run(tmp_path, capsys):
    rc = main(
        ["run", str(ROOT / "configs" / "fig5.yaml"), "--out", str(tmp_path), "--horizon", "0.05", "--no-progress"]
    )
    out = capsys.readouterr().out
    assert rc == 0
    assert "worst normalised criterion" in out and "trajectory.csv" in out and str(tmp_path) in out
    assert (tmp_path / "summary.json").exists()


def test_cli_config_error_is_one_line(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({"robot": "x.yaml", "task": "t.yaml", "measure": {"kind": "heat"}}))
    rc = main(["run", str(p), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "measure.kind" in err and "'torque'" in err and "Traceback" not in err


def test_python_entry_points():
    """ftqp.controller_from_config gives an object with robot and step(q, t); ftqp.run is run."""
    import ftqp

    ctrl = ftqp.controller_from_config(ROOT / "configs/fig8.yaml")
    robot = ctrl.robot
    q = ctrl.q0.copy()
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    for k in range(5):
        qd = ctrl.step(q, 0.01 * k)
        assert qd.shape == (robot.nq,) and np.all(np.abs(qd) <= 1.0 + 1e-9)  # fig8 caps rates at 1 rad/s
        q = q + 0.01 * qd
    assert ctrl.info.task_error < 1e-3
    assert ftqp.run is run
