"""Self-motion: the configurations that hold the end effector at one target.

For one degree of redundancy the self-motion is a curve; :func:`trace` follows it by
predictor–corrector continuation (step along the null vector of the task Jacobian, then Newton
back onto the target) until it closes on itself or reaches a joint limit in both directions.
For more redundancy :func:`sample` collects IK solutions from many seeded starts.
"""

from __future__ import annotations

import numpy as np

from ftqp.errors import InputError
from ftqp.model.kinematics import FrameTask, iterate_to_target, solve_ik


def _null_vector(J: np.ndarray) -> np.ndarray:
    _, _, vt = np.linalg.svd(J)
    return vt[-1]


def _newton(q: np.ndarray, J: np.ndarray, e: np.ndarray) -> np.ndarray:
    return q + np.linalg.lstsq(J, e, rcond=None)[0]


def _correct(task: FrameTask, q: np.ndarray, pos_d, rot_d, iters: int = 20, tol: float = 1e-11) -> np.ndarray | None:
    q, reached = iterate_to_target(task, q, pos_d, rot_d, _newton, iters=iters, tol=tol)
    if reached:
        return q
    task.update(q)
    e = task.error(pos_d, rot_d)
    return q if float(e @ e) < 1e-16 else None


def trace(
    task: FrameTask,
    pos_d,
    rot_d=None,
    q0: np.ndarray | None = None,
    *,
    step: float = 0.01,
    max_points: int = 20000,
) -> np.ndarray:
    """Points (rows) along the self-motion curve through an IK solution at the target.

    Requires exactly one degree of redundancy (n − tracked axes = 1). Points are `step` apart in
    joint space (radians/metres), ordered along the curve; within joint limits.
    """
    robot = task.robot
    if robot.nq - task.m != 1:
        raise InputError(
            f"trace needs one degree of redundancy; robot has {robot.nq} joints and the task tracks {task.m} axes"
        )
    pos_d = np.asarray(pos_d, float)
    start = solve_ik(task, pos_d, rot_d, q0)
    if start is None:
        raise InputError(f"target {pos_d.tolist()} is not reachable within the joint limits")
    lo, hi = robot.lower, robot.upper
    branches = []
    closed = False
    for direction in (1.0, -1.0):
        pts = [start]
        task.update(start)
        t_prev = direction * _null_vector(task.jacobian())
        q = start
        for _ in range(max_points):
            task.update(q)
            t = _null_vector(task.jacobian())
            if t @ t_prev < 0:
                t = -t
            nxt = _correct(task, q + step * t, pos_d, rot_d)
            if nxt is None or np.any(nxt < lo) or np.any(nxt > hi):
                break
            # wrap-around for unlimited joints is not folded: the curve closes in R^n
            pts.append(nxt)
            t_prev, q = t, nxt
            if len(pts) > 10 and np.linalg.norm(nxt - start) < 0.75 * step:
                closed = True
                break
        branches.append(np.array(pts))
        if closed:
            break
    if closed:
        return branches[0]
    return np.vstack([branches[1][::-1], branches[0][1:]])


def sample(task: FrameTask, pos_d, rot_d=None, *, count: int = 200, seed: int = 0) -> np.ndarray:
    """Up to `count` IK solutions at the target from seeded random starts (any redundancy)."""
    robot = task.robot
    lo, hi = robot.joint_ranges()
    rng = np.random.default_rng(seed)
    sols = []
    for _ in range(count):
        q = solve_ik(task, np.asarray(pos_d, float), rot_d, rng.uniform(lo, hi), restarts=0)
        if q is not None:
            sols.append(q)
    if not sols:
        raise InputError(f"target {np.asarray(pos_d).tolist()} is not reachable within the joint limits")
    return np.array(sols)
