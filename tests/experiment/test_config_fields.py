"""A bad value for every field of the run-config schema (issue 18): the pydantic models of
``ftqp/experiment/config/`` are walked from :class:`RunConfig` (tasks, limits, measure, controller,
plant, failures, plots, robot, initial and the path and pose models they hold), so a field added to
any of them fails :func:`test_every_field_has_a_bad_value_case` until it has its case in
:data:`CASES` (or a reviewed reason in :data:`NO_BAD_VALUE`).

Each case writes a real YAML file, loads it through :func:`ftqp.experiment.config.load_config` (and,
for the cases marked ``build``, :func:`ftqp.experiment.build.build`, where names and weights are
checked against the robot) and asserts a :class:`~ftqp.errors.ConfigError` naming the file, the
dotted field and what is allowed, never pydantic's own report. The campaign schema's table is in
``test_campaign_inputs.py``; a few cases go through the CLI (exit 2) at the end."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from pydantic import BaseModel

from ftqp.errors import ConfigError
from ftqp.experiment.build import build
from ftqp.experiment.config import RunConfig, load_config
from ftqp.schema import _models_in, read_yaml
from ftqp.trajectory.paths import TaskSpec
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"
NAN, INF = math.nan, math.inf

#: the inline ``task:`` of the arm base config (tasks/horizontal_line.yaml written inline)
LINE_TASK = {
    "frame": "ee",
    "track": ["x", "y"],
    "path": {"type": "line", "start": [2.0, -1.9, 0.0], "end": [-2.0, -1.9, 0.0], "duration": 10.0},
}


def _base(name: str) -> dict:
    raw = copy.deepcopy(read_yaml(CONFIGS / f"{name}.yaml", "run config"))
    if isinstance(raw["robot"], dict):
        raw["robot"]["path"] = str(CONFIGS / raw["robot"]["path"])
    else:
        raw["robot"] = str(CONFIGS / raw["robot"])
    if name == "fig5":
        raw["task"] = copy.deepcopy(LINE_TASK)
    return raw


def _declaring(model: type[BaseModel], field: str) -> type[BaseModel]:
    """The class of `model`'s MRO that declares `field` (inherited fields have one case)."""
    for cls in model.__mro__:
        if field in getattr(cls, "__annotations__", {}):
            return cls
    return model


def schema_fields() -> set[tuple[str, str]]:
    """(declaring model, field) of every field of every model a run config can hold."""
    seen: list[type[BaseModel]] = []
    todo: list[type[BaseModel]] = [RunConfig, TaskSpec]  # task: inline is read as a TaskSpec
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.append(m)
        for f in m.model_fields.values():
            todo += _models_in(f.annotation)
    return {(_declaring(m, f).__name__, f) for m in seen for f in m.model_fields}


@dataclass
class Case:
    base: str  #: shipped config the bad value is written into
    edit: Callable[[dict], Any]  #: puts the bad value in (mutates the raw mapping)
    field: str  #: the dotted field the error must name
    says: tuple[str, ...]  #: words of the message (what is allowed)
    build: bool = False  #: only building the run can see it (names, weights: against the robot)


def put(path: str, value: Any) -> Callable[[dict], None]:
    """An edit setting dotted `path` (integer parts index lists) to `value`."""

    def edit(raw: dict) -> None:
        node: Any = raw
        parts = path.split(".")
        for p in parts[:-1]:
            node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
        last = parts[-1]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value

    return edit


def add_task(item: dict) -> Callable[[dict], None]:
    return lambda raw: raw["tasks"].append(item)


def task(i: int, **fields) -> Callable[[dict], None]:
    return lambda raw: raw["tasks"][i].update(fields)


H = "humanoid_reach"  # velocity level, floating base: tasks 0, 1 contacts, 2 right_hand, 3 upright, 4 posture
A = "humanoid_stand"  # acceleration level, torque plant: 0, 1 contacts, 2 com, 3 posture
F = "fig5"  # the arm, task: inline
NEW = 5  # the index of a task appended to humanoid_reach's five
STR = ("valid string",)
NUMBER = ("valid number",)
FINITE = ("finite",)

