"""The compiled hold loop (ftqp/sim/hold.py, ftqp/experiment/loop/settle.py; issue 16 §1): the
held phase of a failure run gives the Python loop's records, metrics and plant state bit for bit;
the periodic stop ends a conservative free swing after one period with the peak of the full
window (at most |Δ²g|/8 below it at the peak row: the control steps' sampling) and says so in its
metrics."""

from __future__ import annotations

import numpy as np
import pytest

from ftqp.experiment.build import FailureEvent, build
from ftqp.experiment.config import load_config
from ftqp.experiment.loop import Run, settle
from ftqp.experiment.loop.failures import displacement
from ftqp.experiment.records import _COLUMNS
from ftqp.sim import hold


def _run(
    config,
    joint,
    at,
    *,
    controller=None,
    damping=0.0,
    settle_timeout=3.0,
    compiled=True,
    periodic=False,
    response="hold",
):
    cfg = load_config(config)
    cfg.plant.type, cfg.failures, cfg.settle_timeout = "mujoco", [], settle_timeout
    if controller:
        cfg.controller.type, cfg.controller.solver = controller, None
    setup = build(cfg, None, events=[FailureEvent(joint, at, "free_swinging", damping, 0.0, response)])
    was = settle.ENABLED, hold.ENABLED
    settle.ENABLED = hold.ENABLED = compiled
    try:
        return Run(setup, periodic_stop=periodic).finish()
    finally:
        settle.ENABLED, hold.ENABLED = was


@pytest.mark.parametrize(
    "config, joint, at, controller, damping, response",
    [
        ("fig6", "q2", 5.0, None, 0.0, "hold"),
        ("fig6", "q2", 5.005, "minimum_norm", 20.0, "hold"),
        ("fig9_min", "e1", 6.5, None, 0.0, "hold"),
        ("fig6", "q2", 5.0, None, 0.0, "continue"),  # the compiled physics steps only (MujocoPlant._steps)
        ("dual_arm_carry", "left_elbow_joint", 1.5, None, 0.0, "hold"),  # the whole-body controller (wb_held_periods)
    ],
)
def test_compiled_hold_equals_python_loop(config, joint, at, controller, damping, response):
    kw = dict(controller=controller, damping=damping, response=response, settle_timeout=2.0)
    a = _run(config, joint, at, compiled=False, **kw)
    b = _run(config, joint, at, compiled=True, **kw)
    assert a.rec.rows == b.rec.rows and a.k == b.k
    for name in _COLUMNS:
        if name != "step_us":  # the controller's wall time
            np.testing.assert_array_equal(a.rec.view(name), b.rec.view(name), err_msg=name)
    assert a.metrics() == b.metrics()
    np.testing.assert_array_equal(a.plant.snapshot().physics, b.plant.snapshot().physics)
    assert a.ctrl.info == b.ctrl.info


def _peak_bound(run) -> float:
    """B = |g_{k−1} − 2 g_k + g_{k+1}| / 8 at the run's peak row k (g: the sampled displacement of
    its failure): how far its peak can lie below any later sample of the same swing (the peak's
    parabola through three samples, the nearest sample at most dt/2 from its vertex; the campaigns
    guide derives it)."""
    f = run.live[0]
    x = run.rec.view("x")[f.row_on :]
    g = displacement(x, f.x_on)
    end = int(np.searchsorted(run.rec.view("t")[f.row_on :], f.t_end + 1e-9))
    k = int(np.argmax(g[:end]))
    assert g[k] == f.peak and k + 1 < len(g)
    return abs(g[k - 1] - 2.0 * g[k] + g[k + 1]) / 8.0


