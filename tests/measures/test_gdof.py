"""General-dof measures (:mod:`ftqp.measures.general`): floating bases, ball, hinge and slide joints, nq ≠ nv.

* Jacobians vs central finite differences along ``mj_integratePos`` (h = 1e-6) on 32 seeded
  random floating trees (3–15 joints, balls, hinges, slides, two-joint bodies, a massless body
  with inertia, random gravity, some with a second fixed-base tree), error
  max|D_fd − D| / max(1, max|D|) ≤ 1e-6 (as ``test_jacobians``);
* values vs MuJoCo: g vs ``qfrc_bias`` (qvel = 0) and ``mj_rne``, mii vs the ``mj_fullM``
  diagonal minus ``dof_armature`` (and with it for ``armature=True``), error max|x − ref| / max|ref|
  ≤ 1e-9;
* values and ∂g vs Pinocchio with a free-flyer root (its own URDF parser), ≤ 1e-9, after
  converting conventions (quaternion xyzw, free-flyer linear velocity in the base frame);
* the arm case: on fixed-base robots the new function equals :func:`ftqp.jointwise` to 1e-12;
* joint subsets, input errors, buffer reuse; the contact check.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import ftqp
from ftqp.errors import InputError, RobotError
from ftqp.measures.general import GeneralModel, check_contacts, general_model, jointwise_general
from tests.helpers.robots_floating import (
    mujoco_from_urdf,
    pin_columns_general,
    pin_q_general,
    pinocchio_general,
    random_floating_urdf,
    random_floating_xml,
    random_qpos,
)
from tests.helpers.robots_random import (
    SHIPPED,
    random_dh_robot,
    random_gravity,
    random_q,
    random_tree_robot,
    worst_errors,
)

H = 1e-6
TOL_FD = 1e-6
TOL_REF = 1e-9
TOL_ARM = 1e-12
N_FLOATING = 32
N_URDF = 16
N_Q = 3
KEYS = ("g", "mii", "a", "swing")
WORST, _record, _print_worst = worst_errors("[test_gdof] worst error")

_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


def floating_model(seed: int, floating: bool = True) -> mujoco.MjModel:
    rng = np.random.default_rng([11, seed])
    n = 3 + seed % 13  # 3..15 joints
    return mujoco.MjModel.from_xml_string(random_floating_xml(rng, n, floating=floating))


def fd_jacobians(gm: GeneralModel, q: np.ndarray, h: float = H) -> dict[str, np.ndarray]:
    """Central differences along mj_integratePos: out[k][:, c] ≈ d/dε X(q ⊕ ε e_c)."""
    m = gm.model
    out = {k: np.zeros((gm.m, gm.nv)) for k in KEYS}
    for c in range(gm.nv):
        e = np.zeros(gm.nv)
        e[c] = h
        qp, qm = q.copy(), q.copy()
        mujoco.mj_integratePos(m, qp, e, 1.0)
        mujoco.mj_integratePos(m, qm, -e, 1.0)
        jp = jointwise_general(gm, qp).copy()
        jm = jointwise_general(gm, qm)
        for k in KEYS:
            out[k][:, c] = (getattr(jp, k) - getattr(jm, k)) / (2.0 * h)
    return out


def jac_err(d_fd: np.ndarray, d: np.ndarray) -> float:
    return float(np.max(np.abs(d_fd - d)) / max(1.0, float(np.max(np.abs(d)))))


def rel_err(x, ref) -> float:
    ref = np.asarray(ref)
    return float(np.max(np.abs(np.asarray(x) - ref)) / max(float(np.max(np.abs(ref))), 1e-300))


def safe_q(gm: GeneralModel, rng, margin: float = 1e-3) -> np.ndarray:
    """A random configuration with every swing angle `margin` away from the ±π branch cut."""
    for _ in range(200):
        q = random_qpos(gm.model, rng)
        if np.all(np.pi - np.abs(jointwise_general(gm, q).swing) > margin):
            return q
    raise RuntimeError("no configuration away from the swing branch cut")


def mujoco_rows(model: mujoco.MjModel, q: np.ndarray) -> dict[str, np.ndarray]:
    data = mujoco.MjData(model)
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    rne = np.zeros(model.nv)
    mujoco.mj_rne(model, data, 0, rne)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return {"bias": data.qfrc_bias.copy(), "rne": rne, "mdiag": np.diag(full).copy()}


# ---------------------------------------------------------------------------------------------
# finite differences and MuJoCo on random floating trees with balls
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(N_FLOATING))
def test_fd_random_floating_trees(seed):
    model = floating_model(seed, floating=seed % 8 != 7)  # every 8th: a ball-jointed fixed base
    gm = GeneralModel(model)
    rng = np.random.default_rng([12, seed])
    for _ in range(N_Q):
        q = safe_q(gm, rng)
        jw = jointwise_general(gm, q).copy()
        fd = fd_jacobians(gm, q)
        for k in KEYS:
            err = jac_err(fd[k], getattr(jw, "d" + k))
            _record(f"fd d{k}", err)
            assert err <= TOL_FD, (seed, k, err)
        # free-joint translation columns are exactly zero for these measures
        for j in np.flatnonzero(model.jnt_type == _FREE):
            adr = model.jnt_dofadr[j]
            for d in (jw.dg, jw.dmii, jw.da, jw.dswing):
                assert np.all(d[:, adr : adr + 3] == 0.0)
            # ... and the base rotation columns are not (gravity turns relative to the arm)
            assert np.max(np.abs(jw.dg[:, adr + 3 : adr + 6])) > 1e-3
        # slides: swing and its gradient are exactly zero
        slides = model.jnt_type[gm.joints] == _SLIDE
        assert np.all(jw.swing[slides] == 0.0) and np.all(jw.dswing[slides] == 0.0)


@pytest.mark.parametrize("seed", range(N_FLOATING))
def test_mujoco_rows_random_floating_trees(seed):
    model = floating_model(seed, floating=seed % 8 != 7)
    gm = GeneralModel(model)
    gm_arm = GeneralModel(model, armature=True)
    rng = np.random.default_rng([13, seed])
    arm = np.array(model.dof_armature)[gm.dofs]
    for _ in range(N_Q):
        q = random_qpos(model, rng)
        jw = jointwise_general(gm, q)
        ref = mujoco_rows(model, q)
        for name, x, r in (
            ("g~qfrc_bias", jw.g, ref["bias"][gm.dofs]),
            ("g~mj_rne", jw.g, ref["rne"][gm.dofs]),
            ("mii~fullM-armature", jw.mii, ref["mdiag"][gm.dofs] - arm),
            ("a=-g/mii", jw.a, -ref["bias"][gm.dofs] / (ref["mdiag"][gm.dofs] - arm)),
        ):
            err = rel_err(x, r)
            _record(name, err)
            assert err <= TOL_REF, (seed, name, err)
        jwa = jointwise_general(gm_arm, q)
        err = rel_err(jwa.mii, ref["mdiag"][gm.dofs])
        _record("mii(armature)~fullM", err)
        assert err <= TOL_REF
        np.testing.assert_array_equal(jwa.g, jw.g)


@pytest.mark.parametrize("seed", [3, 9, 14])
def test_far_from_the_origin(seed):
    """Moving the floating base 1.2 km away changes no measure and no Jacobian (uniform gravity):
    the kernel works relative to each tree's root body, so nothing cancels catastrophically."""
    model = floating_model(seed)
    gm = GeneralModel(model)
    q = random_qpos(model, np.random.default_rng([20, seed]))
    near = jointwise_general(gm, q).copy()
    q[:3] += [1000.0, -500.0, 300.0]
    far = jointwise_general(gm, q)
    for f in _FIELDS:
        a, b = getattr(near, f), getattr(far, f)
        err = float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(a)))))
        _record("far " + f, err)
        assert err <= 1e-9, (f, err)
    ref = mujoco_rows(model, q)
    assert rel_err(far.g, ref["bias"][gm.dofs]) <= TOL_REF


