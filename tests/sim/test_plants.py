"""ftqp.sim.plants: the kinematic plant is today's integration; the MuJoCo plant holds, tracks, fails,
locks and settles as the measures predict; snapshots branch exactly; bad input is a clear error.

The MuJoCo checks against the measures (section 2 of math.md):
* first acceleration (22): at rest at q, joint i fails free-swinging with zero damping and every
  other joint is held (``hold_others``): the first physics step's qacc_i equals a_i to 1e-6
  relative (1e-7 rad/s² absolute where a_i ≈ 0: an axis along gravity or a centre of mass on the axis);
* swing angle (38-39): with damping ratio 2 on the failed joint (as ftqp.sim.failure) the settled
  displacement equals θ̂_i to 1e-3 rad. θ̂ knows no joint limits, so these plants have
  ``joint_limits=False``; configurations have |θ̂_i| < 3 rad (away from the unstable upright).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.measures import kernels
from ftqp.sim.plants import (
    HOLD_ARMATURE,
    PLANTS,
    KinematicPlant,
    MujocoPlant,
    impulsive_lock,
    steps_per_period,
)
from tests.conftest import ROBOTS, ROOT

PLANAR3, K1207I, PANDA = ROBOTS / "planar3.yaml", ROBOTS / "k1207i.yaml", ROBOTS / "panda.xml"
ARMS = [PLANAR3, K1207I, PANDA]


@pytest.fixture(scope="module")
def robots():
    return {p.stem: ftqp.load_robot(p) for p in ARMS}


def _inside(robot, rng, margin=0.15):
    """A random q at least `margin` of each range inside the joint limits."""
    lo, hi = robot.joint_ranges()
    span = hi - lo
    return rng.uniform(lo + margin * span, hi - margin * span)


def _mid(robot):
    lo, hi = robot.joint_ranges()
    return (lo + hi) / 2


def _swing_q(robot, rng, tries=400):
    """A q inside the limits where every hinge has |θ̂| < 3 rad and k/M_ii >= 0.05 1/s²."""
    for _ in range(tries):
        q = _inside(robot, rng, 0.05)
        jw = ftqp.jointwise(robot, q)
        k = np.hypot(jw.g, np.diag(jw.dg))
        if np.all(np.abs(jw.swing) < 3.0) and np.all((k / jw.mii >= 0.05) | (np.abs(jw.g) < 1e-9)):
            return q
    raise AssertionError("no configuration found")


# -- kinematic --------------------------------------------------------------------------------------
def test_kinematic_plant_is_q_plus_dt_qd(robots):
    robot = robots["k1207i"]
    rng = np.random.default_rng(1)
    plant = KinematicPlant(robot)
    q0 = _inside(robot, rng)
    plant.reset(q0)
    assert plant.time == 0.0 and np.all(plant.qd == 0.0)
    q = q0.copy()
    for _ in range(20):
        qd = rng.normal(size=7)
        plant.advance(q + 1.0, qd, 0.01)  # q_ref is checked, not used
        q = q + 0.01 * qd
        assert np.array_equal(plant.q, q)  # bit for bit the run loop's integration
        assert np.array_equal(plant.qd, qd)
    assert plant.time == pytest.approx(0.2, abs=1e-15)
    # the returned state is a copy
    plant.q[0] = 99.0
    assert plant.q[0] == q[0]


def test_kinematic_plant_puts_a_rounding_overshoot_back_on_the_limit(robots):
    robot = robots["planar3"]
    plant = KinematicPlant(robot)
    hi = robot.upper[0]
    q0 = np.array([hi - 0.3, 0.0, 0.0])
    plant.reset(q0)
    qd = np.array([(hi - q0[0]) / 0.01 * (1 + 1e-13), 0.0, 0.0])  # lands an ulp or so beyond the limit
    plant.advance(q0, qd, 0.01)
    assert plant.q[0] == hi
    plant.reset(q0)
    plant.advance(q0, np.array([40.0, 0.0, 0.0]), 0.01)  # a real violation is kept
    assert plant.q[0] > hi + 0.05


def test_kinematic_plant_integrates_on_the_manifold_when_nq_differs_from_nv():
    xml = """<mujoco><worldbody><body name="base"><freejoint/><geom size="0.1" mass="1"/>
      <body name="l1"><joint name="h" type="hinge" axis="0 0 1"/><geom size="0.1" mass="1" pos="0.3 0 0"/>
      </body></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    plant = KinematicPlant(model)
    q0 = np.array([0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0, 0.4])
    plant.reset(q0)
    qd = np.array([0.5, -0.2, 0.1, 0.3, -0.7, 1.1, 2.0])
    plant.advance(q0, qd, 0.05)
    want = q0.copy()
    mujoco.mj_integratePos(model, want, qd, 0.05)
    np.testing.assert_array_equal(plant.q, want)
    assert np.linalg.norm(plant.q[3:7]) == pytest.approx(1.0, abs=1e-15)
    assert plant.q[7] == pytest.approx(0.4 + 0.1, abs=1e-15)
    plant.fail("h", mode="locked")
    plant.advance(plant.q, qd, 0.05)
    assert plant.q[7] == pytest.approx(0.5, abs=1e-15) and plant.qd[6] == 0.0


