"""The compiled held phase of the whole-body controller (ftqp/sim/hold.py ``wb_held_periods``,
ftqp/experiment/loop/settle.py): a ``hold`` run of a ``tasks:`` config gives the Python loop's
records, metrics, plant state and controller state bit for bit (dual_arm_carry, and a config with
every compiled task type: a hard pose, a hard path, a hard CoM, soft relative frame, joint and
posture tasks, with the gradient, Gauss–Newton and minimum-norm forms), over single runs and
sweep branches (a branch's own controller copy); the comparison catches a wrong map from the
plan's errors to the record; the runs the kernel cannot take fall back to the Python loop; and
the periodic stop now ends whole-body swings too, its rows the full window's first rows."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from ftqp.control.wholebody import WholeBodyController
from ftqp.experiment.build import FailureEvent, build
from ftqp.experiment.config import load_config
from ftqp.experiment.loop import Run, settle
from ftqp.experiment.loop.failures import displacement
from ftqp.experiment.records import _COLUMNS
from ftqp.experiment.sweep import failure_sweep
from ftqp.sim import hold
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"


def _mixed(tmp_path, cost="gradient", type_="qp"):
    """dual_arm_carry with every compiled task type: the left hand's pose held (hard: rotation
    errors, so every task error is a hypot of two nonzero numbers), the right hand's path (hard),
    the CoM height (hard), the hands' relative pose, the right elbow and the posture (soft)."""
    raw = yaml.safe_load((CONFIGS / "dual_arm_carry.yaml").read_text())
    raw["robot"] = str(CONFIGS / "robots" / "dual_arm.xml")
    raw["name"] = "dual_arm_mixed"
    raw["tasks"] = [
        {"type": "frame", "name": "left_hand", "hard": True, "frame": "left_hand", "track": "pose"},
        raw["tasks"][1],
        {"type": "com", "name": "com_z", "hard": True, "axes": ["z"]},
        {"type": "relative_frame", "name": "grip", "frame": "right_hand", "relative_to": "left_hand",
         "track": "pose", "weight": 1.0},
        {"type": "joint", "name": "elbow", "joints": ["right_elbow_joint"], "weight": 0.1},
        {"type": "posture", "name": "posture", "weight": 0.01},
    ]  # fmt: skip
    raw["controller"] = {"type": type_, "cost": cost, "gain": 1.0, "solver": "daqp" if type_ == "qp" else None}
    raw["settle_timeout"] = 1.0
    p = tmp_path / f"mixed_{type_}_{cost}.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


class _Count:
    """Counts the calls of the compiled whole-body held loop."""

    def __init__(self, monkeypatch):
        self.calls, fn = 0, hold.wb_held_periods

        def spy(*a):
            self.calls += 1
            return fn(*a)

        monkeypatch.setattr(hold, "wb_held_periods", spy)


def _setup(config, joint, at, *, horizon=2.0, controller=None, damping=0.0, settle_timeout=1.0):
    cfg = load_config(config)
    cfg.plant.type, cfg.failures, cfg.settle_timeout = "mujoco", [], settle_timeout
    if controller:
        cfg.controller.type, cfg.controller.solver = controller, None
    return build(cfg, horizon, events=[FailureEvent(joint, at, "free_swinging", damping, 0.0, "hold")])


def _run(setup, compiled, periodic=False):
    was = settle.ENABLED, hold.ENABLED
    settle.ENABLED = hold.ENABLED = compiled
    try:
        return Run(setup, periodic_stop=periodic).finish()
    finally:
        settle.ENABLED, hold.ENABLED = was


def _same(a, b):
    """Records, metrics, plant and controller state of two runs identical bit for bit."""
    assert a.rec.rows == b.rec.rows and a.k == b.k
    for name in _COLUMNS:
        if name != "step_us":  # the controller's wall time
            np.testing.assert_array_equal(a.rec.view(name), b.rec.view(name), err_msg=name)
    assert a.metrics() == b.metrics()
    np.testing.assert_array_equal(a.plant.snapshot().physics, b.plant.snapshot().physics)
    assert a.ctrl.info == b.ctrl.info
    for ta, tb in zip(a.ctrl.tasks, b.ctrl.tasks, strict=True):
        assert ta.errors() == tb.errors(), ta.name
    qa, qb = a.ctrl.qp, b.ctrl.qp
    for name in ("H", "c", "A", "b", "lb", "ub"):
        np.testing.assert_array_equal(getattr(qa, name), getattr(qb, name), err_msg=name)
    for ta, tb in zip(a.ctrl.tasks, b.ctrl.tasks, strict=True):
        np.testing.assert_array_equal(ta.J, tb.J, err_msg=ta.name)
        np.testing.assert_array_equal(ta.v, tb.v, err_msg=ta.name)
    pa, pb = a.ctrl._plan, b.ctrl._plan
    if pa is not None:
        np.testing.assert_array_equal(pa.err, pb.err)
        if pa.daqp:  # the previous H daqp's reload is decided by
            np.testing.assert_array_equal(pa.h_prev, pb.h_prev)
    for name in ("qpos", "xpos", "site_xpos", "subtree_com"):
        np.testing.assert_array_equal(getattr(a.ctrl.wb.data, name), getattr(b.ctrl.wb.data, name), err_msg=name)


