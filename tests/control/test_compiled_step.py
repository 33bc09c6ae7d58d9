"""The arm controllers' step in one compiled call (:mod:`ftqp.control.compiled_step`) gives the
Python step's numbers bit for bit: each part against its Python twin (DAQP by address against
``daqp.solve``, the path sample, J⁺v through numpy's BLAS/LAPACK), whole runs against the Python
loop, and the cases it does not cover fall back to the Python step (and are seen to)."""

from __future__ import annotations

import numpy as np
import pytest

from ftqp import blas_c
from ftqp.control import compiled_step, fused, pinv_c
from ftqp.control.controllers import _Pinv
from ftqp.control.qp import StepQP
from ftqp.experiment.build import build
from ftqp.experiment.config import load_config
from ftqp.experiment.loop import Run, nominal
from ftqp.solvers import daqp_c
from ftqp.trajectory import path_kernels
from ftqp.trajectory.paths import Path3, TimeLaw

pytest.importorskip("daqp")


def _setup(config: str, controller: str, **ctl):
    cfg = load_config(config)
    cfg.plant.type, cfg.failures = "mujoco", []
    cfg.controller.type = controller
    if controller != "qp":
        cfg.controller.solver = None
    for k, v in ctl.items():
        setattr(cfg.controller, k, v)
    return build(cfg, None)


def test_daqp_by_address_equals_daqp_solve():
    """Random step QPs (solved and infeasible): the same exit flag and the same minimiser's bits."""
    from ftqp.solvers.daqp import DaqpBackend

    rng = np.random.default_rng(0)
    flags = set()
    for n, m in ((3, 2), (7, 6)):
        be, qp = DaqpBackend(n, m), StepQP.empty(n, m)
        call = daqp_c.DaqpCall.make(be, qp)
        assert call is not None
        for trial in range(300):
            if trial % 2:
                G = rng.normal(size=(n, n))
                qp.H[:] = G @ G.T + 0.1 * np.eye(n)
            qp.c[:], qp.A[:], qp.b[:] = rng.normal(size=n), rng.normal(size=(m, n)), rng.normal(size=m)
            w = rng.uniform(0.05, 2.0, size=n)
            qp.lb[:], qp.ub[:] = -w, w * rng.uniform(0.2, 1.5, size=n)
            x = be.solve(qp)
            flag = daqp_c.solve(call.iv)
            flags.add(flag >= 1)
            assert (x is not None) == (flag >= 1)
            if x is not None:
                assert np.array_equal(x, call.x)
    assert flags == {True, False}


def test_path_sample_equals_python():
    """Lines and waypoints (a zero-length segment, a path standing still), both time laws, from before
    the start to after the end: the reference's bits."""
    rng = np.random.default_rng(1)
    ref = np.zeros(18)
    for trial in range(24):
        P = rng.normal(size=(int(rng.integers(2, 6)), 3))
        if trial % 5 == 1:
            P[1] = P[0]
        if trial % 7 == 3:
            P[:] = P[0]
        law = TimeLaw(rng.uniform(0.5, 5.0), "trapezoid", 0.2, 0.3) if trial % 2 else TimeLaw(rng.uniform(0.5, 5.0))
        path = Path3(P, None, law)
        arr = path_kernels.layout(path)
        for t in [*np.arange(-0.05, law.T + 0.05, 0.01), 0.0, law.T, law.ta, law.T - law.td]:
            pos, vel, rot, omega = path.sample(float(t))
            path_kernels.sample_into(arr, float(t), ref, 0)
            assert rot is None and omega is None
            assert np.array_equal(ref[:3], pos) and np.array_equal(ref[3:6], vel)


