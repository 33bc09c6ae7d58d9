"""The compiled whole-body step (ftqp.control.assembly) builds the same QP as the reference build
in Python (``WholeBodyController.build_reference``), on random states of the humanoid, the dual arm
and random floating trees with ball and slide joints; its task rows are MuJoCo's Jacobians and the
derivatives along ``mj_integratePos``; task types it does not know go through their own update
(soft) or make the controller use the reference build (hard)."""

import mujoco
import numpy as np
import pytest

from ftqp.control.limits import ComSupport
from ftqp.control.state import WholeBodyModel
from ftqp.control.tasks import ComTask, ContactTask, FrameTask, JointTask, PostureTask, RelativeFrameTask
from ftqp.control.tasks.base import Task
from ftqp.control.wholebody import WholeBodyController, WholeBodyMeasure, WholeBodyParams
from ftqp.errors import InputError
from ftqp.experiment.build import build as build_wholebody
from ftqp.experiment.config import load_config
from tests.conftest import ROOT
from tests.helpers.robots_floating import random_floating_xml

ROBOTS = ROOT / "configs" / "robots"
FIELDS = ("H", "c", "A", "b", "G", "h", "lb", "ub")


def _wb(name):
    return WholeBodyModel(mujoco.MjModel.from_xml_path(str(ROBOTS / f"{name}.xml")))


def _random_q(wb, q0, rng, scale=0.15):
    q = wb.integrate(q0, rng.normal(scale=scale, size=wb.nv), 1.0)
    lo, hi = wb.lower, wb.upper
    qj = q[wb.joint_qpos]
    q[wb.joint_qpos] = np.where(np.isfinite(lo), np.maximum(qj, lo + 0.02), qj)
    q[wb.joint_qpos] = np.where(np.isfinite(hi), np.minimum(q[wb.joint_qpos], hi - 0.02), q[wb.joint_qpos])
    return q


def _errors(ctrl):
    return [(t.position_error, t.rotation_error, t.joint_error) for t in ctrl.tasks]


def _compare(ctrl, q, t, tol=1e-10):
    """Compiled build and reference build at (q, t): every QP array, f, each task's J, v and errors."""
    assert ctrl._plan is not None, "the compiled path must be in use"
    qp = ctrl.build(q, t).copy()
    f = ctrl.info.f
    tasks = [(tk.J.copy(), tk.v.copy()) for tk in ctrl.tasks]
    errs = _errors(ctrl)
    ref = ctrl.build_reference(q, t).copy()
    for name in FIELDS:
        a, b = getattr(qp, name), getattr(ref, name)
        assert a.shape == b.shape, name
        fin = np.isfinite(b)
        assert np.array_equal(np.isfinite(a), fin), name  # the same bounds are open
        scale = 1.0 + (float(np.max(np.abs(b[fin]))) if fin.any() else 0.0)
        assert np.max(np.abs(a[fin] - b[fin]), initial=0.0) <= tol * scale, (name, np.max(np.abs(a[fin] - b[fin])))
    assert f == pytest.approx(ctrl.info.f, rel=tol, abs=tol)
    for (J, v), tk in zip(tasks, ctrl.tasks, strict=True):
        assert np.allclose(J, tk.J, rtol=0, atol=tol * (1 + np.max(np.abs(tk.J)))), tk.name
        assert np.allclose(v, tk.v, rtol=0, atol=tol * (1 + np.max(np.abs(tk.v)))), tk.name
    assert np.allclose(errs, _errors(ctrl), rtol=0, atol=tol)
    return qp


@pytest.mark.parametrize("config", ["humanoid_reach", "dual_arm_carry"])
def test_shipped_configs_compiled_qp_equals_reference(config):
    setup = build_wholebody(load_config(ROOT / "configs" / f"{config}.yaml"))
    ctrl, wb = setup.controller, setup.wb
    rng = np.random.default_rng(1)
    assert not ctrl._plan.python_soft
    for k in range(6):
        _compare(ctrl, _random_q(wb, setup.q0, rng), 0.3 * k)