@pytest.mark.parametrize("seed", range(0, N_FLOATING, 4))
def test_dof_axes_are_mujocos_cdof(seed):
    """The world angular velocity the kernel gives each dof (docs/math.md §2: xaxis, columns of
    xmat, zero for translations) is the angular part of MuJoCo's cdof after mj_comPos, and a
    translational dof's cdof is its axis."""
    model = floating_model(seed, floating=seed % 8 != 7)
    gm = GeneralModel(model)
    q = random_qpos(model, np.random.default_rng([22, seed]))
    jointwise_general(gm, q)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    np.testing.assert_allclose(gm._omega.T, data.cdof[:, 0:3], rtol=0, atol=1e-12)
    trans = np.all(data.cdof[:, 0:3] == 0.0, axis=1)
    assert np.any(trans)
    np.testing.assert_allclose(np.linalg.norm(data.cdof[trans, 3:6], axis=1), 1.0, rtol=0, atol=1e-12)
    # the linear part, at the tree's centre of mass c: ω × (c − p_k), p_k the anchor of §2
    for k in np.flatnonzero(~trans):
        j, b = model.dof_jntid[k], model.dof_bodyid[k]
        p = data.xpos[b] if model.jnt_type[j] == _FREE else data.xanchor[j]
        c = data.subtree_com[model.body_rootid[b]]
        np.testing.assert_allclose(data.cdof[k, 3:6], np.cross(gm._omega[:, k], c - p), rtol=0, atol=1e-12)


