"""Any mink task as a soft task of ftqp's whole-body QP (:class:`ftqp.integrations.mink.MinkTask`).

Proves the map of :mod:`ftqp.control.tasks.mink_task`: (1) ftqp's step equals ``mink.solve_ik``
with the same tasks, hard rows and joint limits (damping = 1/w) on the floating humanoid and the
Panda at random states; (2) the adapter adds w Tᵀ H_m T and (w/dt) Tᵀ c_m, mink's own objective,
for every task kind (residual with LM damping, inertia-weighted, semidefinite, non-diagonal),
and a mink task that duplicates an ftqp soft task gives the same (H, c); (3) a closed loop with a
mink ComTask moves the CoM to its target while the feet hold; bad inputs are named errors.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.control.state import WholeBodyModel
from ftqp.control.tasks import ComTask, ContactTask, PostureTask
from ftqp.control.wholebody import WholeBodyController, WholeBodyParams
from ftqp.integrations.mink import MinkTask
from tests.conftest import ROBOTS, ROOT

HUMANOID = ROBOTS / "humanoid.xml"
PANDA_XML = ROBOTS / "panda.xml"


def _load(path):
    return mujoco.MjModel.from_xml_path(str(path))


def _random_q(wb, rng, start=None, scale=0.2):
    q = wb.neutral() if start is None else start.copy()
    q = wb.integrate(q, rng.normal(scale=scale, size=wb.nv), 1.0)
    q[wb.joint_qpos] = np.clip(q[wb.joint_qpos], wb.lower + 0.05, wb.upper - 0.05)
    return q


def _panda_coupled():
    """The Panda with a joint equality q1 = q3 (for mink's EqualityConstraintTask)."""
    spec = mujoco.MjSpec.from_file(str(PANDA_XML))
    eq = spec.add_equality()
    eq.type, eq.objtype, eq.name1, eq.name2 = mujoco.mjtEq.mjEQ_JOINT, mujoco.mjtObj.mjOBJ_JOINT, "joint1", "joint3"
    return spec.compile()


def _start(wb, robot):
    return wb.keyframe("stand") if robot == "humanoid" else np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])


def _offset(rng, T, scale=0.05):
    """A pose near T (mink SE3)."""
    d = mink.SE3.from_rotation_and_translation(
        mink.SO3.exp(rng.normal(scale=scale * 4, size=3)), rng.normal(scale=scale, size=3)
    )
    return d @ T


def _mink_tasks(robot, model, conf, wb, rng):
    """FrameTask, ComTask, PostureTask, RelativeFrameTask, DampingTask with random costs, gains,
    LM damping and targets near the state."""
    hand, rel_to = ("right_hand", ("pelvis", "body")) if robot == "humanoid" else ("ee", ("link2", "body"))
    other = "left_hand" if robot == "humanoid" else "flange"
    u = rng.uniform
    frame = mink.FrameTask(hand, "site", position_cost=u(0.5, 2), orientation_cost=u(0.1, 1), gain=u(0.2, 1),
                           lm_damping=u(0.1, 1))  # fmt: skip
    frame.set_target(_offset(rng, conf.get_transform_frame_to_world(hand, "site")))
    com = mink.ComTask(cost=rng.uniform(0.2, 2, size=3), gain=u(0.1, 1), lm_damping=u(0, 1))
    com.set_target(conf.data.subtree_com[1] + rng.normal(scale=0.02, size=3))
    posture = mink.PostureTask(model, cost=rng.uniform(0.01, 0.3, size=model.nv), gain=u(0.1, 1), lm_damping=u(0, 1))
    posture.set_target(_random_q(wb, rng, conf.q.copy(), 0.1))
    rel = mink.RelativeFrameTask(other, "site", *rel_to, position_cost=u(0.2, 1), orientation_cost=u(0.1, 1),
                                 gain=u(0.2, 1), lm_damping=u(0, 0.5))  # fmt: skip
    rel.set_target(_offset(rng, conf.get_transform(other, "site", *rel_to)))
    damping = mink.DampingTask(model, cost=rng.uniform(0.01, 0.2, size=model.nv))
    return [frame, com, posture, rel, damping]


