"""The whole-body QP: its build (rows, bounds, inequality rows), priorities on infeasible steps
(contacts exact, the other hard tasks scaled, stuck recorded), soft weights, the base velocity
limit in the base frame, and every solver ftqp knows with inequality rows against a certified solution."""

import mujoco
import numpy as np
import pytest

from ftqp.control.limits import ComSupport
from ftqp.control.qp import WholeBodyQP
from ftqp.control.state import WholeBodyModel
from ftqp.control.tasks import ContactTask, FrameTask, JointTask
from ftqp.control.wholebody import WholeBodyController, WholeBodyMeasure, WholeBodyParams
from ftqp.errors import ConfigError
from ftqp.solvers.inequality import make_inequality_backend
from tests.conftest import ROOT
from tests.helpers.solvers import certified_infeasible, certified_solution, solver_params

ROBOTS = ROOT / "configs" / "robots"


def _wb(name):
    return WholeBodyModel(mujoco.MjModel.from_xml_path(str(ROBOTS / f"{name}.xml")))


def test_build_rows_bounds_and_inequalities_dual_arm():
    wb = _wb("dual_arm")
    q = wb.keyframe("ready")
    dt = 0.01
    caps = np.linspace(1.0, 2.0, len(wb.joint_names))
    tasks = [FrameTask("l", "left_hand", hard=True), FrameTask("r", "right_hand", track="pose", hard=True)]
    lim = ComSupport(points=[[-1, -1], [1, -1], [1, 1], [-1, 1]], margin=0.1)
    ctrl = WholeBodyController(wb, tasks, [], WholeBodyParams(solver="daqp", dt=dt, rate_cap=tuple(caps)), [lim])
    qp = ctrl.build(q, 0.0)
    assert (qp.m, qp.n, qp.p) == (9, 14, 4)
    assert np.allclose(qp.A[:3], tasks[0].J) and np.allclose(qp.A[3:], tasks[1].J)
    assert np.allclose(qp.b, 0.0)  # targets default to the start pose
    lo = np.maximum(-caps, np.minimum((wb.lower - q) / dt, 0.0))
    hi = np.minimum(caps, np.maximum((wb.upper - q) / dt, 0.0))
    assert np.allclose(qp.lb, lo) and np.allclose(qp.ub, hi)
    # G u ≤ h: the CoM after the step stays 0.1 inside the square
    c = wb.data.subtree_com[0][:2]
    assert np.allclose(qp.h, 1.0 - 0.1 - np.array([-c[1], c[0], c[1], -c[0]]))
    u = ctrl.step(q, 0.0)
    assert u.shape == (14,) and np.allclose(u, 0.0, atol=1e-12)  # on target, no fault term: stay