def test_kinematic_failures(robots):
    robot = robots["planar3"]
    plant = KinematicPlant(robot)
    plant.reset([0.1, 0.2, 0.3])
    with pytest.raises(ftqp.InputError, match="needs physics"):
        plant.fail("q2")
    f = plant.fail("q2", mode="locked")
    assert f.joint == "q2" and f.mode == "locked" and f.time == 0.0
    plant.advance(plant.q, [1.0, 1.0, 1.0], 0.1)
    np.testing.assert_allclose(plant.q, [0.2, 0.2, 0.4], rtol=0, atol=1e-15)
    assert plant.settle("q2") == 0.0
    plant.hold_others("q2")
    plant.advance(plant.q, [1.0, 1.0, 1.0], 0.1)
    np.testing.assert_allclose(plant.q, [0.2, 0.2, 0.4], rtol=0, atol=1e-15)
    snap = plant.snapshot()
    plant.reset([0.0, 0.0, 0.0])
    plant.restore(snap)
    np.testing.assert_array_equal(plant.q, [0.2, 0.2, 0.4])
    assert set(plant.failures) == {"q2"}


# -- MuJoCo: no failure ----------------------------------------------------------------------------
@pytest.mark.parametrize("path", ARMS, ids=lambda p: p.stem)
def test_mujoco_plant_at_rest_stays_put(robots, path):
    """Bias compensation: with q_ref = q0 and q̇_ref = 0 the arm does not move (gravity held)."""
    robot = robots[path.stem]
    rng = np.random.default_rng(2)
    plant = MujocoPlant(robot)
    for _ in range(3):
        q0 = _inside(robot, rng)
        plant.reset(q0)
        for _ in range(100):
            plant.advance(q0, np.zeros(robot.nq), 0.01)
        assert plant.time == pytest.approx(1.0, abs=1e-9)
        assert np.max(np.abs(plant.q - q0)) <= 1e-6
        assert np.max(np.abs(plant.qd)) <= 1e-6
        # what holds it is the servo, against a real gravity load
        assert np.max(np.abs(plant.data.qfrc_applied)) > 1.0


def test_mujoco_plant_without_servo_falls(robots):
    """The same arm with zero gains and its bias compensation removed falls: gravity is real."""
    robot = robots["planar3"]
    plant = MujocoPlant(robot)
    plant.reset([0.0, 0.0, 0.0])
    for i in range(3):
        plant.fail(i)
    plant.advance([0.0, 0.0, 0.0], np.zeros(3), 0.1)
    assert plant.q[0] < -0.01


@pytest.mark.parametrize("path", [K1207I, PANDA], ids=lambda p: p.stem)
def test_mujoco_plant_tracks_a_smooth_reference(robots, path):
    """Every joint follows q0 + A(1 − cos 2πf t) (from rest; A 0.2 rad, f 0.3 to 0.6 Hz) within 1e-3 rad,
    the controller's view: q̇_ref at the start of each 10 ms period, the reference ramped across it."""
    robot = robots[path.stem]
    n = robot.nq
    q0 = _mid(robot)
    amp = 0.2 * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    w = 2 * np.pi * np.linspace(0.3, 0.6, n)
    plant = MujocoPlant(robot)
    plant.reset(q0)
    dt, worst = 0.01, 0.0
    for k in range(400):
        t = k * dt
        q_ref = q0 + amp * (1 - np.cos(w * t))
        worst = max(worst, float(np.max(np.abs(plant.q - q_ref))))
        plant.advance(q_ref, amp * w * np.sin(w * t), dt)
    assert worst < 1e-3, worst
    assert worst > 1e-6  # a real servo lags: the plant is not the kinematic one