def _ftqp_step(wb, hard, mink_tasks, weight, dt, q):
    ctrl = WholeBodyController(
        wb, hard + [MinkTask(t, weight, name=f"m{i}") for i, t in enumerate(mink_tasks)],
        params=WholeBodyParams(type="minimum_norm", dt=dt),
    )  # fmt: skip
    ctrl.reset(q)
    v = ctrl.step(q, 0.0)
    assert not ctrl.info.infeasible
    return ctrl, v


# -- (1) the step equals mink.solve_ik ------------------------------------------------------------


@pytest.mark.parametrize("robot", ["humanoid", "panda"])
@pytest.mark.parametrize("seed", range(4))
def test_step_equals_mink_solve_ik(robot, seed):
    """ftqp's minimum-norm step with MinkTask(t, w) for each task equals mink.solve_ik(tasks, dt,
    damping=1/w) with the same hard rows (humanoid: both feet held in 6D, ftqp contacts vs mink
    FrameTask constraints) and joint limits (mink ConfigurationLimit with gain 1 = ftqp's
    (q_lim − q)/dt box), to 1e-6 relative, at random states, weights and time steps."""
    rng = np.random.default_rng(100 + seed)
    model = _load(HUMANOID if robot == "humanoid" else PANDA_XML)
    wb = WholeBodyModel(model)
    q = _random_q(wb, rng, _start(wb, robot))
    dt = float(rng.choice([0.005, 0.01, 0.02]))
    weight = float(rng.uniform(0.3, 3.0))
    conf = mink.Configuration(model)
    conf.update(q)
    tasks = _mink_tasks(robot, model, conf, wb, rng)
    feet = ("left_foot", "right_foot") if robot == "humanoid" else ()
    constraints = []
    for s in feet:
        c = mink.FrameTask(s, "site", position_cost=1.0, orientation_cost=1.0)
        c.set_target_from_configuration(conf)
        constraints.append(c)
    limits = [mink.ConfigurationLimit(model, gain=1.0)]
    v_mink = mink.solve_ik(conf, tasks, dt, "daqp", damping=1.0 / weight, limits=limits, constraints=constraints)
    _, v_ftqp = _ftqp_step(wb, [ContactTask(s, s) for s in feet], tasks, weight, dt, q)
    scale = max(1.0, float(np.max(np.abs(v_mink))))
    assert np.max(np.abs(v_ftqp - v_mink)) <= 1e-6 * scale
    assert np.max(np.abs(v_mink)) > 0.05  # a real step, not two zeros
    # u (ftqp's variable) and qvel differ by the base rotation on the humanoid: the map is exercised
    if robot == "humanoid":
        R = wb.base_rotation()
        assert np.linalg.norm(R - np.eye(3)) > 0.05


def test_step_equals_mink_with_regulariser_and_general_weights():
    """The dense path (KineticEnergyRegularizationTask: H = cost M / dt²; objectives with a definite
    and a singular Hessian) and a mink.Task subclass with a non-diagonal weight (its own
    compute_qp_residual) give mink's step too."""
    rng = np.random.default_rng(7)
    model = _load(HUMANOID)
    wb = WholeBodyModel(model)
    q = _random_q(wb, rng, wb.keyframe("stand"))
    dt = 0.01
    conf = mink.Configuration(model)
    conf.update(q)
    ke = mink.KineticEnergyRegularizationTask(cost=1e-3)
    ke.set_dt(dt)
    A = rng.normal(size=(3, 3))  # full weight matrix

    class Weighted(mink.ComTask):
        def compute_qp_residual(self, configuration):
            e, J = self.compute_error(configuration), self.compute_jacobian(configuration)
            return A @ J, -self.gain * (A @ e), 0.2 * float(e @ e)

    com = Weighted(cost=1.0, gain=0.5)
    com.set_target(conf.data.subtree_com[1] + [0.02, -0.01, 0.01])
    hand = mink.FrameTask("right_hand", "site", position_cost=1.0, orientation_cost=0.3, gain=0.5)
    hand.set_target(_offset(rng, conf.get_transform_frame_to_world("right_hand", "site")))
    tasks = [ke, com, hand, _Dense(wb.nv, rng, wb.nv + 2), _Dense(wb.nv, rng, 4)]
    c = [mink.FrameTask(s, "site", position_cost=1.0, orientation_cost=1.0) for s in ("left_foot", "right_foot")]
    for t in c:
        t.set_target_from_configuration(conf)
    v_mink = mink.solve_ik(conf, tasks, dt, "daqp", damping=1.0, limits=[mink.ConfigurationLimit(model, gain=1.0)],
                           constraints=c)  # fmt: skip
    ctrl, v_ftqp = _ftqp_step(wb, [ContactTask(s, s) for s in ("left_foot", "right_foot")], tasks, 1.0, dt, q)
    assert np.max(np.abs(v_ftqp - v_mink)) <= 1e-6 * max(1.0, float(np.max(np.abs(v_mink))))
    assert ctrl.info.errors["m0"] == {"joint_error": 0.0}  # a pure regulariser has no error
    assert ctrl.task("m0").rows == wb.nv and ctrl.task("m1").rows == 3 + wb.nv  # factor; residual + LM rows


