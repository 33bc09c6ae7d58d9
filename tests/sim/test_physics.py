"""The free-swinging failure simulated in MuJoCo, against a_i and swing_i of :func:`ftqp.jointwise`.

The arm is at rest at q; joint i loses its torque (no actuation at all) and every other joint is
held still. Two ways to hold:

* armature hold (every robot): a copy of the model with ``dof_armature = 1e10`` on the other
  joints and 0 on joint i; their accelerations are then O(1e-10) of the torques on them (in the
  long settling runs of (b) they are also re-pinned every 50 steps, see :func:`settle`);
* frozen hold (whenever the failed joint is the last one listed on its body): the model rebuilt through ``MjSpec`` with every other joint removed and its transform
  at q baked into the body's pos/quat, so joint i is the only degree of freedom (exact).

(a) first acceleration: ``mj_forward`` at zero velocity, ``qacc[i]`` vs a_i;
    error |qacc_i − a_i| / max(1, |a_i|) <= 1e-6 (armature) and <= 1e-9 (frozen).
(b) swing angle: viscous damping b = 4 sqrt(M_ii k) on joint i only (damping ratio 2 at the
    equilibrium, k = sqrt(g_i² + (∂g_i/∂q_i)²) the amplitude of the torque curve; joint
    limits, contacts, springs and actuators disabled), implicit integrator, simulate until
    qvel_i ~ 0; the settled displacement q_i(end) − q_i(start) vs swing_i, <= 1e-3 rad, sign
    included. Configurations are chosen with |swing_i| < 3 rad (away from the unstable
    equilibrium at ±π).
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.model.dh import load_dh
from tests.helpers.robots_random import (
    PLANAR3,
    SHIPPED,
    random_dh_params,
    random_dh_robot,
    random_q,
    random_tree_robot,
    worst_errors,
    write_dh_yaml,
)

HOLD_ARMATURE = 1e10
TOL_ACC_ARMATURE = 1e-6
TOL_ACC_FROZEN = 1e-9
TOL_SWING = 1e-3
VTOL = 1e-7  # settled when |qvel_i| < VTOL·ω: position within ~VTOL/0.27 rad of the equilibrium
WORST, _record, _print_worst = worst_errors("[test_physics] worst error")


_DISABLE = (
    mujoco.mjtDisableBit.mjDSBL_CONTACT
    | mujoco.mjtDisableBit.mjDSBL_LIMIT
    | mujoco.mjtDisableBit.mjDSBL_EQUALITY
    | mujoco.mjtDisableBit.mjDSBL_ACTUATION
    | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
    | mujoco.mjtDisableBit.mjDSBL_SPRING
)


def _passive_only(m: mujoco.MjModel) -> None:
    """Make `m` a free-swinging arm: gravity, inertia and (below) damping only."""
    m.opt.disableflags |= int(_DISABLE)
    m.dof_damping[:] = 0.0
    m.dof_frictionloss[:] = 0.0
    m.jnt_stiffness[:] = 0.0
    m.body_gravcomp[:] = 0.0
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT


def armature_held(model: mujoco.MjModel, i: int, damping: float = 0.0) -> mujoco.MjModel:
    """A copy of `model` where joint i swings freely (no armature, `damping` on it) and every other
    joint is held by an armature of 1e10."""
    m = copy.deepcopy(model)
    _passive_only(m)
    m.dof_armature[:] = HOLD_ARMATURE
    m.dof_armature[i] = 0.0
    m.dof_damping[i] = damping
    return m


# ---------------------------------------------------------------------------------------------
# frozen hold: rebuild the model with the other joints welded at q
# ---------------------------------------------------------------------------------------------


def _joint_transform(jtype: int, axis: np.ndarray, anchor: np.ndarray, qj: float) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of a joint's motion in its body frame: hinge T(a)·R(axis, q)·T(−a), slide T(axis q)."""
    if jtype == int(mujoco.mjtJoint.mjJNT_SLIDE):
        return np.eye(3), axis * qj
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, axis, qj)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    rot = rot.reshape(3, 3)
    return rot, anchor - rot @ anchor