def _every_task_humanoid(cost="gradient", base_limit=(0.8, 1.5)):
    wb = _wb("humanoid")
    arm = [n for n in wb.joint_names if n.startswith("right_") and "hip" not in n and "knee" not in n]
    arm = [n for n in arm if "ankle" not in n]
    upper = [n for n in wb.joint_names if "hip" not in n and "knee" not in n and "ankle" not in n]  # no contact
    rng = np.random.default_rng(0)
    Wm = rng.normal(size=(len(arm), len(arm)))
    tasks = [
        ContactTask("lf", "left_foot"),
        ContactTask("rf", "right_foot", track="position"),
        FrameTask("hand", "right_hand", track="pose", hard=True),
        FrameTask("pelvis", "pelvis", track=["x", "rz"], weight=2.0),  # a body, soft
        RelativeFrameTask("rel", "left_hand", relative_to="right_hand", track="pose", weight=0.5),
        ComTask("com", axes=["x", "y", "z"], weight=3.0),
        JointTask("waist", ["waist_yaw_joint"], hard=True),
        JointTask("elbow", ["left_elbow_joint", "left_wrist_yaw_joint"], weight=0.7, gain=2.0),
        PostureTask("posture", weight=0.01),
    ]
    lim = ComSupport(sites=[f"{s}_foot_c{i}" for s in ("left", "right") for i in range(4)], margin=0.01)
    measures = [
        WholeBodyMeasure("torque", np.eye(len(arm)), tuple(arm), 1.0),
        WholeBodyMeasure("acceleration", Wm @ Wm.T, tuple(arm), 0.5),
        WholeBodyMeasure("swing", np.eye(len(upper)), tuple(upper), 0.1),  # a second joint set
    ]
    prm = WholeBodyParams(solver="daqp", cost=cost, dt=0.005, base_velocity_limit=base_limit, rate_cap=3.0)
    ctrl = WholeBodyController(wb, tasks, measures, prm, [lim])
    return wb, ctrl


@pytest.mark.parametrize("cost", ["gradient", "gauss_newton", "none"])
def test_every_task_type_limit_and_measure_kind_on_the_humanoid(cost):
    wb, ctrl = _every_task_humanoid(cost)
    q0 = wb.keyframe("stand")
    ctrl.reset(q0)
    rng = np.random.default_rng(2)
    for k in range(4):
        _compare(ctrl, _random_q(wb, q0, rng), 0.1 * k)
    # targets replaced after reset are taken up by the next compiled build
    hand = ctrl.task("hand")
    hand.target = (hand.target[0] + np.array([0.01, -0.02, 0.03]), hand.target[1])
    ctrl.task("com").target = ctrl.task("com").target + 0.01
    ctrl.task("elbow").targets = np.array([0.2, -0.1])
    qp = _compare(ctrl, _random_q(wb, q0, rng), 0.5)
    assert np.max(np.abs(qp.b)) > 1e-3
    # ... and so are targets changed in place (rows: lf 6, rf 3, then the hand's 6; z is row 11)
    q = _random_q(wb, q0, rng)
    b0 = ctrl.build(q, 0.5).b.copy()
    hand.target[0][2] += 0.05
    b1 = _compare(ctrl, q, 0.5).b
    assert b1[11] - b0[11] == pytest.approx(ctrl.params.feedback_gain * 0.05, rel=1e-9)


def test_minimum_norm_reports_f_without_the_cost():
    wb = _wb("humanoid")
    tasks = [ContactTask("lf", "left_foot"), FrameTask("hand", "right_hand", hard=True)]
    arm = tuple(n for n in wb.joint_names if n.startswith("right_shoulder") or n == "right_elbow_joint")
    mk = [WholeBodyMeasure("torque", np.eye(len(arm)), arm)]
    mn = WholeBodyController(wb, tasks, mk, WholeBodyParams(type="minimum_norm"))
    q = _random_q(wb, wb.keyframe("stand"), np.random.default_rng(5))
    mn.reset(q)
    qp = _compare(mn, q, 0.0)
    assert mn.info.f > 0 and np.allclose(qp.c, 0.0) and np.allclose(qp.H, np.eye(wb.nv))