@pytest.mark.parametrize(
    "config, joint, at, controller",
    [
        ("fig6", "q2", 2.5, None),
        ("fig6", "q2", 4.0625, None),  # the bench's largest gap: 0.65 B
        ("fig6", "q2", 9.6875, "minimum_norm"),
        ("fig5", "q3", 8.125, None),
    ],
)
def test_periodic_stop_has_the_peak_of_the_full_window(config, joint, at, controller):
    full = _run(config, joint, at, controller=controller, settle_timeout=30.0)
    early = _run(config, joint, at, controller=controller, settle_timeout=30.0, periodic=True)
    f, e = full.metrics()[0], early.metrics()[0]
    assert f["end_reason"] == "timeout" and f["end_time"] == pytest.approx(at + 30.0, abs=0.011)
    assert e["end_reason"] == "periodic" and e["swing_period"] > 0.5
    assert e["end_time"] < at + 3 * e["swing_period"]  # the failure ended after a period, not the window
    assert e["settle_time"] is None and e["settled_ee_displacement"] is None and e["settled_angle"] is None
    # the early run's rows are the first rows of the full one: its peak is one of the full run's samples
    n = early.rec.rows
    np.testing.assert_array_equal(early.rec.q[: min(n, full.rec.rows)], full.rec.q[: min(n, full.rec.rows)])
    assert e["peak_ee_displacement"] <= f["peak_ee_displacement"]
    # ... and at most B below it (exact equality is not reachable: a later cycle samples the swing's
    # crest at another phase; B is reached when the early window's nearest sample is dt/2 off it)
    gap, bound = f["peak_ee_displacement"] - e["peak_ee_displacement"], _peak_bound(early)
    assert gap <= bound
    assert bound <= 2e-4 * f["peak_ee_displacement"]
    for k in ("first_acceleration", "predicted_acceleration", "predicted_swing", "task_completed"):
        assert e[k] == f[k]


def test_periodic_stop_leaves_damped_swings_alone():
    a = _run("fig6", "q2", 5.005, damping=20.0, settle_timeout=30.0)
    b = _run("fig6", "q2", 5.005, damping=20.0, settle_timeout=30.0, periodic=True)
    assert a.metrics() == b.metrics() and b.metrics()[0]["end_reason"] == "settled"


def test_displacement_kernel_sums_as_numpy():
    from ftqp.sim.hold import _displacement

    rng = np.random.default_rng(3)
    for nf in (1, 2, 3):
        x, x_on = rng.normal(size=(2000, 3 * nf)) * 2.0, rng.normal(size=3 * nf)
        got = np.array([_displacement(r, x_on, nf) for r in x])
        np.testing.assert_array_equal(got, displacement(x, x_on))


def test_failure_sweep_cli_periodic_stop(tmp_path):
    import csv

    from ftqp.cli import main as cli

    out = tmp_path / "s"
    argv = ["failure-sweep", "fig6", "--joint", "q2", "--times", "1", "--controllers", "qp"]
    assert cli.main([*argv, "--periodic-stop", "--no-progress", "--out", str(out)]) == 0
    (row,) = list(csv.DictReader((out / "sweep.csv").open()))
    assert row["end_reason"] == "periodic" and float(row["swing_period"]) > 0.5
    assert row["settled_ee_displacement"] == "" and row["settle_time"] == ""


def test_campaign_periodic_stop():
    from ftqp.experiment.campaign.execute import execute_group
    from ftqp.experiment.campaign.schema import parse_campaign
    from ftqp.experiment.campaign.spec import groups
    from tests.reference.sweeps import reference

    raw = {
        "configs": ["fig6"],
        "failures": {"joints": ["q2"], "times": [2.5], "periodic_stop": True},
        "plant": {"type": "mujoco"},
    }
    (row,) = execute_group(groups(parse_campaign(raw).runs())[0])
    full = next(r for r in reference("fig6_q2_hold") if r["controller"] == "qp" and r["time"] == 2.5)
    assert row["error"] == "" and row["settled_ee_displacement"] is None and row["settle_time"] is None
    assert row["peak_ee_displacement"] == pytest.approx(full["peak_ee_displacement"], rel=2e-4)
    assert row["peak_ee_displacement"] <= full["peak_ee_displacement"]