def frozen_model(spec: mujoco.MjSpec, model: mujoco.MjModel, q: np.ndarray, keep: int) -> mujoco.MjModel | None:
    """`model` (compiled from `spec`) with every joint but `keep` welded at q; None when joint
    `keep` is followed by another joint on its body (that transform cannot be baked into the
    body's pos/quat). Body and joint placements are read from the compiled model."""
    spec = spec.copy()
    # elements that refer to joints or to the size of qpos go (actuation etc. is disabled anyway)
    for group in (spec.keys, spec.actuators, spec.sensors, spec.equalities, spec.tendons):
        for el in list(group):
            spec.delete(el)
    keep_body = int(model.jnt_bodyid[keep])
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, k) for k in range(model.njnt)]
    if any(not n for n in names):
        return None
    for b in range(1, model.nbody):
        start, count = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        if count == 0:
            continue
        joints = list(range(start, start + count))
        if b == keep_body:
            if joints[-1] != keep:
                return None
            joints = joints[: joints.index(keep)]
            if not joints:
                continue
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.body_quat[b])
        rot = rot.reshape(3, 3)
        pos = np.array(model.body_pos[b], dtype=float)
        for k in joints:
            r, p = _joint_transform(
                int(model.jnt_type[k]), np.array(model.jnt_axis[k]), np.array(model.jnt_pos[k]), q[k]
            )
            pos = pos + rot @ p
            rot = rot @ r
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.reshape(9))
        bname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        if not bname:
            return None
        body = spec.body(bname)
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        body.pos = pos
        body.quat = quat
        for k in joints:
            spec.delete(spec.joint(names[k]))
    frozen = spec.compile()
    assert frozen.njnt == 1 and mujoco.mj_id2name(frozen, mujoco.mjtObj.mjOBJ_JOINT, 0) == names[keep]
    _passive_only(frozen)
    frozen.dof_armature[:] = 0.0
    # the rebuilt arm is the original one at q: every body in the same place
    d_full = mujoco.MjData(model)
    d_full.qpos[:] = q
    mujoco.mj_kinematics(model, d_full)
    d_fr = mujoco.MjData(frozen)
    d_fr.qpos[0] = q[keep]
    mujoco.mj_kinematics(frozen, d_fr)
    np.testing.assert_allclose(d_fr.xipos, d_full.xipos, rtol=0, atol=1e-12)
    return frozen


# ---------------------------------------------------------------------------------------------
# the checks
# ---------------------------------------------------------------------------------------------


def first_acceleration(m: mujoco.MjModel, qpos: np.ndarray, i: int) -> float:
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    return float(d.qacc[i])


def check_first_acceleration(robot, q: np.ndarray, spec: mujoco.MjSpec | None = None) -> int:
    """(a) on every joint; returns how many joints were also checked with the frozen hold."""
    jw = ftqp.jointwise(robot, q)
    nfrozen = 0
    for i in range(robot.nq):
        acc = first_acceleration(armature_held(robot.model, i), q, i)
        err = abs(acc - jw.a[i]) / max(1.0, abs(jw.a[i]))
        _record("qacc_armature_hold", err)
        assert err <= TOL_ACC_ARMATURE, (robot.name, i, acc, jw.a[i])
        if spec is not None:
            frozen = frozen_model(spec, robot.model, q, i)
            if frozen is None:
                continue
            acc = first_acceleration(frozen, q[i : i + 1], 0)
            err = abs(acc - jw.a[i]) / max(1.0, abs(jw.a[i]))
            _record("qacc_frozen_hold", err)
            assert err <= TOL_ACC_FROZEN, (robot.name, i, acc, jw.a[i])
            nfrozen += 1
    return nfrozen