@pytest.mark.parametrize(
    "config, controller, damping, at, settle_timeout",
    [
        ("dual_arm_carry", None, 0.0, 1.0, 1.0),
        ("dual_arm_carry", "minimum_norm", 0.0, 1.2345, 1.0),  # a failure between control steps
        ("dual_arm_carry", None, 0.5, 1.0, 2.5),  # damped: settles inside the kernel (at 1.69 s)
        ("mixed:gradient", None, 0.0, 1.0, 1.0),
        ("mixed:gauss_newton", None, 0.0, 1.0, 1.0),
        ("mixed:gradient", "minimum_norm", 0.0, 1.0, 1.0),
    ],
)
def test_compiled_wholebody_hold_equals_python_loop(
    tmp_path, monkeypatch, config, controller, damping, at, settle_timeout
):
    if config.startswith("mixed:"):
        config = _mixed(tmp_path, config.split(":")[1])
    count = _Count(monkeypatch)
    kw = dict(controller=controller, damping=damping, settle_timeout=settle_timeout)
    a = _run(_setup(config, "left_elbow_joint", at, **kw), False)
    assert count.calls == 0  # settle.ENABLED False: the Python loop
    b = _run(_setup(config, "left_elbow_joint", at, **kw), True)
    assert count.calls >= 1 and isinstance(b.ctrl, WholeBodyController)
    assert b.rec.rows > b.steps // 2  # the held phase is most of the run
    _same(a, b)
    if damping:
        assert b.metrics()[0]["end_reason"] == "settled"


def test_compiled_wholebody_sweep_branches_equal_python(tmp_path, monkeypatch):
    """Sweep branches (each with its own copy of the controller: its model is not the run's, so
    the frames are the run's own kinematics) and the nominal run between them."""
    config = _mixed(tmp_path)
    count = _Count(monkeypatch)
    kw = dict(controllers=("qp", "minimum_norm"), horizon=2.0)
    was = settle.ENABLED, hold.ENABLED
    try:
        settle.ENABLED = hold.ENABLED = False
        a = failure_sweep(config, "left_elbow_joint", [0.5, 1.25], **kw)
        assert count.calls == 0
        settle.ENABLED = hold.ENABLED = True
        b = failure_sweep(config, "left_elbow_joint", [0.5, 1.25], **kw)
    finally:
        settle.ENABLED, hold.ENABLED = was
    assert count.calls == 4
    assert a == b


def test_a_wrong_error_map_is_caught(tmp_path, monkeypatch):
    """The comparison above sees a compiled loop that reads the wrong error of a task: the left
    hand's rotation error taken as a constant 0 (emap's rotation column off), or the record's
    tasks mapped to the plan's in the wrong order."""
    config = _mixed(tmp_path)
    a = _run(_setup(config, "left_elbow_joint", 1.0), False)
    good = settle._wb_constants

    def rotation_off(run):
        iv, f_site, f_id, emap, tmap = good(run)
        emap = emap.copy()
        emap[:, hold.E_ROT] = 0
        return iv, f_site, f_id, emap, tmap

    def reversed_tasks(run):
        iv, f_site, f_id, emap, tmap = good(run)
        return iv, f_site, f_id, emap, tmap[::-1].copy()

    for wrong in (rotation_off, reversed_tasks):
        monkeypatch.setattr(settle, "_wb_constants", wrong)
        b = _run(_setup(config, "left_elbow_joint", 1.0), True)
        with pytest.raises(AssertionError):
            _same(a, b)
    monkeypatch.setattr(settle, "_wb_constants", good)
    _same(a, _run(_setup(config, "left_elbow_joint", 1.0), True))


