"""A Robot survives copies and pickles (independent buffers, same numbers), one Robot per thread by
deepcopy, model edits after loading need a new Robot, and no dead kinematics method remains."""

from __future__ import annotations

import copy
import pickle
import threading

import numpy as np
import pytest

import ftqp
from ftqp.model.robot import Robot, load_robot
from tests.conftest import PANDA, PANDA_Q1, PANDA_Q2


def _pickled(r):
    return pickle.loads(pickle.dumps(r))


# -- copies and pickles of a Robot ------------------------------------------------------------------


@pytest.mark.parametrize("copier", [copy.deepcopy, _pickled, copy.copy], ids=["deepcopy", "pickle", "copy"])
@pytest.mark.parametrize("used", [False, True], ids=["unused", "used"])
def test_robot_copy_is_independent_and_correct(copier, used):
    truth = ftqp.jointwise(load_robot(PANDA), PANDA_Q2).block.copy()
    r = load_robot(PANDA)
    if used:  # builds the cached workspace (raw buffer addresses) and moves qpos
        ftqp.jointwise(r, PANDA_Q1)
    qpos_before = r.data.qpos.copy()
    r2 = copier(r)
    assert r2.data is not r.data
    assert np.shares_memory(r2._qpos, r2.data.qpos) and not np.shares_memory(r2._qpos, r.data.qpos)
    assert "_ws" not in r2.__dict__
    assert (r2.name, r2.source, r2.ee_frame, r2.armature, r2.joint_names) == (
        r.name,
        r.source,
        r.ee_frame,
        r.armature,
        r.joint_names,
    )
    np.testing.assert_array_equal(ftqp.jointwise(r2, PANDA_Q2).block, truth)
    np.testing.assert_array_equal(r.data.qpos, qpos_before)  # the original is untouched
    # and the original still computes its own values
    np.testing.assert_array_equal(ftqp.jointwise(r, PANDA_Q2).block, truth)
    np.testing.assert_array_equal(ftqp.jointwise(r2, PANDA_Q2).block, truth)


def test_robot_copy_keeps_armature_and_frame():
    model = load_robot(PANDA).model
    model.dof_armature[:] = 0.25
    r = Robot(model, "panda", PANDA, "ee", True)
    mii = ftqp.jointwise(r, PANDA_Q1).mii.copy()
    np.testing.assert_allclose(mii - ftqp.jointwise(load_robot(PANDA), PANDA_Q1).mii, 0.25, rtol=1e-12)
    for r2 in (copy.deepcopy(r), _pickled(r)):
        assert r2.armature and r2.ee_frame == "ee" and r2.source == PANDA
        np.testing.assert_array_equal(ftqp.jointwise(r2, PANDA_Q1).mii, mii)


# -- one Robot per thread ----------------------------------------------------------------------------


def test_one_robot_per_thread_by_deepcopy():
    base = load_robot(PANDA)
    rng = np.random.default_rng(0)
    qs = [rng.uniform(-1, 1, 7) for _ in range(2)]
    truth = [ftqp.jointwise(base, q).block.copy() for q in qs]
    robots = [copy.deepcopy(base) for _ in qs]
    bad = [0, 0]

    def work(k):
        out = ftqp.Jointwise.empty(7)
        for _ in range(3000):
            ftqp.jointwise(robots[k], qs[k], out)
            bad[k] += not np.array_equal(out.block, truth[k])

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert bad == [0, 0]
    for doc in (Robot.__doc__, load_robot.__doc__):
        assert "one Robot per thread" in doc and "copy.deepcopy(robot)" in doc


# -- model edits after loading -----------------------------------------------------------------------


def test_model_edits_need_a_new_robot():
    r = load_robot(PANDA)
    assert r.gravity.tolist() == [0.0, 0.0, -9.81]
    g0 = ftqp.jointwise(r, PANDA_Q1).g.copy()
    r.model.opt.gravity[:] = [0.0, 0.0, -2 * 9.81]
    np.testing.assert_array_equal(ftqp.jointwise(r, PANDA_Q1).g, g0)  # read at construction: not seen
    np.testing.assert_allclose(ftqp.jointwise(Robot(r.model, r.name), PANDA_Q1).g, 2 * g0, rtol=1e-12, atol=1e-12)
    assert "new Robot after editing" in " ".join(Robot.__doc__.split())
    assert "new Robot" in load_robot.__doc__


# -- dead code ----------------------------------------------------------------------------------


def test_robot_has_no_dead_kinematics_method():
    assert not hasattr(Robot, "kinematics")
