"""The ``tasks:`` / ``limits:`` schema of a whole-body run config, and building its controller.

.. code-block:: yaml

    robot: robots/humanoid.xml
    initial: {keyframe: stand}            # or {q: [...]} (nq numbers), or {q: {NAME: value, ...}}
    tasks:
      - {type: contact, name: left_foot, frame: left_foot}              # always hard, 6D (pose) or position
      - {type: frame, name: reach, frame: right_hand, hard: true, track: position,
         path: {type: line, start: [...], end: [...], duration: 4}}     # or target: {pos: [...], rot: ...}
      - {type: posture, name: posture, weight: 0.01}                    # soft: weight · ‖J u − v‖²
    limits:
      - {type: com_support, sites: [left_foot_c0, ...], margin: 0.02}
      # or, on a model without sites (a URDF): points in a site's or body's frame
      # - {type: com_support, frames: {left_sole_link: [[0.1, 0.065, 0], ...], ...}, margin: 0.02}
    measure: {kind: torque, weights: identity, joints: [right_shoulder_pitch_joint, ...]}
    controller: {type: qp, solver: daqp, base_velocity_limit: {linear: 1.0, angular: 2.0}}

Task items: ``type`` (``frame``, ``relative_frame``, ``com``, ``posture``, ``joint``, ``contact``),
``name`` (unique), ``hard: true`` or ``weight`` (> 0), ``feedback_gain`` (1/s, default the
controller's; contacts 1/dt) and the type's own fields (the classes below). A wrong item is a
:class:`~ftqp.errors.ConfigError` naming ``tasks.<i>.<field>`` and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import mujoco
import numpy as np
from pydantic import ConfigDict, Discriminator, Field, Tag, field_validator, model_validator

from ftqp.schema import Strict
from ftqp.trajectory.paths import PathSpec, Pose

TASK_TYPE_NAMES = ("frame", "relative_frame", "com", "posture", "joint", "contact")


class _TaskItem(Strict):
    name: str
    hard: bool | None = None
    weight: float | None = Field(default=None, gt=0.0)
    feedback_gain: float | None = Field(default=None, ge=0.0, description="1/s")

    @model_validator(mode="after")
    def _hard_or_weight(self):
        if self.hard and self.weight is not None:
            raise ValueError("give either hard: true or a weight, not both")
        if not self.hard and self.weight is None:
            raise ValueError("a task needs hard: true or a weight > 0 (a soft task)")
        if self.weight is not None and not math.isfinite(self.weight):
            raise ValueError("weight must be a finite number > 0")
        return self


class FrameItem(_TaskItem):
    type: Literal["frame"]
    frame: str
    track: str | list[str] = "position"
    path: PathSpec | None = None
    target: Pose | None = None

    @model_validator(mode="after")
    def _one(self):
        if self.path is not None and self.target is not None:
            raise ValueError("give a path or a target, not both (neither: hold the start pose)")
        return self


class RelativeFrameItem(_TaskItem):
    type: Literal["relative_frame"]
    frame: str
    relative_to: str
    track: str | list[str] = "position"
    target: Pose | None = None


class ComItem(_TaskItem):
    type: Literal["com"]
    axes: list[Literal["x", "y", "z"]] = Field(default_factory=lambda: ["x", "y"])
    target: list[float] | None = None
    body: str | None = None


class PostureItem(_TaskItem):
    type: Literal["posture"]
    target: list[float] | None = None
    keyframe: str | None = None

    @model_validator(mode="after")
    def _one(self):
        if self.target is not None and self.keyframe is not None:
            raise ValueError("give a target (nq numbers) or a keyframe, not both (neither: the initial configuration)")
        return self


class JointItem(_TaskItem):
    type: Literal["joint"]
    joints: list[str] = Field(min_length=1)
    targets: list[float] | None = None


class ContactItem(_TaskItem):
    type: Literal["contact"]
    frame: str
    track: Literal["pose", "position"] = "pose"
    hard: bool | None = True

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


#: a point in a frame's coordinates, m
FramePoint = Annotated[list[float], Field(min_length=3, max_length=3)]


class ComSupportItem(Strict):
    """The support polygon of ``com_support``, exactly one of: ``sites`` (site names: their
    world positions), ``points`` (world [x, y] pairs) or ``frames`` (``{FRAME: [[x, y, z], ...]}``:
    points in the coordinates of a site or body, e.g. the corners of a sole on a URDF model, which
    has no sites); sites and frame points are placed at the start (the contacts then hold them)."""

    type: Literal["com_support"]
    sites: list[str] | None = None
    points: list[list[float]] | None = None
    frames: dict[str, list[FramePoint]] | None = None
    margin: float = Field(default=0.0, ge=0.0, description="m")
    body: str | None = None

    @model_validator(mode="after")
    def _one(self):
        if sum(x is not None for x in (self.sites, self.points, self.frames)) != 1:
            raise ValueError(
                "give exactly one of sites (site names), points ([[x, y], ...], world) or frames "
                "({FRAME: [[x, y, z], ...]}, points in a site's or body's frame)"
            )
        if self.points is not None:
            bad = [k for k, p in enumerate(self.points) if len(p) != 2 or not all(math.isfinite(v) for v in p)]
            if bad:
                raise ValueError(
                    f"points.{bad[0]}: each point is [x, y], two finite numbers (m, world), got {self.points[bad[0]]}"
                )
        if self.frames is not None:
            if not self.frames:
                raise ValueError("frames needs at least one FRAME: [[x, y, z], ...]")
            for name, pts in self.frames.items():
                if not pts:
                    raise ValueError(f"frames.{name}: give at least one point [x, y, z]")
                if not all(math.isfinite(v) for p in pts for v in p):
                    raise ValueError(f"frames.{name}: the points must be finite numbers (m)")
        return self


LIMIT_TYPE_NAMES = ("com_support",)


class UnknownLimitItem(Strict):
    model_config = ConfigDict(extra="ignore")  # as UnknownTaskItem
    type: Any = Field(default=None, validate_default=True)

    @field_validator("type")
    @classmethod
    def _bad(cls, v):
        if v is None:
            raise ValueError(f"a limit item needs a type; allowed: {', '.join(LIMIT_TYPE_NAMES)}")
        raise ValueError(f"unknown limit type {v!r}; allowed: {', '.join(LIMIT_TYPE_NAMES)}")


def _limit_tag(v: Any) -> str:
    t = v.get("type") if isinstance(v, dict) else getattr(v, "type", None)
    return "ComSupportItem" if t == "com_support" else "UnknownLimitItem"


# tagged by model name, as TaskItem, so that an error's field reads limits.<i>.<key>
LimitItem = Annotated[
    Annotated[ComSupportItem, Tag("ComSupportItem")] | Annotated[UnknownLimitItem, Tag("UnknownLimitItem")],
    Discriminator(_limit_tag),
]


class BaseVelocitySpec(Strict):
    """``base_velocity_limit: {linear: m/s, angular: rad/s}`` in the base frame (a box on u)."""

    linear: float = Field(gt=0.0)
    angular: float = Field(gt=0.0)

    @field_validator("linear", "angular")
    @classmethod
    def _finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError("must be a finite number > 0 (leave base_velocity_limit out for no limit)")
        return v


# -- building ---------------------------------------------------------------------------------


@dataclass(eq=False)
class WholeBodySetup:
    """Everything a ``tasks:`` run needs (the whole-body counterpart of ``config.Setup``)."""

    config: Any
    robot: Any  #: ftqp.Robot or mujoco.MjModel
    controller: Any  #: ftqp.control.wholebody.WholeBodyController
    q0: np.ndarray
    params: Any
    terms: list
    initial: dict = field(default_factory=dict)
    rate_caps: np.ndarray | None = None
    rate_cap_source: str = "none"
    horizon: float | None = None

    @property
    def wb(self):
        return self.controller.wb


def _err(cfg, msg: str, fld: str):
    from ftqp.errors import ConfigError

    return ConfigError(msg, file=cfg.source, field=fld)


def _load_model(cfg):
    """The config's robot, an :class:`ftqp.Robot` (free and ball joints included); a ``robot.base``
    that cannot be honoured (e.g. ``floating`` on a model whose keyframes have no base coordinates)
    is a :class:`~ftqp.errors.ConfigError` naming ``robot.base``, never silently dropped."""
    from ftqp.experiment.config import load_config_robot

    return load_config_robot(cfg)


def _weights(cfg, robot, wb, spec, i: int, many: bool):
    """W of one measure term on its joints (``joints`` None: every hinge/slide joint)."""
    from ftqp.errors import InputError
    from ftqp.measures.weights import weights_matrix

    where = f"measure.{i}" if many else "measure"
    joints = spec.joints if spec.joints is not None else wb.joint_names
    if spec.joints is not None:
        twice = sorted({j for j in joints if joints.count(j) > 1})
        if not joints or twice:
            what = f"named twice: {', '.join(twice)}" if twice else "an empty list"
            raise _err(
                cfg,
                f"joints is {what}; give each measured hinge/slide joint once (leave joints out: all of them)",
                f"{where}.joints",
            )
    for j in joints:
        if j not in wb.joint_names:
            raise _err(cfg, f"unknown joint '{j}'; hinge/slide joints: {', '.join(wb.joint_names)}", f"{where}.joints")
    n = len(joints)
    if spec.joints is None and not isinstance(robot, mujoco.MjModel) and wb.nq == wb.nv == robot.nq:
        try:  # a fixed arm: exactly the W of a task: config
            return weights_matrix(robot, spec.weights, spec.kind)
        except InputError as exc:
            raise _err(cfg, str(exc), f"{where}.weights") from None
    w = spec.weights
    if w == "identity":
        return np.eye(n)
    if w == "normalized":
        return _sampled_normalized(wb, joints, spec.kind)
    arr = np.asarray(w, dtype=float) if isinstance(w, list) else None
    if arr is not None and arr.shape == (n,):
        return np.diag(arr)
    if arr is not None and arr.shape == (n, n):
        return arr
    raise _err(
        cfg,
        f"weights on {n} joints: normalized, identity, {n} numbers (a diagonal) or an {n}×{n} matrix",
        f"{where}.weights",
    )


def _sampled_normalized(wb, joints, kind: str, samples: int = 512, seed: int = 0) -> np.ndarray:
    """diag(1 / max|k_i|²) with max over a seeded sample of the hinge/slide joints in their ranges
    (unlimited ones in [−π, π]), the base at the neutral pose: the normalised weights of (46) on a
    joint subset (a sampled maximum, not the arm's multi-start search)."""
    from ftqp.measures.general import GeneralModel

    gm = GeneralModel(wb.model, list(joints))
    out = gm.empty()
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(wb.lower), wb.lower, -np.pi)
    hi = np.where(np.isfinite(wb.upper), wb.upper, np.pi)
    q = wb.neutral()
    best = np.zeros(len(joints))
    for _ in range(samples):
        q[wb.joint_qpos] = rng.uniform(lo, hi)
        gm.compute(q, out)
        best = np.maximum(best, np.abs(out.measure(kind)[0]))
    best[best <= 0] = 1.0
    return np.diag(1.0 / best**2)


