"""Controllers survive ``copy.deepcopy`` and ``pickle`` (issue 6, section 6).

A controller keeps raw buffer addresses that its compiled kernels read (its step table
``_table``, the robot's workspace) and solver objects with warm starts. A copy made at any point of a run must step
exactly like the original from there on, and the two must be independent afterwards: stepping
one leaves the other unchanged, and their robots / MjData are distinct. Run for every controller
type and every installed QP solver on Fig. 5 / Fig. 8-like runs (torque and swing measures,
with and without binding rate caps, so scaled steps and the second solver are exercised).
"""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest

from ftqp import solvers
from ftqp.control.controllers import make_controller
from ftqp.experiment.build import build
from ftqp.solvers import make_backend
from tests.conftest import ROOT
from tests.helpers.solvers import KNOWN, missing, solver_params

CONFIGS = ROOT / "configs"
#: every backend ftqp knows; a missing one is skipped by name (tests.helpers.solvers)
SOLVERS = KNOWN
#: (config, rate cap override): fig5 torque uncapped; fig6 swing uncapped, fig8 with its cap; fig5
#: with a cap so tight that steps are scaled (infeasible) before and after the copy
CASES = [("fig5", "config"), ("fig6", "config"), ("fig8", "config"), ("fig5", 0.25)]
N_BEFORE, N_AFTER = 20, 20


@pytest.fixture(scope="module")
def setups():
    return {name: build(CONFIGS / f"{name}.yaml") for name in {c for c, _ in CASES}}


def _controller(setup, ctype: str, solver: str | None, cap):
    robot, task, path = copy.deepcopy((setup.robot, setup.arm.task, setup.arm.path))
    params = setup.params
    params = dataclasses.replace(params, type=ctype, solver=solver)
    if cap != "config":
        params = dataclasses.replace(params, rate_cap=cap)
    c = make_controller(robot, task, path, setup.terms, params)
    c.q0 = setup.q0.copy()
    return c


def _combos():
    for cfg, cap in CASES:
        for s in SOLVERS:
            yield pytest.param(cfg, cap, "qp", s, id=f"{cfg}-cap{cap}-qp-{s}", marks=missing(s))
        for ctype in ("gradient_projection", "minimum_norm"):
            yield pytest.param(cfg, cap, ctype, None, id=f"{cfg}-cap{cap}-{ctype}")


def _pickled(c):
    return pickle.loads(pickle.dumps(c))


def _copies(c) -> list:
    """deepcopy, pickle and (what Dask uses, when installed) cloudpickle round trips."""
    out = [copy.deepcopy(c), _pickled(c)]
    try:
        import cloudpickle
    except ImportError:
        return out
    return [*out, cloudpickle.loads(cloudpickle.dumps(c))]


@pytest.mark.parametrize(("cfg", "cap", "ctype", "solver"), list(_combos()))
def test_copy_and_pickle_mid_run_step_alike_and_independently(setups, cfg, cap, ctype, solver):
    setup = setups[cfg]
    c = _controller(setup, ctype, solver, cap)
    dt = c.params.dt
    q = c.q0.copy()
    for k in range(N_BEFORE):
        q = q + dt * c.step(q, k * dt)
    copies = _copies(c)
    for c2 in copies:
        assert type(c2) is type(c)
        assert c2.robot is not c.robot and c2.robot.data is not c.robot.data
        assert c2.robot.model is not c.robot.model
        assert c2.task.robot is c2.robot
        assert c2.info == c.info and c2.info is not c.info
        assert c2.infeasible_steps == c.infeasible_steps
        np.testing.assert_array_equal(c2.q0, c.q0)
        assert not np.shares_memory(c2._table.array, c._table.array)
        assert not set(c2._table.addresses().values()) & set(c._table.addresses().values())
        if ctype == "qp":
            assert c2.solver_name == c.solver_name and c2.backend is not c.backend
            assert c2.solver_failures == c.solver_failures
    # each follows its own trajectory from the same q; all must agree to 1e-12
    qs = [q.copy() for _ in range(1 + len(copies))]
    ctrls = [c, *copies]
    for k in range(N_BEFORE, N_BEFORE + N_AFTER):
        t = k * dt
        qds = [ci.step(qi, t) for ci, qi in zip(ctrls, qs)]
        for ci, qd in zip(ctrls[1:], qds[1:]):
            np.testing.assert_allclose(qd, qds[0], rtol=0, atol=1e-12, err_msg=f"step {k}")
            assert ci.info == c.info
            assert ci.infeasible_steps == c.infeasible_steps
        qs = [qi + dt * qd for qi, qd in zip(qs, qds)]
    if cap == 0.25 and ctype != "minimum_norm":
        assert c.infeasible_steps > 0  # scaled steps (QP: the second solver) were in play
    # independence: stepping the original (elsewhere) leaves copies unchanged
    a, b = copy.deepcopy(c), _pickled(c)
    info_a, qpos_a = dataclasses.replace(a.info), a.robot.data.qpos.copy()
    for k in range(3):
        c.step(qs[0] + 0.05 * (k + 1), 0.37 * k)
    assert a.info == info_a
    np.testing.assert_array_equal(a.robot.data.qpos, qpos_a)
    t = (N_BEFORE + N_AFTER) * dt
    np.testing.assert_allclose(a.step(qs[0], t), b.step(qs[0], t), rtol=0, atol=1e-12)
    # ... and stepping a copy leaves the original unchanged
    info_c, qpos_c = dataclasses.replace(c.info), c.robot.data.qpos.copy()
    a.step(qs[0] - 0.1, 0.5)
    assert c.info == info_c
    np.testing.assert_array_equal(c.robot.data.qpos, qpos_c)


def test_shallow_copy_shares_the_robot_but_not_the_buffers(setups):
    """copy.copy (documented): a new controller on the same robot; it steps like the original."""
    c = _controller(setups["fig5"], "qp", solvers.available_solvers()[0], "config")
    q = c.q0.copy()
    for k in range(5):
        q = q + c.params.dt * c.step(q, k * c.params.dt)
    c2 = copy.copy(c)
    assert c2.robot is c.robot and c2.info is not c.info
    assert not np.shares_memory(c2.qp.H, c.qp.H) and not np.shares_memory(c2._jw.block, c._jw.block)
    np.testing.assert_array_equal(c2.step(q, 0.05), c.step(q, 0.05))


@pytest.mark.parametrize("name", solver_params())
def test_backend_copies_are_fresh_and_match(name):
    """A backend copy is a fresh backend; the original is reset with it, so both solve alike."""
    n, m = 5, 2

    def problem(k):
        r = np.random.default_rng([7, k])
        from ftqp.control.qp import StepQP

        qp = StepQP.empty(n, m)
        L = r.normal(size=(n, n))
        qp.H[:] = np.eye(n) + 0.1 * L @ L.T
        qp.c[:] = r.normal(size=n)
        qp.A[:] = r.normal(size=(m, n))
        qp.lb[:] = -0.5 - r.random(n)
        qp.ub[:] = 0.5 + r.random(n)
        qp.b[:] = qp.A @ r.uniform(-0.4, 0.4, n)
        return qp

    b = make_backend(name, n, m)
    for k in range(10):
        b.solve(problem(k))
    copies = [copy.deepcopy(b), pickle.loads(pickle.dumps(b))]
    for k in range(10, 20):
        x = b.solve(problem(k))
        for b2 in copies:
            assert type(b2) is type(b) and b2 is not b
            np.testing.assert_array_equal(b2.solve(problem(k)), x)
