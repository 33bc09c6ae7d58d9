"""The paper's setting: one hard frame task following a path on a fixed-base robot (English &
Maciejewski's arms; a ``task:`` config, or a ``tasks:`` config of exactly that shape).

A run in this setting (:func:`arm_task` returns its :class:`ArmTask`; None otherwise) has what
the paper's figures need and a general whole-body run has not: the arm controllers with the
paper's gradient projection (:mod:`ftqp.control.controllers`), the start searched over the
self-motion at the path's start pose (``initial: {search: best | worst}``), the start check of the
task Jacobian (σ_min against ``singular_threshold``), the criterion normalised by its global
maximum, inverse-dynamics torques and the arm plots. The fields that only this setting uses
(:data:`ARM_ONLY`) are refused elsewhere, never silently ignored.

``initial: {search: best}`` takes, among the configurations that put the end effector on the
path's start pose (IK from ``samples`` seeded starts; with one degree of redundancy, the whole
self-motion traced through each of them), the one with the lowest criterion f = Σ scale·kᵀWk;
``worst`` the highest (whatever the controller's objective).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ftqp.errors import InputError, InvalidFrame
from ftqp.measures.weights import criterion_values
from ftqp.model.kinematics import FrameTask
from ftqp.model.robot import Robot
from ftqp.trajectory.paths import Path3, path_from_spec

#: config fields only the paper's setting uses: (field, why elsewhere they would have no effect)
ARM_ONLY = {
    "singular_threshold": "the start check of one task Jacobian",
    "initial.search": "the self-motion search at the start pose of one frame task",
    "initial.samples": "the self-motion search at the start pose of one frame task",
    "initial.margin": "the self-motion search at the start pose of one frame task",
    "plots.against": "the arm plots",
    "plots.plane": "the arm snapshots",
    "plots.snapshots": "the arm snapshots",
    "plots.torque_joint": "the torque plot of the arm",
}


@dataclass(eq=False)
class ArmTask:
    """The one task of a run in the paper's setting: its kinematic frame task and its path."""

    task: FrameTask
    path: Path3
    item: object  #: the config's frame item (its track, its path spec)


def why_not(cfg, robot) -> str | None:
    """Why `cfg` on `robot` is not in the paper's setting, or None when it is."""
    if len(cfg.tasks) != 1:
        return f"it has {len(cfg.tasks)} tasks"
    it = cfg.tasks[0]
    if it.type != "frame" or not it.hard or it.path is None:
        return "its one task is not a hard frame task following a path"
    if cfg.limits:
        return "it has limits"
    if not isinstance(robot, Robot) or robot.nq != robot.nv:
        return "the robot has a floating base or ball joints"
    if any(m.joints is not None for m in cfg.terms):
        return "its measure names joints"
    if cfg.controller.base_velocity_limit is not None:
        return "it limits a base velocity"
    return None


def refuse_arm_only(cfg, reason: str) -> None:
    """A field of :data:`ARM_ONLY` given (other than its default) on a run outside the paper's
    setting, or a gradient-projection controller there: a ConfigError naming the field."""
    if cfg.controller.type == "gradient_projection":
        raise cfg.error(
            f"gradient_projection (the paper's baseline) needs exactly one hard frame task following a path, "
            f"no limits and a fixed base; this config does not ({reason}); allowed here: qp, minimum_norm",
            "controller.type",
        )
    for fld, what in ARM_ONLY.items():
        head, _, tail = fld.partition(".")
        obj, key = (cfg, head) if not tail else (getattr(cfg, head), tail)
        if getattr(obj, key) != type(obj).model_fields[key].default:
            allowed = "; under plots: only enabled" if head == "plots" else ""
            if fld == "initial.search":
                allowed = "; start from initial: {keyframe: NAME} or {q: [...]}"
            raise cfg.error(
                f"has no effect on this run: it applies to {what}, and this config is not one hard frame task "
                f"on a fixed-base robot ({reason}); leave it out{allowed}",
                fld,
            )


def arm_task(cfg, robot) -> ArmTask:
    """The :class:`ArmTask` of a config in the paper's setting (checked: the frame exists, no more
    tracked axes than joints)."""
    it = cfg.tasks[0]
    try:
        task = FrameTask(robot, it.frame, it.track)
    except (InvalidFrame, InputError) as exc:
        raise cfg.error(str(exc), "tasks.0.frame") from None
    if task.m > robot.nq:
        raise cfg.error(
            f"the task tracks {task.m} axes ({', '.join(tracked_axes(it))}) but robot '{robot.name}' has "
            f"{robot.nq} joint{'s' if robot.nq != 1 else ''}: no motion can follow it; track at most "
            f"{robot.nq} ax{'es' if robot.nq != 1 else 'is'}",
            "tasks.0.track",
        )
    if cfg.plots.torque_joint is not None and cfg.plots.torque_joint not in robot.joint_names:
        raise cfg.error(
            f"unknown joint '{cfg.plots.torque_joint}'; joints of {robot.name}: {', '.join(robot.joint_names)}",
            "plots.torque_joint",
        )
    return ArmTask(task, path_from_spec(it.path), it)


