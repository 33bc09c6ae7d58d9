"""The acceleration-level QP against MuJoCo's inverse dynamics (issue 14 §§1, 4; issue 15 §4).

Independent truth: ``mj_inverse`` (qfrc_inverse = M v̇ + qfrc_bias − qfrc_passive at (q, v, v̇)) and
``mj_applyFT`` (the generalised force of the QP's point forces, not the controller's own Jacobians):
τ = qfrc_inverse − Σ_p applyFT(λ_p, p) on every dof, so the free joint's six entries are 0 (the
floating-base dynamics rows) and the actuated ones equal the returned τ.
"""

from __future__ import annotations

import copy
import pickle
from pathlib import Path

import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.control.acceleration import AccelerationController, AccelerationParams
from ftqp.control.tasks import ComTask, ContactTask, FrameTask, PostureTask
from ftqp.control.wholebody import WholeBodyMeasure
from ftqp.errors import ConfigError, FtqpError

HUMANOID = Path(__file__).resolve().parents[2] / "configs" / "robots" / "humanoid.xml"
ARM = [
    "right_shoulder_pitch_joint", "right_shoulder_roll_joint", "right_shoulder_yaw_joint", "right_elbow_joint",
    "right_wrist_yaw_joint", "right_wrist_pitch_joint", "right_wrist_roll_joint",
]  # fmt: skip


@pytest.fixture(scope="module")
def robot():
    return ftqp.load_robot(HUMANOID)


def _controller(robot, hand=None, measures=(), **kw):
    tasks = [
        ContactTask("left_foot", "left_foot"),
        ContactTask("right_foot", "right_foot"),
        ComTask("com", axes=("x", "y", "z"), weight=10.0),
        PostureTask("posture", weight=1.0),
    ]
    if hand is not None:
        tasks.append(FrameTask("hand", "right_hand", track="position", target=(np.asarray(hand), None), hard=True))
    return AccelerationController(robot, tasks, measures, params=AccelerationParams(dt=0.002, **kw))


def _inverse_torque(robot, ctl, q, v):
    """τ from mj_inverse with the QP's v̇ and contact forces (see the module text), in MuJoCo's
    discrete-time form (``invdiscrete``: the inverse of the integrator's step, joint damping
    implicit, at the controller's physics step) when the controller models the plant's implicit
    damping, as it does by default."""
    m = copy.deepcopy(robot.model)
    if ctl.terms.implicit_step > 0.0:
        m.opt.timestep = ctl.terms.implicit_step
        m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(m, d)
    d.qacc[:] = ctl.info.vdot
    mujoco.mj_inverse(m, d)
    fc = np.zeros(m.nv)
    k = 0
    for cp in ctl.points:
        for i in range(cp.k):
            mujoco.mj_applyFT(m, d, ctl.info.forces[k], np.zeros(3), cp.world[i], cp.body, fc)
            k += 1
    return d.qfrc_inverse - fc


def test_at_rest_in_double_support_tau_equals_mj_inverse(robot):
    ctl = _controller(robot)
    q = robot.keyframe("stand")
    v = np.zeros(robot.nv)
    ctl.reset(q)
    tau = ctl.step(q, v, 0.0)
    ref = _inverse_torque(robot, ctl, q, v)
    assert np.max(np.abs(ref - tau)) <= 1e-9
    assert np.max(np.abs(ref[:6])) <= 1e-9  # the floating base needs no torque
    assert np.all(tau[:6] == 0.0)
    fz = ctl.info.forces[:, 2]
    weight = robot.model.body_subtreemass[0] * 9.81
    assert abs(fz.sum() - weight) <= 1e-3 * weight  # the feet carry the robot
    assert fz.min() >= 1.0 - 1e-9  # f_min
    assert ctl.info.s == 1.0 and not ctl.info.stuck