def _no_frame(wb, name: str) -> str:
    """The message for a frame name that is neither a site nor a body of the model."""
    import difflib

    m = wb.model
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, k) for k in range(m.nsite)]
    names += [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, k) for k in range(1, m.nbody)]
    names = [n for n in names if n]
    close = difflib.get_close_matches(name, names, n=3)
    return (
        f"no site or body named '{name}'"
        + (f"; close: {', '.join(close)}" if close else "")
        + f"; sites and bodies: {', '.join(names)}"
    )


def check_task_names(cfg, wb) -> None:
    """Every name a task item gives (frames, bodies, joints) and the sizes of its targets exist in
    the model: a :class:`~ftqp.errors.ConfigError` naming ``tasks.<i>.<field>`` and what is allowed."""
    from ftqp.errors import InputError
    from ftqp.model.kinematics import parse_axes

    for i, it in enumerate(cfg.tasks):
        for fld in ("frame", "relative_to"):
            name = getattr(it, fld, None)
            if name is not None:
                try:
                    wb.frame(name)
                except InputError:
                    raise _err(cfg, _no_frame(wb, name), f"tasks.{i}.{fld}") from None
        if it.type == "com" and it.body is not None:
            if mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_BODY, it.body) < 0:
                bodies = [mujoco.mj_id2name(wb.model, mujoco.mjtObj.mjOBJ_BODY, k) for k in range(1, wb.model.nbody)]
                raise _err(
                    cfg, f"no body named '{it.body}'; bodies: {', '.join(b for b in bodies if b)}", f"tasks.{i}.body"
                )
        if it.type == "joint":
            for j in it.joints:
                if j not in wb.joint_names:
                    raise _err(
                        cfg,
                        f"unknown joint '{j}'; hinge/slide joints: {', '.join(wb.joint_names)}",
                        f"tasks.{i}.joints",
                    )
        if it.type == "posture" and it.target is not None and len(it.target) != wb.nq:
            raise _err(
                cfg,
                f"target needs nq = {wb.nq} numbers ({', '.join(wb.qpos_names)}), got {len(it.target)}",
                f"tasks.{i}.target",
            )
        if it.type == "frame" and it.target is not None and it.target.rot is None:
            if np.any(parse_axes(it.track) >= 3):
                raise _err(
                    cfg, f"track {it.track!r} has rotation axes: the target needs rot (a rotation)", f"tasks.{i}.target"
                )