def test_runs_the_kernel_cannot_take_fall_back(tmp_path, monkeypatch):
    """Two failures, a controller without its compiled plan (``compiled=False``): the Python loop
    (the same numbers as with the compiled loop off)."""
    count = _Count(monkeypatch)
    cfg = load_config("dual_arm_carry")
    cfg.plant.type, cfg.failures, cfg.settle_timeout = "mujoco", [], 0.5
    events = [
        FailureEvent(j, 1.0, "free_swinging", 0.0, 0.0, "hold") for j in ("left_elbow_joint", "right_elbow_joint")
    ]
    two = [_run(build(cfg, 1.5, events=events), c) for c in (False, True)]
    assert count.calls == 0
    _same(*two)
    runs = []
    for compiled in (False, True):
        setup = _setup("dual_arm_carry", "left_elbow_joint", 1.0, horizon=1.5, settle_timeout=0.5)
        ctrl = setup.controller
        setup.controller = WholeBodyController(ctrl.wb, ctrl.tasks, ctrl._report, ctrl.params, compiled=False)
        setup.controller.reset(setup.q0)
        runs.append(_run(setup, compiled))
    assert count.calls == 0
    _same(*runs)


def test_periodic_stop_ends_a_wholebody_swing(monkeypatch):
    """The periodic stop, now that the compiled loop takes whole-body runs: the early run's rows
    are the full window's first rows, its peak one of their samples and at most |Δ²g|/8 below the
    full window's (tests/experiment/test_hold_loop.py, for the arm)."""
    count = _Count(monkeypatch)
    full = _run(_setup("dual_arm_carry", "left_elbow_joint", 1.0, settle_timeout=30.0), True)
    early = _run(_setup("dual_arm_carry", "left_elbow_joint", 1.0, settle_timeout=30.0), True, periodic=True)
    assert count.calls == 2
    f, e = full.metrics()[0], early.metrics()[0]
    assert f["end_reason"] == "timeout" and e["end_reason"] == "periodic" and e["swing_period"] > 0.1
    assert e["end_time"] < 1.0 + 3 * e["swing_period"] and e["end_time"] < f["end_time"] - 10.0
    assert e["settle_time"] is None and e["settled_ee_displacement"] is None and e["settled_angle"] is None
    n = early.rec.rows
    for name in _COLUMNS:
        if name not in ("step_us", "x"):
            np.testing.assert_array_equal(early.rec.view(name), full.rec.view(name)[:n], err_msg=name)
    np.testing.assert_array_equal(early.rec.view("x"), full.rec.view("x")[:n])
    assert e["peak_ee_displacement"] <= f["peak_ee_displacement"]
    fl = early.live[0]
    g = displacement(early.rec.view("x")[fl.row_on :], fl.x_on)
    end = int(np.searchsorted(early.rec.view("t")[fl.row_on :], fl.t_end + 1e-9))
    k = int(np.argmax(g[:end]))
    assert g[k] == e["peak_ee_displacement"]
    assert f["peak_ee_displacement"] - e["peak_ee_displacement"] <= abs(g[k - 1] - 2.0 * g[k] + g[k + 1]) / 8.0
    for key in ("first_acceleration", "predicted_acceleration", "predicted_swing", "task_completed"):
        assert e[key] == f[key]


@pytest.mark.parametrize("config", ["dual_arm_carry", "mixed"])
def test_observe_kernel_gives_the_builds_errors_and_measure(tmp_path, config):
    """``assembly_kernels.observe`` (the held period's observation) against the full build at
    random configurations: the same errors and f bit for bit, the QP's arrays left alone."""
    from ftqp.control import assembly_kernels as ak

    setup = _setup(_mixed(tmp_path) if config == "mixed" else config, "left_elbow_joint", 1.0)
    ctrl = setup.controller
    plan = ctrl._plan
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = setup.q0 + rng.normal(scale=0.5, size=setup.q0.shape)
        ctrl.build(q, 0.7)
        err, f, H = plan.err.copy(), plan.f, ctrl.qp.H.copy()
        assert (
            ak.observe(plan.ctx, plan.tasks, plan.gms, plan.terms, setup.q0 + 0.1) == 0
        )  # elsewhere first: every number is rewritten
        assert ak.observe(plan.ctx, plan.tasks, plan.gms, plan.terms, q) == 0
        np.testing.assert_array_equal(plan.err, err)
        assert plan.f == f
        np.testing.assert_array_equal(ctrl.qp.H, H)
    q[3] = np.nan
    assert ak.observe(plan.ctx, plan.tasks, plan.gms, plan.terms, q) == -1