def test_default_gains_scale_with_the_joint_inertia(robots):
    robot = robots["k1207i"]
    plant = MujocoPlant(robot)
    q0 = _mid(robot)
    plant.reset(q0)
    M = np.zeros((7, 7))
    mujoco.mj_fullM(plant.model, plant.data, M)
    w = 2 * np.pi * plant.bandwidth
    np.testing.assert_allclose(plant.kp, w * w * np.diag(M), rtol=1e-12)
    np.testing.assert_allclose(plant.kd, 2 * w * np.diag(M), rtol=1e-12)
    np.testing.assert_allclose(plant.model.dof_damping, plant.kd, rtol=1e-12)  # −K_d q̇ is joint damping
    assert plant.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    given = MujocoPlant(robot, kp=[100.0] * 7, kd=3.0)
    given.reset(q0)
    np.testing.assert_array_equal(given.kp, 100.0)
    np.testing.assert_array_equal(given.kd, 3.0)
    only_kp = MujocoPlant(robot, kp=400.0)
    only_kp.reset(q0)
    np.testing.assert_allclose(only_kp.kd, 2 * np.sqrt(400.0 * np.diag(M)), rtol=1e-12)


def test_servo_kernel_is_the_servo_law():
    rng = np.random.default_rng(3)
    n = 5
    f, q, bias, r, hqd, kp, kdqd = (rng.normal(size=n) for _ in range(7))
    on = np.array([1.0, 0.0, 1.0, 1.0, 0.0])
    kp *= on
    kdqd *= on
    r0 = r.copy()
    names = {"qfrc": f, "qpos": q, "bias": bias, "ref": r, "hqd": hqd, "kp": kp, "kdqd": kdqd, "on": on}
    table = kernels.SERVO_TABLE.build(names, n=n)
    kernels.servo_into(table.array)
    np.testing.assert_allclose(f, on * bias + kp * (r0 - q) + kdqd, rtol=1e-15)
    assert np.all(f[on == 0] == 0.0)
    np.testing.assert_allclose(r, r0 + hqd, rtol=1e-15)


# -- MuJoCo: failures -------------------------------------------------------------------------------
@pytest.mark.parametrize("path", ARMS, ids=lambda p: p.stem)
def test_first_acceleration_is_the_acceleration_measure(robots, path):
    robot = robots[path.stem]
    rng = np.random.default_rng(4)
    plant = MujocoPlant(robot)
    for _ in range(3):
        q = _inside(robot, rng, 0.05)
        jw = ftqp.jointwise(robot, q)
        for i in range(robot.nq):
            plant.reset(q)
            plant.fail(i, mode="free_swinging", damping=0.0)
            plant.hold_others(i)
            plant.advance(q, np.zeros(robot.nq), plant.timestep)
            acc, want = plant.qacc[i], jw.a[i]
            # relative, with a floor of 1e-7 rad/s² where a_i ≈ 0 (k1207i's tool roll, panda's joint 1):
            # what is left there is the held joints' ~τ/1e10 drift coupled through M
            assert abs(acc - want) <= 1e-6 * max(abs(want), 0.1), (path.stem, i, acc, want)
            # zero damping: the velocity after the step is h·qacc; the held joints did not move
            assert plant.qd[i] == pytest.approx(plant.timestep * acc, rel=1e-9, abs=1e-15)
            others = np.arange(robot.nq) != i
            assert np.all(plant.q[others] == q[others]) and np.all(plant.qd[others] == 0.0)
            assert plant.data.qfrc_applied[i] == 0.0  # the failed joint's servo is gone