def test_equality_constraint_task_as_soft_task_equals_mink():
    """mink's EqualityConstraintTask (a joint coupling q1 = q3 on the Panda), soft, with a FrameTask:
    the same step as mink.solve_ik, and the coupling error closes in a closed loop."""
    model = _panda_coupled()
    wb = WholeBodyModel(model)
    q = _start(wb, "panda")
    q[0] += 0.4
    conf = mink.Configuration(model)
    conf.update(q)
    coupling = mink.EqualityConstraintTask(model, cost=1.0, gain=0.5, lm_damping=0.1)
    hand = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=0.5, gain=0.3)
    hand.set_target_from_configuration(conf)
    tasks = [coupling, hand]
    dt = 0.01
    v_mink = mink.solve_ik(conf, tasks, dt, "daqp", damping=1.0, limits=[mink.ConfigurationLimit(model, gain=1.0)])
    ctrl, v = _ftqp_step(wb, [], tasks, 1.0, dt, q)
    assert np.max(np.abs(v - v_mink)) <= 1e-6 * max(1.0, float(np.max(np.abs(v_mink))))
    e0 = ctrl.info.errors["m0"]["joint_error"]
    for k in range(100):
        q = wb.integrate(q, ctrl.step(q, k * dt), dt)
    assert e0 == pytest.approx(0.4, rel=1e-9) and ctrl.info.errors["m0"]["joint_error"] < 1e-3


# -- (2) the (H, c) map ---------------------------------------------------------------------------


def _contribution(wb, task, weight, dt, q):
    """(H, c) the adapter adds to the minimum-norm QP (whose own H is the identity)."""
    ctrl = WholeBodyController(
        wb, [MinkTask(task, weight, name="t")], params=WholeBodyParams(type="minimum_norm", dt=dt)
    )
    ctrl.reset(q)
    qp = ctrl.build(q, 0.0)
    return qp.H - np.eye(wb.nv), qp.c.copy()


class _Dense(mink.tasks.BaseTask):
    """A dense objective ½ΔqᵀBᵀBΔq + (Bᵀr)ᵀΔq: B of `rank` rows (rank < nv: a singular Hessian
    with c in its range; rank > nv: positive definite)."""

    def __init__(self, nv, rng, rank):
        self.B = rng.normal(scale=0.1, size=(rank, nv))
        self.r = rng.normal(scale=0.1, size=rank)

    def compute_qp_objective(self, configuration):
        return mink.Objective(self.B.T @ self.B, self.B.T @ self.r)


@pytest.mark.parametrize(
    "kind", ["frame", "com", "posture", "relative", "damping", "kinetic", "semidefinite", "definite"]
)
def test_adapter_adds_mink_objective_exactly(kind):
    """H += w Tᵀ H_m T, c += (w/dt) Tᵀ c_m with (H_m, c_m) from the task's own compute_qp_objective
    (LM damping included), T = blockdiag(R_base, 1), on the humanoid at a rolled base: to 1e-10."""
    rng = np.random.default_rng(3)
    model = _load(HUMANOID)
    wb = WholeBodyModel(model)
    q = _random_q(wb, rng, wb.keyframe("stand"), 0.3)
    conf = mink.Configuration(model)
    conf.update(q)
    frame, com, posture, rel, damping = _mink_tasks("humanoid", model, conf, wb, rng)
    frame.lm_damping = 0.7
    ke = mink.KineticEnergyRegularizationTask(cost=1e-3)
    ke.set_dt(0.02)
    task = dict(frame=frame, com=com, posture=posture, relative=rel, damping=damping, kinetic=ke,
                semidefinite=_Dense(wb.nv, rng, 3), definite=_Dense(wb.nv, rng, wb.nv + 3))[kind]  # fmt: skip
    w, dt = 2.5, 0.01
    Hm, cm = task.compute_qp_objective(conf)
    wb.kinematics(q)
    T = np.eye(wb.nv)
    a = wb.free_dof
    T[a : a + 3, a : a + 3] = wb.base_rotation()
    H, c = _contribution(wb, task, w, dt, q)
    scale = max(1.0, float(np.max(np.abs(Hm))))
    assert np.max(np.abs(H - w * T.T @ Hm @ T)) <= 1e-10 * scale
    assert np.max(np.abs(c - (w / dt) * T.T @ cm)) <= 1e-10 * max(1.0, float(np.max(np.abs(cm))) / dt)
    if kind == "frame":  # the LM term is there: μ = λ‖αWe‖² > 0
        mu = task.compute_qp_residual(conf)[2]
        assert mu > 1e-4