def test_free_dofs_have_no_position_limit_and_base_box_is_body_frame():
    wb = _wb("humanoid")
    q = wb.keyframe("stand")
    yaw = 0.7
    q[3:7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
    pelvis = FrameTask("pelvis", "pelvis", hard=True, target=(np.array([1.0, 0.0, 0.7]), None))
    free = WholeBodyController(wb, [pelvis], [], WholeBodyParams(solver="daqp"))
    qp = free.build(q, 0.0)
    assert np.all(np.isinf(qp.lb[:6])) and np.all(np.isinf(qp.ub[:6]))
    pelvis2 = FrameTask("pelvis", "pelvis", hard=True, target=(np.array([1.0, 0.0, 0.7]), None))
    ctrl = WholeBodyController(wb, [pelvis2], [], WholeBodyParams(solver="daqp", base_velocity_limit=(0.3, 0.5)))
    qp = ctrl.build(q, 0.0)
    assert np.allclose(qp.ub[:6], [0.3] * 3 + [0.5] * 3) and np.allclose(qp.lb[:6], [-0.3] * 3 + [-0.5] * 3)
    v = ctrl.step(q, 0.0)
    R = wb.data.xmat[wb.free_body].reshape(3, 3)
    body_lin = R.T @ v[:3]
    assert np.max(np.abs(body_lin)) <= 0.3 + 1e-9
    assert np.max(np.abs(v[3:6])) <= 0.5 + 1e-9
    # the world-frame velocity would break a world box: the limit is in the base frame
    assert np.max(np.abs(v[:3])) > 0.3 + 1e-3
    assert ctrl.info.infeasible and 0 < ctrl.info.s < 1


def _carry(rate_cap, soft=(), contact_target=None):
    wb = _wb("dual_arm")
    q = wb.keyframe("ready")
    contact = ContactTask("hold", "left_hand", track="position", gain=1.0)
    far = FrameTask("reach", "right_hand", hard=True, target=(np.array([0.6, -0.4, 1.3]), None))
    ctrl = WholeBodyController(
        wb, [contact, far, *soft], [], WholeBodyParams(solver="daqp", rate_cap=rate_cap, dt=0.01)
    )
    ctrl.reset(q)
    if contact_target is not None:
        contact.target = (contact_target, None)
    return ctrl, q


def test_priorities_contact_exact_while_the_other_hard_task_is_scaled():
    ctrl, q = _carry(0.5)
    v = ctrl.step(q, 0.0)
    info = ctrl.info
    assert info.infeasible and 0.0 < info.s < 1.0 and not info.stuck
    c, r = ctrl.task("hold"), ctrl.task("reach")
    assert np.max(np.abs(c.J @ v - c.v)) < 1e-9  # the contact row holds exactly (unscaled)
    assert np.allclose(r.J @ v, info.s * r.v, atol=1e-7)  # the reach row: s v, direction kept
    assert np.max(np.abs(v)) <= 0.5 + 1e-9
    # s is the largest: (1 + 1e-3) s is infeasible for the same rows and bounds
    qp = ctrl.build(q, 0.0).copy()
    qp.b[3:] *= info.s * 1.01
    assert make_inequality_backend("daqp").solve(qp) is None


def test_stuck_step_is_recorded_not_raised():
    # the contact must close 0.2 m at K = 1 (0.2 m/s) with every joint capped at 1e-3 rad/s
    ctrl, q = _carry(1e-3, contact_target=np.array([0.3, 0.3, 0.9]))
    v = ctrl.step(q, 0.0)
    assert ctrl.info.stuck and ctrl.stuck_steps == 1 and ctrl.info.s == 0.0
    assert np.all(v == 0.0)
    from ftqp.experiment.verdict import verdict

    status, reasons = verdict({"stuck_steps": 1, "first_stuck_t": 0.0, "steps": 1})
    assert status == "failed" and "stuck" in reasons[0]


def test_soft_tasks_cannot_make_a_step_infeasible():
    """A soft task pulling hard against everything changes neither feasibility nor s: it is a cost."""
    base, q = _carry(0.5)
    base.step(q, 0.0)
    s0 = base.info.s
    wild = JointTask("wild", ["right_elbow_joint", "left_elbow_joint"], targets=[50.0, -50.0], weight=1e6, gain=100.0)
    ctrl, _ = _carry(0.5, soft=[wild])
    v = ctrl.step(q, 0.0)
    assert ctrl.info.s == pytest.approx(s0, abs=1e-9) and not ctrl.info.stuck
    c = ctrl.task("hold")
    assert np.max(np.abs(c.J @ v - c.v)) < 1e-9
    # feasible problem: a soft task with an unreachable target leaves the step feasible (s = 1)
    ok, q = _carry(None)
    ok.task("reach").target = (ok.task("reach").point.pos + np.array([0.0, 0.0, 0.01]), None)
    wild2 = JointTask("wild", ["right_elbow_joint"], targets=[50.0], weight=1e6, gain=100.0)
    ctrl2 = WholeBodyController(ok.wb, [*ok.tasks, wild2], [], ok.params)
    ctrl2.reset(q)
    ctrl2.task("reach").target = ok.task("reach").target
    ctrl2.step(q, 0.0)
    assert ctrl2.info.s == 1.0 and not ctrl2.info.infeasible


def test_soft_weights_blend_conflicting_tasks_exactly():
    """min ½‖u‖² + ½w₁(u − v₁)² + ½w₂(u − v₂)² on one joint: u = (w₁v₁ + w₂v₂)/(1 + w₁ + w₂)."""
    wb = _wb("dual_arm")
    q = wb.keyframe("ready")
    j = "right_elbow_joint"
    qj = q[wb.joint_qpos[wb.joint_index(j)]]
    for w1, w2 in ((1.0, 1.0), (10.0, 1.0), (1.0, 100.0)):
        a = JointTask("a", [j], targets=[qj + 0.1], weight=w1, gain=1.0)
        b = JointTask("b", [j], targets=[qj - 0.2], weight=w2, gain=1.0)
        ctrl = WholeBodyController(wb, [a, b], [], WholeBodyParams(solver="daqp"))
        v = ctrl.step(q, 0.0)
        k = wb.joint_dof[wb.joint_index(j)]
        assert v[k] == pytest.approx((w1 * 0.1 + w2 * -0.2) / (1 + w1 + w2), abs=1e-9)
        assert np.allclose(np.delete(v, k), 0.0, atol=1e-12)


def test_fault_term_is_a_cost_and_minimum_norm_drops_it():
    wb = _wb("dual_arm")
    q = wb.keyframe("ready")
    arm = [n for n in wb.joint_names if n.startswith("right_")]
    W = np.eye(len(arm))
    mk = [WholeBodyMeasure("torque", W, tuple(arm))]

    def ctrl(typ):
        return WholeBodyController(wb, [FrameTask("r", "right_hand", hard=True)], mk, WholeBodyParams(type=typ))

    qp_c, mn = ctrl("qp"), ctrl("minimum_norm")
    v = qp_c.step(q, 0.0)
    assert np.allclose(mn.step(q, 0.0), 0.0, atol=1e-12)
    assert qp_c.info.f == pytest.approx(mn.info.f)  # f is reported by both
    t = qp_c.task("r")
    assert np.max(np.abs(t.J @ v)) < 1e-9 and np.linalg.norm(v) > 1e-3  # pure self-motion
    # the step lowers f to first order: ∇f·v < 0
    from ftqp.measures.general import jointwise_general

    out = jointwise_general(wb.model, q, arm)
    grad = 2 * out.dg.T @ out.g
    assert grad @ v < 0
    with pytest.raises(ConfigError, match="single hard task"):
        WholeBodyParams(type="gradient_projection")


def _random_qp(seed, n=8, m=2, p=3):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    qp = WholeBodyQP.empty(n, m, p)
    qp.H[:] = M @ M.T + np.eye(n)
    qp.c[:] = rng.normal(size=n)
    qp.A[:] = rng.normal(size=(m, n))
    x0 = rng.uniform(-0.5, 0.5, size=n)  # a feasible point
    qp.b[:] = qp.A @ x0
    qp.G[:] = rng.normal(size=(p, n))
    qp.h[:] = qp.G @ x0 + rng.uniform(0.0, 0.3, size=p)
    qp.lb[:] = -1.0
    qp.ub[:] = 1.0
    qp.lb[0] = -np.inf  # an open bound
    return qp


@pytest.mark.parametrize("solver", solver_params())
def test_inequality_backends_match_the_certified_solution(solver):
    """Every backend (daqp too) against the certified KKT point of each QP (daqp's answer gives
    only the active set to certify, tests.helpers.solvers), its own answer feasible; the rows of
    G x ≤ h are active at most of these optima (they matter); an infeasible QP (certified by an
    LP) is None from both."""
    ref = make_inequality_backend("daqp")
    other = make_inequality_backend(solver)
    active = 0
    for seed in range(5):
        qp = _random_qp(seed)
        guess, x = ref.solve(qp), other.solve(qp)
        assert guess is not None and x is not None, (solver, seed)
        x_ref = certified_solution(qp.H, qp.c, qp.A, qp.b, qp.lb, qp.ub, guess, qp.G, qp.h)
        assert np.max(np.abs(x - x_ref)) < 1e-6, (solver, seed)
        eq, ineq, viol = qp.residuals(x)
        assert max(eq, ineq, viol) < 1e-8, (solver, seed)
        active += bool(np.any(np.abs(qp.G @ x_ref - qp.h) <= 1e-9))
    assert active >= 3, active
    qp = _random_qp(0)
    qp.h[:] = -10.0  # infeasible with the box
    qp.lb[0] = -1.0
    assert certified_infeasible(qp.A, qp.b, qp.lb, qp.ub, qp.G, qp.h)
    assert ref.solve(qp) is None and other.solve(qp) is None


def test_inequality_rows_bind():
    """Dropping G changes the daqp solution: the rows are not ignored."""
    qp = _random_qp(1)
    qp.c[:] = -50 * qp.G.sum(axis=0)  # push against the rows
    x = make_inequality_backend("daqp").solve(qp)
    free = WholeBodyQP(qp.H, qp.c, qp.A, qp.b, np.zeros((0, qp.n)), np.zeros(0), qp.lb, qp.ub)
    y = make_inequality_backend("daqp").solve(free)
    assert np.max(qp.G @ x - qp.h) <= 1e-8 and np.max(qp.G @ y - qp.h) > 1e-3