def test_random_floating_trees_cover_the_brief():
    """The seeds above have 3..15 joints, free, ball, hinge and slide joints, two-joint bodies,
    a massless body with inertia in every model, second trees and a ball-jointed fixed base."""
    sizes, types, two, second, massless = set(), set(), 0, 0, 0
    for seed in range(N_FLOATING):
        model = floating_model(seed, floating=seed % 8 != 7)
        types.update(int(t) for t in model.jnt_type)
        sizes.add(model.njnt - 1)  # joints below the base joint (free, or ball for fixed bases)
        two += int(np.any(model.body_jntnum > 1))
        roots = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0]
        second += int(len(roots) > 1)
        massless += int(np.any((model.body_mass == 0) & (model.body_inertia.sum(axis=1) > 0)))
    assert sizes == set(range(3, 16))
    assert types == {0, 1, 2, 3}
    assert two >= 8 and second >= 4
    assert massless == N_FLOATING


# ---------------------------------------------------------------------------------------------
# Pinocchio, free-flyer root (its own URDF parser)
# ---------------------------------------------------------------------------------------------


def _pin_pair(seed: int):
    rng = np.random.default_rng([14, seed])
    urdf = random_floating_urdf(rng, 3 + seed % 12)
    grav = random_gravity(rng)
    model = mujoco_from_urdf(urdf, grav)
    pm = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    pm.gravity.linear = grav
    pm.armature = np.zeros(pm.nv)
    return rng, model, pm


def _pin_q(model, pm, q: np.ndarray) -> np.ndarray:
    """MuJoCo qpos (xyz, quaternion wxyz, joints) as Pinocchio's q (xyz, quaternion xyzw, joints
    in Pinocchio's order)."""
    qp = np.zeros(pm.nq)
    qp[:3] = q[:3]
    qp[3:6] = q[4:7]
    qp[6] = q[3]
    for jid in range(2, pm.njoints):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pm.names[jid])
        qp[pm.joints[jid].idx_q] = q[model.jnt_qposadr[j]]
    return qp


def _pin_to_mj_columns(model, pm, D: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Columns of a Pinocchio tangent-space Jacobian in MuJoCo's velocity order: Pinocchio's
    free-flyer linear velocity is in the base frame, MuJoCo's in the world frame (angular: both
    in the base frame), so the world-frame columns are D_lin Rᵀ."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q[3:7])
    R = R.reshape(3, 3)
    out = np.zeros((D.shape[0], model.nv))
    out[:, 0:3] = D[:, 0:3] @ R.T
    out[:, 3:6] = D[:, 3:6]
    for jid in range(2, pm.njoints):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pm.names[jid])
        out[:, model.jnt_dofadr[j]] = D[:, pm.joints[jid].idx_v]
    return out