PATH = {"type": "line", "start": [0.3, -0.17, 0.89], "end": [0.4, -0.2, 0.95], "duration": 2.0}
REL = {"type": "relative_frame", "name": "rel", "frame": "left_hand", "relative_to": "pelvis", "weight": 1.0}
COM = {"type": "com", "name": "c", "weight": 1.0}
JOINT = {"type": "joint", "name": "j", "joints": ["right_elbow_joint"], "weight": 1.0}


def _frame_item(**fields) -> Callable[[dict], None]:
    return task(2, **fields)


#: (declaring model, field) -> its bad-value case
CASES: dict[tuple[str, str], Case] = {
    # -- RunConfig --------------------------------------------------------------------------------
    ("RunConfig", "name"): Case(H, put("name", 5), "name", STR),
    ("RunConfig", "description"): Case(H, put("description", ["a"]), "description", STR),
    ("RunConfig", "paper"): Case(F, put("paper", {"fig": 5}), "paper", STR),
    ("RunConfig", "robot"): Case(H, put("robot", 5), "robot", ("file path or a mapping",)),
    ("RunConfig", "task"): Case(F, put("task", 5), "task", ("task file (path) or a mapping",)),
    ("RunConfig", "tasks"): Case(H, put("tasks", []), "tasks", ("at least one task",)),
    ("RunConfig", "limits"): Case(H, put("limits", "none"), "limits", ("valid list",)),
    ("RunConfig", "dt"): Case(H, put("dt", NAN), "dt", ("got nan; allowed: a finite number > 0",)),
    ("RunConfig", "horizon"): Case(H, put("horizon", -1.0), "horizon", ("greater than 0",)),
    ("RunConfig", "initial"): Case(H, put("initial", "stand"), "initial", ("must be a mapping with keys q, search, keyframe",)),
    ("RunConfig", "measure"): Case(H, put("measure", 3), "measure", ("mapping {kind, weights, scale, joints} or a list",)),
    ("RunConfig", "controller"): Case(H, put("controller", "qp"), "controller", ("must be a mapping with keys type, cost, level",)),
    ("RunConfig", "damping"): Case(F, put("damping", INF), "damping", FINITE),
    ("RunConfig", "plots"): Case(F, put("plots", "yes"), "plots", ("must be a mapping with keys enabled",)),
    ("RunConfig", "tolerance"): Case(H, put("tolerance", 0.0), "tolerance", ("greater than 0",)),
    ("RunConfig", "singular_threshold"): Case(F, put("singular_threshold", -1.0), "singular_threshold", ("greater than or equal to 0",)),
    ("RunConfig", "plant"): Case(H, put("plant", "mujoco"), "plant", ("must be a mapping with keys type, actuation",)),
    ("RunConfig", "failures"): Case(F, put("failures", {"joint": "q2", "at": 1.0}), "failures", ("valid list",)),
    ("RunConfig", "settle_timeout"): Case(F, put("settle_timeout", INF), "settle_timeout", FINITE),
    # -- robot: and initial: ----------------------------------------------------------------------
    ("RobotSpec", "path"): Case(H, put("robot.path", 5), "robot.path", STR),
    ("RobotSpec", "compiler"): Case(H, put("robot.compiler", {"no_such_option": 1}), "robot.compiler", ("no_such_option", "allowed")),
    ("RobotSpec", "base"): Case(H, put("robot.base", "wobbly"), "robot.base", ("'fixed' or 'floating'",)),
    ("InitialSpec", "q"): Case(F, put("initial", {"q": [0.1, NAN, 0.0]}), "initial", ("q must be finite",)),
    ("InitialSpec", "search"): Case(F, put("initial", {"search": "good"}), "initial.search", ("'best' or 'worst'",)),
    ("InitialSpec", "keyframe"): Case(H, put("initial.keyframe", "sit"), "initial.keyframe", ("sit", "stand"), build=True),
    ("InitialSpec", "samples"): Case(F, put("initial.samples", 0), "initial.samples", ("greater than or equal to 1",)),
    ("InitialSpec", "margin"): Case(F, put("initial.margin", NAN), "initial.margin", ("got nan; allowed: a finite number >= 0",)),
    # -- tasks: (the fields every item has, once: on the posture item) ------------------------------
    ("_TaskItem", "name"): Case(H, task(4, name=5), "tasks.4.name", STR),
    ("_TaskItem", "hard"): Case(H, task(4, hard="maybe"), "tasks.4.hard", ("allowed: true, false",)),
    ("_TaskItem", "weight"): Case(H, task(4, weight=-1.0), "tasks.4.weight", ("greater than 0",)),
    ("_TaskItem", "feedback_gain"): Case(H, task(4, feedback_gain=NAN), "tasks.4.feedback_gain", ("got nan; allowed: a finite number >= 0",)),
    ("_TaskItem", "kp"): Case(A, task(3, kp=-1.0), "tasks.3.kp", ("greater than or equal to 0",)),
    ("_TaskItem", "kd"): Case(A, task(3, kd=INF), "tasks.3.kd", ("finite number >= 0",)),
    ("FrameItem", "type"): Case(H, task(2, type="frames"), "tasks.2.type", ("unknown task type 'frames'", "allowed: frame")),
    ("FrameItem", "frame"): Case(H, task(2, frame="right_hnd"), "tasks.2.frame", ("right_hnd", "right_hand"), build=True),
    ("FrameItem", "track"): Case(H, task(2, track="sideways"), "tasks.2.track", ("sideways", "position")),
    ("FrameItem", "path"): Case(H, task(2, path={**PATH, "type": "circle"}), "tasks.2.path.type", ("'line' or 'waypoints'",)),
    ("FrameItem", "target"): Case(H, task(3, target={"pos": [0.0, 0.0]}), "tasks.3.target.pos", ("at least 3",)),
    ("RelativeFrameItem", "type"): Case(H, add_task({**REL, "type": "relative"}), f"tasks.{NEW}.type", ("unknown task type", "relative_frame")),
    ("RelativeFrameItem", "frame"): Case(H, add_task({**REL, "frame": 5}), f"tasks.{NEW}.frame", STR),
    ("RelativeFrameItem", "relative_to"): Case(H, add_task({**REL, "relative_to": "nope"}), f"tasks.{NEW}.relative_to", ("'nope'", "sites and bodies"), build=True),
    ("RelativeFrameItem", "track"): Case(H, add_task({**REL, "track": ["q"]}), f"tasks.{NEW}.track", ("'q'", "x, y, z")),
    ("RelativeFrameItem", "target"): Case(H, add_task({**REL, "target": {"pos": [NAN, 0.0, 0.0]}}), f"tasks.{NEW}.target.pos", FINITE),
    ("ComItem", "type"): Case(H, add_task({**COM, "type": "centre"}), f"tasks.{NEW}.type", ("allowed: frame",)),
    ("ComItem", "axes"): Case(H, add_task({**COM, "axes": ["w"]}), f"tasks.{NEW}.axes.0", ("'x', 'y' or 'z'",)),
    ("ComItem", "target"): Case(H, add_task({**COM, "target": [0.0, INF]}), f"tasks.{NEW}", ("target must be finite",)),
    ("ComItem", "body"): Case(H, add_task({**COM, "body": "nobody"}), f"tasks.{NEW}.body", ("nobody", "torso_link"), build=True),
    ("PostureItem", "type"): Case(H, task(4, type="pose"), "tasks.4.type", ("allowed: frame",)),
    ("PostureItem", "target"): Case(H, task(4, target=[NAN] * 35), "tasks.4", ("target must be finite",)),
    ("PostureItem", "keyframe"): Case(H, task(4, keyframe="sit"), "tasks.4.keyframe", ("sit", "stand"), build=True),
    ("JointItem", "type"): Case(H, add_task({**JOINT, "type": "joints"}), f"tasks.{NEW}.type", ("allowed: frame",)),
    ("JointItem", "joints"): Case(H, add_task({**JOINT, "joints": []}), f"tasks.{NEW}.joints", ("at least 1",)),
    ("JointItem", "targets"): Case(H, add_task({**JOINT, "targets": [NAN]}), f"tasks.{NEW}", ("targets must be finite",)),
    ("ContactItem", "type"): Case(H, task(0, type="contacts"), "tasks.0.type", ("allowed: frame",)),
    ("ContactItem", "frame"): Case(H, task(0, frame="left_fot"), "tasks.0.frame", ("left_fot", "left_foot"), build=True),
    ("ContactItem", "track"): Case(H, task(0, track="orientation"), "tasks.0.track", ("'pose' or 'position'",)),
    ("ContactItem", "hard"): Case(H, task(0, hard=False), "tasks.0", ("always hard",)),
    ("ContactItem", "points"): Case(A, task(0, points=[[0.0, 0.0]]), "tasks.0.points", ("3 finite numbers",)),
    ("ContactItem", "sites"): Case(A, task(0, sites=[]), "tasks.0.sites", ("empty list",)),
    ("ContactItem", "mu"): Case(A, task(0, mu=0.0), "tasks.0.mu", ("greater than 0",)),
    ("ContactItem", "f_min"): Case(A, task(0, f_min=NAN), "tasks.0.f_min", ("got nan; allowed: a finite number >= 0",)),
    ("ContactItem", "faces"): Case(A, task(0, faces=3), "tasks.0.faces", ("greater than or equal to 4",)),
    # -- paths and poses (a frame task's path, the task: form) --------------------------------------
    ("PathSpec", "type"): Case(F, put("task.path.type", "arc"), "task.path.type", ("'line' or 'waypoints'",)),
    ("PathSpec", "start"): Case(F, put("task.path.start", [NAN, 0.0, 0.0]), "task.path.start.pos", FINITE),
    ("PathSpec", "end"): Case(F, put("task.path.end", "left"), "task.path.end", ("must be a mapping with keys pos, rot",)),
    ("PathSpec", "points"): Case(F, put("task.path.points", [[0.0, 0.0, 0.0]]), "task.path", ("`points` belongs to type waypoints",)),
    ("PathSpec", "duration"): Case(F, put("task.path.duration", INF), "task.path.duration", ("finite number of seconds",)),
    ("PathSpec", "profile"): Case(F, put("task.path.profile", "smooth"), "task.path.profile", ("'constant' or 'trapezoid'",)),
    ("PathSpec", "accel"): Case(F, lambda r: r["task"]["path"].update(profile="trapezoid", accel=1.5), "task.path.accel", ("less than 1",)),
    ("PathSpec", "decel"): Case(F, lambda r: r["task"]["path"].update(profile="trapezoid", decel=NAN), "task.path.decel", ("got nan; allowed: a finite number",)),
    ("Pose", "pos"): Case(H, _frame_item(path={**PATH, "start": {"pos": [0.3, INF, 0.9]}}), "tasks.2.path.start.pos", FINITE),
    ("Pose", "rot"): Case(H, task(3, target={"pos": [0, 0, 1], "rot": [[1, 0], [0, 1]]}), "tasks.3.target.rot", ("rot must be a 3×3 matrix",)),
    ("TaskSpec", "name"): Case(F, put("task.name", 5), "task.name", STR),
    ("TaskSpec", "description"): Case(F, put("task.description", {"a": 1}), "task.description", STR),
    ("TaskSpec", "frame"): Case(F, put("task.frame", "hand"), "task.frame", ("hand", "ee"), build=True),
    ("TaskSpec", "track"): Case(F, put("task.track", "sideways"), "task.track", ("sideways", "position")),
    ("TaskSpec", "path"): Case(F, put("task.path", "line"), "task.path", ("must be a mapping with keys type, start, end",)),
    # -- limits: ----------------------------------------------------------------------------------
    ("ComSupportItem", "type"): Case(H, put("limits.0.type", "com_box"), "limits.0.type", ("unknown limit type", "allowed: com_support")),
    ("ComSupportItem", "sites"): Case(H, put("limits.0.sites", "left_foot_c0"), "limits.0.sites", ("valid list",)),
    ("ComSupportItem", "points"): Case(H, lambda r: r["limits"][0].pop("sites") and r["limits"][0].update(points=[[0, NAN], [1, 0], [0, 1]]), "limits.0", ("points.0", "finite")),
    ("ComSupportItem", "frames"): Case(H, lambda r: r["limits"][0].pop("sites") and r["limits"][0].update(frames={}), "limits.0", ("frames needs at least one",)),
    ("ComSupportItem", "margin"): Case(H, put("limits.0.margin", -0.1), "limits.0.margin", ("greater than or equal to 0",)),
    ("ComSupportItem", "body"): Case(H, put("limits.0.body", "nobody"), "limits.0.body", ("nobody", "torso_link"), build=True),
    ("UnknownLimitItem", "type"): Case(H, lambda r: r["limits"][0].pop("type"), "limits.0.type", ("needs a type", "com_support")),
    ("UnknownTaskItem", "type"): Case(H, lambda r: r["tasks"][4].pop("type"), "tasks.4.type", ("needs a type", "allowed: frame")),
    # -- measure: ---------------------------------------------------------------------------------
    ("MeasureSpec", "kind"): Case(H, put("measure.kind", "mass"), "measure.kind", ("'torque', 'acceleration' or 'swing'",)),
    ("MeasureSpec", "weights"): Case(H, put("measure.weights", [-1.0] * 7), "measure.weights", ("positive semidefinite",), build=True),
    ("MeasureSpec", "scale"): Case(H, put("measure.scale", NAN), "measure.scale", ("got nan; allowed: a finite number >= 0",)),
    ("MeasureSpec", "joints"): Case(H, put("measure.joints", ["right_elbow_joint", "right_elbow_joint"]), "measure.joints", ("named twice",), build=True),
    # -- controller: ------------------------------------------------------------------------------
    ("ControllerSpec", "type"): Case(H, put("controller.type", "lqr"), "controller.type", ("'qp', 'gradient_projection' or 'minimum_norm'",)),
    ("ControllerSpec", "cost"): Case(H, put("controller.cost", "hessian"), "controller.cost", ("'gradient', 'gauss_newton' or 'none'",)),
    ("ControllerSpec", "level"): Case(H, put("controller.level", "jerk"), "controller.level", ("'velocity' or 'acceleration'",)),
    ("ControllerSpec", "gain"): Case(H, put("controller.gain", -1.0), "controller.gain", ("greater than or equal to 0",)),
    ("ControllerSpec", "solver"): Case(H, put("controller.solver", "no_such_solver"), "controller.solver", ("not installed or unknown", "allowed (installed): ")),
    ("ControllerSpec", "rate_cap"): Case(F, put("controller.rate_cap", -1.0), "controller.rate_cap", ("number > 0", "null", "none")),
    ("ControllerSpec", "feedback_gain"): Case(H, put("controller.feedback_gain", INF), "controller.feedback_gain", FINITE),
    ("ControllerSpec", "objective"): Case(F, put("controller.objective", "max"), "controller.objective", ("'minimize' or 'maximize'",)),
    ("ControllerSpec", "base_velocity_limit"): Case(H, put("controller.base_velocity_limit", 1.0), "controller.base_velocity_limit", ("must be a mapping with keys linear, angular",)),
    ("BaseVelocitySpec", "linear"): Case(H, put("controller.base_velocity_limit.linear", INF), "controller.base_velocity_limit.linear", FINITE),
    ("BaseVelocitySpec", "angular"): Case(H, put("controller.base_velocity_limit.angular", 0.0), "controller.base_velocity_limit.angular", ("greater than 0",)),
    ("ControllerSpec", "kp"): Case(A, put("controller.kp", NAN), "controller.kp", ("got nan; allowed: a finite number >= 0",)),
    ("ControllerSpec", "kd"): Case(A, put("controller.kd", -1.0), "controller.kd", ("greater than or equal to 0",)),
    ("ControllerSpec", "contact_gain"): Case(A, put("controller.contact_gain", INF), "controller.contact_gain", FINITE),
    ("ControllerSpec", "reg_acceleration"): Case(A, put("controller.reg_acceleration", 0.0), "controller.reg_acceleration", ("greater than 0",)),
    ("ControllerSpec", "reg_force"): Case(A, put("controller.reg_force", NAN), "controller.reg_force", ("got nan; allowed: a finite number > 0",)),
    ("ControllerSpec", "fault_kp"): Case(A, put("controller.fault_kp", -2.0), "controller.fault_kp", ("greater than or equal to 0",)),
    ("ControllerSpec", "fault_kd"): Case(A, put("controller.fault_kd", INF), "controller.fault_kd", FINITE),
    ("ControllerSpec", "lock_time"): Case(A, put("controller.lock_time", 0.0), "controller.lock_time", ("greater than 0",)),
    ("ControllerSpec", "relax_weight"): Case(A, put("controller.relax_weight", NAN), "controller.relax_weight", ("got nan; allowed: a finite number >= 0",)),
    ("ControllerSpec", "contact_relax_weight"): Case(A, put("controller.contact_relax_weight", -1.0), "controller.contact_relax_weight", ("greater than or equal to 0",)),
    ("ControllerSpec", "fault_after_failure"): Case(A, put("controller.fault_after_failure", "sometimes"), "controller.fault_after_failure", ("allowed: true, false",)),
    ("ControllerSpec", "limit_omega"): Case(A, put("controller.limit_omega", -1.0), "controller.limit_omega", ("greater than or equal to 0",)),
    ("ControllerSpec", "limit_margin"): Case(A, put("controller.limit_margin", NAN), "controller.limit_margin", ("got nan; allowed: a finite number >= 0",)),
    ("ControllerSpec", "com_limit_omega"): Case(A, put("controller.com_limit_omega", INF), "controller.com_limit_omega", FINITE),
    # -- plant: -----------------------------------------------------------------------------------
    ("PlantSpec", "type"): Case(H, put("plant", {"type": "gazebo"}), "plant.type", ("'kinematic' or 'mujoco'",)),
    ("PlantSpec", "actuation"): Case(A, put("plant.actuation", "hydraulic"), "plant.actuation", ("'servo' or 'torque'",)),
    ("PlantSpec", "timestep"): Case(A, put("plant.timestep", NAN), "plant.timestep", ("got nan; allowed: a finite number > 0",)),
    ("PlantSpec", "servo"): Case(F, put("plant", {"type": "mujoco", "servo": 50}), "plant.servo", ("must be a mapping with keys kp, kd",)),
    ("PlantSpec", "joint_limits"): Case(F, put("plant", {"type": "mujoco", "joint_limits": "maybe"}), "plant.joint_limits", ("allowed: true, false",)),
    ("PlantSpec", "contact"): Case(A, put("plant.contact", "stiff"), "plant.contact", ("must be a mapping with keys cone, condim",)),
    ("PlantSpec", "fall_height"): Case(A, put("plant.fall_height", -0.1), "plant.fall_height", ("greater than 0",)),
    ("ServoSpec", "kp"): Case(F, put("plant", {"type": "mujoco", "servo": {"kp": NAN}}), "plant.servo.kp", ("kp must be a finite number >= 0 or a list",)),
    ("ServoSpec", "kd"): Case(F, put("plant", {"type": "mujoco", "servo": {"kd": [-1.0, 1.0, 1.0]}}), "plant.servo.kd", ("kd must be a finite number >= 0 or a list",)),
    ("ContactSpec", "cone"): Case(A, put("plant.contact", {"cone": "round"}), "plant.contact.cone", ("'pyramidal', 'elliptic' or 'model'",)),
    ("ContactSpec", "condim"): Case(A, put("plant.contact", {"condim": 2}), "plant.contact.condim", ("1", "3", "4", "6", "'model'")),
    ("ContactSpec", "solref"): Case(A, put("plant.contact", {"solref": [0.004]}), "plant.contact.solref", ("2 finite numbers",)),
    ("ContactSpec", "solimp"): Case(A, put("plant.contact", {"solimp": [0.9, NAN, 0.001]}), "plant.contact.solimp", ("3 or 5 finite numbers",)),
    # -- failures: --------------------------------------------------------------------------------
    ("FailureSpec", "joint"): Case(F, put("failures", [{"joint": "q9", "at": 1.0, "mode": "locked"}]), "failures.0.joint", ("q9", "q1"), build=True),
    ("FailureSpec", "at"): Case(F, put("failures", [{"joint": "q2", "at": -1.0, "mode": "locked"}]), "failures.0.at", ("greater than or equal to 0",)),
    ("FailureSpec", "mode"): Case(F, put("failures", [{"joint": "q2", "at": 1.0, "mode": "broken"}]), "failures.0.mode", ("'free_swinging' or 'locked'",)),
    ("FailureSpec", "damping"): Case(F, put("failures", [{"joint": "q2", "at": 1.0, "mode": "locked", "damping": NAN}]), "failures.0.damping", ("got nan; allowed: a finite number >= 0",)),
    ("FailureSpec", "detect_delay"): Case(F, put("failures", [{"joint": "q2", "at": 1.0, "mode": "locked", "detect_delay": -0.5}]), "failures.0.detect_delay", ("greater than or equal to 0",)),
    ("FailureSpec", "response"): Case(F, put("failures", [{"joint": "q2", "at": 1.0, "mode": "locked", "response": "pray"}]), "failures.0.response", ("'hold', 'brake_then_continue' or 'continue'",)),
    # -- plots: -----------------------------------------------------------------------------------
    ("PlotsSpec", "enabled"): Case(F, put("plots", {"enabled": "maybe"}), "plots.enabled", ("allowed: true, false",)),
    ("PlotsSpec", "against"): Case(F, put("plots", {"against": "w"}), "plots.against", ("'auto', 'x', 'y', 'z', 'distance' or 't'",)),
    ("PlotsSpec", "plane"): Case(F, put("plots", {"plane": "ab"}), "plots.plane", ("'auto', 'xy', 'xz' or 'yz'",)),
    ("PlotsSpec", "snapshots"): Case(F, put("plots", {"snapshots": 100}), "plots.snapshots", ("less than or equal to 60",)),
    ("PlotsSpec", "torque_joint"): Case(F, put("plots", {"torque_joint": "q9"}), "plots.torque_joint", ("q9", "q1"), build=True),
}  # fmt: skip