def _floating_tree(seed):
    """A random floating tree (free root) with ball, hinge and slide joints (seeded search)."""
    rng = np.random.default_rng(seed)
    while True:
        m = mujoco.MjModel.from_xml_string(random_floating_xml(rng, 9, ball_prob=0.3, slide_prob=0.3))
        types = set(int(t) for t in m.jnt_type)
        if {0, 1, 2, 3} <= types:
            return m


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("cost", ["gradient", "gauss_newton"])
def test_random_floating_trees_with_ball_and_slide_joints(seed, cost):
    m = _floating_tree(seed)
    wb = WholeBodyModel(m)
    bodies = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(2, m.nbody)]
    names = wb.joint_names
    tasks = [
        ContactTask("root", "base", track="position"),
        FrameTask("tip", bodies[-1], track="pose", hard=True),
        FrameTask("mid", bodies[len(bodies) // 2], weight=1.5),
        RelativeFrameTask("rel", bodies[-1], relative_to=bodies[0], track=["x", "ry"], weight=0.3),
        ComTask("com", weight=2.0),
        JointTask("j", names[:2], weight=0.4),
        PostureTask("posture", weight=0.05),  # ball joints: mj_differentiatePos
    ]
    W = np.eye(len(names))
    measures = [WholeBodyMeasure("torque", W, None), WholeBodyMeasure("swing", W, None, 0.2)]
    lim = ComSupport(points=[[-1, -1], [1, -1], [1, 1], [-1, 1]], margin=0.05)
    prm = WholeBodyParams(cost=cost, base_velocity_limit=(1.0, 2.0))
    ctrl = WholeBodyController(wb, tasks, measures, prm, [lim])
    rng = np.random.default_rng(seed + 10)
    q0 = _random_q(wb, m.qpos0.copy(), rng, 0.5)
    ctrl.reset(q0)
    for k in range(4):
        _compare(ctrl, _random_q(wb, q0, rng, 0.3), 0.1 * k)


def test_task_rows_are_mujoco_jacobians_and_derivatives_along_integrate():
    """The compiled hard rows (u coordinates) turned back to qvel columns equal mj_jacSite /
    mj_jacBody / mj_jacSubtreeCom, and central differences of the frame position and CoM along
    mj_integratePos (1e-6)."""
    wb = _wb("humanoid")
    tasks = [
        FrameTask("hand", "right_hand", hard=True),
        FrameTask("pelvis", "pelvis", hard=True),
        ComTask("com", axes=["x", "y", "z"], hard=True),
    ]
    ctrl = WholeBodyController(wb, tasks, [], WholeBodyParams())
    q = _random_q(wb, wb.keyframe("stand"), np.random.default_rng(3), 0.3)
    ctrl.reset(q)
    A = ctrl.build(q, 0.0).A.copy()
    R = wb.data.xmat[wb.free_body].reshape(3, 3).copy()
    a = wb.free_dof
    Jq = A.copy()
    Jq[:, a : a + 3] = A[:, a : a + 3] @ R.T  # u → qvel columns (T⁻¹)
    d = wb.data
    jp, jr = np.zeros((3, wb.nv)), np.zeros((3, wb.nv))
    sid = mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_SITE, "right_hand")
    mujoco.mj_jacSite(wb.model, d, jp, jr, sid)
    assert np.allclose(Jq[0:3], jp, rtol=0, atol=1e-12)
    bid = mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    mujoco.mj_jacBody(wb.model, d, jp, jr, bid)
    assert np.allclose(Jq[3:6], jp, rtol=0, atol=1e-12)
    mujoco.mj_jacSubtreeCom(wb.model, d, jp, 0)
    assert np.allclose(Jq[6:9], jp, rtol=0, atol=1e-12)

    def points(qq):
        wb.kinematics(qq)
        return np.concatenate([d.site_xpos[sid], d.xpos[bid], d.subtree_com[0]])

    eps = 1e-6
    fd = np.zeros((9, wb.nv))
    for k in range(wb.nv):
        e = np.zeros(wb.nv)
        e[k] = eps
        fd[:, k] = (points(wb.integrate(q, e)) - points(wb.integrate(q, -e))) / (2 * eps)
    assert np.max(np.abs(Jq - fd)) <= 1e-6 * (1 + np.max(np.abs(fd)))


class WrappedSoft(Task):
    """A task type the kernel does not know: J, v in qvel coordinates from its own update (the
    interface a wrapped mink.Task uses)."""

    type = "wrapped"

    def __init__(self, name, frame, **kw):
        super().__init__(name, **kw)
        self.frame = frame
        self.rows = 3

    def bind(self, wb, default_gain, dt=None):
        super().bind(wb, default_gain, dt)
        self.sid = mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_SITE, self.frame)
        self._jr = np.zeros((3, wb.nv))
        self.updates = 0

    def update(self, q, t):
        wb = self.wb
        mujoco.mj_jacSite(wb.model, wb.data, self.J, self._jr, self.sid)
        self.v[:] = self.K * (np.array([0.4, 0.3, 1.0]) - wb.data.site_xpos[self.sid])
        self.updates += 1