def settle(m: mujoco.MjModel, qpos: np.ndarray, i: int, omega: float, max_time: float = 400.0) -> np.ndarray:
    """Simulate from rest at qpos until |qvel_i| < VTOL·ω (checked every 50 steps); final qpos.

    The other joints are held by their armature within each 50-step chunk and re-pinned to their
    start (qpos = start, qvel = 0) between chunks: under a constant torque of ~50 N m an
    armature of 1e10 still lets a held joint drift ~4e-9 rad/s², which over a 400 s settle
    would move the equilibrium of joint i by ~1e-4 rad. The drift removed is recorded.
    """
    m.opt.timestep = 0.05 / omega
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    others = np.arange(m.nv) != i
    max_steps = int(max_time * omega / 0.05)
    steps = 0
    while steps < max_steps:
        mujoco.mj_step(m, d, 50)
        steps += 50
        _record("held_joint_drift_per_chunk", float(np.max(np.abs(d.qpos[others] - qpos[others]), initial=0.0)))
        d.qpos[others] = qpos[others]
        d.qvel[others] = 0.0
        if abs(d.qvel[i]) < VTOL * omega:
            break
    assert abs(d.qvel[i]) < VTOL * omega, f"joint {i} did not settle in {steps} steps"
    return d.qpos.copy()


def swing_setup(robot, q: np.ndarray, i: int) -> tuple[float, float]:
    """(damping, ω): ω² = k / M_ii with k the torque amplitude of joint i about its axis."""
    jw = ftqp.jointwise(robot, q)
    k = float(np.hypot(jw.g[i], jw.dg[i, i]))
    omega = np.sqrt(k / jw.mii[i])
    return 4.0 * np.sqrt(jw.mii[i] * k), float(omega)


def pick_q(robot, rng, tries: int = 300, min_omega2: float = 0.05) -> np.ndarray:
    """A q (within limits) where every hinge has |swing| < 3 rad and a torque curve not too flat
    (k / M_ii >= `min_omega2` 1/s², so the settling time stays short); the best of `tries`."""
    best, best_bad = None, None
    hinges = np.flatnonzero(robot.jtype == 0)
    for _ in range(tries):
        q = random_q(robot, rng)
        jw = ftqp.jointwise(robot, q)
        k = np.hypot(jw.g, np.diag(jw.dg))
        bad = np.sum((np.abs(jw.swing[hinges]) >= 3.0) | (k[hinges] / jw.mii[hinges] < min_omega2))
        if best_bad is None or bad < best_bad:
            best, best_bad = q, bad
        if bad == 0:
            break
    return best


def check_swing(robot, q: np.ndarray, spec: mujoco.MjSpec | None = None, min_omega2: float = 0.05) -> int:
    """(b) on every hinge with |swing| < 3 and k/M_ii >= min_omega2; returns how many were simulated."""
    jw = ftqp.jointwise(robot, q)
    count = 0
    for i in np.flatnonzero(robot.jtype == 0):
        b, omega = swing_setup(robot, q, i)
        if abs(jw.swing[i]) >= 3.0 or omega**2 < min_omega2:
            continue
        end = settle(armature_held(robot.model, i, damping=b), q, i, omega)
        disp = end[i] - q[i]
        err = abs(disp - jw.swing[i])
        _record("swing_armature_hold", err)
        assert err <= TOL_SWING, (robot.name, i, disp, jw.swing[i])
        count += 1
        if spec is not None:
            frozen = frozen_model(spec, robot.model, q, i)
            if frozen is not None:
                frozen.dof_damping[0] = b
                end = settle(frozen, q[i : i + 1], 0, omega)
                err = abs(end[0] - q[i] - jw.swing[i])
                _record("swing_frozen_hold", err)
                assert err <= TOL_SWING, (robot.name, i, end[0] - q[i], jw.swing[i])
    return count


# ---------------------------------------------------------------------------------------------
# tests
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_first_acceleration_random(seed, tmp_path):
    rng = np.random.default_rng([20, seed])
    if seed % 2 == 0:
        rr = random_dh_robot(rng, tmp_path, n=3 + seed, prismatic_prob=0.3, payload=True, armature=True)
        spec = load_dh(rr.path)[1]
    else:
        rr = random_tree_robot(rng, n=3 + seed, slide_prob=0.3, armature=True)
        spec = mujoco.MjSpec.from_string(rr.xml)
    for _ in range(2):
        nfrozen = check_first_acceleration(rr.robot, random_q(rr.robot, rng), spec)
        assert nfrozen >= 1