@pytest.mark.parametrize("path", [PLANAR3, K1207I], ids=lambda p: p.stem)
def test_settled_angle_is_the_swing_angle(robots, path):
    robot = robots[path.stem]
    rng = np.random.default_rng(5)
    plant = MujocoPlant(robot, joint_limits=False)
    checked = 0
    for _ in range(2 if path == K1207I else 3):
        q = _swing_q(robot, rng)
        jw = ftqp.jointwise(robot, q)
        for i in range(robot.nq):
            k = np.hypot(jw.g[i], jw.dg[i, i])
            if k < 1e-9:
                continue
            plant.reset(q)
            plant.advance(q, np.zeros(robot.nq), 0.01)  # fail after some time, not at t = 0
            plant.fail(i, damping=4.0 * np.sqrt(k * jw.mii[i]))  # damping ratio 2
            plant.hold_others(i)
            t_settle = plant.settle(i, tol=1e-5, window=0.5, timeout=60.0)
            assert t_settle is not None and 0.0 < t_settle < 60.0
            assert plant.time == pytest.approx(0.01 + t_settle + 0.5, abs=2e-3)
            assert abs(plant.qd[i]) < 1e-5
            assert abs(plant.q[i] - q[i] - jw.swing[i]) <= 1e-3, (path.stem, i, plant.q[i] - q[i], jw.swing[i])
            others = np.arange(robot.nq) != i
            np.testing.assert_array_equal(plant.q[others], q[others])  # held rigidly where they were
            checked += 1
    assert checked >= 2 * robot.nq - 2


def test_settle_times_out_without_damping(robots):
    plant = MujocoPlant(robots["planar3"], joint_limits=False)
    plant.reset([0.0, 0.0, 0.0])
    plant.advance([0.0, 0.0, 0.0], np.zeros(3), 0.01)
    plant.fail("q3")
    plant.hold_others("q3")
    assert plant.settle("q3", timeout=2.0) is None  # an undamped pendulum swings forever
    assert plant.time == pytest.approx(0.01 + 2.0, abs=1e-9)
    assert plant.settle("q3", timeout=2.0) is None  # past the timeout: nothing more is simulated
    assert plant.time == pytest.approx(2.01, abs=1e-9)


def test_locked_joint_stops_and_stays_while_the_others_track(robots):
    robot = robots["panda"]
    n = robot.nq
    q0 = _mid(robot)
    plant = MujocoPlant(robot)
    plant.reset(q0)
    qd_ref = np.full(n, 0.3)
    q_ref = q0.copy()
    for _ in range(30):  # moving at 0.3 rad/s on every joint
        plant.advance(q_ref, qd_ref, 0.01)
        q_ref = q_ref + 0.01 * qd_ref
    assert abs(plant.qd[3]) > 0.2
    M = np.zeros((n, n))
    mujoco.mj_forward(plant.model, plant.data)
    mujoco.mj_fullM(plant.model, plant.data, M)
    before = plant.qd
    plant.fail("joint4", mode="locked")
    after = plant.qd
    assert after[3] == 0.0
    # an ideal brake: an impulse on joint 4 only conserves the others' momentum (M q̇)_j
    free = np.arange(n) != 3
    np.testing.assert_allclose((M @ after)[free], (M @ before)[free], rtol=1e-9, atol=1e-12)
    q_lock = plant.q[3]
    worst = 0.0
    for _ in range(200):
        plant.advance(q_ref, qd_ref, 0.01)  # the reference keeps asking joint 4 to move
        q_ref = q_ref + 0.01 * qd_ref
        assert abs(plant.qd[3]) <= 1e-9
        worst = max(worst, abs(plant.q[3] - q_lock))
    assert worst <= 1e-9
    assert plant.model.dof_armature[3] == HOLD_ARMATURE
    err = np.abs(plant.q - q_ref)[free]
    assert np.max(err) < 2e-3  # the servoed joints still follow their references
    t = plant.time
    assert plant.settle("joint4", window=0.2) == pytest.approx(t - plant.failures["joint4"].time, abs=1e-9)
    assert plant.time == pytest.approx(t + 0.2, abs=1e-9)  # still from the call on, for the window