def test_unknown_soft_task_runs_through_its_own_update():
    wb = _wb("humanoid")
    soft = WrappedSoft("wrapped", "left_hand", weight=0.8)
    tasks = [ContactTask("lf", "left_foot"), ContactTask("rf", "right_foot"), soft, PostureTask("p", weight=0.01)]
    ctrl = WholeBodyController(wb, tasks, [], WholeBodyParams(solver="daqp", dt=0.005))
    q = wb.keyframe("stand")
    ctrl.reset(q)
    assert ctrl._plan is not None and ctrl._plan.python_soft == [soft]
    rng = np.random.default_rng(4)
    for k in range(3):
        _compare(ctrl, _random_q(wb, q, rng), 0.1 * k)
    n = soft.updates
    v = ctrl.step(q, 0.0)
    assert soft.updates == n + 1
    assert np.linalg.norm(v) > 1e-3  # the soft pull moves the body while the feet hold
    u = v.copy()
    R = wb.data.xmat[wb.free_body].reshape(3, 3)
    u[:3] = R.T @ v[:3]  # qvel → u
    for c in ("lf", "rf"):
        tk = ctrl.task(c)
        assert np.max(np.abs(tk.J @ u - tk.v)) < 1e-9
    # the same step with the reference build (a second controller, its own tasks)
    tasks2 = [ContactTask("lf", "left_foot"), ContactTask("rf", "right_foot")]
    tasks2 += [WrappedSoft("wrapped", "left_hand", weight=0.8), PostureTask("p", weight=0.01)]
    ref = WholeBodyController(_wb("humanoid"), tasks2, [], WholeBodyParams(solver="daqp", dt=0.005), compiled=False)
    ref.reset(q)
    assert ref._plan is None
    assert np.allclose(ref.step(q, 0.0), v, rtol=0, atol=1e-9)


class WrappedHard(WrappedSoft):
    type = "wrapped_hard"


def test_unknown_hard_task_uses_the_reference_build():
    wb = _wb("humanoid")
    hard = WrappedHard("wrapped", "left_hand", hard=True)
    ctrl = WholeBodyController(wb, [ContactTask("lf", "left_foot"), hard], [], WholeBodyParams())
    q = wb.keyframe("stand")
    ctrl.reset(q)
    assert ctrl._plan is None
    v = ctrl.step(q, 0.0)
    assert np.max(np.abs(hard.J @ v - hard.v)) < 1e-9 and hard.updates >= 1


@pytest.mark.parametrize("config", ["humanoid_reach", "dual_arm_carry"])
def test_compiled_runs_equal_reference_runs(config):
    """Closed loop, 120 steps: the compiled step and the reference step (compiled=False) give the
    same velocities, f and task errors."""
    cfg = load_config(ROOT / "configs" / f"{config}.yaml")
    a, b = build_wholebody(cfg), build_wholebody(cfg)
    ref = WholeBodyController(
        b.wb, b.controller.tasks, b.controller._report, b.controller.params, b.controller.limits, compiled=False
    )
    ref.reset(b.q0)
    assert a.controller._plan is not None and ref._plan is None
    qa, qb = a.q0.copy(), b.q0.copy()
    dt = cfg.dt
    for k in range(120):
        va, vb = a.controller.step(qa, k * dt), ref.step(qb, k * dt)
        assert np.allclose(va, vb, rtol=0, atol=1e-9), k
        assert a.controller.info.f == pytest.approx(ref.info.f, rel=1e-9)
        assert np.allclose(_errors(a.controller), _errors(ref), rtol=1e-6, atol=1e-12)
        qa, qb = a.wb.integrate(qa, va, dt), b.wb.integrate(qb, vb, dt)


def test_non_finite_q_is_an_input_error():
    wb = _wb("dual_arm")
    ctrl = WholeBodyController(wb, [FrameTask("r", "right_hand", hard=True)], [], WholeBodyParams())
    q = wb.keyframe("ready")
    ctrl.reset(q)
    q[3] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        ctrl.step(q, 0.0)
    with pytest.raises(InputError, match="must be"):
        ctrl.step(q[:-1], 0.0)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_copies_and_pickles_step_like_the_original_and_independently(how):
    """A copy made mid-run rebuilds its compiled step on its own buffers and MjData: it steps like
    the original, and stepping it leaves the original unchanged."""
    import copy
    import pickle

    setup = build_wholebody(load_config(ROOT / "configs" / "humanoid_reach.yaml"))
    ctrl, wb, dt = setup.controller, setup.wb, setup.config.dt
    q = setup.q0.copy()
    for k in range(5):
        q = wb.integrate(q, ctrl.step(q, k * dt), dt)
    dup = copy.deepcopy(ctrl) if how == "deepcopy" else pickle.loads(pickle.dumps(ctrl))
    assert dup._plan is not None and dup.wb.data is not ctrl.wb.data
    assert all(gm.data is dup.wb.data for gm, _ in dup._gm.values())
    qa = qb = q
    for k in range(5, 25):
        vb = dup.step(qb, k * dt)  # the copy first: it must not write into the original
        va = ctrl.step(qa, k * dt)
        assert np.allclose(va, vb, rtol=0, atol=1e-9), k
        assert dup.info.f == pytest.approx(ctrl.info.f, rel=1e-9)
        qa, qb = wb.integrate(qa, va, dt), dup.wb.integrate(qb, vb, dt)
    # its own addresses: building the copy elsewhere leaves the original's QP and MjData as they were
    pa, pb = ctrl._plan.ctx[0], dup._plan.ctx[0]
    assert pa["mj_d"] != pb["mj_d"] and pa["A"] != pb["A"] and pa["H"] != pb["H"]
    A, xpos = ctrl.qp.A.copy(), ctrl.wb.data.xpos.copy()
    dup.step(wb.integrate(qb, np.full(wb.nv, 0.05), 1.0), 0.5)
    assert np.array_equal(ctrl.qp.A, A) and np.array_equal(ctrl.wb.data.xpos, xpos)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize("compiled", [True, False])