def build_tasks(cfg) -> list:
    """Task objects of a config's ``tasks:`` list."""
    from ftqp.control.tasks import make_task
    from ftqp.errors import InputError
    from ftqp.model.kinematics import parse_axes
    from ftqp.trajectory.paths import check_rotation, path_from_spec

    out = []
    for i, it in enumerate(cfg.tasks):
        kw: dict[str, Any] = {"name": it.name, "gain": it.feedback_gain}
        if it.type != "contact":
            kw["hard"] = bool(it.hard)
            kw["weight"] = it.weight
        if it.type in ("frame", "relative_frame"):
            try:
                parse_axes(it.track)
            except Exception as exc:
                raise _err(cfg, str(exc).split(": ", 1)[-1], f"tasks.{i}.track") from None
            kw.update(frame=it.frame, track=it.track)
            if it.target is not None:
                rot = None if it.target.rot is None else check_rotation(it.target.rot)
                kw["target"] = (np.asarray(it.target.pos, dtype=float), rot)
            if it.type == "frame" and it.path is not None:
                kw["path"] = path_from_spec(it.path)
            if it.type == "relative_frame":
                kw["relative_to"] = it.relative_to
        elif it.type == "contact":
            kw.update(frame=it.frame, track=it.track)
        elif it.type == "com":
            kw.update(axes=list(it.axes), target=it.target, body=it.body)
        elif it.type == "posture":
            kw["target"] = it.target
        elif it.type == "joint":
            kw.update(joints=it.joints, targets=it.targets)
        try:
            out.append(make_task(it.type, **kw))
        except InputError as exc:
            raise _err(cfg, str(exc), f"tasks.{i}") from None
    return out