@pytest.mark.parametrize("implicit", [True, False])
def test_dynamics_rows_hold_while_moving(robot, implicit):
    """While moving, τ is MuJoCo's inverse dynamics of the QP's v̇ and forces: its discrete-time
    form (damping implicit: what the plant's Euler step does) by default, the continuous one with
    ``implicit_damping=False``; the two differ by h D v̇ (the humanoid's 0.5 N m s/rad joints)."""
    rng = np.random.default_rng(3)
    ctl = _controller(robot, hand=[0.40, -0.20, 0.95], implicit_damping=implicit)
    assert (ctl.terms.implicit_step > 0.0) == implicit
    q = robot.keyframe("stand")
    ctl.reset(q)
    v = 0.2 * rng.standard_normal(robot.nv)
    tau = ctl.step(q, v, 0.0)
    ref = _inverse_torque(robot, ctl, q, v)
    assert np.max(np.abs(ref - tau)) <= 1e-9 * max(1.0, np.max(np.abs(tau)))
    assert ctl.info.dynamics_residual <= 1e-9
    # the contact rows: each sole's 6D acceleration is −K_c times its velocity (J̇v included)
    for task in ctl.contacts:
        acc = task.J @ ctl.info.vdot + task.jdv
        assert np.max(np.abs(acc + 50.0 * (task.J @ v))) <= 1e-8


def test_torque_limits_hold_exactly_and_unreachable_task_is_scaled(robot):
    ctl = _controller(robot, hand=[1.2, -0.2, 0.9], kp=400.0)
    q = robot.keyframe("stand")
    ctl.reset(q)
    tau = ctl.step(q, np.zeros(robot.nv), 0.0)
    act = ctl.actuation
    assert np.all(tau >= act.lower - 0.0) and np.all(tau <= act.upper + 0.0)
    assert ctl.info.infeasible and 0.0 <= ctl.info.s < 1.0 and not ctl.info.stuck
    assert ctl.info.dynamics_residual <= 1e-7
    assert np.max(np.abs(tau) / np.where(np.isfinite(act.upper), act.upper, np.inf)) > 0.999  # a limit binds


def test_passive_joint_has_zero_torque_and_its_row_holds(robot):
    ctl = _controller(robot, hand=[0.36, -0.18, 0.92])
    q = robot.keyframe("stand")
    ctl.reset(q)
    ctl.step(q, np.zeros(robot.nv), 0.0)
    ctl.fail_joint("right_elbow_joint", "free_swinging", damping=0.0)
    dof = int(robot.model.jnt_dofadr[mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, "right_elbow_joint")])
    rng = np.random.default_rng(1)
    for k in range(5):
        v = 0.1 * rng.standard_normal(robot.nv)
        tau = ctl.step(q, v, 0.002 * k)
        assert abs(tau[dof]) <= 1e-12
        assert ctl.info.dynamics_residual <= 1e-9
        # the elbow's own row with the plant's damping (0 after the failure, the model's 0.5 replaced)
        m = robot.model
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        row = M[dof] @ ctl.info.vdot + d.qfrc_bias[dof]  # no passive force: damping 0
        assert abs(row) <= 1e-9
    # the posture task no longer has the elbow's row
    assert dof not in ctl.task("posture").dofs[ctl._rows["posture"]]


def test_locked_joint_is_held(robot):
    ctl = _controller(robot)
    q = robot.keyframe("stand")
    ctl.reset(q)
    ctl.fail_joint("left_elbow_joint", "locked")
    dof = int(robot.model.jnt_dofadr[mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, "left_elbow_joint")])
    v = np.zeros(robot.nv)
    v[dof] = 0.4
    ctl.step(q, v, 0.0)
    assert abs(ctl.info.vdot[dof] + 0.4 / 0.002) <= 1e-8