@pytest.mark.parametrize("robot", ["humanoid", "panda"])
def test_duplicate_tasks_give_the_same_qp(robot):
    """mink PostureTask(cost 1, gain K·dt) in MinkTask(w) is ftqp's posture task (weight w, gain K);
    mink ComTask(cost [1, 1, 0], gain K·dt) is ftqp's com task on x, y: the same (H, c) to 1e-10,
    with the same hard rows (humanoid: feet contacts)."""
    rng = np.random.default_rng(11)
    model = _load(HUMANOID if robot == "humanoid" else PANDA_XML)
    wb = WholeBodyModel(model)
    q = _random_q(wb, rng, _start(wb, robot))
    q_ref = _random_q(wb, rng, q, 0.1)
    dt, K, w_post, w_com = 0.01, 12.0, 0.3, 4.0
    conf = mink.Configuration(model)
    conf.update(q)
    c_target = conf.data.subtree_com[1][:2] + np.array([0.03, -0.02])
    mp = mink.PostureTask(model, cost=1.0, gain=K * dt)
    mp.set_target(q_ref)
    mc = mink.ComTask(cost=[1.0, 1.0, 0.0], gain=K * dt)
    mc.set_target(np.r_[c_target, 0.0])
    hard = ("left_foot", "right_foot") if robot == "humanoid" else ()
    prm = WholeBodyParams(type="minimum_norm", dt=dt)
    ours = [PostureTask("p", target=q_ref, weight=w_post, gain=K), ComTask("c", target=c_target, weight=w_com, gain=K)]
    theirs = [MinkTask(mp, w_post, name="p"), MinkTask(mc, w_com, name="c")]
    qps = []
    for soft in (ours, theirs):
        ctrl = WholeBodyController(wb, [ContactTask(s, s) for s in hard] + soft, params=prm)
        ctrl.reset(q)
        qps.append(ctrl.build(q, 0.0).copy())
    a, b = qps
    assert np.max(np.abs(a.H - b.H)) <= 1e-10 * np.max(np.abs(a.H))
    assert np.max(np.abs(a.c - b.c)) <= 1e-10 * np.max(np.abs(a.c))
    assert np.max(np.abs(a.c)) > 0.1  # targets away from the state: the linear terms are exercised
    assert np.array_equal(a.A, b.A) and np.array_equal(a.b, b.b)


# -- (3) closed loop ------------------------------------------------------------------------------