def _rotation(rng) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def test_path_sample_with_rotations_equals_python():
    """Pose paths (turning, held, a standing start): the 18-vector x_d, ẋ_d, R_d, ω_d bit for bit
    (numpy's dgemv by address for C_k @ coefficients, libm's sin and cos)."""
    fns = blas_c.addresses()
    assert fns is not None
    rng = np.random.default_rng(3)
    ref = np.zeros(18)
    for trial in range(12):
        k = int(rng.integers(2, 5))
        P = rng.normal(size=(k, 3))
        R = [_rotation(rng) for _ in range(k)]
        if trial % 3 == 0:
            R = [R[0]] * k  # orientation held (the K-1207i paths)
        law = TimeLaw(rng.uniform(0.5, 5.0), "trapezoid", 0.2, 0.2) if trial % 2 else TimeLaw(rng.uniform(0.5, 5.0))
        path = Path3(P, R, law)
        arr = path_kernels.layout(path)
        for t in [*np.arange(-0.05, law.T + 0.05, 0.01), 0.0, law.T]:
            pos, vel, rot, omega = path.sample(float(t))
            path_kernels.sample_into(arr, float(t), ref, fns[1])
            want = np.concatenate([pos, vel, rot.reshape(9), omega])
            assert np.array_equal(ref, want), (trial, t)


def test_particular_solution_equals_pinv_apply():
    """J⁺v through numpy's own dsyrk / dgesv / dgemv: _Pinv.apply's bits (JJᵀ too)."""
    fns = blas_c.addresses()
    assert fns is not None
    fns = np.array(fns, dtype=np.int64)
    rng = np.random.default_rng(2)
    for m, n in ((2, 3), (6, 7)):
        P, J, v = _Pinv(m, n), np.zeros((m, n)), np.zeros(m)
        y, out, JJt, work = np.zeros((m, 1)), np.zeros(n), np.zeros((m, m)), np.zeros(pinv_c.scratch_size(m))
        for _ in range(500):
            J[:] = rng.normal(size=(m, n)) * rng.uniform(0.01, 10.0)
            v[:] = rng.normal(size=m)
            want = P.apply(J, v, None)[0].copy()
            info = pinv_c.particular(fns, J.ctypes.data, m, n, v, JJt.ctypes.data, y.ctypes.data, out, work.ctypes.data)
            assert info == 0 and np.array_equal(out, want) and np.array_equal(JJt, P.JJt)
        J[:] = 0.0  # singular JJᵀ: LAPACK's info, out untouched (the Python step then takes pinv)
        out[:] = 7.0
        assert pinv_c.particular(fns, J.ctypes.data, m, n, v, JJt.ctypes.data, y.ctypes.data, out, work.ctypes.data)
        assert np.all(out == 7.0)


_COLUMNS = ("t", "q", "qd", "task_error", "position_error", "rotation_error", "f", "s", "infeasible", "err")


def _run(setup, seconds: float, compiled: bool, monkeypatch=None, codes=None):
    was = compiled_step.ENABLED
    compiled_step.ENABLED = compiled
    try:
        if codes is not None:
            inner = nominal.step_period

            def counted(*a):
                rc = inner(*a)
                codes.append(rc)
                return rc

            monkeypatch.setattr(nominal, "step_period", counted)
        run = Run(setup, ())
        run.run_to(seconds)
    finally:
        compiled_step.ENABLED = was
    rec = run.rec
    cols = {k: getattr(rec, k)[: rec.rows].copy() for k in _COLUMNS}
    return run, cols