def test_hold_others_stops_a_moving_arm_and_only_the_failed_joint_moves(robots):
    robot = robots["k1207i"]
    n = robot.nq
    q0 = _mid(robot)
    plant = MujocoPlant(robot)
    plant.reset(q0)
    qd_ref = np.full(n, 0.2)
    q_ref = q0.copy()
    for _ in range(20):
        plant.advance(q_ref, qd_ref, 0.01)
        q_ref = q_ref + 0.01 * qd_ref
    plant.fail("e1", damping=5.0)
    plant.hold_others("e1")
    held = plant.q
    assert np.all(plant.qd[np.arange(n) != 2] == 0.0)
    for _ in range(100):
        plant.advance(q_ref, qd_ref, 0.01)
    moved = np.abs(plant.q - held)
    assert moved[2] > 1e-3
    assert np.all(moved[np.arange(n) != 2] == 0.0)
    assert plant.failures["e1"].time == pytest.approx(0.2, abs=1e-9)


def test_impulsive_lock_conserves_the_free_momentum():
    rng = np.random.default_rng(6)
    A = rng.normal(size=(5, 5))
    M = A @ A.T + 5 * np.eye(5)
    v = rng.normal(size=5)
    locked = np.array([False, True, False, True, False])
    out = impulsive_lock(M, v, locked)
    assert np.all(out[locked] == 0.0)
    np.testing.assert_allclose((M @ out)[~locked], (M @ v)[~locked], rtol=1e-12)
    assert np.array_equal(impulsive_lock(M, v, np.zeros(5, bool)), v)


# -- snapshots --------------------------------------------------------------------------------------
def _scenario(plant, q_ref, qd_ref, fail: bool):
    rows = []
    r = q_ref.copy()
    for k in range(30):
        if fail and k == 10:
            plant.fail(1, damping=2.0)
            plant.hold_others(1)
        plant.advance(r, qd_ref, 0.01)
        r = r + 0.01 * qd_ref
        rows.append(np.concatenate([plant.q, plant.qd, [plant.time]]))
    if fail:
        rows.append(np.array([plant.settle(1, tol=1e-2, timeout=3.0) or -1.0, plant.time]))
    return rows


@pytest.mark.parametrize("fail", [False, True])
def test_snapshot_restore_gives_identical_continuations(robots, fail):
    robot = robots["k1207i"]
    q0 = _mid(robot)
    qd_ref = np.linspace(-0.3, 0.3, 7)
    plant = MujocoPlant(robot)
    plant.reset(q0)
    for _ in range(25):
        plant.advance(q0, qd_ref, 0.01)
    snap = plant.snapshot()
    first = _scenario(plant, q0, qd_ref, fail)
    # wander off: another failure, a lock, a reset
    plant.fail(4, mode="locked")
    plant.advance(q0, -qd_ref, 0.05)
    plant.restore(snap)
    assert plant.failures == {}
    second = _scenario(plant, q0, qd_ref, fail)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    # a fresh plant given the snapshot continues the same way too
    other = MujocoPlant(robot)
    other.reset(q0 + 0.1)
    other.restore(snap)
    third = _scenario(other, q0, qd_ref, fail)
    for a, b in zip(first, third, strict=True):
        np.testing.assert_array_equal(a, b)


def test_snapshot_after_a_failure_restores_the_failure(robots):
    robot = robots["planar3"]
    plant = MujocoPlant(robot)
    plant.reset([0.3, 0.2, 0.1])
    plant.advance([0.3, 0.2, 0.1], np.zeros(3), 0.01)
    plant.fail("q2", damping=1.0)
    plant.hold_others("q2")
    snap = plant.snapshot()
    plant.advance([0.3, 0.2, 0.1], np.zeros(3), 0.5)
    a = plant.q
    plant.reset([0.0, 0.0, 0.0])  # undoes the failure in the model (armature, damping, servo)
    assert plant.model.dof_armature[0] == 0.0
    plant.restore(snap)
    assert plant.model.dof_armature[0] == HOLD_ARMATURE and plant.model.dof_damping[1] == 1.0
    assert set(plant.failures) == {"q2"}
    plant.advance([0.3, 0.2, 0.1], np.zeros(3), 0.5)
    np.testing.assert_array_equal(plant.q, a)