def test_closed_loop_mink_com_task_moves_the_com_while_the_feet_hold():
    """The humanoid stands on both feet (hard contacts); a mink ComTask (x, y) with a target 3 cm
    forward and 2 cm sideways, and a weak ftqp posture task: after 2 s the CoM is on target to 1 mm
    (it started 36 mm away), the feet have not moved (1e-5 m), and the step has come to rest; the
    task's reported error follows mink's own compute_error."""
    model = _load(HUMANOID)
    wb = WholeBodyModel(model)
    q = wb.keyframe("stand")
    dt = 0.01
    conf = mink.Configuration(model)
    conf.update(q)
    target = conf.data.subtree_com[1] + [0.03, 0.02, 0.0]
    com = mink.ComTask(cost=[1.0, 1.0, 0.0], gain=0.1)
    com.set_target(target)
    feet = [ContactTask(s, s) for s in ("left_foot", "right_foot")]
    ctrl = WholeBodyController(
        wb, [*feet, MinkTask(com, weight=100.0, name="com"), PostureTask("posture", weight=0.01)],
        params=WholeBodyParams(type="minimum_norm", dt=dt),
    )  # fmt: skip
    ctrl.reset(q)
    wb.kinematics(q)
    feet0 = [wb.data.site_xpos[wb.frame(s)[1]].copy() for s in ("left_foot", "right_foot")]
    e0 = np.linalg.norm((wb.data.subtree_com[1] - target)[:2])
    for k in range(200):
        v = ctrl.step(q, k * dt)
        assert not ctrl.info.infeasible
        q = wb.integrate(q, v, dt)
    conf.update(q)
    e1 = np.linalg.norm(com.compute_error(conf)[:2])
    assert e0 > 0.03 and e1 < 1e-3
    assert ctrl.info.errors["com"]["position_error"] == pytest.approx(
        float(np.linalg.norm(com.compute_error(ctrl.task("com").configuration)[:2])), rel=1e-12
    )
    wb.kinematics(q)
    for s, p0 in zip(("left_foot", "right_foot"), feet0, strict=True):
        assert np.linalg.norm(wb.data.site_xpos[wb.frame(s)[1]] - p0) < 1e-5
    assert np.linalg.norm(v) < 0.05


def test_task_changes_between_steps_are_seen_and_from_start_holds():
    """The adapter reads the mink task every step (set_target after reset moves the command), and
    from_start=True sets the target at the controller's reset (a held posture: zero command)."""
    model = _load(PANDA_XML)
    wb = WholeBodyModel(model)
    q = _start(wb, "panda")
    posture = mink.PostureTask(model, cost=1.0, gain=0.5, lm_damping=2.0)
    adapter = MinkTask(posture, from_start=True)
    ctrl = WholeBodyController(wb, [adapter], params=WholeBodyParams(type="minimum_norm"))
    ctrl.reset(q)
    assert np.array_equal(posture.target_q, q)
    assert np.max(np.abs(ctrl.step(q, 0.0))) < 1e-12
    assert adapter.rows == 7  # on target: μ = 0, no damping rows
    posture.set_target(q + 0.1)
    v = ctrl.step(q, 0.0)
    assert np.all(v > 0.1)  # towards the new target
    assert ctrl.info.errors["PostureTask"]["joint_error"] == pytest.approx(0.1 * np.sqrt(7), rel=1e-9)
    mu = 2.0 * 0.5**2 * 0.07  # λ ‖α W e‖²
    assert adapter.rows == 14 and np.allclose(ctrl.qp.H, (2.0 + mu) * np.eye(7), rtol=1e-12, atol=0)


def test_mink_tasks_of_one_model_share_one_configuration(monkeypatch):
    """Two mink tasks of a controller are evaluated on one mink Configuration, updated once per
    step; another model gets its own."""
    model = _load(PANDA_XML)
    wb = WholeBodyModel(model)
    q = _start(wb, "panda")
    a = MinkTask(mink.PostureTask(model, cost=1.0), from_start=True)
    b = MinkTask(mink.DampingTask(model, cost=1.0))
    ctrl = WholeBodyController(wb, [a, b], params=WholeBodyParams(type="minimum_norm"))
    ctrl.reset(q)
    assert a.configuration is b.configuration
    calls = []
    real = mink.Configuration.update
    monkeypatch.setattr(mink.Configuration, "update", lambda self, q=None: calls.append(1) or real(self, q))
    ctrl.step(q + 0.01, 0.0)
    assert len(calls) == 1
    assert np.array_equal(a.configuration.q, q + 0.01)
    other = WholeBodyModel(_load(PANDA_XML))
    c = MinkTask(mink.DampingTask(model, cost=1.0))
    WholeBodyController(other, [c], params=WholeBodyParams(type="minimum_norm")).reset(q)
    assert c.configuration is not a.configuration and c.configuration.model is other.model