#: config fields an arm run uses and a ``tasks:`` run does not: (field, why); given, they are refused
_ARM_ONLY = {
    "singular_threshold": "a tasks: run has no start check of one task Jacobian (the verdict judges every hard task)",
    "initial.samples": "it applies to initial: {search: ...}; a tasks: run starts from a keyframe or a given q",
    "initial.margin": "it applies to initial: {search: ...}; a tasks: run starts from a keyframe or a given q",
    "plots.against": "a tasks: run plots against time",
    "plots.plane": "a tasks: run draws no arm snapshots",
    "plots.snapshots": "a tasks: run draws no arm snapshots",
    "plots.torque_joint": "a tasks: run draws no torque plot",
}


def check_unused(cfg) -> None:
    """A field given in a ``tasks:`` config that such a run does not use (a value other than its
    default: a config written back in full, as ``ftqp bench compare`` does, still loads) is a
    :class:`~ftqp.errors.ConfigError` (never silently ignored)."""
    for fld, why in _ARM_ONLY.items():
        head, _, tail = fld.partition(".")
        obj, key = (cfg, head) if not tail else (getattr(cfg, head), tail)
        if getattr(obj, key) != type(obj).model_fields[key].default:  # given, other than its default
            allowed = "; under plots: only enabled" if head == "plots" else ""
            raise _err(cfg, f"has no effect on a tasks: (whole-body) run: {why}; leave it out{allowed}", fld)