# -- errors -----------------------------------------------------------------------------------------
def test_errors_are_clear(robots):
    robot = robots["planar3"]
    plant = MujocoPlant(robot)
    with pytest.raises(ftqp.InputError, match="reset"):
        plant.advance([0, 0, 0], [0, 0, 0], 0.01)
    plant.reset([0.0, 0.0, 0.0])
    with pytest.raises(ftqp.InputError, match=r"unknown joint 'q7'; joints: q1, q2, q3"):
        plant.fail("q7")
    with pytest.raises(ftqp.InputError, match="out of range"):
        plant.fail(3)
    with pytest.raises(ftqp.InputError, match="not a multiple of the physics timestep"):
        plant.advance([0, 0, 0], [0, 0, 0], 0.0105)
    with pytest.raises(ftqp.InputError, match="positive"):
        plant.advance([0, 0, 0], [0, 0, 0], 0.0)
    with pytest.raises(ftqp.InputError, match="non-finite"):
        plant.advance([0, np.nan, 0], [0, 0, 0], 0.01)
    with pytest.raises(ftqp.InputError, match="non-finite"):
        plant.advance([0, 0, 0], [0, 0, np.inf], 0.01)
    with pytest.raises(ftqp.InputError, match="3 entries"):
        plant.advance([0, 0], [0, 0, 0], 0.01)
    with pytest.raises(ftqp.InputError, match="unknown failure mode 'broken'; allowed: free_swinging, locked"):
        plant.fail("q1", mode="broken")
    with pytest.raises(ftqp.InputError, match="damping"):
        plant.fail("q1", damping=-1.0)
    with pytest.raises(ftqp.InputError, match="has not failed"):
        plant.hold_others("q1")
    with pytest.raises(ftqp.InputError, match="has not failed"):
        plant.settle("q1")
    plant.fail("q1")
    with pytest.raises(ftqp.InputError, match="already failed"):
        plant.fail("q1", mode="locked")
    with pytest.raises(ftqp.InputError, match="window"):
        plant.settle("q1", window=0.0)
    with pytest.raises(ftqp.InputError, match="timestep"):
        MujocoPlant(robot, timestep=0.0)
    with pytest.raises(ftqp.InputError, match="kp must be a scalar or one value per joint"):
        MujocoPlant(robot, kp=[1.0, 2.0])
    with pytest.raises(ftqp.InputError, match="kd must be finite"):
        MujocoPlant(robot, kd=-1.0)
    with pytest.raises(ftqp.InputError, match="another model"):
        MujocoPlant(robots["panda"]).restore(plant.snapshot())
    with pytest.raises(ftqp.InputError, match="snapshot"):
        plant.restore(KinematicPlant(robot).snapshot())
    assert issubclass(ftqp.InputError, ftqp.FtqpError)


def test_steps_per_period():
    assert steps_per_period(0.01, 0.001) == 10
    assert steps_per_period(0.003, 0.001) == 3  # 0.003 / 0.001 = 2.9999999999999996
    assert steps_per_period(0.01 + 5e-10, 0.001) == 10
    with pytest.raises(ftqp.InputError, match="dt = k"):
        steps_per_period(0.0005, 0.001)


def test_the_plant_model_is_a_copy(robots):
    robot = robots["panda"]
    plant = MujocoPlant(robot)
    plant.reset(_mid(robot))
    plant.fail(2)
    plant.hold_others(2)
    assert plant.model is not robot.model
    assert np.all(robot.model.dof_armature == 0.0) and np.all(robot.model.dof_damping == 0.0)
    assert robot.model.opt.timestep == 0.002
    assert set(PLANTS) == {"kinematic", "mujoco"}


def test_physics_steps_allocate_no_arrays(robots):
    """The hot path allocates nothing: tracemalloc's peak over 3000 plant steps is no larger than over a
    bare loop of mj_step1 + mj_step2 (a numpy temporary of 7 floats alone would add ≥ 160 bytes)."""
    import tracemalloc

    robot = robots["k1207i"]
    plant = MujocoPlant(robot)
    q0 = _mid(robot)
    plant.reset(q0)
    plant.advance(q0, np.full(7, 0.1), 0.01)
    m, d = plant.model, plant.data
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2

    def bare(k):
        for _ in range(k):
            step1(m, d)
            step2(m, d)

    peaks = {}
    for name, fn in (("bare", bare), ("plant", plant._steps)):
        fn(10)
        tracemalloc.start()
        fn(3000)
        peaks[name] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peaks["plant"] <= peaks["bare"] + 64, peaks


