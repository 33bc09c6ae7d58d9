"""Run configurations (YAML): robot, task, measure, controller and start, validated on load.

.. code-block:: yaml

    robot: robots/planar3.yaml              # paths are relative to this file
    # or: robot: {path: arm.urdf, compiler: {balanceinertia: true}, base: fixed}   (RobotSpec)
    task: ../tasks/horizontal_line.yaml     # or the task itself, inline (a mapping)
    dt: 0.01                                # control period, s
    initial: {search: best}                 # {q: [...]} | {search: best} | {search: worst}
    measure: {kind: torque, weights: normalized}   # or a list of {kind, weights, scale}
    controller: {type: qp, cost: gradient, gain: 1.0, solver: daqp, rate_cap: null,
                 feedback_gain: 10.0, objective: minimize}
    tolerance: 0.01                         # m (position axes) and rad (rotation axes)
    singular_threshold: 1.0e-3              # least σ_min of the task Jacobian at the start
    # optional: name, description, paper (what the paper reports), horizon (s, default: the
    # path duration), damping (λ of gauss_newton), plots (see PlotsSpec)

``rate_cap``: absent or ``null`` — the model's joint velocity limits
(:attr:`ftqp.model.robot.Robot.velocity_limit`; when the model gives none, the run is uncapped, a warning
says so and the verdict records it); ``none`` (the word) — no caps, on purpose; a number —
every joint capped at it (rad/s, m/s; for ``gradient_projection`` a cap on ‖q̇‖, the paper's Fig. 8).

Before the first step :func:`build` checks the start: within the joint limits, on the path
(task error at t = 0 within ``tolerance``, else a :class:`ConfigError` naming the distance), and
not singular for the task (σ_min of the task Jacobian ≥ ``singular_threshold``, else the verdict
fails with that reason; the run still goes ahead, to show what happens). A task with more tracked
axes than the robot has joints is refused.

``initial: {search: best}`` takes, among the configurations that put the end effector on the
path's start pose (IK from ``samples`` seeded starts; with one degree of redundancy, the whole
self-motion traced through each of them), the one
with the lowest criterion f = Σ scale·kᵀWk; ``worst`` the highest. Best and worst refer to f
itself, whatever the controller's objective.
"""

from __future__ import annotations

import difflib
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Discriminator, Field, PrivateAttr, Tag, ValidationError, field_validator, model_validator

from ftqp.errors import ConfigError, FtqpError, InputError, InvalidFrame
from ftqp.experiment.shipped import resolve_config
from ftqp.experiment.wholebody_config import BaseVelocitySpec, LimitItem, TaskItem
from ftqp.measures.weights import criterion_values
from ftqp.model.kinematics import FrameTask
from ftqp.model.robot import ERD_PREFIX, FloatingBase, Robot, example_robot_data_urdf, load_robot
from ftqp.schema import Strict, config_error, finite_validator, read_yaml
from ftqp.trajectory.paths import Path3, TaskSpec, load_task, parse_task, path_from_spec

log = logging.getLogger("ftqp.experiment.config")


def installed_solvers() -> list[str]:
    """QP solvers ftqp can use here (ftqp's own registry when present, else qpsolvers')."""
    try:
        from ftqp.solvers import available_solvers
    except ImportError:  # pragma: no cover - the registry ships with ftqp
        import qpsolvers

        return sorted(qpsolvers.available_solvers)
    return list(available_solvers())


class MeasureSpec(Strict):
    """One term scale·kᵀWk of the criterion; ``weights`` as :func:`ftqp.measures.weights.weights_matrix`."""

    kind: Literal["torque", "acceleration", "swing"]
    weights: Any = "normalized"
    scale: float = Field(default=1.0, ge=0.0)
    #: hinge/slide joints measured (a ``tasks:`` config; default: all of them)
    joints: list[str] | None = None

    _scale = finite_validator("scale", message="scale must be a finite number >= 0")


