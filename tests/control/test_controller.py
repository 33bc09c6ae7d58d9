"""The control step: QP = gradient projection with no bound active, bounds hold, tracking is exact,
infeasible steps are scaled, the criterion falls along the self-motion (math.md §5)."""

from __future__ import annotations

import numpy as np
import pytest

import ftqp
from ftqp.control.controllers import ControllerParams, MeasureTerm, make_controller
from ftqp.control.selfmotion import trace
from ftqp.measures.weights import focus, normalized
from ftqp.model.kinematics import FrameTask
from ftqp.solvers import SolverNotFound
from tests.conftest import PANDA, PLANAR, ROOT
from tests.helpers.solvers import solver_params

#: every backend ftqp knows; a missing one is skipped by name
SOLVERS = solver_params()


class Line:
    """x_d(t) = start + t·vel (test double for a task path)."""

    def __init__(self, start, vel, duration=1e9, rot=None):
        self.start, self.vel, self.duration, self.rot = np.asarray(start, float), np.asarray(vel, float), duration, rot

    def sample(self, t):
        return self.start + t * self.vel, self.vel.copy(), self.rot, None if self.rot is None else np.zeros(3)


@pytest.fixture(scope="module")
def planar():
    robot = ftqp.load_robot(PLANAR)
    return robot, FrameTask(robot, "ee", ["x", "y"]), normalized(robot)


def _start(robot, task, W, pos):
    P = trace(task, pos)
    B = ftqp.jointwise_batch(robot, P)
    f = np.einsum("mi,ij,mj->m", B.g, W, B.g)
    return P[int(np.argmin(f))], P


@pytest.mark.parametrize("solver", SOLVERS)
def test_qp_gradient_equals_gradient_projection(planar, solver):
    """With no bound active, the QP's KKT solution is J⁺v − k(1 − J⁺J)∇f exactly (math.md §5)."""
    robot, task, W = planar
    rng = np.random.default_rng(3)
    terms = [MeasureTerm("torque", W)]
    worst = 0.0
    for _ in range(5):
        q0 = rng.uniform(-2.5, 2.5, 3)
        task.update(q0)
        path = Line(task.position() + np.array([0.01, -0.02, 0.0]), [-0.3, 0.1, 0.0])
        params = dict(gain=0.7, feedback_gain=5.0, dt=0.01)
        qp = make_controller(
            robot, task, path, terms, ControllerParams(type="qp", cost="gradient", solver=solver, **params)
        )
        gp = make_controller(robot, task, path, terms, ControllerParams(type="gradient_projection", **params))
        a, b = qp.step(q0, 0.2), gp.step(q0, 0.2)
        assert not qp.info.infeasible
        assert np.all(qp.qp.lb < a - 1e-3) and np.all(a + 1e-3 < qp.qp.ub), "a bound is active: not the test's case"
        worst = max(worst, float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))))
    assert worst <= 1e-8, worst


@pytest.mark.parametrize("solver", SOLVERS)
def test_bounds_never_violated(planar, solver):
    """Rate caps and joint limits as bounds hold to 1e-9 along a run that presses on both."""
    robot, task, W = planar
    q = np.array([0.2, 1.2, -1.0])
    task.update(q)
    # the target moves fast, and the lower limit of joint 2 is placed close to where it goes
    lo, hi = robot.lower.copy(), robot.upper.copy()
    robot.lower[:] = [-np.pi, 1.0, -np.pi]
    try:
        path = Line(task.position(), [-1.5, 0.8, 0.0])
        cap = 0.8
        ctrl = make_controller(
            robot,
            task,
            path,
            [MeasureTerm("torque", W)],
            ControllerParams(solver=solver, rate_cap=cap, dt=0.01, gain=5.0),
        )
        worst = 0.0
        for k in range(150):
            qd = ctrl.step(q, 0.01 * k)
            lb, ub = ctrl.qp.lb, ctrl.qp.ub
            worst = max(worst, float(np.max(np.abs(qd))) - cap, float(np.max(lb - qd)), float(np.max(qd - ub)))
            q = q + 0.01 * qd
            worst = max(worst, float(np.max(robot.lower - q)), float(np.max(q - robot.upper)))
        assert worst <= 1e-9, worst
        assert ctrl.infeasible_steps > 0  # the test did press on the bounds
    finally:
        robot.lower[:], robot.upper[:] = lo, hi


