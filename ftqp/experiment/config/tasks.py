"""``tasks:`` of a run config: hard and soft tasks (one item each), and the ``task:`` form.

.. code-block:: yaml

    tasks:
      - {type: contact, name: left_foot, frame: left_foot}              # always hard, 6D (pose) or position
      - {type: frame, name: reach, frame: right_hand, hard: true, track: position,
         path: {type: line, start: [...], end: [...], duration: 4}}     # or target: {pos: [...], rot: ...}
      - {type: posture, name: posture, weight: 0.01}                    # soft: weight · ‖J u − v‖²

Items: ``type`` (``frame``, ``relative_frame``, ``com``, ``posture``, ``joint``, ``contact``),
``name`` (unique), ``hard: true`` or ``weight`` (> 0), ``feedback_gain`` (1/s, default the
controller's; contacts 1/dt) and the type's own fields (the classes below).

**The ``task:`` form** (a task file or an inline mapping: ``frame``, ``track``, ``path``, see
:mod:`ftqp.trajectory.paths`) is one hard frame task: :func:`task_item` turns it into the item
``{type: frame, name: task, hard: true, frame, track, path}`` when the config is parsed, and
nothing after the parse knows the difference.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Discriminator, Field, Tag, field_validator, model_validator

from ftqp.schema import Strict, finite_validator
from ftqp.trajectory.paths import PathSpec, Pose, TaskSpec, check_track

TASK_TYPE_NAMES = ("frame", "relative_frame", "com", "posture", "joint", "contact")

#: the name of the one task of a ``task:`` config
TASK_NAME = "task"


def _finite(values, what: str) -> None:
    if values is not None and not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} must be finite numbers, got {list(values)}")


class _TaskItem(Strict):
    """The fields every task item has (each ``tasks:`` item below adds its type's own)."""

    #: the task's name, unique in the config (the summary's and the CSV's task columns)
    name: str
    #: true: an equality row of the QP (scaled, never violated, when infeasible)
    hard: bool | None = None
    #: > 0: a soft task, the least-squares term weight · ‖J v − v_cmd‖²
    weight: float | None = Field(default=None, gt=0.0)
    feedback_gain: float | None = Field(default=None, ge=0.0, description="1/s")
    #: acceleration level: K_p (1/s²) and K_d (1/s; default 2√K_p) of the task's PD reference
    kp: float | None = Field(default=None, ge=0.0, description="1/s², acceleration level")
    kd: float | None = Field(default=None, ge=0.0, description="1/s, acceleration level")

    _gains_finite = finite_validator("kp", "kd", message="must be a finite number >= 0")

    @model_validator(mode="after")
    def _hard_or_weight(self):
        if self.hard and self.weight is not None:
            raise ValueError("give either hard: true or a weight, not both")
        if not self.hard and self.weight is None:
            raise ValueError("a task needs hard: true or a weight > 0 (a soft task)")
        if self.weight is not None and not math.isfinite(self.weight):
            raise ValueError("weight must be a finite number > 0")
        if self.feedback_gain is not None and not math.isfinite(self.feedback_gain):
            raise ValueError("feedback_gain must be a finite number >= 0 (1/s)")
        return self


class FrameItem(_TaskItem):
    #: ``frame``: a site or body follows a path or holds a target
    type: Literal["frame"]
    #: a site or body; None: the robot's end effector (its default frame)
    frame: str | None
    #: tracked axes: ``position``, ``pose`` or a list of ``x, y, z, rx, ry, rz``
    track: str | list[str] = "position"
    path: PathSpec | None = None
    target: Pose | None = None

    @field_validator("track")
    @classmethod
    def _track(cls, v: str | list[str]) -> str | list[str]:
        return check_track(v)

    @model_validator(mode="after")
    def _one(self):
        if self.path is not None and self.target is not None:
            raise ValueError("give a path or a target, not both (neither: hold the start pose)")
        return self


class RelativeFrameItem(_TaskItem):
    #: ``relative_frame``: the pose of one frame relative to another (bimanual)
    type: Literal["relative_frame"]
    #: the site or body whose relative pose is tracked
    frame: str
    #: the site or body it is measured in
    relative_to: str
    #: tracked axes of the relative pose: ``position``, ``pose`` or a list of ``x, y, z, rx, ry, rz``
    track: str | list[str] = "position"
    #: the relative pose to reach (None: the one at the start)
    target: Pose | None = None

    @field_validator("track")
    @classmethod
    def _track(cls, v: str | list[str]) -> str | list[str]:
        return check_track(v)


class ComItem(_TaskItem):
    #: ``com``: the centre of mass on chosen world axes
    type: Literal["com"]
    #: world axes of the CoM that are tracked (distinct entries of x, y, z)
    axes: list[Literal["x", "y", "z"]] = Field(default_factory=lambda: ["x", "y"])
    #: m, one number per axis (None: the CoM at the start)
    target: list[float] | None = None
    #: the body whose subtree's CoM is tracked (None: the whole robot)
    body: str | None = None

    @model_validator(mode="after")
    def _targets(self):
        _finite(self.target, "target")
        return self


class PostureItem(_TaskItem):
    #: ``posture``: every joint towards a configuration (joint-space error along mj_differentiatePos)
    type: Literal["posture"]
    #: nq numbers, MuJoCo's qpos layout (None, and no keyframe: the initial configuration)
    target: list[float] | None = None
    #: a keyframe of the MJCF model as the target
    keyframe: str | None = None

    @model_validator(mode="after")
    def _one(self):
        if self.target is not None and self.keyframe is not None:
            raise ValueError("give a target (nq numbers) or a keyframe, not both (neither: the initial configuration)")
        _finite(self.target, "target")
        return self


class JointItem(_TaskItem):
    #: ``joint``: some hinge/slide joints towards targets
    type: Literal["joint"]
    #: hinge or slide joint names
    joints: list[str] = Field(min_length=1)
    #: rad (m), one per joint (None: their initial values)
    targets: list[float] | None = None

    @model_validator(mode="after")
    def _targets(self):
        _finite(self.targets, "targets")
        return self


#: fields of a contact item that only the acceleration level reads
CONTACT_ACCELERATION_ONLY = ("points", "sites", "mu", "f_min", "faces", "kd")


class ContactItem(_TaskItem):
    """A contact; at the acceleration level also its force points (``points`` [[x, y, z], …] in
    the frame, or ``sites``; neither: the lowest face of the body's collision box), friction ``mu``
    (default: the geom's), least normal force ``f_min`` (N, default 1), pyramid ``faces`` (≥ 4,
    default 4) and ``kd``, the drift gain K_c (1/s; default ``controller.contact_gain``)."""

    #: ``contact``: a frame held where it starts
    type: Literal["contact"]
    #: the site or body held fixed
    frame: str
    #: ``pose`` (6D) or ``position`` (3D)
    track: Literal["pose", "position"] = "pose"
    #: a contact is always hard (``hard: false`` and ``weight`` are refused)
    hard: bool | None = True
    #: acceleration level: force points [x, y, z] in the frame, m (None, and no sites: the lowest face of the
    #: body's collision box)
    points: list[list[float]] | None = None
    #: acceleration level: sites as force points (instead of points)
    sites: list[str] | None = None
    #: acceleration level: friction coefficient (None: the geom's)
    mu: float | None = Field(default=None, gt=0.0)
    f_min: float | None = Field(default=None, ge=0.0, description="N")
    #: acceleration level: faces of the friction pyramid (None: 4)
    faces: int | None = Field(default=None, ge=4)

    _contact_finite = finite_validator("mu", "f_min", message="must be a finite number")

    @field_validator("points")
    @classmethod
    def _points(cls, v):
        if v is None:
            return v
        if not v:
            raise ValueError("a contact needs at least one point [x, y, z] (m, in its frame); got none")
        for p in v:
            if len(p) != 3 or not all(math.isfinite(x) for x in p):
                raise ValueError(f"each point is 3 finite numbers [x, y, z] (m, in the contact's frame), got {p}")
        return v

    @field_validator("sites")
    @classmethod
    def _sites(cls, v):
        if v is not None and not v:
            raise ValueError("sites names no site (an empty list); give site names, or leave sites out")
        return v

    @model_validator(mode="after")
    def _points_or_sites(self):
        if self.points is not None and self.sites is not None:
            raise ValueError("give points or sites, not both")
        if self.kp is not None:
            raise ValueError("a contact has no kp (its points do not move): leave kp out; kd is its drift gain")
        return self

    @model_validator(mode="before")
    @classmethod
    def _always_hard(cls, v: Any) -> Any:
        if isinstance(v, dict):
            if v.get("hard") is False or v.get("weight") is not None:
                raise ValueError("a contact is always hard: leave out hard: false and weight")
        return v


class UnknownTaskItem(Strict):
    # only the type is wrong (or missing): the item's other keys are not reported as unknown
    model_config = ConfigDict(extra="ignore")
    type: Any = Field(default=None, validate_default=True)

    @field_validator("type")
    @classmethod
    def _bad(cls, v):
        if v is None:
            raise ValueError(f"a task item needs a type; allowed: {', '.join(TASK_TYPE_NAMES)}")
        if v == "mink":  # a Python-API feature: mink tasks are Python objects
            raise ValueError(
                "mink tasks have no YAML form: in Python, add ftqp.integrations.mink.MinkTask(task, weight) to a "
                f"WholeBodyController's tasks; allowed here: {', '.join(TASK_TYPE_NAMES)}"
            )
        raise ValueError(f"unknown task type {v!r}; allowed: {', '.join(TASK_TYPE_NAMES)}")


_ITEMS = {
    "frame": FrameItem,
    "relative_frame": RelativeFrameItem,
    "com": ComItem,
    "posture": PostureItem,
    "joint": JointItem,
    "contact": ContactItem,
}


def _task_tag(v: Any) -> str:
    t = v.get("type") if isinstance(v, dict) else getattr(v, "type", None)
    return _ITEMS[t].__name__ if t in _ITEMS else "UnknownTaskItem"


TaskItem = Annotated[
    Annotated[FrameItem, Tag("FrameItem")]
    | Annotated[RelativeFrameItem, Tag("RelativeFrameItem")]
    | Annotated[ComItem, Tag("ComItem")]
    | Annotated[PostureItem, Tag("PostureItem")]
    | Annotated[JointItem, Tag("JointItem")]
    | Annotated[ContactItem, Tag("ContactItem")]
    | Annotated[UnknownTaskItem, Tag("UnknownTaskItem")],
    Discriminator(_task_tag),
]


def task_item(spec: TaskSpec) -> FrameItem:
    """The ``tasks:`` item of a ``task:`` (a :class:`~ftqp.trajectory.paths.TaskSpec`): one hard
    frame task named :data:`TASK_NAME` following the task's path."""
    return FrameItem(type="frame", name=TASK_NAME, hard=True, frame=spec.frame, track=spec.track, path=spec.path)


__all__ = [
    "CONTACT_ACCELERATION_ONLY",
    "TASK_NAME",
    "TASK_TYPE_NAMES",
    "ComItem",
    "ContactItem",
    "FrameItem",
    "JointItem",
    "PostureItem",
    "RelativeFrameItem",
    "TaskItem",
    "task_item",
]