class InitialSpec(Strict):
    """Start configuration: given (``q``) or searched over the self-motion at the start pose."""

    #: nq numbers (MuJoCo's qpos layout), or a mapping by coordinate name (``Robot.qpos_names``:
    #: joint names, ``floating_base_x`` … ``_qz``) whose missing entries keep the model's reference
    #: configuration (qpos0: hinges at 0, the floating base where the root stands in the file);
    #: the named form suits a URDF, which has no keyframe (configs/talos_reach.yaml)
    q: list[float] | dict[str, float] | None = None
    search: Literal["best", "worst"] | None = None
    #: a keyframe of the MJCF model (``tasks:`` configs): ``initial: {keyframe: stand}``
    keyframe: str | None = None
    #: seeded IK starts at the start pose; with one degree of redundancy the self-motion is then
    #: traced through every distinct solution (each branch once), else the solutions are used
    samples: int = Field(default=50, ge=1)
    #: rad (m): searched candidates must lie at least this far inside every joint limit (a
    #: maximum of f on a self-motion cut by a limit sits on the limit, where tracking it pins
    #: the joint)
    margin: float = Field(default=0.0, ge=0.0)

    @model_validator(mode="after")
    def _one(self) -> InitialSpec:
        if sum(x is not None for x in (self.q, self.search, self.keyframe)) != 1:
            raise ValueError("give exactly one of `q: [...]`, `search: best | worst` or `keyframe: NAME`")
        values = self.q.values() if isinstance(self.q, dict) else self.q
        if self.q is not None and not all(math.isfinite(v) for v in values):
            raise ValueError("q must be finite numbers")
        if isinstance(self.q, dict) and not self.q:
            raise ValueError("q by name needs at least one coordinate (NAME: value)")
        return self


class ControllerSpec(Strict):
    """The control step (``math.md`` §5); passed to :class:`ftqp.control.controllers.ControllerParams`."""

    type: Literal["qp", "gradient_projection", "minimum_norm"] = "qp"
    cost: Literal["gradient", "gauss_newton", "none"] = "gradient"
    gain: float = Field(default=1.0, ge=0.0)
    solver: str | None = Field(default=None, description="QP solver (type qp); default: ftqp's choice")
    rate_cap: float | Literal["none"] | None = Field(
        default=None,
        description="rad/s (m/s), every joint; null: the model's velocity limits; none: no caps",
    )
    feedback_gain: float = Field(default=10.0, ge=0.0, description="1/s")
    objective: Literal["minimize", "maximize"] = "minimize"
    #: ``tasks:`` configs with a floating base: {linear: m/s, angular: rad/s}, base frame
    base_velocity_limit: BaseVelocitySpec | None = None

    _finite = finite_validator("gain", "feedback_gain", message="must be a finite number >= 0")

    @field_validator("rate_cap")
    @classmethod
    def _rate_cap(cls, v: float | str | None) -> float | str | None:
        if isinstance(v, float) and not (math.isfinite(v) and v > 0):
            raise ValueError(
                f"rate_cap must be a number > 0 (rad/s), null (the model's velocity limits) or none (no caps), got {v}"
            )
        return v

    @field_validator("solver")
    @classmethod
    def _solver(cls, v: str | None) -> str | None:
        if v is None:
            return v
        installed = installed_solvers()
        if v not in installed:
            raise ValueError(f"solver '{v}' is not installed or unknown; allowed (installed): {', '.join(installed)}")
        return v


class PlotsSpec(Strict):
    """Which pictures a run draws (PNG, next to trajectory.csv)."""

    enabled: bool = True
    #: abscissa of the criterion and joint-rate plots: end-effector x, y or z, distance along the
    #: path (m) or time; ``auto``: x when the path runs along world x (Figs 5–8), else distance
    against: Literal["auto", "x", "y", "z", "distance", "t"] = "auto"
    #: projection of the arm snapshots; ``auto``: gravity vertical, the path's main direction across
    plane: Literal["auto", "xy", "xz", "yz"] = "auto"
    snapshots: int = Field(default=6, ge=0, le=60)
    #: a joint name: also plot its inverse-dynamics torque against distance along the path (Figs 10, 12)
    torque_joint: str | None = None


class ServoSpec(Strict):
    """Servo gains of the mujoco plant (:class:`ftqp.sim.plants.MujocoPlant`): None (the default:
    50 Hz, damping ratio 1, scaled by each joint's inertia), a number or one per joint."""

    kp: float | list[float] | None = Field(default=None, description="N m/rad (N/m for slides)")
    kd: float | list[float] | None = Field(default=None, description="N m s/rad (N s/m)")


