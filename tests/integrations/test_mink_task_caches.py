"""The mink task's caches: the qpos map follows the model (not its id), and the measure is computed
once per configuration."""

from __future__ import annotations

import mink
import mujoco
import numpy as np
import pytest

import ftqp
import ftqp.integrations.mink as mink_task_module
from ftqp.integrations.mink import FaultToleranceTask
from ftqp.measures.weights import normalized
from ftqp.model.robot import load_robot
from tests.conftest import PANDA, PANDA_Q1, PANDA_Q2

# -- the mink task's caches ---------------------------------------------------------------------------


def _panda_with_extra_joint() -> mujoco.MjModel:
    """The panda in a larger model: a separate pendulum first, so the arm's qpos addresses shift."""
    text = PANDA.read_text()
    extra = (
        '<body name="extra" pos="2 0 0"><joint name="extra_j" type="hinge" axis="0 1 0"/>'
        '<inertial pos="0 0 -0.1" mass="0.5" diaginertia="0.01 0.01 0.01"/></body>'
    )
    i = text.index("<worldbody>") + len("<worldbody>")
    return mujoco.MjModel.from_xml_string(text[:i] + extra + text[i:])


def test_mink_task_map_follows_the_model_not_its_id(monkeypatch):
    panda = load_robot(PANDA)
    W = normalized(panda, "torque")
    task = FaultToleranceTask(panda, "torque", W)
    small, big = panda.model, _panda_with_extra_joint()
    assert big.nq == 8
    # every model gets the same id(): a map keyed by id would hand one model's map to the other
    monkeypatch.setattr(mink_task_module, "id", lambda obj: 0, raising=False)
    for q in (PANDA_Q1, PANDA_Q2):
        want = float(ftqp.jointwise(panda, q).g @ W @ ftqp.jointwise(panda, q).g)
        for model, qfull in ((small, q), (big, np.concatenate([[1.1], q])), (small, q)):
            conf = mink.Configuration(model)
            conf.update(qfull)
            assert task.criterion(conf) == pytest.approx(want, rel=1e-12)
            J = task.compute_jacobian(conf)
            assert J.shape == (task.W_half.shape[0], model.nv)
            if model is big:
                assert np.all(J[:, 0] == 0.0)
    assert task._map_cache[0] is small  # the map keeps its model alive with it


def test_mink_task_measure_computed_once_per_configuration(monkeypatch):
    panda = load_robot(PANDA)
    W = normalized(panda, "torque")
    task = FaultToleranceTask(panda, "torque", W, lm_damping=0.0)  # H is then DkᵀWDk
    calls = []
    real = mink_task_module.compute

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(mink_task_module, "compute", counting)
    conf = mink.Configuration(panda.model)
    for q in (PANDA_Q1, PANDA_Q2, PANDA_Q1):
        conf.update(q)
        before = len(calls)
        H, c = task.compute_qp_objective(conf)  # error and Jacobian at one q
        assert len(calls) - before == 1
        jw = ftqp.jointwise(panda, q)
        np.testing.assert_allclose(c, jw.dg.T @ W @ jw.g, rtol=1e-12, atol=1e-12 * np.abs(c).max())
        np.testing.assert_allclose(H, jw.dg.T @ W @ jw.dg, rtol=1e-12, atol=1e-12 * np.abs(H).max())
    # q changed in place (update_from_keyframe / integrate_inplace): recomputed
    conf.integrate_inplace(np.full(7, 0.1), 1.0)
    before = len(calls)
    k = task.compute_error(conf)
    assert len(calls) - before == 1
    jw = ftqp.jointwise(panda, conf.q)
    np.testing.assert_allclose(k, task.W_half @ jw.g, rtol=1e-12, atol=1e-12)