@pytest.mark.parametrize("solver", SOLVERS)
def test_tracking_exact_on_a_feasible_path(planar, solver):
    """Each step meets J q̇ = v to solver precision; closed loop, the task error stays <= 1e-6."""
    robot, task, W = planar
    q, _ = _start(robot, task, W, [1.2, -1.9, 0.0])
    dt = 1e-3
    path = Line([1.2, -1.9, 0.0], [-0.05, 0.0, 0.0])
    ctrl = make_controller(
        robot, task, path, [MeasureTerm("torque", W)], ControllerParams(solver=solver, dt=dt, feedback_gain=20.0)
    )
    eq_worst, err_worst = 0.0, 0.0
    for k in range(1000):
        qd = ctrl.step(q, k * dt)
        eq_worst = max(eq_worst, float(np.max(np.abs(ctrl.qp.A @ qd - ctrl.qp.b))))
        err_worst = max(err_worst, ctrl.info.task_error)
        assert not ctrl.info.infeasible
        q = q + dt * qd
    tol_eq = 1e-6 if solver in ("osqp", "clarabel", "piqp", "proxqp") else 1e-9
    assert eq_worst <= tol_eq, eq_worst
    assert err_worst <= 1e-6, err_worst


def test_too_fast_path_is_scaled_not_an_error(planar):
    """A path the caps cannot follow: steps are scaled (s < 1), counted, direction kept."""
    robot, task, W = planar
    q, _ = _start(robot, task, W, [1.5, -1.9, 0.0])
    path = Line([1.5, -1.9, 0.0], [-3.0, 0.0, 0.0])
    ctrl = make_controller(
        robot, task, path, [MeasureTerm("torque", W)], ControllerParams(rate_cap=0.5, dt=0.01, feedback_gain=0.0)
    )
    scales = []
    for k in range(100):
        qd = ctrl.step(q, 0.01 * k)
        assert np.max(np.abs(qd)) <= 0.5 + 1e-9
        if ctrl.info.infeasible:
            scales.append(ctrl.info.s)
            # direction kept: J q̇ = s v with the same v
            np.testing.assert_allclose(ctrl.qp.A @ qd, ctrl.info.s * ctrl.qp.b, atol=1e-7)
        q = q + 0.01 * qd
    assert ctrl.infeasible_steps == len(scales) > 50
    assert all(0.0 <= s < 1.0 for s in scales)
    assert max(scales) > 0.05  # it still moves


def test_criterion_decreases_along_self_motion(planar):
    """End effector held still: the gradient QP walks down f along the self-motion, monotonically."""
    robot, task, W = planar
    q0 = np.array([-2.0, 1.2, 0.8])
    task.update(q0)
    hold = Line(task.position(), [0.0, 0.0, 0.0])
    ctrl = make_controller(
        robot, task, hold, [MeasureTerm("torque", W)], ControllerParams(gain=0.05, dt=0.01, feedback_gain=10.0)
    )
    q, fs = q0.copy(), []
    for k in range(600):
        qd = ctrl.step(q, 0.01 * k)
        fs.append(ctrl.info.f)
        q = q + 0.01 * qd
    fs = np.array(fs)
    assert np.all(np.diff(fs) <= 1e-9 * fs[0]), np.max(np.diff(fs))
    assert fs[-1] < 0.7 * fs[0]
    assert ctrl.info.task_error < 1e-4


def test_maximize_increases_the_criterion(planar):
    robot, task, W = planar
    q0 = np.array([0.03, -1.97, 0.32])  # near the best configuration of Fig. 4
    task.update(q0)
    hold = Line(task.position(), [0.0, 0.0, 0.0])
    ctrl = make_controller(
        robot, task, hold, [MeasureTerm("torque", W)], ControllerParams(gain=0.01, objective="maximize")
    )
    q, fs = q0.copy(), []
    for k in range(200):
        q = q + 0.01 * ctrl.step(q, 0.01 * k)
        fs.append(ctrl.info.f)
    assert fs[-1] > fs[0] and np.all(np.diff(fs) >= -1e-9 * fs[0])