class PlantSpec(Strict):
    """What the controller's rates act on: ``kinematic`` (q ← q + dt·q̇, the default) or
    ``mujoco`` (the robot's model stepped at ``timestep``, PD servo plus bias compensation)."""

    type: Literal["kinematic", "mujoco"] = "kinematic"
    timestep: float = Field(default=0.001, gt=0.0, description="s, physics step of the mujoco plant")
    servo: ServoSpec = Field(default_factory=ServoSpec)
    #: the model's joint limits in the physics (off by default: θ̂ (38–39) and the paper's
    #: measures know no limits, and the controller keeps the servoed joints inside them)
    joint_limits: bool = False

    _finite = finite_validator("timestep", message="must be a finite number")


#: failure responses (issue 8): see :mod:`ftqp.experiment.failures`
RESPONSES = ("hold", "brake_then_continue", "continue")


class FailureSpec(Strict):
    """One joint failure of a run (:mod:`ftqp.experiment.failures`)."""

    joint: str
    at: float = Field(ge=0.0, description="s")
    mode: Literal["free_swinging", "locked"] = "free_swinging"
    damping: float = Field(default=0.0, ge=0.0, description="N m s/rad on the failed joint after the failure")
    detect_delay: float = Field(default=0.0, ge=0.0, description="s before the controller knows")
    response: Literal["hold", "brake_then_continue", "continue"] = "hold"

    _finite = finite_validator("at", "damping", "detect_delay", message="must be a finite number")


