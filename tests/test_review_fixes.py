"""Review fixes: Robot copies and pickles, thread use, cheap path samples, one copy of the
rotation maths, CLI input checks, shipped robots, the mink task's caches, solver failures."""

from __future__ import annotations

import copy
import json
import math
import pickle
import threading
from pathlib import Path

import mink
import mujoco
import numpy as np
import pytest

import ftqp
import ftqp.integrations.mink as mink_task_module
from ftqp.bench import measures as bench_measures_module
from ftqp.bench import step as bench_step_module
from ftqp.bench.measures import bench_measures, shipped_robots
from ftqp.cli.main import main
from ftqp.errors import ConfigError, InputError
from ftqp.integrations.mink import FaultToleranceTask
from ftqp.measures.weights import normalized
from ftqp.model.kinematics import exp_rotation, rotation_error
from ftqp.model.robot import Robot, load_robot
from ftqp.trajectory.paths import Path3, TimeLaw

ROOT = Path(__file__).resolve().parents[1]
PANDA = ROOT / "configs" / "robots" / "panda.xml"
PLANAR = ROOT / "configs" / "robots" / "planar3.yaml"
Q1 = np.full(7, 0.3)
Q2 = np.array([-0.7, 0.4, -0.2, -1.9, 0.5, 1.2, -0.3])


def _pickled(r):
    return pickle.loads(pickle.dumps(r))


# -- 1. copies and pickles of a Robot ------------------------------------------------------------------


@pytest.mark.parametrize("copier", [copy.deepcopy, _pickled, copy.copy], ids=["deepcopy", "pickle", "copy"])
@pytest.mark.parametrize("used", [False, True], ids=["unused", "used"])
def test_robot_copy_is_independent_and_correct(copier, used):
    truth = ftqp.jointwise(load_robot(PANDA), Q2).block.copy()
    r = load_robot(PANDA)
    if used:  # builds the cached workspace (raw buffer addresses) and moves qpos
        ftqp.jointwise(r, Q1)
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
    np.testing.assert_array_equal(ftqp.jointwise(r2, Q2).block, truth)
    np.testing.assert_array_equal(r.data.qpos, qpos_before)  # the original is untouched
    # and the original still computes its own values
    np.testing.assert_array_equal(ftqp.jointwise(r, Q2).block, truth)
    np.testing.assert_array_equal(ftqp.jointwise(r2, Q2).block, truth)


def test_robot_copy_keeps_armature_and_frame():
    model = load_robot(PANDA).model
    model.dof_armature[:] = 0.25
    r = Robot(model, "panda", PANDA, "ee", True)
    mii = ftqp.jointwise(r, Q1).mii.copy()
    np.testing.assert_allclose(mii - ftqp.jointwise(load_robot(PANDA), Q1).mii, 0.25, rtol=1e-12)
    for r2 in (copy.deepcopy(r), _pickled(r)):
        assert r2.armature and r2.ee_frame == "ee" and r2.source == PANDA
        np.testing.assert_array_equal(ftqp.jointwise(r2, Q1).mii, mii)


# -- 2. one Robot per thread ----------------------------------------------------------------------------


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


# -- 3. model edits after loading -----------------------------------------------------------------------


def test_model_edits_need_a_new_robot():
    r = load_robot(PANDA)
    assert r.gravity.tolist() == [0.0, 0.0, -9.81]
    g0 = ftqp.jointwise(r, Q1).g.copy()
    r.model.opt.gravity[:] = [0.0, 0.0, -2 * 9.81]
    np.testing.assert_array_equal(ftqp.jointwise(r, Q1).g, g0)  # read at construction: not seen
    np.testing.assert_allclose(ftqp.jointwise(Robot(r.model, r.name), Q1).g, 2 * g0, rtol=1e-12, atol=1e-12)
    assert "new Robot after editing" in " ".join(Robot.__doc__.split())
    assert "new Robot" in load_robot.__doc__


# -- 4. dead code ----------------------------------------------------------------------------------


def test_robot_has_no_dead_kinematics_method():
    assert not hasattr(Robot, "kinematics")


# -- 5. Path3.sample: same outputs as the straightforward implementation ------------------------------------