@pytest.mark.parametrize("seed", range(N_URDF))
def test_pinocchio_free_flyer_rows(seed):
    rng, model, pm = _pin_pair(seed)
    pd = pm.createData()
    gm = GeneralModel(model)
    rows = [pm.joints[pm.getJointId(n)].idx_v for n in gm.names]
    for _ in range(N_Q):
        q = random_qpos(model, rng)
        qp = _pin_q(model, pm, q)
        jw = jointwise_general(gm, q)
        g = pin.computeGeneralizedGravity(pm, pd, qp)
        dg = pin.computeGeneralizedGravityDerivatives(pm, pd, qp)
        dg_mj = _pin_to_mj_columns(model, pm, np.asarray(dg)[rows], q)
        M = np.array(pin.crba(pm, pd, qp))
        for name, x, r in (
            ("g~pin", jw.g, g[rows]),
            ("dg~pin", jw.dg, dg_mj),
            ("mii~pin.crba", jw.mii, np.diag(M)[rows]),
        ):
            err = rel_err(x, r)
            _record(name, err)
            assert err <= TOL_REF, (seed, name, err)
        # Pinocchio's translation columns are zero too
        assert np.max(np.abs(np.asarray(dg)[rows][:, 0:3])) <= 1e-9 * max(1.0, np.max(np.abs(jw.dg)))


@pytest.mark.parametrize("seed", range(N_FLOATING))
def test_pinocchio_rows_random_floating_trees_with_balls(seed):
    """The MJCF trees with balls, rebuilt in Pinocchio (free flyer, spherical, revolute and
    prismatic joints) from MuJoCo's raw model arrays: g, ∂g and the crba diagonal."""
    model = floating_model(seed, floating=seed % 8 != 7)
    pm = pinocchio_general(model)
    pd = pm.createData()
    gm = GeneralModel(model)
    rows = [pm.joints[pm.getJointId(f"jnt{j}")].idx_v for j in gm.joints]
    rng = np.random.default_rng([19, seed])
    for _ in range(N_Q):
        q = random_qpos(model, rng)
        qp = pin_q_general(model, pm, q)
        jw = jointwise_general(gm, q)
        g = pin.computeGeneralizedGravity(pm, pd, qp)
        dg = np.asarray(pin.computeGeneralizedGravityDerivatives(pm, pd, qp))[rows]
        M = np.array(pin.crba(pm, pd, qp))
        for name, x, r in (
            ("g~pin(balls)", jw.g, g[rows]),
            ("dg~pin(balls)", jw.dg, pin_columns_general(model, pm, dg, q)),
            ("mii~pin.crba(balls)", jw.mii, np.diag(M)[rows]),
        ):
            err = rel_err(x, r)
            _record(name, err)
            assert err <= TOL_REF, (seed, name, err)


# ---------------------------------------------------------------------------------------------
# the arm case: the existing kernel
# ---------------------------------------------------------------------------------------------

_FIELDS = ("g", "dg", "mii", "dmii", "a", "da", "swing", "dswing")


def _same_as_arm(robot, qs) -> None:
    gm = GeneralModel(robot.model)
    for q in qs:
        jw = ftqp.jointwise(robot, q)
        jg = jointwise_general(gm, q)
        for f in _FIELDS:
            a, b = getattr(jw, f), getattr(jg, f)
            err = float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(a)))))
            _record("arm " + f, err)
            assert err <= TOL_ARM, (robot.name, f, err)


@pytest.mark.parametrize("path", SHIPPED)
def test_equals_arm_kernel_on_shipped_robots(path):
    robot = ftqp.load_robot(path)
    rng = np.random.default_rng(15)
    _same_as_arm(robot, [random_q(robot, rng) for _ in range(5)])


@pytest.mark.parametrize("seed", range(8))
def test_equals_arm_kernel_on_random_fixed_trees(seed, tmp_path):
    rng = np.random.default_rng([16, seed])
    if seed % 2:
        robot = random_dh_robot(rng, tmp_path, n=3 + seed, payload=True).robot
    else:
        robot = random_tree_robot(rng, n=3 + seed).robot
    _same_as_arm(robot, [random_q(robot, rng) for _ in range(4)])


