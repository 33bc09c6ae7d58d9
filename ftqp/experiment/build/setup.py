"""One :class:`Setup` from a config: the robot, its controller (any family), the plant and the
failure events, q(0) and the horizon. :func:`build` is the only way a run, a sweep, a campaign
or the Python API (:func:`controller_from_config`) turns a config into things that run."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ftqp.experiment.build import arm as arm_setting
from ftqp.experiment.build.controller import (
    acceleration_controller,
    arm_controller,
    rate_cap,
    warn_uncapped,
    wholebody_controller,
)
from ftqp.experiment.build.measure import arm_terms, wholebody_terms
from ftqp.experiment.build.plant import FailureEvent, check_failures, check_physics, make_plant
from ftqp.experiment.build.robot import load_config_robot, start_q
from ftqp.experiment.build.tasks import build_limits, build_tasks, check_task_names, frame_name, posture_keyframes
from ftqp.experiment.config.run import RunConfig, load_config, step_count


@dataclass(frozen=True)
class TaskInfo:
    """What the records and the summary know of one task: its config item's facts, and where its
    errors are read each step (``source``: the task object — the loop reads the one at the same
    index of its own controller's ``tasks``, a branch's copy after a fork — or None for the arm
    controllers, whose one task's errors are the step's)."""

    name: str
    type: str
    hard: bool
    weight: float | None
    error_kind: str  #: "frame" (position m, rotation rad) or "joint"
    has_rot: bool
    is_contact: bool
    source: Any = None


@dataclass(eq=False)
class Setup:
    """Everything a run needs, built from a config (see :func:`build`)."""

    config: RunConfig
    robot: Any  #: ftqp.Robot (or a bare mujoco.MjModel)
    wb: Any  #: ftqp.control.state.WholeBodyModel: names, addresses, limits, integrate
    #: velocity level: .step(q, t, qd=None) -> q̇, .observe(q, t, qd), .info, .fail_joint(name, mode);
    #: acceleration level (ftqp.control.acceleration): .step(q, v, t) -> τ, .info, .fail_joint(name, mode, damping)
    controller: Any
    params: Any
    terms: list
    q0: np.ndarray
    initial: dict
    horizon: float
    steps: int
    tasks: list[TaskInfo]
    #: the frames whose displacement a failure reports: (is_site, id) of each
    frames: list[tuple[bool, int]]
    events: list[FailureEvent] = field(default_factory=list)
    #: per-joint rate caps (inf: that joint uncapped), or None for no caps at all
    rate_caps: np.ndarray | None = None
    #: "config" | "model" | "none" | "unknown" (see ftqp.experiment.build.controller)
    rate_cap_source: str = "none"
    #: the paper's setting (ftqp.experiment.build.arm.ArmTask), or None
    arm: Any = None
    #: the start check of the paper's setting (σ_min of the task Jacobian at q0, errors at t = 0)
    start_check: dict = field(default_factory=dict)
    plant: Any = None

    @property
    def limits(self) -> list:
        return list(getattr(self.controller, "limits", []))

    @property
    def torque(self) -> bool:
        """The run is at the acceleration level on the torque plant (the plant calls the controller)."""
        return self.config.controller.level == "acceleration"

    @property
    def physics(self) -> bool:
        """The plant is MuJoCo (or failures happen): the run goes through a plant."""
        return self.config.plant.type != "kinematic"


def _task_infos(cfg, ctrl, arm) -> list[TaskInfo]:
    from ftqp.model.kinematics import parse_axes

    if arm is not None:
        it = cfg.tasks[0]
        return [TaskInfo(it.name, "frame", True, None, "frame", bool(arm.task.has_rot), False)]
    out = []
    for t in ctrl.tasks:
        rot = bool(getattr(t, "has_rot", False))
        if not rot and hasattr(t, "track"):
            rot = bool(np.any(parse_axes(t.track) >= 3))
        out.append(TaskInfo(t.name, t.type, t.hard, t.weight, t.error_kind, rot, t.is_contact, t))
    return out


def _frames(cfg, wb, robot) -> list[tuple[bool, int]]:
    """The end effectors of a failure's displacement: the frames of the hard frame-like tasks that
    are not contacts, or of every frame-like task when none is hard."""
    items = [it for it in cfg.tasks if it.type in ("frame", "relative_frame")]
    hard = [it for it in items if it.hard]
    out = []
    for it in hard or items:
        obj, i = wb.frame(frame_name(it, robot) if it.type == "frame" else it.frame)
        out.append((obj == mujoco.mjtObj.mjOBJ_SITE, int(i)))
    return out


def _on_paths(cfg, ctrl, q0) -> dict:
    """The start check of every hard frame task following a path (as the paper setting's): its
    error at t = 0 within ``tolerance``, else a ConfigError naming the task and the distance,
    before anything is simulated. Returns each such task's errors at the start."""
    ctrl.observe(q0, 0.0)
    out, tol = {}, cfg.tolerance
    for i, (it, task) in enumerate(zip(cfg.tasks, ctrl.tasks, strict=True)):
        if it.type != "frame" or not it.hard or it.path is None:
            continue
        pe, re = float(task.position_error), float(task.rotation_error)
        out[it.name] = {"position_error": pe, "rotation_error": re if task.has_rot else None}
        far = [f"{pe:.4g} m from its path's start position" if pe > tol else "",
               f"{re:.4g} rad from its path's start rotation" if task.has_rot and re > tol else ""]  # fmt: skip
        far = [f for f in far if f]
        if far:
            fld = "initial.q" if cfg.initial.q is not None else "initial"
            raise cfg.error(
                f"the start puts frame '{task.frame}' of the hard task '{it.name}' (tasks.{i}) {' and '.join(far)} "
                f"(tolerance {tol:g}); start on the path, or move the path's start to where the frame is",
                fld,
            )
    return out


def _horizon(cfg, horizon, arm, tasks) -> float:
    if horizon is not None:
        return float(horizon)
    if cfg.horizon is not None:
        return float(cfg.horizon)
    if arm is not None:
        return float(arm.path.duration)
    durations = [t.path.duration for t in tasks if getattr(t, "path", None) is not None]
    if not durations:
        raise cfg.error("no task follows a path: give the run a horizon (s)", "horizon")
    return float(max(durations))


def build(config: RunConfig | str | Path, horizon: float | None = None, events=None) -> Setup:
    """The :class:`Setup` of a config (or config file, or shipped name): `horizon` (s) overrides
    the config's; `events` (a list of :class:`FailureEvent`) replaces its ``failures:``."""
    from ftqp.control.state import WholeBodyModel

    cfg = config if isinstance(config, RunConfig) else load_config(config)
    robot = load_config_robot(cfg)
    wb = WholeBodyModel(robot, name=cfg.name)
    check_task_names(cfg, wb, robot)
    acc = cfg.controller.level == "acceleration"
    reason = "the controller is at the acceleration level" if acc else arm_setting.why_not(cfg, robot)
    arm = None
    if reason is None:
        arm = arm_setting.arm_task(cfg, robot)
    else:
        arm_setting.refuse_arm_only(cfg, reason)
    if arm is not None:
        terms = arm_terms(cfg, robot)
        cap, src = rate_cap(cfg, robot.velocity_limit)
        params, ctrl = arm_controller(cfg, robot, arm, terms, cap)
        if cfg.initial.search is not None:
            q0, how = arm_setting.search_start(cfg, arm, terms)
        else:
            q0, how = start_q(cfg, wb)
        start = arm_setting.start_check(cfg, arm, q0)
        tasks = []
        warn_uncapped(robot.name, robot.joint_names, robot.velocity_limit, src)
    else:
        if cfg.initial.search is not None:
            raise cfg.error("a start search needs the paper's setting; give initial: {keyframe} or {q}", "initial")
        tasks = build_tasks(cfg, robot)
        contacts = [t.frame for t in tasks if t.is_contact]
        terms = wholebody_terms(cfg, robot, wb, contacts)
        cap, src = rate_cap(cfg, wb.velocity_limit)
        q0, how = start_q(cfg, wb)
        wb.kinematics(q0)
        limits = build_limits(cfg, wb, q0)
        posture_keyframes(cfg, wb, tasks)
        if acc:
            params, ctrl = acceleration_controller(cfg, wb, tasks, terms, limits, q0)
            start = {}
        else:
            params, ctrl = wholebody_controller(cfg, wb, tasks, terms, limits, cap, q0)
            start = _on_paths(cfg, ctrl, q0)
    T = _horizon(cfg, horizon, arm, tasks)
    steps = step_count(cfg, T)
    if cfg.plant.type != "kinematic" or (cfg.failures if events is None else events):
        check_physics(cfg, wb)  # first: a floating base's advice is its own (controller.level)
    events = check_failures(cfg, wb.joint_names, events, horizon=T)
    if acc:  # the model's velocity limits are the QP's bounds (rate_cap is a velocity-level field)
        caps = None if cap is None else np.array(cap, dtype=float)
        warn_uncapped(wb.name, wb.joint_names, wb.velocity_limit, src)
    else:
        caps = None if cap is None else np.array(ctrl.caps)
    return Setup(
        config=cfg, robot=robot, wb=wb, controller=ctrl, params=params, terms=terms, q0=q0, initial=how,
        horizon=T, steps=steps, tasks=_task_infos(cfg, ctrl, arm), frames=_frames(cfg, wb, robot),
        events=events, rate_caps=caps, rate_cap_source=src, arm=arm, start_check=start,
        plant=make_plant(cfg, robot, ctrl),
    )  # fmt: skip


def controller_from_config(config: RunConfig | str | Path):
    """The controller of a run config: ``q̇ = controller.step(q, t)``; ``controller.robot`` is its
    robot (arm controllers; ``controller.wb`` the model of a whole-body one) and ``controller.q0``
    the run's initial configuration (``initial:``)."""
    s = build(config)
    s.controller.q0 = s.q0
    return s.controller


__all__ = ["FailureEvent", "Setup", "TaskInfo", "build", "controller_from_config"]