class _ReferencePath:
    """The previous Path3.sample, step by step (rotation vector per segment, Rodrigues per call)."""

    def __init__(self, points, rotations, law):
        self.P = np.array(points, float)
        self.R = None if rotations is None else [np.array(R, float) for R in rotations]
        self.law = law
        seg = np.linalg.norm(np.diff(self.P, axis=0), axis=1)
        self.w = None if self.R is None else [rotation_error(b, a) for a, b in zip(self.R[:-1], self.R[1:])]
        ang = np.zeros(len(seg)) if self.w is None else np.linalg.norm(self.w, axis=1)
        self.L = seg if seg.sum() > 0 else ang
        self.cum = np.concatenate([[0.0], np.cumsum(self.L)])
        self.total = float(self.cum[-1])

    def locate(self, ell):
        n = len(self.L)
        k = min(max(int(np.searchsorted(self.cum, ell, side="right")) - 1, 0), n - 1)
        while k < n - 1 and self.L[k] == 0.0:
            k += 1
        u = 0.0 if self.L[k] == 0.0 else (ell - self.cum[k]) / self.L[k]
        return k, min(max(u, 0.0), 1.0)

    def sample(self, t):
        s, sd = self.law(float(t))
        R = self.R
        if self.total == 0.0 or sd == 0.0:
            if self.total == 0.0 or s <= 0.0:
                return self.P[0], np.zeros(3), None if R is None else R[0], None if R is None else np.zeros(3)
            if s >= 1.0:
                return self.P[-1], np.zeros(3), None if R is None else R[-1], None if R is None else np.zeros(3)
        k, u = self.locate(s * self.total)
        a, b, L = self.P[k], self.P[k + 1], self.L[k]
        rate = sd * self.total / L if L > 0 else 0.0
        pos, vel = a + u * (b - a), (b - a) * rate
        if R is None:
            return pos, vel, None, None
        return pos, vel, exp_rotation(u * self.w[k]) @ R[k], self.w[k] * rate


def _paths():
    rng = np.random.default_rng(7)
    out = []
    for trial in range(24):
        n = int(rng.integers(2, 6))
        pts = rng.normal(size=(n, 3))
        rots = [exp_rotation(rng.normal(size=3) * rng.uniform(0.0, 1.0)) for _ in range(n)]
        if trial % 4 == 1:  # a zero-length segment (rotation held on it)
            pts[1] = pts[0]
            rots[1] = rots[0]
        if trial % 5 == 2:  # orientation held on a moving segment
            rots[-1] = rots[-2]
        law = TimeLaw(7.0) if trial % 2 else TimeLaw(7.0, "trapezoid", rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4))
        out.append((pts, None if trial % 3 == 0 else rots, law))
    near_pi = exp_rotation([0.0, 0.0, math.pi - 1e-3])
    out.append((np.zeros((3, 3)), [np.eye(3), exp_rotation([0.3, 0.1, 0.0]), near_pi], TimeLaw(4.0, "trapezoid")))
    out.append((np.zeros((2, 3)), [np.eye(3), np.eye(3)], TimeLaw(2.0)))
    out.append((np.zeros((2, 3)), None, TimeLaw(2.0)))
    out.append(([[0, 0, 0], [1, 0, 0]], [np.eye(3), near_pi], TimeLaw(3.0)))
    return out


def test_path_sample_matches_reference_implementation():
    rng = np.random.default_rng(11)
    for points, rots, law in _paths():
        fast, ref = Path3(points, rots, law), _ReferencePath(points, rots, law)
        T = law.T
        joints = [T * c / ref.total for c in ref.cum] if ref.total else []
        ts = np.concatenate([rng.uniform(-1.0, T + 1.0, 200), [0.0, T, 1e-300, T - 1e-12, law.ta, T - law.td], joints])
        for t in ts:
            got, want = fast.sample(t), ref.sample(t)
            for x, y in zip(got, want):
                assert (x is None) == (y is None)
                if x is not None:
                    assert x.shape == y.shape
                    np.testing.assert_allclose(x, y, rtol=0, atol=1e-12, err_msg=f"t = {t}")


def test_path_samples_are_fresh_arrays():
    R1 = exp_rotation([0.2, -0.1, 0.4])
    for rots in (None, [np.eye(3), R1]):
        path = Path3([[0, 0, 0], [1, 2, 0]], rots, TimeLaw(2.0))
        for t in (-1.0, 0.7, 2.0):
            first = [None if x is None else x.copy() for x in path.sample(t)]
            for x in path.sample(t):
                if x is not None:
                    x[...] = np.nan  # a caller may modify what it gets
            for x, y in zip(path.sample(t), first):
                assert (x is None and y is None) or np.array_equal(x, y)
    np.testing.assert_array_equal(path.points, [[0, 0, 0], [1, 2, 0]])
    np.testing.assert_array_equal(path.rotations[1], R1)


# -- 6. one copy of the rotation maths ----------------------------------------------------------------