#: fields with no bad value, each with the reason (reviewed)
NO_BAD_VALUE: dict[tuple[str, str], str] = {}


def test_every_field_has_a_bad_value_case():
    fields = schema_fields()
    missing = sorted(fields - set(CASES) - set(NO_BAD_VALUE))
    assert not missing, f"fields of the run-config schema without a bad-value case in CASES: {missing}"
    stale = sorted((set(CASES) | set(NO_BAD_VALUE)) - fields)
    assert not stale, f"cases for fields that no longer exist: {stale}"


def write(tmp_path: Path, raw: dict, name: str = "bad.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw, sort_keys=False, allow_unicode=True))
    return p


def no_pydantic_text(text: str) -> None:
    assert "validation error" not in text and "pydantic" not in text, text


@pytest.mark.parametrize("key", list(CASES), ids=[f"{m}.{f}" for m, f in CASES])
def test_a_bad_value_is_refused_naming_file_field_and_what_is_allowed(tmp_path, key):
    case = CASES[key]
    raw = _base(case.base)
    case.edit(raw)
    path = write(tmp_path, raw)
    with pytest.raises(ConfigError) as ei:
        cfg = load_config(path)
        if not case.build:
            pytest.fail(f"{key}: accepted when loaded (mark it build=True if only the robot can tell)")
        build(cfg)
    e = ei.value
    assert e.file is not None and Path(e.file).resolve() == path.resolve(), str(e)
    assert e.field == case.field, f"field {e.field!r}, expected {case.field!r}: {e}"
    no_pydantic_text(str(e))
    missing = [w for w in case.says if w not in str(e)]
    assert not missing, f"{missing} not in: {e}"


# -- through the CLI: exit 2, the same message ---------------------------------------------------

CLI_CASES = [("RunConfig", "dt"), ("ServoSpec", "kp"), ("ControllerSpec", "kp"), ("FrameItem", "track")]


@pytest.mark.parametrize("key", CLI_CASES, ids=[f"{m}.{f}" for m, f in CLI_CASES])
def test_cli_run_of_a_bad_value_exits_2_naming_file_and_field(tmp_path, capsys, key):
    from ftqp.cli.main import main

    case = CASES[key]
    raw = _base(case.base)
    case.edit(raw)
    path = write(tmp_path, raw)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert f"field '{case.field}'" in err and "bad.yaml" in err, err
    assert all(w in err for w in case.says), err
    no_pydantic_text(err)
    assert not (tmp_path / "out").exists()


def test_cli_run_of_a_bad_value_in_a_real_process(tmp_path):
    import os
    import subprocess
    import sys

    raw = _base(A)
    raw["plant"]["contact"] = {"solimp": [0.9, NAN, 0.001]}
    path = write(tmp_path, raw)
    r = subprocess.run(
        [sys.executable, "-m", "ftqp.cli.main", "run", str(path), "--out", str(tmp_path / "out"), "--no-progress"],
        capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "500"},
    )  # fmt: skip
    err = " ".join(r.stderr.split())
    assert r.returncode == 2, r.stderr
    assert "field 'plant.contact.solimp': solimp needs 3 or 5 finite numbers" in err, err
    no_pydantic_text(err)