def test_copies_and_pickles_step_equally(robot):
    ctl = _controller(robot, hand=[0.40, -0.20, 0.95], measures=[WholeBodyMeasure("torque", np.eye(7), tuple(ARM))])
    q = robot.keyframe("stand")
    ctl.reset(q)
    rng = np.random.default_rng(2)
    states = [(q, 0.05 * rng.standard_normal(robot.nv)) for _ in range(4)]
    for qq, vv in states[:2]:
        ctl.step(qq, vv, 0.0)
    ctl.fail_joint("right_wrist_roll_joint", "free_swinging")
    twins = [copy.deepcopy(ctl), pickle.loads(pickle.dumps(ctl))]
    for k, (qq, vv) in enumerate(states[2:]):
        tau = ctl.step(qq, vv, 0.002 * k)
        for tw in twins:
            assert np.allclose(tw.step(qq, vv, 0.002 * k), tau, rtol=0, atol=1e-9)
            assert tw.info.f == pytest.approx(ctl.info.f, rel=1e-12)
    assert twins[0].wb.data is not ctl.wb.data


def test_fault_term_lowers_the_measure_against_minimum_norm(robot):
    """Integrating each QP's own v̇ (no physics) along a reach: the run's mean f is lower with the term."""
    W = np.eye(7)
    means = {}
    for kind in ("qp", "minimum_norm"):
        tasks = [
            ContactTask("left_foot", "left_foot"),
            ContactTask("right_foot", "right_foot"),
            ComTask("com", axes=("x", "y", "z"), weight=10.0),
            PostureTask("posture", weight=0.01),
            FrameTask(
                "hand", "right_hand", track="position", target=(np.array([0.40, -0.22, 0.95]), None), hard=True, kp=25.0
            ),
        ]
        ctl = AccelerationController(
            robot, tasks, [WholeBodyMeasure("torque", W, tuple(ARM))], params=AccelerationParams(dt=0.01, type=kind)
        )
        q = robot.keyframe("stand")
        v = np.zeros(robot.nv)
        ctl.reset(q)
        fs = []
        for k in range(80):
            ctl.step(q, v, 0.01 * k)
            fs.append(ctl.info.f)
            v = v + 0.01 * ctl.info.vdot
            q = robot.integrate(q, v, 0.01)
        means[kind] = np.mean(fs)
        assert ctl.info.position_error < 0.02
    assert means["qp"] < 0.9 * means["minimum_norm"], means


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"points": []}, "left_foot.points"),
        ({"points": [[0, 0]]}, "left_foot.points"),
        ({"mu": 0.0}, "left_foot.mu"),
        ({"mu": -0.5}, "left_foot.mu"),
        ({"f_min": -1.0}, "left_foot.f_min"),
        ({"faces": 3}, "left_foot.faces"),
    ],
)
def test_bad_contact_inputs_name_their_field(kw, field):
    with pytest.raises(ConfigError) as exc:
        ContactTask("left_foot", "left_foot", **kw)
    assert exc.value.field == field
    assert isinstance(exc.value, FtqpError)


def test_a_6d_contact_without_points_is_refused(robot):
    # the hand's box does not collide: no sole to take the corners from
    with pytest.raises(ConfigError, match="has no points") as exc:
        AccelerationController(robot, [ContactTask("hand", "right_hand")])
    assert exc.value.field == "hand.points"


def test_contact_points_from_sites_box_and_points_agree(robot):
    sites = [f"left_foot_c{i}" for i in range(4)]
    local = [[-0.09, -0.03, 0.0], [0.09, -0.03, 0.0], [0.09, 0.03, 0.0], [-0.09, 0.03, 0.0]]
    made = []
    for kw in ({}, {"sites": sites}, {"points": local}):
        ctl = AccelerationController(robot, [ContactTask("left_foot", "left_foot", **kw)])
        made.append(ctl.points[0])
    assert made[0].source == "box" and made[0].mu == 1.0 and made[0].mu_source == "geom"
    for cp in made[1:]:
        assert np.allclose(np.sort(cp.local, axis=0), np.sort(made[0].local, axis=0), atol=1e-12)


def test_a_robot_without_torque_limits_is_flagged_with_a_warning(caplog):
    panda = ftqp.load_robot("panda")  # no actuators, no actuatorfrcrange: torques unbounded
    with caplog.at_level("WARNING", logger="ftqp.acceleration"):
        ctl = AccelerationController(panda, [PostureTask("posture", weight=1.0)])
    assert not ctl.torque_limited
    assert "no torque limits on 7 actuated joint(s)" in caplog.text