def test_copies_made_before_reset_or_on_the_reference_path_read_their_own_frames(how, compiled):
    """The tasks' pose and CoM views follow the copy's MjData: a copy made before ``reset`` takes its
    targets (hand, CoM) where the original does, and a copy stepping through the reference build
    reports the original's errors (before, they were frozen copies of the original's poses: a
    copy's hand target was [0, 0, 0] and its errors stayed at their values when it was copied)."""
    import copy
    import pickle

    def dup(c):
        return copy.deepcopy(c) if how == "deepcopy" else pickle.loads(pickle.dumps(c))

    wb, ctrl = _every_task_humanoid()
    ctrl.compiled = compiled
    early = dup(ctrl)  # before reset
    q0 = wb.keyframe("stand")
    ctrl.reset(q0)
    early.reset(q0)
    late = dup(ctrl)  # after reset
    for name in ("hand", "com", "rel"):
        for c in (early, late):
            a, b = ctrl.task(name).target, c.task(name).target
            a, b = (
                (a, b)
                if name == "com"
                else (np.concatenate([a[0], np.ravel(a[1])]), np.concatenate([b[0], np.ravel(b[1])]))
            )
            assert np.allclose(a, b, rtol=0, atol=1e-12), name
    q = q0.copy()
    for k in range(4):
        v = ctrl.step(q, 0.01 * k)
        assert not ctrl.info.stuck and np.max(np.abs(v)) > 1e-3
        for c in (early, late):
            assert np.allclose(c.step(q, 0.01 * k), v, rtol=0, atol=1e-9)
            assert np.allclose(_errors(c), _errors(ctrl), rtol=0, atol=1e-12)
        q = wb.integrate(q, v, 0.005)
    assert max(max(e) for e in _errors(ctrl)) > 1e-6  # the errors compared are not all zero


def test_weights_gains_and_support_margins_changed_after_reset_are_taken_up():
    """A soft task's weight, a task's gain K or a com_support margin changed after reset enters
    the next compiled build, as the reference build reads them (before, the compiled H kept the
    old weight: |ΔH| = 4.99, and h the old margin)."""
    wb, ctrl = _every_task_humanoid()
    q0 = wb.keyframe("stand")
    ctrl.reset(q0)
    rng = np.random.default_rng(4)
    q = _random_q(wb, q0, rng)
    H0, b0 = ctrl.build(q, 0.1).H.copy(), ctrl.qp.b.copy()
    ctrl.task("posture").weight = 5.0
    ctrl.task("hand").K = 3.0
    qp = _compare(ctrl, q, 0.1)
    assert np.max(np.abs(qp.H - H0)) > 1.0 and np.max(np.abs(qp.b - b0)) > 1e-6
    ctrl.task("posture").weight = -1.0
    with pytest.raises(InputError, match="weight > 0"):
        ctrl.build(q, 0.1)
    ctrl.task("posture").weight = 5.0
    # ... and so are a com_support margin and polygon (same edges, moved) replaced after reset
    lim = ctrl.limits[0]
    h0 = ctrl.build(q, 0.1).h.copy()
    lim.margin = lim.margin + 0.01
    lim.offsets = lim.offsets + 0.002
    qp = _compare(ctrl, q, 0.1)
    assert np.allclose(qp.h - h0, -0.008, rtol=0, atol=1e-12)
    lim.normals = lim.normals[:-1]
    with pytest.raises(InputError, match="call the controller's reset"):
        ctrl.build(q, 0.1)
