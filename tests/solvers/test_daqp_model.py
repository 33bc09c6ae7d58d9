"""DAQP with one kept ``daqp.Model`` (workspace set up once, data updated each call, warm working
set, H refactorised only when it changed) gives ``daqp.solve``'s answer (a fresh workspace per
call) on every step of the shipped whole-body configs, and recovers after a failed solve; the
kept ProxSuite object follows daqp on the humanoid."""

from dataclasses import replace

import daqp
import numpy as np
import pytest

from ftqp.control.qp import WholeBodyQP
from ftqp.control.wholebody import WholeBodyController
from ftqp.experiment.build import build as build_wholebody
from ftqp.experiment.config import load_config
from ftqp.solvers.inequality import DaqpInequality
from ftqp.solvers.registry import available_solvers
from tests.conftest import ROOT


def _fresh(qp):
    """daqp.solve on a new workspace, the backend's former call."""
    n, m, p = qp.n, qp.m, qp.p
    M = np.vstack([qp.A, qp.G])
    bu = np.concatenate([np.clip(qp.ub, -1e30, 1e30), qp.b, qp.h])
    bl = np.concatenate([np.clip(qp.lb, -1e30, 1e30), qp.b, np.full(p, -1e30)])
    sense = np.zeros(n + m + p, dtype=np.int32)
    sense[n : n + m] = 5
    x, _, flag, _ = daqp.solve(qp.H, qp.c, M, bu, bl, sense, primal_tol=1e-9)
    return x, flag


@pytest.mark.parametrize(
    ("config", "keep_upright", "h_constant"),
    [
        ("humanoid_reach", True, False),  # the soft upright task's JᵀJ moves with q: H refactorised
        ("humanoid_reach", False, True),  # posture only (constant rows): H constant
        ("dual_arm_carry", True, True),  # no soft task
    ],
)
def test_kept_model_equals_fresh_solve_on_every_step(config, keep_upright, h_constant):
    cfg = load_config(ROOT / "configs" / f"{config}.yaml")
    if not keep_upright:
        cfg.tasks = [t for t in cfg.tasks if t.name != "upright"]
    setup = build_wholebody(cfg)
    ctrl, wb, dt = setup.controller, setup.wb, setup.config.dt
    assert isinstance(ctrl.backend, DaqpInequality) and ctrl._plan is not None
    q = setup.q0.copy()
    unchanged = 0
    for k in range(150):
        if k == 50:  # the backend used in between for a problem of another shape ...
            assert ctrl.backend.solve(_random_qp(np.random.default_rng(k), 8, 2, 3)) is not None
        if k == 80:  # ... and for one of the same shape with another H
            other = ctrl.build(q, k * dt).copy()
            other.H *= 3.0
            assert ctrl.backend.solve(other) is not None
        qp = ctrl.build(q, k * dt)
        y, flag = _fresh(qp)
        assert flag >= 1, k
        x = ctrl._plan.solve()  # the kept model on the buffers the kernel filled
        unchanged += not ctrl._plan.ctx[0]["h_changed"]
        assert x is not None and np.max(np.abs(x - y)) <= 1e-9 * (1 + np.max(np.abs(y))), k
        v = ctrl.step(q, k * dt)
        assert not ctrl.info.infeasible
        u = np.clip(y, qp.lb, qp.ub)
        assert np.allclose(v, wb.to_qvel(u), rtol=0, atol=1e-9), k
        q = wb.integrate(q, v, dt)
    if h_constant:
        assert unchanged > 100  # H is constant here: the factorisation is reused, and still exact
    else:
        assert unchanged < 10  # H moves every step: refactorised, and still exact


def _random_qp(rng, n, m, p, feasible=True):
    M = rng.normal(size=(n, n))
    qp = WholeBodyQP.empty(n, m, p)
    qp.H[:] = M @ M.T + np.eye(n)
    qp.c[:] = rng.normal(size=n)
    qp.A[:] = rng.normal(size=(m, n))
    x0 = rng.uniform(-0.5, 0.5, size=n)
    qp.b[:] = qp.A @ x0
    qp.G[:] = rng.normal(size=(p, n))
    qp.h[:] = qp.G @ x0 + (rng.uniform(0.0, 0.3, size=p) if feasible else -20.0)
    qp.lb[:], qp.ub[:] = -1.0, 1.0
    return qp


def test_kept_model_after_an_infeasible_problem_and_a_new_shape():
    rng = np.random.default_rng(0)
    be = DaqpInequality()
    for n, m, p, feasible in [
        (8, 2, 3, True),
        (8, 2, 3, False),
        (8, 2, 3, True),
        (6, 1, 2, True),
        (6, 0, 0, True),
        (6, 0, 0, True),
    ]:
        qp = _random_qp(rng, n, m, p, feasible)
        x = be.solve(qp)
        y, flag = _fresh(qp)
        if not feasible:
            assert x is None and flag < 1
            continue
        assert flag >= 1 and x is not None
        assert np.max(np.abs(x - y)) <= 1e-9


@pytest.mark.skipif("proxqp" not in available_solvers(), reason="proxsuite not installed")
def test_kept_proxqp_object_follows_daqp_on_the_humanoid():
    """The proxqp backend keeps one ProxSuite object (warm-started updates) and gives daqp's
    steps on the humanoid run to 1e-6."""
    from ftqp.solvers.inequality import ProxqpInequality

    cfg = load_config(ROOT / "configs" / "humanoid_reach.yaml")
    a, b = build_wholebody(cfg), build_wholebody(cfg)
    prox = WholeBodyController(
        b.wb,
        b.controller.tasks,
        b.controller._report,
        replace(b.controller.params, solver="proxqp"),
        b.controller.limits,
    )
    prox.reset(b.q0)
    assert isinstance(prox.backend, ProxqpInequality) and prox._plan is not None and not prox._plan.daqp
    q = a.q0.copy()
    for k in range(60):
        va, vb = a.controller.step(q, k * cfg.dt), prox.step(q, k * cfg.dt)
        assert not prox.info.infeasible
        assert np.max(np.abs(va - vb)) < 1e-6, k
        q = a.wb.integrate(q, va, cfg.dt)
    assert prox.backend.warm_solves > 30