def test_torque_limits_come_from_the_model(robot):
    act = AccelerationController(robot, [PostureTask("posture", weight=1.0)]).actuation
    m = robot.model
    for a in range(m.nu):
        dof = int(m.jnt_dofadr[m.actuator_trnid[a, 0]])
        assert act.upper[dof] == m.actuator_ctrlrange[a, 1] * m.actuator_gear[a, 0]
    assert not act.actuated[:6].any() and act.actuated[6:].all()


# -- issue 15: the controller that knows a joint has failed -----------------------------------------


@pytest.mark.parametrize("joint", ["right_elbow_joint", "right_shoulder_pitch_joint", "left_shoulder_roll_joint"])
def test_hold_from_rest_gives_the_failed_joint_the_measure_s_acceleration(robot, joint):
    """hold(): the base and every joint off the soles' chains braked, the legs fixed by the
    contacts: at rest every dof but the failed one has v̇ = 0, and the failed joint's v̇ is the
    paper's a_i (22) of the whole-body model (ftqp.jointwise, independent of the QP) to 1e-9 —
    with the motor rotor's inertia (``dof_armature``, which MuJoCo's M and so the QP include):
    ``Robot(armature=True)``."""
    ctl = _controller(robot, hand=[0.36, -0.18, 0.92])
    q = robot.keyframe("stand")
    v = np.zeros(robot.nv)
    ctl.reset(q)
    ctl.step(q, v, 0.0)
    ctl.fail_joint(joint, "free_swinging", damping=0.0)
    ctl.hold()
    tau = ctl.step(q, v, 0.002)
    i = robot.joint_names.index(joint)
    dof = int(robot.model.jnt_dofadr[mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, joint)])
    a = ftqp.jointwise(ftqp.Robot(model=robot.model, name="humanoid with rotors", armature=True), q).a[i]
    assert ctl.info.vdot[dof] == pytest.approx(a, rel=1e-9, abs=1e-9)
    others = np.delete(ctl.info.vdot, dof)
    assert np.max(np.abs(others)) <= 1e-8 and abs(tau[dof]) <= 1e-12
    assert not ctl.info.infeasible and ctl.info.dynamics_residual <= 1e-9
    assert not ctl._active  # no hard task but the contacts in the QP during the hold


def test_a_free_swinging_joint_demotes_the_hard_tasks_outboard_of_it(robot):
    """A hard frame task whose frame is outboard of a free-swinging joint is followed as a
    weighted term from the detection on (kept hard, the QP whips the free link into place with
    the whole body); a hard task elsewhere stays hard, and a locked joint demotes nothing."""
    tasks = [
        ContactTask("left_foot", "left_foot"),
        ContactTask("right_foot", "right_foot"),
        FrameTask("hand", "right_hand", track="position", target=(np.array([0.36, -0.18, 0.92]), None), hard=True),
        FrameTask("other", "left_hand", track="position", hard=True),
        PostureTask("posture", weight=1.0),
    ]
    ctl = AccelerationController(robot, tasks, params=AccelerationParams(dt=0.002, relax_weight=3.0))
    q = robot.keyframe("stand")
    ctl.reset(q)
    ctl.fail_joint("left_wrist_roll_joint", "locked")
    assert ctl.demoted == {}
    ctl.fail_joint("right_elbow_joint", "free_swinging")
    assert ctl.demoted == {"hand": "right_elbow_joint"}
    assert [t.name for t in ctl.others] == ["other"] and ctl._soft_weight["hand"] == 3.0
    tau = ctl.step(q, np.zeros(robot.nv), 0.0)
    assert np.all(np.isfinite(tau)) and ctl.info.dynamics_residual <= 1e-9