def test_rotation_maths_have_one_home():
    import ftqp.trajectory.paths as tasks

    for name in ("rotvec", "exp_rot"):
        assert not hasattr(tasks, name)
    assert not hasattr(bench_step_module, "_rotation")
    rng = np.random.default_rng(2)
    for _ in range(20):
        v = rng.normal(size=3)
        v *= rng.uniform(0.0, 3.1) / np.linalg.norm(v)
        R = exp_rotation(v)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(rotation_error(R, np.eye(3)), v, atol=1e-12)
        R0 = exp_rotation(rng.normal(size=3))
        np.testing.assert_allclose(rotation_error(R @ R0, R0), v, atol=1e-12)  # world frame: R_d Rᵀ
    np.testing.assert_array_equal(exp_rotation(np.zeros(3)), np.eye(3))
    np.testing.assert_allclose(exp_rotation([0, 0, math.pi / 2]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


# -- 7. CLI input checks and the shipped robots ------------------------------------------------------------


@pytest.mark.parametrize("target", ["0.6", "0.6,-1.9,0.1", ","])
def test_cli_figure_target_needs_two_numbers(capsys, target):
    assert main(["figure", "fig4", "--target", target, "--out", "/nonexistent/x.png"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "--target needs two numbers x,y" in err and "internal" not in err


@pytest.mark.parametrize("flag, value", [("--repeat", "0"), ("--number", "0"), ("--repeat", "-3"), ("--number", "x")])
def test_cli_bench_counts_must_be_positive(capsys, flag, value):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "measures", f"{flag}={value}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and "must be a positive integer" in err


def test_bench_measures_rejects_zero_repeat():
    with pytest.raises(InputError, match=">= 1"):
        bench_measures([str(PANDA)], repeat=0)
    with pytest.raises(InputError, match=">= 1"):
        bench_measures([str(PANDA)], number=0)


def test_shipped_robots_from_any_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    names = ("configs/robots/panda.xml", "configs/robots/k1207i.yaml")
    assert shipped_robots(names) == [ROOT / n for n in names]  # not in the cwd: the repository's
    assert [p.name for p in shipped_robots()] == ["k1207i.yaml", "panda.xml"]
    local = tmp_path / "configs" / "robots"
    local.mkdir(parents=True)
    (local / "panda.xml").write_text(PANDA.read_text())
    assert shipped_robots(names) == [tmp_path / names[0], ROOT / names[1]]  # the cwd first
    with pytest.raises(ConfigError) as exc:
        shipped_robots(("configs/robots/nope.xml",))
    msg = str(exc.value)
    assert str(tmp_path / "configs/robots/nope.xml") in msg and str(ROOT / "configs/robots/nope.xml") in msg
    # both benchmarks use it
    assert bench_measures_module.DEFAULT_ROBOTS == ("configs/robots/k1207i.yaml", "configs/robots/panda.xml")
    assert [p.name for p in shipped_robots(bench_step_module.DEFAULT_ROBOTS)] == ["panda.xml", "k1207i.yaml"]


def test_bench_step_default_robots_missing_is_a_config_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench_step_module, "DEFAULT_ROBOTS", ("configs/robots/missing.xml",))
    with pytest.raises(ConfigError, match="default robot not found"):
        bench_step_module.bench_step(None, ["daqp"], repeat=1, number=1)


# -- 8. the mink task's caches ---------------------------------------------------------------------------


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
    for q in (Q1, Q2):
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
    for q in (Q1, Q2, Q1):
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


# -- 9. solver failures in the summary -------------------------------------------------------------------


def test_summary_reports_solver_failures(tmp_path, monkeypatch, capsys):
    from ftqp.experiment import runner

    cfg = ROOT / "configs" / "fig5.yaml"
    real_build = runner.build

    def build_with_failures(c):
        setup = real_build(c)
        ctrl = setup.controller
        step = ctrl.step

        def failing_step(q, t):
            out = step(q, t)
            ctrl.solver_failures = getattr(ctrl, "solver_failures", 0) + (1 if t < 0.05 else 0)
            return out

        ctrl.step = failing_step
        return setup

    monkeypatch.setattr(runner, "build", build_with_failures)
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "--horizon", "0.1", "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    dt = summary["dt"]
    assert summary["solver_failures"] == sum(1 for k in range(summary["steps"]) if k * dt < 0.05)
    assert summary["solver_failures"] > 0
    assert "solver failures" in capsys.readouterr().out


def test_summary_solver_failures_zero_not_shown(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["run", str(ROOT / "configs" / "fig5.yaml"), "--out", str(out), "--horizon", "0.05", "--no-progress"]) == 0
    )
    assert json.loads((out / "summary.json").read_text())["solver_failures"] == 0
    assert "solver failures" not in capsys.readouterr().out