def build_wholebody(cfg) -> WholeBodySetup:
    """Robot, tasks, limits, measure terms, controller and q(0) of a ``tasks:`` config."""
    from ftqp.control.limits import ComSupport
    from ftqp.control.state import WholeBodyModel
    from ftqp.control.wholebody import WholeBodyController, WholeBodyMeasure, WholeBodyParams
    from ftqp.errors import ConfigError, FtqpError, InputError
    from ftqp.experiment.config import initial_q
    from ftqp.measures.general import check_contacts

    check_unused(cfg)
    robot = _load_model(cfg)
    wb = WholeBodyModel(robot, name=cfg.name)
    tasks = build_tasks(cfg)
    check_task_names(cfg, wb)
    many = isinstance(cfg.measure, list)
    terms = [
        WholeBodyMeasure(
            m.kind, _weights(cfg, robot, wb, m, i, many), None if m.joints is None else tuple(m.joints), m.scale
        )
        for i, m in enumerate(cfg.terms)
    ]
    contacts = [t.frame for t in tasks if t.is_contact]
    for i, m in enumerate(cfg.terms):  # no measured joint may carry a contact (math.md, general dofs §7)
        try:
            check_contacts(wb.model, m.joints, contacts)
        except InputError as exc:
            raise _err(cfg, str(exc), f"measure.{i}.joints" if many else "measure.joints") from None
    limits = []
    for i, li in enumerate(cfg.limits):
        for name in li.sites or []:
            if mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_SITE, name) < 0:
                sites = [mujoco.mj_id2name(wb.model, mujoco.mjtObj.mjOBJ_SITE, k) for k in range(wb.model.nsite)]
                raise _err(cfg, f"no site named '{name}'; sites: {', '.join(sites) or 'none'}", f"limits.{i}.sites")
        for name in li.frames or {}:
            try:
                wb.frame(name)
            except InputError:
                raise _err(cfg, _no_frame(wb, name), f"limits.{i}.frames.{name}") from None
        if li.body is not None and mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_BODY, li.body) < 0:
            bodies = [mujoco.mj_id2name(wb.model, mujoco.mjtObj.mjOBJ_BODY, k) for k in range(1, wb.model.nbody)]
            raise _err(
                cfg, f"no body named '{li.body}'; bodies: {', '.join(b for b in bodies if b)}", f"limits.{i}.body"
            )
        limits.append(ComSupport(sites=li.sites, points=li.points, frames=li.frames, margin=li.margin, body=li.body))
    c = cfg.controller
    if c.base_velocity_limit is not None and wb.free_dof < 0:
        raise _err(
            cfg,
            f"the robot '{wb.name}' has no floating base (free joint) to limit; allowed: base_velocity_limit on a "
            "floating-base robot (an MJCF free joint, or robot: {path, base: floating}), or leave it out",
            "controller.base_velocity_limit",
        )
    if c.type == "gradient_projection":
        raise ConfigError(
            f"gradient_projection needs a single hard task (the task: key); this config has a tasks list of "
            f"{len(cfg.tasks)}; allowed with tasks: qp, minimum_norm",
            file=cfg.source,
            field="controller.type",
        )
    if c.rate_cap == "none":
        cap, src = None, "none"
    elif c.rate_cap is not None:
        cap, src = float(c.rate_cap), "config"
    elif np.any(np.isfinite(wb.velocity_limit)):
        cap, src = tuple(float(v) for v in wb.velocity_limit), "model"
    else:
        cap, src = None, "unknown"
    bvl = None if c.base_velocity_limit is None else (c.base_velocity_limit.linear, c.base_velocity_limit.angular)
    params = WholeBodyParams(
        type=c.type, cost=c.cost, gain=c.gain, solver=c.solver, rate_cap=cap, feedback_gain=c.feedback_gain,
        objective=c.objective, dt=cfg.dt, damping=cfg.damping, base_velocity_limit=bvl,
    )  # fmt: skip
    spec = cfg.initial
    if spec.keyframe is not None:
        try:
            q0 = wb.keyframe(spec.keyframe)
        except InputError as exc:
            raise _err(cfg, str(exc), "initial.keyframe") from None
        how = {"method": "keyframe", "keyframe": spec.keyframe}
    elif spec.q is not None:
        q0 = initial_q(cfg, wb.qpos_names, wb.neutral())
        if q0.shape != (wb.nq,):
            raise _err(cfg, f"q must have nq = {wb.nq} entries ({', '.join(wb.qpos_names)})", "initial.q")
        if wb.robot is not None:
            try:
                wb.robot.check_q(q0, "the start")
            except InputError as exc:
                raise _err(cfg, str(exc), "initial.q") from None
        how = {"method": "given"}
    else:
        raise _err(cfg, "a tasks: config starts from initial: {keyframe: NAME} or {q: [...]}", "initial")
    bad = [
        f"{n} = {q0[a]:.6g} not in [{lo:.6g}, {hi:.6g}]"
        for n, a, lo, hi in zip(wb.joint_names, wb.joint_qpos, wb.lower, wb.upper, strict=True)
        if not (lo - 1e-9 <= q0[a] <= hi + 1e-9)
    ]
    if bad:
        raise _err(cfg, f"the start is outside the joint limits: {'; '.join(bad)}", "initial")
    wb.kinematics(q0)
    for i, lim in enumerate(limits):  # the support polygon at the start: at least 3 points, not collinear
        try:
            lim.bind(wb, cfg.dt)
            lim.reset(q0)
        except InputError as exc:
            raise _err(cfg, str(exc), f"limits.{i}") from None
        inside = lim.inside_margin()  # the start check: a CoM outside the shrunk polygon has no step
        if inside < -1e-9:
            room = inside + lim.margin
            where = f"{room:.3g} m inside the polygon itself" if room >= 0 else f"{-room:.3g} m outside the polygon"
            raise _err(
                cfg,
                f"the start's CoM ground projection is {-inside:.3g} m outside the support polygon shrunk by the "
                f"margin {lim.margin:g} m ({where}): no step could keep it inside; allowed: "
                + (f"a margin ≤ {room:.3g} m, or " if room >= 0 else "")
                + "a start with the CoM over the support",
                f"limits.{i}.margin" if room >= 0 else "initial",
            )
    for i, it in enumerate(cfg.tasks):
        if it.type == "posture" and it.keyframe is not None:
            try:
                tasks[i].target = wb.keyframe(it.keyframe)
            except InputError as exc:
                raise _err(cfg, str(exc), f"tasks.{i}.keyframe") from None
    try:
        ctrl = WholeBodyController(wb, tasks, terms, params, limits)
        ctrl.reset(q0)
    except (InputError, ConfigError) as exc:
        raise _err(cfg, str(exc), getattr(exc, "field", None) or "tasks") from None
    except FtqpError as exc:
        raise _err(cfg, str(exc), "controller") from None
    durations = [t.path.duration for t in tasks if getattr(t, "path", None) is not None]
    caps = None if cap is None else np.array(ctrl.caps)
    return WholeBodySetup(cfg, robot, ctrl, q0, params, terms, how, caps, src, max(durations) if durations else None)


__all__ = [
    "TASK_TYPE_NAMES",
    "BaseVelocitySpec",
    "ComSupportItem",
    "LimitItem",
    "TaskItem",
    "WholeBodySetup",
    "build_tasks",
    "build_wholebody",
    "check_task_names",
    "check_unused",
]