def test_an_unreachable_task_is_scaled_and_comes_back_to_s_1(robot):
    """Priorities: a hard hand target beyond what the torques allow is scaled (s < 1, never an
    exception); the same task with a reachable target is back at s = 1."""
    ctl = _controller(robot, hand=[1.2, -0.2, 0.9], kp=400.0)
    q = robot.keyframe("stand")
    v = np.zeros(robot.nv)
    ctl.reset(q)
    ctl.step(q, v, 0.0)
    assert ctl.info.infeasible and ctl.info.s < 1.0
    ctl.task("hand").target = (np.array([0.36, -0.18, 0.92]), None)
    ctl.step(q, v, 0.002)
    assert not ctl.info.infeasible and ctl.info.s == 1.0


def test_when_contacts_and_limits_admit_no_step_the_feet_become_weighted_not_stuck(robot):
    """The last stage: a hold whose braking the torques cannot give (a joint moving fast against
    a small torque limit) is not stuck: the dynamics rows and the torque limits hold exactly, the
    contacts and braked joints are followed as weighted terms."""
    ctl = _controller(robot, contact_relax_weight=1e4)
    q = robot.keyframe("stand")
    ctl.reset(q)
    ctl.hold()
    v = np.zeros(robot.nv)
    v[robot.model.jnt_dofadr[mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, "waist_pitch_joint")]] = 40.0
    tau = ctl.step(q, v, 0.0)
    act = ctl.actuation
    assert ctl.info.contacts_relaxed and not ctl.info.stuck
    assert np.all(tau >= act.lower) and np.all(tau <= act.upper)
    assert ctl.info.dynamics_residual <= 1e-7


def test_copies_made_before_the_first_step_follow_q(robot):
    """A copy (deepcopy or pickle) of a controller that has never stepped — as a campaign's
    cached setup is — steps equally at configurations that change: its fault term's measures are
    views of the block the kernel writes (a copy that detached them kept f = 0 and turned the QP
    into minimum norm in every campaign run)."""
    ctl = _controller(robot, hand=[0.40, -0.20, 0.95], measures=[WholeBodyMeasure("torque", np.eye(7), tuple(ARM))])
    q0 = robot.keyframe("stand")
    twins = [copy.deepcopy(ctl), pickle.loads(pickle.dumps(ctl))]
    rng = np.random.default_rng(5)
    arm = [robot.model.jnt_qposadr[mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in ARM]
    for k in range(3):
        q = q0.copy()
        q[arm] += 0.2 * rng.standard_normal(len(arm))
        v = 0.05 * rng.standard_normal(robot.nv)
        tau = ctl.step(q, v, 0.002 * k)
        assert ctl.info.f > 0
        for tw in twins:
            assert np.allclose(tw.step(q, v, 0.002 * k), tau, rtol=0, atol=1e-9)
            assert tw.info.f == pytest.approx(ctl.info.f, rel=1e-12)


@pytest.mark.parametrize("keep", [False, True])
def test_the_fault_term_leaves_the_qp_when_a_failure_is_known_unless_kept(robot, keep):
    """``fault_after_failure`` (default False): from the detection on the QP is minimum norm — its
    step equals a minimum_norm controller's with the same failure — while f is still reported."""
    meas = [WholeBodyMeasure("torque", np.eye(7), tuple(ARM))]
    ctl = _controller(robot, hand=[0.40, -0.20, 0.95], measures=meas, fault_after_failure=keep)
    mn = _controller(robot, hand=[0.40, -0.20, 0.95], measures=meas, type="minimum_norm")
    q = robot.keyframe("stand")
    v = np.zeros(robot.nv)
    for c in (ctl, mn):
        c.reset(q)
        c.fail_joint("left_elbow_joint", "locked")
    tau, ref = ctl.step(q, v, 0.0), mn.step(q, v, 0.0)
    assert ctl.info.f == pytest.approx(mn.info.f, rel=1e-12) and ctl.info.f > 0
    assert bool(np.max(np.abs(tau - ref)) <= 1e-9) is (not keep)
    assert bool(ctl.faults) is keep