def test_bench_physics_smoke(capsys, tmp_path):
    """Structure and finite positive numbers only: no timing assertions."""
    import json
    import math

    from ftqp.bench.physics import bench_physics, main

    r = bench_physics([str(PLANAR3)], steps=20, repeat=2)
    (row,) = r["results"]
    assert row["robot"] == "planar3" and row["nv"] == 3
    for key in ("us_per_step", "mj_step_us", "mj_step12_us", "best_us_per_step"):
        assert math.isfinite(row[key]) and row[key] > 0, key
    assert len(row["runs_us"]["plant"]) == 2
    assert r["machine"]["versions"]["mujoco"] and r["settings"]["target_us"] == 10.0
    assert main([str(PLANAR3), "--steps", "10", "--repeat", "1", "--json", str(tmp_path / "p.json")]) == 0
    out = capsys.readouterr().out
    assert "| planar3 | 3 |" in out and "Machine:" in out
    assert json.loads((tmp_path / "p.json").read_text())["results"][0]["robot"] == "planar3"
    assert main([str(PLANAR3), "--steps", "0"]) == 2
    assert "steps and repeat must be >= 1" in capsys.readouterr().err
    with pytest.raises(ftqp.InputError):
        bench_physics([str(PLANAR3)], repeat=0)


def _closed_loop(config: Path, plant_type: str) -> float:
    """The run loop with a plant: the controller reads the measured q, its rate drives the plant and
    the servo reference integrates it, q_ref ← q_ref + dt·q̇ (from q0); the largest task error."""
    from ftqp.experiment.build import build

    setup = build(config)
    ctrl, dt = setup.controller, setup.config.dt
    plant = PLANTS[plant_type](setup.robot)
    plant.reset(setup.q0)
    q_ref = setup.q0.copy()
    worst = 0.0
    for k in range(round(setup.arm.path.duration / dt) + 1):
        qd = np.asarray(ctrl.step(plant.q, k * dt), dtype=float)
        worst = max(worst, float(ctrl.info.task_error))
        plant.advance(q_ref, qd, dt)
        q_ref = q_ref + dt * qd
    return worst


@pytest.mark.parametrize("name", ["fig6", "fig8", "fig10_T3.25"])
def test_closed_loop_physics_tracks_like_the_kinematic_run(name):
    """Issue 8's bound with the default servo, from rest: the physics run's largest task error is at
    most twice the kinematic run's or 1e-3 m (fig6 and fig8 jump from rest into a constant-velocity
    path: the servo's start transient is what the default bandwidth is chosen for)."""
    config = ROOT / "configs" / f"{name}.yaml"
    kinematic = _closed_loop(config, "kinematic")
    physics = _closed_loop(config, "mujoco")
    assert physics <= max(2 * kinematic, 1e-3), (kinematic, physics)
    assert physics != kinematic


def test_copies_and_pickles_continue_alike_on_their_own_buffers(robots):
    import copy
    import pickle

    robot = robots["planar3"]
    plant = MujocoPlant(robot, kp=[500.0, 300.0, 100.0])
    plant.reset([0.3, 0.2, 0.1])
    plant.advance([0.3, 0.2, 0.1], [0.1, 0.1, 0.1], 0.05)
    plant.fail("q3", damping=0.5)
    copies = [copy.deepcopy(plant), pickle.loads(pickle.dumps(plant))]
    for c in copies:
        assert c.data is not plant.data
        assert not set(c._servo.addresses().values()) & set(plant._servo.addresses().values())
        np.testing.assert_array_equal(c.kp, plant.kp)
        assert set(c.failures) == {"q3"}
    plant.advance([0.3, 0.2, 0.1], [0.1, 0.1, 0.1], 0.2)
    for c in copies:
        c.advance([0.3, 0.2, 0.1], [0.1, 0.1, 0.1], 0.2)
        np.testing.assert_array_equal(c.q, plant.q)
    copies[0].advance([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.1)  # moving a copy leaves the original alone
    np.testing.assert_array_equal(copies[1].q, plant.q)
    fresh = copy.deepcopy(MujocoPlant(robot))  # never reset: still needs a reset
    with pytest.raises(ftqp.InputError, match="reset"):
        fresh.advance([0, 0, 0], [0, 0, 0], 0.01)