def test_frame_errors_split_translation_and_rotation_on_weighted_axes():
    model = _load(PANDA_XML)
    wb = WholeBodyModel(model)
    q = _start(wb, "panda")
    conf = mink.Configuration(model)
    conf.update(q)
    hand = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=0.0)  # position only
    hand.set_target(_offset(np.random.default_rng(5), conf.get_transform_frame_to_world("ee", "site")))
    ctrl = WholeBodyController(wb, [MinkTask(hand)], params=WholeBodyParams(type="minimum_norm"))
    ctrl.reset(q)
    ctrl.step(q, 0.0)
    e = hand.compute_error(conf)
    got = ctrl.info.errors["FrameTask[ee]"]
    assert got["position_error"] == pytest.approx(float(np.linalg.norm(e[:3])), rel=1e-12)
    assert got["rotation_error"] == 0.0 and np.linalg.norm(e[3:]) > 0.01  # not weighed: not reported


# -- bad inputs -----------------------------------------------------------------------------------


def _humanoid_ctrl(*tasks):
    wb = WholeBodyModel(_load(HUMANOID))
    ctrl = WholeBodyController(wb, list(tasks), params=WholeBodyParams(type="minimum_norm"))
    ctrl.reset(wb.keyframe("stand"))
    return ctrl


def test_not_a_mink_task_and_bad_weight():
    with pytest.raises(ftqp.InputError, match=r"expects a mink task.*got str"):
        MinkTask("ComTask")
    with pytest.raises(ftqp.InputError, match=r"expects a mink task.*got ComTask"):
        MinkTask(ComTask("c", weight=1.0))  # an ftqp task is not a mink task
    with pytest.raises(ftqp.InputError, match="weight > 0"):
        MinkTask(mink.ComTask(cost=1.0), weight=0.0)
    with pytest.raises(ftqp.InputError, match=r"'ComTask': a MinkTask is soft"):
        MinkTask(mink.ComTask(cost=1.0), hard=True)


def test_task_built_on_another_model():
    panda = _load(PANDA_XML)
    posture = mink.PostureTask(panda, cost=1.0)
    posture.set_target(np.zeros(7))
    with pytest.raises(ftqp.InputError, match=r"'PostureTask'.*nq = 7, nv = 7.*nq = 35, nv = 34"):
        _humanoid_ctrl(MinkTask(posture))
    eq = mink.EqualityConstraintTask(_panda_coupled(), cost=1.0)  # keeps its model
    with pytest.raises(
        ftqp.InputError, match=r"EqualityConstraintTask.*constraints \[0\] of another model.*has 0 equality"
    ):
        _humanoid_ctrl(MinkTask(eq))
    hand = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0)  # a Panda frame
    hand.set_target(mink.SE3.identity())
    with pytest.raises(ftqp.InputError, match=r"'FrameTask\[ee\]'.*raised InvalidFrame"):
        _humanoid_ctrl(MinkTask(hand))

    class WrongJacobian(mink.ComTask):
        def compute_jacobian(self, configuration):
            return np.zeros((3, 7))

    wrong = WrongJacobian(cost=1.0)
    wrong.set_target(np.zeros(3))
    with pytest.raises(ftqp.InputError, match=r"shape \(3, 7\).*nv = 34"):
        _humanoid_ctrl(MinkTask(wrong, name="wrong"))


def test_task_that_raises_is_named():
    class Broken(mink.ComTask):
        def compute_error(self, configuration):
            raise ZeroDivisionError("no mass")

    broken = Broken(cost=1.0)
    broken.set_target(np.zeros(3))
    with pytest.raises(ftqp.InputError, match=r"mink task 'balance' \(Broken\).*ZeroDivisionError: no mass") as info:
        _humanoid_ctrl(MinkTask(broken, name="balance"))
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    # raising only later, inside a step, is named the same way
    flaky = Broken(cost=1.0)
    flaky.set_target(np.zeros(3))
    calls = {"n": 0}

    def sometimes(configuration):
        calls["n"] += 1
        if calls["n"] > 2:
            raise RuntimeError("sensor lost")
        return mink.ComTask.compute_error(flaky, configuration)

    flaky.compute_error = sometimes
    ctrl = _humanoid_ctrl(MinkTask(flaky, name="flaky"))
    with pytest.raises(
        ftqp.InputError, match=r"'flaky' \(Broken\): compute_qp_residual raised RuntimeError: sensor lost"
    ):
        ctrl.step(ctrl.q0, 0.0)

    class NotFinite(mink.ComTask):
        def compute_error(self, configuration):
            return np.full(3, np.nan)

    nan = NotFinite(cost=1.0)
    nan.set_target(np.zeros(3))
    with pytest.raises(ftqp.InputError, match=r"'nan' \(NotFinite\).*non-finite"):
        _humanoid_ctrl(MinkTask(nan, name="nan"))
    no_target = mink.ComTask(cost=1.0)
    with pytest.raises(ftqp.InputError, match=r"TargetNotSet.*from_start=True"):
        _humanoid_ctrl(MinkTask(no_target))
    ke = mink.KineticEnergyRegularizationTask(cost=1.0)
    with pytest.raises(ftqp.InputError, match="no set_target_from_configuration"):
        _humanoid_ctrl(MinkTask(ke, from_start=True))