@pytest.mark.parametrize("seed", range(4))
def test_swing_random(seed, tmp_path):
    rng = np.random.default_rng([21, seed])
    if seed % 2 == 0:
        rr = random_dh_robot(rng, tmp_path, n=4 + seed, prismatic_prob=0.25, payload=True)
        spec = load_dh(rr.path)[1]
    else:
        rr = random_tree_robot(rng, n=4 + seed, slide_prob=0.25)
        spec = mujoco.MjSpec.from_string(rr.xml)
    q = pick_q(rr.robot, rng)
    nsim = check_swing(rr.robot, q, spec if seed < 2 else None)
    assert nsim >= max(1, int(np.sum(rr.robot.jtype == 0)) - 1)


def _spec_of(path: Path) -> mujoco.MjSpec:
    return load_dh(path)[1] if path.suffix == ".yaml" else mujoco.MjSpec.from_file(str(path))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_physics_shipped(path):
    robot = ftqp.load_robot(path)
    spec = _spec_of(path)
    rng = np.random.default_rng(22)
    check_first_acceleration(robot, random_q(robot, rng), spec)
    q = pick_q(robot, rng)
    nsim = check_swing(robot, q, spec)
    assert nsim >= 1


def test_swing_planar3_extended():
    """The paper arm fully extended horizontally falls to hanging: every joint swings −π/2."""
    robot = ftqp.load_robot(PLANAR3)
    q = np.zeros(3)
    jw = ftqp.jointwise(robot, q)
    np.testing.assert_allclose(jw.swing, -np.pi / 2, rtol=0, atol=1e-12)
    assert check_swing(robot, q) == 3


def test_hinge_parallel_to_gravity_does_not_swing(tmp_path):
    """A hinge whose axis is parallel to gravity feels no gravity torque: it does not move
    when it fails, and its swing angle and gradient are zero. Here: a random DH arm with
    gravity along −z, whose first joint turns about the world z axis."""
    rng = np.random.default_rng(23)
    params = random_dh_params(rng, n=5, gravity=[0.0, 0.0, -9.81], prismatic_prob=0.0, payload=True)
    robot = ftqp.load_robot(write_dh_yaml(params, tmp_path / "vertical_base.yaml"))
    q = random_q(robot, rng)
    jw = ftqp.jointwise(robot, q)
    assert abs(jw.g[0]) <= 1e-12 * np.max(np.abs(jw.g))
    assert jw.swing[0] == 0.0
    assert np.all(jw.dswing[0] == 0.0)
    end = settle(armature_held(robot.model, 0, damping=1.0), q, 0, omega=1.0, max_time=20.0)
    _record("parallel_axis_displacement", abs(end[0] - q[0]))
    assert abs(end[0] - q[0]) <= 1e-9


def test_armature_option_matches_a_failure_with_the_rotor_attached():
    """Robot(armature=True): M_ii includes the joint's own rotor inertia, and a_i is then the first
    acceleration of a failed joint that still drags its rotor (armature kept on joint i only)."""
    rng = np.random.default_rng(21)
    rr = random_tree_robot(rng, n=6, slide_prob=0.3, armature=True)
    model = rr.robot.model
    with_rotor = ftqp.Robot(model=model, name="with rotor", armature=True)
    for q in [random_q(with_rotor, rng) for _ in range(3)]:
        plain, jw = ftqp.jointwise(rr.robot, q), ftqp.jointwise(with_rotor, q)
        np.testing.assert_allclose(jw.mii, plain.mii + model.dof_armature, rtol=1e-13)
        np.testing.assert_allclose(jw.g, plain.g, rtol=1e-14)
        np.testing.assert_allclose(jw.dmii, plain.dmii, rtol=1e-13, atol=1e-13)
        for i in range(with_rotor.nq):
            m = armature_held(model, i)
            m.dof_armature[i] = model.dof_armature[i]  # the failed joint keeps its rotor
            acc = first_acceleration(m, q, i)
            assert abs(acc - jw.a[i]) <= 1e-6 * max(1.0, abs(jw.a[i])), (i, acc, jw.a[i])
            assert abs(acc - plain.a[i]) > 1e-6 * max(1.0, abs(plain.a[i])) or abs(plain.g[i]) < 1e-9