@pytest.mark.parametrize(
    ("config", "controller", "ctl"),
    [
        ("fig6", "qp", {}),
        ("fig6", "minimum_norm", {}),
        ("fig8", "minimum_norm", {}),  # capped (1 rad/s): box_scale in compiled code
        ("fig6", "qp", {"rate_cap": 0.5}),  # scaled steps at the start: in Python
        ("fig6", "minimum_norm", {"rate_cap": 0.5}),
        ("fig9_min", "qp", {}),  # K-1207i, the pose tracked along a path with rotations
    ],
)
def test_whole_runs_equal_the_python_step(config, controller, ctl, monkeypatch):
    """Every row, the plant's state and the servo reference bit for bit; the compiled step taken on
    every period it covers and the Python step on the others (the scaled ones)."""
    a_run, a = _run(_setup(config, controller, **ctl), 3.0, False)
    codes: list[int] = []
    b_run, b = _run(_setup(config, controller, **ctl), 3.0, True, monkeypatch, codes)
    for k in _COLUMNS:
        assert np.array_equal(a[k], b[k]), k
    assert np.array_equal(a_run.plant.q, b_run.plant.q) and np.array_equal(a_run.q_ref, b_run.q_ref)
    assert a_run.ctrl.infeasible_steps == b_run.ctrl.infeasible_steps
    assert len(codes) == b_run.rec.rows and set(codes) <= {0, 1}
    fell_back = np.array(codes) == 1
    assert codes.count(0) > 0
    # the periods the compiled step left to Python are exactly the scaled ones
    assert np.array_equal(fell_back, b["infeasible"]), np.flatnonzero(fell_back != b["infeasible"])[:5]
    assert fell_back.any() == ("rate_cap" in ctl)


def test_not_covered_keeps_the_python_step():
    """A path of another class, gradient projection, another solver, a failed joint: no plan."""

    class Shifted(Path3):
        """A path class of the user's own: its sample is its own."""

    s = _setup("fig6", "qp")
    p = s.controller.path
    s.controller.path = Shifted(p.points, None, p.law)
    assert compiled_step.plan(s.controller, s.plant._qpos) is None
    s = _setup("fig6", "gradient_projection")
    assert compiled_step.plan(s.controller, s.plant._qpos) is None
    s = _setup("fig6", "qp")
    assert compiled_step.plan(s.controller, s.plant._qpos) is not None
    s.controller.fail_joint("q2", "locked")
    assert compiled_step.plan(s.controller, s.plant._qpos) is None
    pytest.importorskip("quadprog")
    s = _setup("fig6", "qp", solver="quadprog")
    assert compiled_step.plan(s.controller, s.plant._qpos) is None


def test_switches_keep_the_python_step(monkeypatch):
    """fused.ENABLED or compiled_step.ENABLED False: the compiled step is never called."""
    s = _setup("fig6", "qp")
    monkeypatch.setattr(nominal, "step_period", lambda *a: pytest.fail("the compiled step ran"))
    monkeypatch.setattr(fused, "ENABLED", False)
    Run(s, ()).run_to(0.05)


def test_non_finite_q_falls_back():
    """q not finite: the compiled step does nothing (1), the Python step reports it."""
    s = _setup("fig6", "minimum_norm")
    ctrl = s.controller
    q = np.full(ctrl.robot.nq, np.nan)
    p = compiled_step.plan(ctrl, q)
    assert compiled_step.control(p.array, ctrl._rec, 0.5) == 1
    q[:] = s.q0
    assert compiled_step.control(p.array, ctrl._rec, 0.5) == 0
    assert np.array_equal(p.qd, ctrl.step(s.q0.copy(), 0.5))


def test_a_controller_changed_after_the_plan_takes_the_python_step(monkeypatch):
    """A joint failed on the controller itself (not through a failure event), or a new path: the
    plan no longer holds, the Python step runs (and restricts the failed joint)."""
    s = _setup("fig6", "qp")
    run = Run(s, ())
    run.run_to(0.05)
    fast = nominal.fast_path(run)
    assert nominal.compiled(fast)
    s.controller.fail_joint("q2", "locked")
    assert not nominal.compiled(nominal.fast_path(run))
    monkeypatch.setattr(nominal, "step_period", lambda *a: pytest.fail("the compiled step ran"))
    run.run_to(0.1)
    qp = s.controller.qp
    assert run.rec.rows == 10 and qp.lb[1] == qp.ub[1] == 0.0 and not qp.A[:, 1].any()  # _restrict ran