def test_dense_objectives_without_least_squares_form():
    nv = 34

    class Dense(mink.tasks.BaseTask):
        def __init__(self, H, c):
            self.H, self.c = H, c

        def compute_qp_objective(self, configuration):
            return mink.Objective(self.H, self.c)

    e0 = np.zeros(nv)
    e0[0] = 1.0
    with pytest.raises(ftqp.InputError, match="not positive semidefinite"):
        _humanoid_ctrl(MinkTask(Dense(-np.eye(nv), np.zeros(nv)), name="neg"))
    with pytest.raises(ftqp.InputError, match="not symmetric"):
        _humanoid_ctrl(MinkTask(Dense(np.triu(np.ones((nv, nv))), np.zeros(nv)), name="asym"))
    singular = np.diag(np.r_[0.0, np.ones(nv - 1)])
    with pytest.raises(ftqp.InputError, match="not in the range"):
        _humanoid_ctrl(MinkTask(Dense(singular, e0), name="unbounded"))
    with pytest.raises(ftqp.InputError, match=r"H of shape \(7, 7\)"):
        _humanoid_ctrl(MinkTask(Dense(np.eye(7), np.zeros(7)), name="small"))


def test_yaml_mink_task_says_it_is_a_python_api_feature():
    from ftqp.errors import ConfigError
    from ftqp.experiment.config import parse_config
    from ftqp.schema import read_yaml

    raw = read_yaml(ROOT / "configs" / "humanoid_reach.yaml", "run config")
    raw["tasks"].append({"type": "mink", "name": "com", "task": "ComTask", "weight": 1.0})
    with pytest.raises(ConfigError, match=r"mink tasks have no YAML form.*MinkTask\(task, weight\)") as ei:
        parse_config(raw, ROOT / "configs" / "x.yaml", ROOT / "configs")
    assert ei.value.field == f"tasks.{len(raw['tasks']) - 1}.type"


# -- the guide page's snippet ------------------------------------------------------------------------


def _readme_block() -> str:
    """The one MinkTask block of the mink guide page, docs/guide/mink.md (a missing block fails the test)."""
    import re

    page = ROOT / "docs/guide/mink.md"
    assert page.exists(), "no docs/guide/mink.md"
    section = page.read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", section, re.S) if "MinkTask(" in b]
    assert len(blocks) == 1, f"{len(blocks)} MinkTask blocks on docs/guide/mink.md, want 1"
    return blocks[0]


def test_mink_page_soft_task_snippet(monkeypatch, capsys, tmp_path):
    """The mink guide page's MinkTask block, run as a reader runs it: the CoM reaches its target to 1 mm,
    the hand stays within 1 cm, the feet hold."""
    code = _readme_block()
    monkeypatch.chdir(tmp_path)  # shipped names: the block runs from any folder
    ns: dict = {}
    exec(compile(code, "docs/guide/mink.md (MinkTask block)", "exec"), ns)
    ctrl, com, hand, q = ns["ctrl"], ns["com"], ns["hand"], ns["q"]
    conf = mink.Configuration(ns["model"])
    conf.update(q)
    assert np.linalg.norm(com.compute_error(conf)[:2]) < 1e-3
    assert np.linalg.norm(hand.compute_error(conf)[:3]) < 1e-2
    start = mink.Configuration(ns["model"])
    start.update_from_keyframe("stand")
    for s in ("left_foot", "right_foot"):
        moved = (
            conf.get_transform_frame_to_world(s, "site").translation()
            - start.get_transform_frame_to_world(s, "site").translation()
        )
        assert np.linalg.norm(moved) < 1e-5
    assert ctrl.infeasible_steps == 0
    assert "position_error" in capsys.readouterr().out