class RobotSpec(Strict):
    """``robot: {path: ..., compiler: {...}, base: fixed}``: a robot file with load options (see
    :func:`ftqp.model.robot.load_robot`); the plain string form ``robot: path`` means ``{path: path}``."""

    path: str
    #: URDF only: MuJoCo <compiler> options, e.g. {balanceinertia: true, boundmass: 1e-4}
    compiler: dict[str, Any] | None = None
    #: fixed: weld the root to the world (needed for a URDF that describes a floating-base robot)
    base: Literal["fixed", "floating"] | None = None

    @field_validator("compiler")
    @classmethod
    def _compiler(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        from ftqp.model.robot import urdf_compiler

        urdf_compiler(v)  # a CompilerOptionError (a ValueError) names the option and what is allowed
        return v


class RunConfig(Strict):
    """Schema of a run configuration; unknown keys are errors. After :func:`load_config`, the
    robot path is absolute and the task is validated (:attr:`task_spec`)."""

    name: str | None = None
    description: str | None = None
    paper: str | None = Field(default=None, description="free text: what the paper reports")
    robot: Annotated[
        Annotated[str, Tag("str")] | Annotated[RobotSpec, Tag("RobotSpec")],
        Discriminator(lambda v: "str" if isinstance(v, str) else "RobotSpec"),
    ]
    task: str | dict[str, Any] | None = None
    #: the whole-body form (issue 7): several hard and soft tasks (ftqp.experiment.wholebody_config)
    tasks: list[TaskItem] | None = None
    limits: list[LimitItem] = Field(default_factory=list)
    dt: float = Field(default=0.01, gt=0.0, description="s")
    horizon: float | None = Field(default=None, gt=0.0, description="s; default: the path duration")
    initial: InitialSpec = Field(default_factory=lambda: InitialSpec(search="best"))
    measure: MeasureSpec | list[MeasureSpec]
    controller: ControllerSpec = Field(default_factory=ControllerSpec)
    damping: float = Field(default=1e-6, gt=0.0, description="λ of the gauss_newton cost")
    plots: PlotsSpec = Field(default_factory=PlotsSpec)
    tolerance: float = Field(default=0.01, gt=0.0, description="m for position axes, rad for rotation axes")
    singular_threshold: float = Field(
        default=1e-3, ge=0.0, description="least smallest singular value of the task Jacobian at the start"
    )
    plant: PlantSpec = Field(default_factory=PlantSpec)
    failures: list[FailureSpec] = Field(default_factory=list)
    settle_timeout: float = Field(default=30.0, gt=0.0, description="s after a failure, at most")

    _source: Path | None = PrivateAttr(default=None)
    _task_spec: TaskSpec | None = PrivateAttr(default=None)
    _task_file: Path | None = PrivateAttr(default=None)

    _finite = finite_validator(
        "dt",
        "horizon",
        "damping",
        "tolerance",
        "singular_threshold",
        "settle_timeout",
        message="must be a finite number",
    )

    @field_validator("robot", mode="before")
    @classmethod
    def _robot_form(cls, v: Any) -> Any:
        if not isinstance(v, (str, dict, RobotSpec)):
            raise ValueError(f"robot must be a file path or a mapping {{path, compiler, base}}, got {v!r}")
        return v

    @model_validator(mode="after")
    def _task_or_tasks(self) -> RunConfig:
        if (self.task is None) == (self.tasks is None):
            raise ValueError("give exactly one of `task:` (one hard frame task) or `tasks:` (a list)")
        if self.tasks is not None:
            if not self.tasks:
                raise ValueError("tasks: needs at least one task")
            names = [t.name for t in self.tasks]
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise ValueError(f"task names must be unique; repeated: {', '.join(dup)}")
        else:
            if self.limits:
                raise ValueError("limits: applies to tasks: configs")
            if self.initial.keyframe is not None:
                raise ValueError("initial: {keyframe} applies to tasks: configs")
            if any(m.joints is not None for m in self.terms) or self.controller.base_velocity_limit is not None:
                raise ValueError("measure joints and base_velocity_limit apply to tasks: configs")
        return self

    @property
    def source(self) -> Path | None:
        """The config file (absolute), or None for a config built in memory."""
        return self._source

    @property
    def robot_path(self) -> Path:
        return Path(self.robot if isinstance(self.robot, str) else self.robot.path)

    @property
    def robot_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`ftqp.model.robot.load_robot` given under ``robot:`` (compiler, base)."""
        if isinstance(self.robot, str):
            return {}
        return {k: v for k, v in (("compiler", self.robot.compiler), ("base", self.robot.base)) if v is not None}

    @property
    def task_spec(self) -> TaskSpec:
        if self._task_spec is None:
            raise InputError("the task of this config is not resolved; load it with load_config")
        return self._task_spec

    @property
    def task_file(self) -> Path | None:
        """The task file, or None when the task is inline."""
        return self._task_file

    @property
    def terms(self) -> list[MeasureSpec]:
        return self.measure if isinstance(self.measure, list) else [self.measure]

    @property
    def stem(self) -> str:
        return self._source.stem if self._source is not None else (self.name or "run")


def parse_config(raw: Any, file: Path | str | None = None, base: Path | None = None) -> RunConfig:
    """Validate a run-config mapping; relative paths resolve against `base` (default: cwd)."""
    file = Path(file) if file is not None else None
    if not isinstance(raw, dict):
        raise ConfigError("a run config must be a mapping with keys robot, task, measure, ...", file=file)
    try:
        cfg = RunConfig.model_validate(raw)
    except ValidationError as exc:
        raise config_error(exc, file, RunConfig) from None
    base = (base if base is not None else Path.cwd()).resolve()
    fld = "robot" if isinstance(cfg.robot, str) else "robot.path"
    if str(cfg.robot_path).startswith(ERD_PREFIX):
        # a URDF of the optional example-robot-data package, kept as its name (load_robot finds
        # it): a missing package or an unknown name is said here, with the config's field
        try:
            example_robot_data_urdf(str(cfg.robot_path)[len(ERD_PREFIX) :])
        except ConfigError as exc:
            raise ConfigError(_bare(exc), file=file, field=fld) from None
    else:
        robot = (base / cfg.robot_path).resolve()
        if not robot.exists():
            raise ConfigError(
                f"robot file {robot} does not exist (relative paths start at {base})", file=file, field=fld
            )
        if isinstance(cfg.robot, str):
            cfg.robot = str(robot)
        else:
            cfg.robot.path = str(robot)
    if cfg.task is None:
        pass  # a tasks: config: its items are validated by the schema, built by build_wholebody
    elif isinstance(cfg.task, str):
        tfile = (base / cfg.task).resolve()
        if not tfile.exists():
            raise ConfigError(
                f"task file {tfile} does not exist (relative paths start at {base})", file=file, field="task"
            )
        cfg._task_file = tfile
        cfg._task_spec = load_task(tfile)
    else:
        cfg._task_spec = parse_task(cfg.task, file, prefix="task")
    cfg._source = file.resolve() if file is not None else None
    check_plant(cfg)
    return cfg


def check_plant(cfg: RunConfig) -> None:
    """Cross-field checks of ``plant`` and ``failures`` (the joint names are checked against the
    robot by :func:`ftqp.experiment.failures.check_failures`)."""
    file = (
        cfg.source
    )  # tasks: configs: fixed-base robots only, checked on the robot (ftqp.experiment.wholebody_physics)
    if cfg.plant.type == "mujoco":
        k = round(cfg.dt / cfg.plant.timestep)
        if k < 1 or abs(k * cfg.plant.timestep - cfg.dt) > 1e-9:
            raise ConfigError(
                f"dt = {cfg.dt:g} s is not a multiple of plant.timestep = {cfg.plant.timestep:g} s; "
                f"allowed: dt = k·timestep (k = 1, 2, ...), e.g. dt = {max(k, 1) * cfg.plant.timestep:g}",
                file=file,
                field="plant.timestep",
            )
    for i, f in enumerate(cfg.failures):
        if cfg.plant.type == "kinematic" and f.mode == "free_swinging":
            raise ConfigError(
                f"a free_swinging failure of joint '{f.joint}' needs physics: the kinematic plant has no mass; "
                "allowed: mode locked, or plant: {type: mujoco} (ftqp run --plant mujoco)",
                file=file,
                field=f"failures.{i}.mode",
            )


def load_config(path: str | Path) -> RunConfig:
    """Read and validate a run config (a file, or the name of a shipped config such as ``fig5``:
    :func:`ftqp.experiment.shipped.resolve_config`); the robot and task paths resolve against its folder."""
    path = resolve_config(path)
    return parse_config(read_yaml(path, "run config"), path, path.resolve().parent)


#: most control steps a run may take (10^7 rows of q, q̇, x, ...: about 1 GB for 7 joints)
MAX_STEPS = 10_000_000


def step_count(cfg: RunConfig, T: float) -> int:
    """Rows of a run of `T` seconds at the config's ``dt``: ``round(T / dt) + 1`` (t = 0 included),
    or a :class:`ConfigError` naming ``dt`` when T / dt exceeds :data:`MAX_STEPS` or is below one
    step; checked before anything is allocated."""
    ratio = T / cfg.dt
    if not (math.isfinite(ratio) and ratio <= MAX_STEPS):
        raise ConfigError(
            f"dt = {cfg.dt:g} s gives {ratio:.3g} steps over the horizon of {T:g} s; "
            f"allowed: at most {MAX_STEPS:.0e} steps (dt >= {T / MAX_STEPS:.3g} s)",
            file=cfg.source,
            field="dt",
        )
    if ratio < 1.0:
        raise ConfigError(
            f"dt = {cfg.dt:g} s gives {ratio:.3g} steps over the horizon of {T:g} s; "
            f"allowed: at least one step (dt <= {T:g} s, the horizon)",
            file=cfg.source,
            field="dt",
        )
    return round(ratio) + 1


# -- building a run --------------------------------------------------------------------------------


@dataclass(eq=False)
class Setup:
    """Everything a run needs, built from a config (see :func:`build`)."""

    config: RunConfig
    robot: Robot
    task: FrameTask
    path: Path3
    terms: list  # list[ftqp.control.controllers.MeasureTerm]
    params: Any  # ftqp.control.controllers.ControllerParams
    controller: Any  # ftqp.control.controllers controller: .robot, .task, .params, .step(q, t), .info
    q0: np.ndarray
    initial: dict = field(default_factory=dict)  #: how q0 was found (method, candidates, f0)
    #: per-joint rate caps of the run (inf: that joint uncapped), or None for no caps at all
    rate_caps: np.ndarray | None = None
    #: where the caps come from: "config" (a number), "model" (velocity limits), "none" (the
    #: config said rate_cap: none), "unknown" (nothing known: uncapped)
    rate_cap_source: str = "none"
    #: the start check (:func:`start_check`): errors at t = 0, σ_min of the task Jacobian
    start_check: dict = field(default_factory=dict)


def _bare(exc: ConfigError) -> str:
    """The message of a ConfigError without its ``file: field '...': `` prefix."""
    where = [w for w in (exc.file, f"field '{exc.field}'" if exc.field else None) if w]
    prefix = ": ".join(where) + ": " if where else ""
    text = str(exc)
    return text[len(prefix) :] if prefix and text.startswith(prefix) else text


def _task_where(cfg: RunConfig, fld: str) -> tuple[Path | None, str]:
    """(file, dotted field) of a task field, for errors: the task file or ``task.`` inline."""
    if cfg.task_file is not None:
        return cfg.task_file, fld
    return cfg.source, f"task.{fld}"


def measure_terms(cfg: RunConfig, robot: Robot) -> list:
    """The config's measure as :class:`ftqp.control.controllers.MeasureTerm` objects (W built per robot)."""
    from ftqp.control.controllers import MeasureTerm
    from ftqp.measures.weights import weights_matrix

    out = []
    many = isinstance(cfg.measure, list)
    for i, m in enumerate(cfg.terms):
        where = f"measure.{i}" if many else "measure"
        try:
            W = weights_matrix(robot, m.weights, m.kind)
        except InputError as exc:
            raise ConfigError(str(exc), file=cfg.source, field=f"{where}.weights") from None
        out.append(MeasureTerm(m.kind, W, m.scale))
    return out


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


def initial_q(cfg: RunConfig, names: list[str], neutral: np.ndarray) -> np.ndarray:
    """The configuration of ``initial: {q: ...}``: the nq numbers as given, or the mapping by
    coordinate name (`names`, one per qpos entry) over `neutral`; an unknown name is a
    :class:`ConfigError` naming ``initial.q.<name>`` and the allowed names (the length of a list
    is checked by the caller, which knows the robot)."""
    given = cfg.initial.q
    if not isinstance(given, dict):
        return np.asarray(given, dtype=float)
    index = {n: i for i, n in enumerate(names)}
    for name in given:
        if name not in index:
            close = difflib.get_close_matches(name, names, n=3)
            hint = f"; close: {', '.join(close)}" if close else ""
            raise ConfigError(
                f"no coordinate named '{name}'{hint}; allowed: {', '.join(names)}",
                file=cfg.source,
                field=f"initial.q.{name}",
            )
    q = np.array(neutral, dtype=float)
    for name, v in given.items():
        q[index[name]] = float(v)
    return q


def initial_configuration(cfg: RunConfig, task: FrameTask, path: Path3, terms) -> tuple[np.ndarray, dict]:
    """q(0) of a run and how it was found (``initial`` of the config)."""
    from ftqp.control.selfmotion import sample

    robot = task.robot
    spec = cfg.initial
    if spec.q is not None:
        q = initial_q(cfg, robot.qpos_names, robot.neutral())
        if q.shape != (robot.nq,):
            raise ConfigError(
                f"q must have {robot.nq} entries (joints {', '.join(robot.joint_names)}), got {len(spec.q)}",
                file=cfg.source,
                field="initial.q",
            )
        out = [
            f"{robot.joint_names[i]} = {q[i]:.6g} not in [{robot.lower[i]:.6g}, {robot.upper[i]:.6g}]"
            for i in range(robot.nq)
            if not (robot.lower[i] <= q[i] <= robot.upper[i])
        ]
        if out:
            raise ConfigError(f"q is outside the joint limits: {'; '.join(out)}", file=cfg.source, field="initial.q")
        return q, {"method": "given", "candidates": 1}
    pos, _, rot, _ = path.sample(0.0)
    redundancy = robot.nq - task.m
    try:
        seeds = sample(task, pos, rot, count=spec.samples)
        if redundancy == 1:
            Q = _trace_branches(task, pos, rot, seeds)
            method = "trace"
        else:
            Q, method = seeds, "sample"
    except InputError:
        first = "path.start" if cfg.task_spec.path.type == "line" else "path.points.0"
        file, fld = _task_where(cfg, first)
        what = f"position {np.round(pos, 6).tolist()}" + (
            f" with rotation {np.round(rot, 6).tolist()}" if task.has_rot else ""
        )
        raise ConfigError(
            f"the start pose ({what}, axes {cfg.task_spec.axes()}) is not reachable by robot "
            f"'{robot.name}' within its joint limits",
            file=file,
            field=fld,
        ) from None
    if spec.margin > 0:
        inside = np.all((Q >= robot.lower + spec.margin) & (Q <= robot.upper - spec.margin), axis=1)
        if not np.any(inside):
            raise ConfigError(
                f"none of the {len(Q)} configurations at the start pose is {spec.margin} inside every joint limit",
                file=cfg.source,
                field="initial.margin",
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


def resolve_rate_cap(cfg: RunConfig, robot: Robot) -> tuple[float | tuple[float, ...] | None, str]:
    """(``ControllerParams.rate_cap``, source) of a config's ``rate_cap`` (see the module text):
    a number; the model's velocity limits (source "model"); None with source "none" (the config
    said ``none``) or "unknown" (nothing known: :func:`build` warns, the verdict records it)."""
    c = cfg.controller.rate_cap
    if c == "none":
        return None, "none"
    if c is not None:
        return float(c), "config"
    vl = np.asarray(robot.velocity_limit, dtype=float)
    known = np.isfinite(vl)
    if not np.any(known):
        return None, "unknown"
    return tuple(float(v) for v in vl), "model"


def _warn_uncapped(robot: Robot, source: str) -> None:
    """The one warning of a run whose rate caps are not (all) known."""
    if source == "unknown":
        log.warning(
            "no joint rate cap known: robot '%s' gives no velocity limits and the config sets no rate_cap; "
            "the run is uncapped (set controller.rate_cap to a number, or to none to say so)",
            robot.name,
        )
    elif source == "model" and not np.all(np.isfinite(robot.velocity_limit)):
        missing = [robot.joint_names[i] for i in np.flatnonzero(~np.isfinite(robot.velocity_limit))]
        log.warning("robot '%s' gives no velocity limit for joints %s: they run uncapped", robot.name, missing)


def start_check(cfg: RunConfig, task: FrameTask, path: Path3, q0: np.ndarray) -> dict:
    """Check q(0) before the first step: within the joint limits and on the path (task error at
    t = 0 within ``tolerance``, position and rotation axes each in their unit), else a
    :class:`ConfigError` naming the distance; returns the errors and the smallest singular value
    σ_min of the task Jacobian at q(0) (a singular start is judged by :func:`ftqp.experiment.verdict.verdict`)."""
    robot = task.robot
    fld = "initial.q" if cfg.initial.q is not None else "initial"
    out = [
        f"{robot.joint_names[i]} = {q0[i]:.6g} not in [{robot.lower[i]:.6g}, {robot.upper[i]:.6g}]"
        for i in range(robot.nq)
        if not (robot.lower[i] <= q0[i] <= robot.upper[i])
    ]
    if out:
        raise ConfigError(f"the start is outside the joint limits: {'; '.join(out)}", file=cfg.source, field=fld)
    pos, _, rot, _ = path.sample(0.0)
    if task.has_rot and rot is None:
        file, tf = _task_where(cfg, "track")
        raise ConfigError(
            f"the task tracks rotation axes ({', '.join(cfg.task_spec.axes())}) but its path gives no "
            "rotation; give every path point as {pos: [...], rot: [[...], [...], [...]]}",
            file=file,
            field=tf,
        )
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
        how = "q" if cfg.initial.q is not None else f"the searched start ({cfg.initial.search})"
        raise ConfigError(
            f"{how} = {np.round(q0, 6).tolist()} puts frame '{task.frame}' {' and '.join(far)} on the "
            f"tracked axes {cfg.task_spec.axes()} (tolerance {tol:g}); start on the path, or use "
            "initial: {search: best}",
            file=cfg.source,
            field=fld,
        )
    sigma = np.linalg.svd(task.jacobian(), compute_uv=False)
    return {
        "position_error": pe,
        "rotation_error": re,
        "sigma_min": float(sigma.min()) if sigma.size else 0.0,
        "singular_threshold": cfg.singular_threshold,
    }


def load_config_robot(cfg: RunConfig) -> Robot:
    """The robot of a config, loaded with the options under ``robot:`` (``compiler``, ``base``);
    an error about those options names the config's field."""
    opts = cfg.robot_options
    path = cfg.robot_path
    try:
        # example-robot-data:NAME stays a string (a Path would be taken for a file)
        return load_robot(str(path) if str(path).startswith(ERD_PREFIX) else path, **opts)
    except FloatingBase as exc:
        raise ConfigError(str(exc), file=cfg.source, field="robot.base" if opts.get("base") else "robot") from None
    except ConfigError as exc:
        if exc.field is not None and exc.field.startswith("compiler"):
            raise ConfigError(_bare(exc), file=cfg.source, field=f"robot.{exc.field}") from None
        raise


def build(config: RunConfig | str | Path) -> Setup:
    """Robot, task, path, measure terms, controller and q(0) of a config (or config file)."""
    from ftqp.control.controllers import ControllerParams, make_controller

    cfg = config if isinstance(config, RunConfig) else load_config(config)
    if cfg.tasks is not None:
        from ftqp.experiment.wholebody_config import build_wholebody

        return build_wholebody(cfg)
    robot = load_config_robot(cfg)
    ts = cfg.task_spec
    try:
        task = FrameTask(robot, ts.frame, ts.track)
    except InvalidFrame as exc:
        file, fld = _task_where(cfg, "frame")
        raise ConfigError(str(exc), file=file, field=fld) from None
    except InputError as exc:
        file, fld = _task_where(cfg, "frame")
        raise ConfigError(str(exc), file=file, field=fld) from None
    if task.m > robot.nq:
        file, fld = _task_where(cfg, "track")
        raise ConfigError(
            f"the task tracks {task.m} axes ({', '.join(ts.axes())}) but robot '{robot.name}' has "
            f"{robot.nq} joint{'s' if robot.nq != 1 else ''}: no motion can follow it; track at most "
            f"{robot.nq} ax{'es' if robot.nq != 1 else 'is'}",
            file=file,
            field=fld,
        )
    path = path_from_spec(ts.path)
    terms = measure_terms(cfg, robot)
    c = cfg.controller
    if cfg.plots.torque_joint is not None and cfg.plots.torque_joint not in robot.joint_names:
        raise ConfigError(
            f"unknown joint '{cfg.plots.torque_joint}'; joints of {robot.name}: {', '.join(robot.joint_names)}",
            file=cfg.source,
            field="plots.torque_joint",
        )
    rate_cap, cap_source = resolve_rate_cap(cfg, robot)
    try:
        params = ControllerParams(
            type=c.type,
            cost=c.cost,
            gain=c.gain,
            solver=c.solver,
            rate_cap=rate_cap,
            feedback_gain=c.feedback_gain,
            objective=c.objective,
            dt=cfg.dt,
            damping=cfg.damping,
        )
        ctrl = make_controller(robot, task, path, terms, params)
    except ConfigError as exc:
        raise ConfigError(_bare(exc), file=cfg.source, field=exc.field) from None
    except FtqpError as exc:  # e.g. SolverNotFound: the message lists what is installed
        raise ConfigError(str(exc), file=cfg.source, field="controller") from None
    q0, how = initial_configuration(cfg, task, path, terms)
    start = start_check(cfg, task, path, q0)
    _warn_uncapped(robot, cap_source)
    caps = None if rate_cap is None else np.array(ctrl.caps)
    return Setup(cfg, robot, task, path, terms, params, ctrl, q0, how, caps, cap_source, start)


def controller_from_config(config: RunConfig | str | Path):
    """The controller of a run config: ``q̇ = controller.step(q, t)``; ``controller.robot`` is its
    robot and ``controller.q0`` the run's initial configuration (``initial:``)."""
    s = build(config)
    s.controller.q0 = s.q0
    return s.controller


__all__ = [
    "ControllerSpec",
    "FailureSpec",
    "InitialSpec",
    "MeasureSpec",
    "PlantSpec",
    "PlotsSpec",
    "RobotSpec",
    "RunConfig",
    "ServoSpec",
    "Setup",
    "build",
    "check_plant",
    "controller_from_config",
    "criterion_values",
    "initial_configuration",
    "load_config",
    "load_config_robot",
    "parse_config",
    "resolve_rate_cap",
    "start_check",
    "step_count",
]