def test_gauss_newton_settles_at_a_self_motion_minimum(planar):
    """Held still, gauss_newton walks to a local minimum of f over the self-motion curve."""
    robot, task, _ = planar
    W = focus(robot, ["q2"])
    q0 = np.array([-2.0, 1.2, 0.8])
    task.update(q0)
    pos = task.position()
    hold = Line(pos, [0.0, 0.0, 0.0])
    terms = [MeasureTerm("swing", W)]
    gn = make_controller(robot, task, hold, terms, ControllerParams(cost="gauss_newton", damping=1e-3, dt=0.01))
    q = q0.copy()
    for k in range(400):
        q = q + 0.01 * gn.step(q, 0.01 * k)
    f_end = gn.info.f
    # f along the self-motion near the final q: no neighbour is lower
    P = trace(task, pos, q0=q, step=0.002)
    B = ftqp.jointwise_batch(robot, P)
    f = np.einsum("mi,ij,mj->m", B.swing, W, B.swing)
    k = int(np.argmin(np.linalg.norm(P - q, axis=1)))
    near = f[max(k - 25, 0) : k + 25]
    assert f_end <= near.min() + 1e-5, (f_end, near.min())  # swing within ~3e-3 rad of the minimum
    assert f_end < 0.5 * f[np.argmin(np.linalg.norm(P - q0, axis=1))]


def test_unknown_solver_lists_installed(planar):
    robot, task, W = planar
    with pytest.raises(SolverNotFound, match=r"installed: .*daqp"):
        make_controller(
            robot, task, Line([0, 0, 0], [0, 0, 0]), [MeasureTerm("torque", W)], ControllerParams(solver="nope")
        )


def test_bad_params_name_the_field():
    with pytest.raises(ftqp.ConfigError, match=r"controller\.rate_cap.*allowed"):
        ControllerParams(rate_cap=-1.0)
    with pytest.raises(ftqp.ConfigError, match=r"controller\.type"):
        ControllerParams(type="pid")
    with pytest.raises(ftqp.ConfigError, match="gauss_newton"):
        ControllerParams(cost="gauss_newton", objective="maximize")


@pytest.mark.skipif(not PANDA.exists(), reason="panda.xml not shipped yet")
@pytest.mark.parametrize("solver", SOLVERS)
def test_pose_tracking_on_panda(solver):
    """Full pose tracked as a hard equality on a 7-DOF arm, every solver."""
    robot = ftqp.load_robot(PANDA)
    task = FrameTask(robot, "ee", "pose")
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    task.update(q)
    path = Line(task.position(), [0.0, -0.05, 0.0], rot=task.rotation())
    ctrl = make_controller(
        robot,
        task,
        path,
        [MeasureTerm("torque", normalized(robot))],
        ControllerParams(solver=solver, rate_cap=1.0, dt=0.005),
    )
    err = 0.0
    for k in range(200):
        qd = ctrl.step(q, 0.005 * k)
        err = max(err, ctrl.info.task_error)
        assert not ctrl.info.infeasible
        q = q + 0.005 * qd
    assert err < 1e-4


K1207I = ROOT / "configs/robots/k1207i.yaml"


@pytest.mark.parametrize("solver", SOLVERS)
def test_stuck_on_two_limits_scales_to_zero_not_an_error(solver):
    """Regression: K-1207i with s1 exactly on and e1 4.5e-13 below their upper limits (reached
    by a maximising run); the task cannot move on, the step scales (s ≈ 0), no solver fails."""
    from ftqp.trajectory.paths import load_task, path_from_spec

    robot = ftqp.load_robot(K1207I)
    spec = load_task(ROOT / "tasks/k1207i_line_T13.yaml")
    task = FrameTask(robot, spec.frame, spec.track)
    q = np.array(
        [
            3.054326,
            0.104969436020474,
            3.054325999999549,
            2.559670035630494,
            2.917782799213458,
            0.895048737405842,
            -3.009443259535724,
        ]
    )
    q[0] = robot.upper[0]
    q[2] = robot.upper[2] - 4.5e-13
    ctrl = make_controller(
        robot, task, path_from_spec(spec.path), [MeasureTerm("torque", focus(robot, ["s2"]))],
        ControllerParams(gain=1e-5, solver=solver, objective="maximize"),
    )  # fmt: skip
    qd = ctrl.step(q, 10.28)
    assert ctrl.info.infeasible and 0.0 <= ctrl.info.s < 1e-3
    assert np.all(q + 0.01 * qd <= robot.upper + 1e-12) and np.all(q + 0.01 * qd >= robot.lower - 1e-12)
