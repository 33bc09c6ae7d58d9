"""The acceleration step's compiled build (:mod:`ftqp.control.acceleration.plan`, ``full``: the fault
term, the base velocity and CoM support rows and the bounds too) gives the Python build's QP: 400
steps of the shipped humanoid_reach_physics (a free-swinging elbow failing half way: the passive
dofs' bounds opened, the fault term leaving the QP) and 200 of talos_reach_physics (the base
velocity rows), each step's blocks and f compared at the same (q, v, t). The blocks the compiled
build writes with the same kernels are equal bit for bit (A, b, G, lb, ub, f); H, c and h, where
the fault term's and the CoM support's products are loops instead of numpy's BLAS (another
summation order), to 1e-15 of the block's size."""

from __future__ import annotations

import copy
from importlib import metadata

import mujoco
import numpy as np
import pytest

from ftqp.experiment.build import build
from ftqp.experiment.config import load_config
from tests.conftest import ROOT

HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())
EXACT = ("A", "b", "G", "lb", "ub")
SUMMED = ("H", "c", "h")


def _pair(name: str, ctype: str = "qp"):
    cfg = load_config(ROOT / "configs" / f"{name}.yaml")
    cfg.failures = []
    cfg.controller.type = ctype
    if ctype != "qp":
        cfg.controller.solver = None
    setup = build(cfg)
    compiled = setup.controller
    python = copy.deepcopy(compiled)
    python._plan_for = lambda: None  # the Python build, step by step
    return setup, compiled, python


def _blocks(qp) -> dict:
    return {k: getattr(qp, k).copy() for k in ("H", "c", "A", "b", "G", "h", "lb", "ub")}


def _compare(setup, compiled, python, steps: int, fail_at: int | None = None) -> dict:
    """Drive both controllers along the compiled one's v̇ (q ⊕ dt v, v + dt v̇) and compare each
    step's QP and f; returns the largest relative differences."""
    m = compiled.wb.model
    q = np.array(setup.q0, dtype=float)
    v = np.zeros(compiled.wb.nv)
    dt = 1e-3
    worst = dict.fromkeys(SUMMED, 0.0)
    for k in range(steps):
        if k == fail_at:
            for c in (compiled, python):
                c.fail_joint("right_elbow_joint", "free_swinging", 0.0)
        t = k * dt
        a = _blocks(compiled.build(q, v, t))
        fa = compiled.info.f
        assert compiled._plan is not None and compiled._plan.full, "the compiled build must be in use"
        b = _blocks(python.build(q, v, t))
        assert python._plan is None
        assert fa == python.info.f, f"step {k}: f {fa!r} != {python.info.f!r}"
        for name in EXACT:
            assert np.array_equal(a[name], b[name]), f"step {k}: {name} differs"
        for name in SUMMED:
            scale = max(1.0, float(np.max(np.abs(b[name])))) if b[name].size else 1.0
            d = float(np.max(np.abs(a[name] - b[name]))) / scale if b[name].size else 0.0
            assert d <= 1e-15, f"step {k}: {name} differs by {d:.3g} of its size"
            worst[name] = max(worst[name], d)
        compiled.step(q, v, t)
        v = v + dt * compiled.info.vdot
        qn = q.copy()
        mujoco.mj_integratePos(m, qn, v, dt)
        q = qn
    return worst


def test_compiled_build_equals_python_humanoid_reach_physics_with_a_failure():
    setup, compiled, python = _pair("humanoid_reach_physics")
    assert compiled.faults and compiled.limits, "the shipped config has a fault term and CoM support rows"
    _compare(setup, compiled, python, 400, fail_at=200)
    assert compiled._any_passive and not compiled.faults  # the failure's branch was compared too


def test_compiled_build_equals_python_minimum_norm():
    setup, compiled, python = _pair("humanoid_reach_physics", "minimum_norm")
    assert not compiled.faults and compiled._report  # f reported, no cost
    _compare(setup, compiled, python, 100)


@pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")
def test_compiled_build_equals_python_talos_reach_physics():
    setup, compiled, python = _pair("talos_reach_physics")
    assert compiled.base_bound is not None, "the shipped config has base velocity rows"
    _compare(setup, compiled, python, 200)


def test_a_wrong_fault_cost_is_caught():
    """The comparison fails when the compiled build is wrong: a changed fault gain in the record."""
    setup, compiled, python = _pair("humanoid_reach_physics")
    compiled.build(setup.q0, None, 0.0)
    from ftqp.control.acceleration.plan_kernels import F_W

    fp = compiled._plan.table.buffer("ffl")
    fp[0, F_W] *= 1.0 + 1e-12
    with pytest.raises(AssertionError, match=r"H differs|c differs"):
        _compare(setup, compiled, python, 3)