def tracked_axes(it) -> list[str]:
    from ftqp.model.kinematics import AXES, parse_axes

    return [AXES[i] for i in parse_axes(it.track)]


def _trace_branches(task: FrameTask, pos, rot, seeds: np.ndarray, tol: float = 0.05) -> np.ndarray:
    """Points of every self-motion branch through the IK solutions `seeds` (one trace per branch:
    a seed within `tol` of a traced point is on a known branch). Joint limits cut a self-motion
    into pieces, and a 7-DOF arm has several self-motion manifolds at one pose."""
    from ftqp.control.selfmotion import trace

    curves: list[np.ndarray] = []
    for q in seeds:
        if curves and float(np.min(np.linalg.norm(np.vstack(curves) - q, axis=1))) < tol:
            continue
        try:
            curves.append(trace(task, pos, rot, q0=q))
        except InputError:  # this seed does not continue (e.g. on a limit): keep it alone
            curves.append(q[None, :])
    return np.vstack(curves)


def search_start(cfg, arm: ArmTask, terms) -> tuple[np.ndarray, dict]:
    """q(0) of ``initial: {search: best | worst}`` and how it was found (see the module text)."""
    from ftqp.control.selfmotion import sample

    task, path, spec = arm.task, arm.path, cfg.initial
    robot = task.robot
    pos, _, rot, _ = path.sample(0.0)
    try:
        seeds = sample(task, pos, rot, count=spec.samples)
        if robot.nq - task.m == 1:
            Q, method = _trace_branches(task, pos, rot, seeds), "trace"
        else:
            Q, method = seeds, "sample"
    except InputError:
        first = "path.start" if arm.item.path.type == "line" else "path.points.0"
        what = f"position {np.round(pos, 6).tolist()}" + (
            f" with rotation {np.round(rot, 6).tolist()}" if task.has_rot else ""
        )
        raise cfg.error(
            f"the start pose ({what}, axes {tracked_axes(arm.item)}) is not reachable by robot "
            f"'{robot.name}' within its joint limits",
            f"tasks.0.{first}",
        ) from None
    if spec.margin > 0:
        inside = np.all((Q >= robot.lower + spec.margin) & (Q <= robot.upper - spec.margin), axis=1)
        if not np.any(inside):
            raise cfg.error(
                f"none of the {len(Q)} configurations at the start pose is {spec.margin} inside every joint limit",
                "initial.margin",
            )
        Q = Q[inside]
    f = criterion_values(robot, terms, Q)
    k = int(np.argmin(f)) if spec.search == "best" else int(np.argmax(f))
    return Q[k].copy(), {
        "method": f"{method}, {spec.search} criterion",
        "candidates": len(Q),
        "f0": float(f[k]),
        "f_range": [float(f.min()), float(f.max())],
    }


def start_check(cfg, arm: ArmTask, q0: np.ndarray) -> dict:
    """q(0) within the joint limits and on the path (task error at t = 0 within ``tolerance``, position and rotation axes each
    in their unit), else a :class:`ConfigError` naming the distance; returns the errors and the
    smallest singular value σ_min of the task Jacobian at q(0) (a singular start is judged by the
    verdict)."""
    task, path = arm.task, arm.path
    robot = task.robot
    fld = "initial.q" if cfg.initial.q is not None else "initial"
    out = [
        f"{robot.joint_names[i]} = {q0[i]:.6g} not in [{robot.lower[i]:.6g}, {robot.upper[i]:.6g}]"
        for i in range(robot.nq)
        if not (robot.lower[i] <= q0[i] <= robot.upper[i])
    ]
    if out:
        raise cfg.error(f"the start is outside the joint limits: {'; '.join(out)}", fld)
    pos, _, rot, _ = path.sample(0.0)
    task.update(q0)
    e = task.error(pos, rot)
    on_pos = task.axes < 3
    pe = float(np.linalg.norm(e[on_pos]))
    re = float(np.linalg.norm(e[~on_pos])) if task.has_rot else None
    tol = cfg.tolerance
    far = []
    if pe > tol:
        far.append(f"{pe:.4g} m from the path's start position {np.round(pos, 6).tolist()}")
    if re is not None and re > tol:
        far.append(f"{re:.4g} rad from the path's start rotation")
    if far:
        how = "q" if cfg.initial.search is None else f"the searched start ({cfg.initial.search})"
        raise cfg.error(
            f"{how} = {np.round(q0, 6).tolist()} puts frame '{task.frame}' {' and '.join(far)} on the "
            f"tracked axes {tracked_axes(arm.item)} (tolerance {tol:g}); start on the path, or use "
            "initial: {search: best}",
            fld,
        )
    sigma = np.linalg.svd(task.jacobian(), compute_uv=False)
    return {
        "position_error": pe,
        "rotation_error": re,
        "sigma_min": float(sigma.min()) if sigma.size else 0.0,
        "singular_threshold": cfg.singular_threshold,
    }


__all__ = [
    "ARM_ONLY",
    "ArmTask",
    "arm_task",
    "refuse_arm_only",
    "search_start",
    "start_check",
    "tracked_axes",
    "why_not",
]