def test_robot_argument():
    """An ftqp.Robot is accepted as the model (its MjModel and armature setting)."""
    robot = ftqp.load_robot(SHIPPED[0])
    q = np.array([0.3, -0.2, 0.5])
    np.testing.assert_allclose(jointwise_general(robot, q).block, ftqp.jointwise(robot, q).block, rtol=0, atol=1e-12)
    # built once per joint set and kept on the robot; copies rebuild their own
    assert general_model(robot) is general_model(robot)
    assert general_model(robot, ["q2"]) is general_model(robot, ["q2"]) is not general_model(robot)
    twin = copy.deepcopy(robot)
    assert general_model(twin) is not general_model(robot)
    np.testing.assert_array_equal(jointwise_general(twin, q).block, jointwise_general(robot, q).block)


# ---------------------------------------------------------------------------------------------
# joint subsets, errors, buffers
# ---------------------------------------------------------------------------------------------


def test_subset_rows_equal_full_rows():
    model = floating_model(9)
    full = GeneralModel(model)
    rng = np.random.default_rng(17)
    pick = [full.names[k] for k in rng.permutation(full.m)[: max(1, full.m // 2)]]
    sub = GeneralModel(model, pick)
    assert sub.names == pick
    rows = [full.names.index(n) for n in pick]
    for _ in range(3):
        q = random_qpos(model, rng)
        a = jointwise_general(full, q).copy()
        b = jointwise_general(sub, q)
        for f in _FIELDS:
            np.testing.assert_array_equal(getattr(b, f), getattr(a, f)[rows], err_msg=f)
        # joint ids work as names do, and a MjModel argument gives the same numbers
        ids = [int(full.joints[r]) for r in rows]
        np.testing.assert_array_equal(jointwise_general(model, q, ids).block, b.block)


def test_errors_name_the_problem():
    model = floating_model(5)
    with pytest.raises(InputError, match="only hinge and slide joints can be measured; root is free"):
        GeneralModel(model, ["root"])
    ball = next(
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt) if model.jnt_type[j] == _BALL
    )
    with pytest.raises(InputError, match=f"{ball} is ball"):
        GeneralModel(model, [ball])
    with pytest.raises(InputError, match=f"only hinge and slide joints can be measured; root is free, {ball} is ball"):
        GeneralModel(model, ["root", "j1", ball])
    unnamed = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
        '<body><joint/><inertial pos="1 0 0" mass="1" diaginertia="1 1 1"/></body></body></worldbody></mujoco>'
    )
    with pytest.raises(InputError, match="joint #0 is free"):
        GeneralModel(unnamed, [0])
    assert GeneralModel(unnamed).names == ["joint1"]
    with pytest.raises(InputError, match="no joint named 'nope'"):
        GeneralModel(model, ["nope"])
    with pytest.raises(InputError, match="joints named twice"):
        GeneralModel(model, ["j1", "j1"])
    with pytest.raises(InputError, match="out of range"):
        GeneralModel(model, [99])
    gm = GeneralModel(model)
    with pytest.raises(InputError, match=f"nq = {model.nq}"):
        jointwise_general(gm, np.zeros(model.nv))
    q = model.qpos0.copy()
    q[-1] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        jointwise_general(gm, q)
    with pytest.raises(InputError, match="out must be"):
        jointwise_general(gm, model.qpos0, out=GeneralModel(model, ["j1"]).empty())
    only_ball = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(RobotError, match="no hinge or slide joint"):
        GeneralModel(only_ball)
    with pytest.raises(InputError, match=r"expected a mujoco\.MjModel"):
        jointwise_general("robot.xml", q)


def test_copies_and_pickles_are_rebuilt():
    """A copy has its own MjData and address table (never the original's) and the same numbers."""
    import pickle

    model = floating_model(4)
    gm = GeneralModel(model, ["j1", "j3"], armature=True)
    q = random_qpos(model, np.random.default_rng(21))
    ref = jointwise_general(gm, q).copy()
    for other in (copy.copy(gm), copy.deepcopy(gm), pickle.loads(pickle.dumps(gm))):
        assert other.data is not gm.data and other.ptr[0] != gm.ptr[0]
        assert other.names == gm.names and other.armature
        np.testing.assert_array_equal(jointwise_general(other, q).block, ref.block)
        np.testing.assert_array_equal(jointwise_general(gm, q).block, ref.block)


def test_out_buffer_reuse():
    model = floating_model(12)
    gm = GeneralModel(model)
    out = gm.empty()
    out.block[:] = np.nan  # every entry is written by each call
    rng = np.random.default_rng(18)
    for _ in range(3):
        q = random_qpos(model, rng)
        res = jointwise_general(gm, q, out=out)
        assert res is out
        np.testing.assert_array_equal(out.block, jointwise_general(gm, q).block)
    assert out.dg.shape == (gm.m, model.nv)
    # the fused call (q, mj_kinematics through its C address, measures) equals the unfused one
    assert gm.fused
    q = random_qpos(model, rng)
    other = gm.empty()
    np.testing.assert_array_equal(gm.compute(q, out).block, gm.compute_unfused(q, other).block)
    k, dk = out.measure("swing")
    assert k is out.swing and dk is out.dswing


# ---------------------------------------------------------------------------------------------
# contacts: a joint whose outboard subtree is in hard contact is refused
# ---------------------------------------------------------------------------------------------

_BIPED = """
<mujoco model="biped">
  <worldbody>
    <body name="pelvis" pos="0 0 1">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="10" diaginertia="1 1 1"/>
      <body name="thigh_l" pos="0 0.1 -0.1">
        <joint name="hip_l" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.2" mass="3" diaginertia=".1 .1 .02"/>
        <body name="foot_l" pos="0 0 -0.8">
          <joint name="ankle_l" type="hinge" axis="0 1 0"/>
          <inertial pos="0.05 0 0" mass="1" diaginertia=".01 .01 .01"/>
          <site name="sole_l"/>
        </body>
      </body>
      <body name="thigh_r" pos="0 -0.1 -0.1">
        <joint name="hip_r" type="ball"/>
        <inertial pos="0 0 -0.2" mass="3" diaginertia=".1 .1 .02"/>
        <body name="foot_r" pos="0 0 -0.8">
          <inertial pos="0.05 0 0" mass="1" diaginertia=".01 .01 .01"/>
        </body>
      </body>
      <body name="arm" pos="0 0.2 0.4">
        <joint name="shoulder" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.2" mass="2" diaginertia=".05 .05 .01"/>
        <body name="forearm" pos="0 0 -0.3">
          <joint name="elbow" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.15" mass="1" diaginertia=".02 .02 .005"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_contact_on_the_outboard_side_is_refused():
    model = mujoco.MjModel.from_xml_string(_BIPED)
    check_contacts(model, ["shoulder", "elbow"], ["sole_l", "foot_r"])  # arm joints: fine
    check_contacts(model, None, [])  # no contact: every joint fine
    with pytest.raises(InputError, match="joint 'hip_l' moves site 'sole_l', which is in hard contact"):
        check_contacts(model, ["shoulder", "hip_l"], ["sole_l"])
    with pytest.raises(InputError, match="joint 'ankle_l' moves body 'foot_l'"):
        check_contacts(model, ["ankle_l"], ["foot_l"])
    # default joints = all hinge/slide joints: hip_l is the first that carries the contact
    with pytest.raises(InputError, match="joint 'hip_l' moves site 'sole_l'"):
        check_contacts(model, None, ["sole_l"])
    # the right foot hangs from a ball joint, which is never measured: hinges elsewhere are fine
    check_contacts(model, None, ["foot_r"])
    # a contact on the base (pelvis) is outboard of no measured joint
    check_contacts(model, None, ["pelvis"])
    with pytest.raises(InputError, match="contact 'hand' is not a site or body"):
        check_contacts(model, None, ["hand"])


# ---------------------------------------------------------------------------------------------
# the benchmark (structure only: no timing assertions)
# ---------------------------------------------------------------------------------------------


def test_bench_gdof_smoke(tmp_path, capsys):
    from ftqp.bench.gdof import bench_gdof, format_markdown, main

    r = bench_gdof(sizes=(6, 10), repeat=2, number=3)
    # a floating base alone (nv = 6) has nothing to measure: only the fixed chain at 6
    assert [(row["family"], row["nv"]) for row in r["rows"]] == [
        ("chain", 6),
        ("chain", 10),
        ("floating chain", 10),
        ("floating tree", 10),
    ]
    for row in r["rows"]:
        assert row["g_agreement"] <= TOL_REF and row["fused"]
        for v in (*row["median_us"].values(), *row["min_us"].values(), row["ratio"], row["ratio_paired"]):
            assert np.isfinite(v) and v > 0
        assert ("ftqp.jointwise" in row["median_us"]) == (row["family"] == "chain")
    assert r["machine"]["versions"]["pin"] and r["machine"]["load_average"] is not None
    text = format_markdown(r)
    assert text.count("\n| ") == 1 + len(r["rows"])  # separator + rows
    assert main(["--sizes", "10", "--repeat", "1", "--number", "2", "--out", str(tmp_path)]) == 0
    assert "floating tree | 10" in capsys.readouterr().out
    assert (tmp_path / "gdof.md").is_file() and (tmp_path / "gdof.json").is_file()


# ---------------------------------------------------------------------------------------------
# the shipped humanoid (floating base, both feet in contact, fault measure on the right arm)
# ---------------------------------------------------------------------------------------------

HUMANOID = SHIPPED[0].parent / "humanoid.xml"


@pytest.mark.skipif(not HUMANOID.exists(), reason="configs/robots/humanoid.xml not shipped")
def test_humanoid_right_arm():
    model = mujoco.MjModel.from_xml_path(str(HUMANOID))
    arm = [f"right_{j}_joint" for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")]
    arm += [f"right_wrist_{j}_joint" for j in ("yaw", "pitch", "roll")]
    feet = ["left_foot", "right_foot"]
    check_contacts(model, arm, feet)  # the arm carries no foot
    with pytest.raises(InputError, match="joint 'left_knee_joint' moves site 'left_foot'"):
        check_contacts(model, ["left_knee_joint", *arm], feet)
    with pytest.raises(InputError, match="joint 'left_hip_yaw_joint' moves site 'left_foot'"):
        check_contacts(model, None, feet)  # every hinge by default: the legs are refused
    gm = GeneralModel(model, arm)
    rng = np.random.default_rng(23)
    stand = model.key_qpos[0].copy()
    for q in (stand, random_qpos(model, rng, scale=0.5), random_qpos(model, rng, scale=0.5)):
        jw = jointwise_general(gm, q).copy()
        ref = mujoco_rows(model, q)
        assert rel_err(jw.g, ref["bias"][gm.dofs]) <= TOL_REF
        assert rel_err(jw.mii, ref["mdiag"][gm.dofs] - model.dof_armature[gm.dofs]) <= TOL_REF
        fd = fd_jacobians(gm, q)
        # a swing of exactly 0 is the degenerate case (s ∥ z: at "stand" the hand's centre of mass
        # is on the wrist-yaw axis), where θ̂ is discontinuous and set to 0 with a zero gradient
        flat = jw.swing == 0.0
        assert np.all(jw.dswing[flat] == 0.0)
        for k in KEYS:
            rows = ~flat if k == "swing" else slice(None)
            err = jac_err(fd[k][rows], getattr(jw, "d" + k)[rows])
            _record(f"humanoid fd d{k}", err)
            assert err <= TOL_FD, (k, err)
        # the pelvis rotation columns move the arm's gravity torques; its translation columns do not
        assert np.all(jw.dg[:, 0:3] == 0.0) and np.max(np.abs(jw.dg[:, 3:6])) > 0.1
        # leg joints are on other branches: zero columns
        legs = [
            model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in ("left_knee_joint", "right_hip_yaw_joint")
        ]
        assert np.all(jw.dg[:, legs] == 0.0) and np.all(jw.dmii[:, legs] == 0.0)
