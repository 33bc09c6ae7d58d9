"""The run config as a whole (:class:`RunConfig`): its sections, reading it from YAML, and the
checks across sections.

.. code-block:: yaml

    robot: robots/planar3.yaml              # paths are relative to this file (robot.py)
    task: ../tasks/horizontal_line.yaml     # one hard frame task; or tasks: [...] (tasks.py)
    limits: []                              # inequality rows (limits.py)
    dt: 0.01                                # control period, s
    initial: {search: best}                 # {q: [...]} | {keyframe: NAME} | {search: best | worst}
    measure: {kind: torque, weights: normalized}   # or a list of terms (measure.py)
    controller: {type: qp, cost: gradient, gain: 1.0, solver: daqp}   (controller.py)
    plant: {type: kinematic}                # or mujoco (plant.py); failures: [...] (failures.py)
    # or the acceleration level on the torque plant (configs/humanoid_stand.yaml): dt defaults to
    # plant.timestep, the plant to {type: mujoco, actuation: torque}, a failure's response to continue
    # controller: {level: acceleration, type: qp}   plant: {timestep: 0.001, contact: {solref: [...]}}
    plots: {enabled: true}                  # (outputs.py)
    tolerance: 0.01                         # m (position axes) and rad (rotation axes)
    # optional: name, description, paper, horizon (s, default: the longest task path),
    # damping (λ of gauss_newton), singular_threshold, settle_timeout

:func:`parse_config` validates a mapping (every error a :class:`~ftqp.errors.ConfigError` naming
the file and the dotted field), resolves the robot and task files against the config's folder and
turns a ``task:`` into its ``tasks:`` item (:func:`ftqp.experiment.config.tasks.task_item`);
:meth:`RunConfig.where` maps a field of that item back to where the user wrote it (the task file,
or ``task.…`` inline), so that later errors name the user's own field.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

from pydantic import Discriminator, Field, PrivateAttr, Tag, ValidationError, field_validator, model_validator

from ftqp.errors import ConfigError, InputError
from ftqp.experiment.config.controller import ACCELERATION_ONLY, VELOCITY_ONLY, ControllerSpec
from ftqp.experiment.config.failures import FailureSpec, parse_fail
from ftqp.experiment.config.limits import LimitItem
from ftqp.experiment.config.measure import MeasureSpec
from ftqp.experiment.config.outputs import PlotsSpec
from ftqp.experiment.config.plant import SERVO_ONLY, TORQUE_ONLY, PlantSpec
from ftqp.experiment.config.robot import InitialSpec, RobotSpec
from ftqp.experiment.config.tasks import CONTACT_ACCELERATION_ONLY, TaskItem, task_item
from ftqp.files.shipped import resolve_config
from ftqp.model.urdf import ERD_PREFIX, example_robot_data_urdf
from ftqp.schema import Strict, config_error, finite_validator, read_yaml
from ftqp.trajectory.paths import load_task, parse_task

#: most control steps a run may take (10^7 rows of q, q̇, x, ...: about 1 GB for 7 joints)
MAX_STEPS = 10_000_000


class RunConfig(Strict):
    """Schema of a run configuration; unknown keys are errors. After :func:`parse_config` the
    robot path is absolute and ``tasks`` holds the run's tasks (a ``task:`` converted)."""

    #: a short name of the run (the summary's name; the output folder is named after the file)
    name: str | None = None
    #: free text: what the run shows (``ftqp configs`` prints its first sentence)
    description: str | None = None
    paper: str | None = Field(default=None, description="free text: what the paper reports")
    robot: Annotated[
        Annotated[str, Tag("str")] | Annotated[RobotSpec, Tag("RobotSpec")],
        Discriminator(lambda v: "str" if isinstance(v, str) else "RobotSpec"),
    ]
    #: one hard frame task: a task file or the task inline (converted into ``tasks`` when parsed)
    task: str | dict[str, Any] | None = None
    #: the run's tasks, hard or soft (at least one; names unique): the items below, by ``type``
    tasks: list[TaskItem] | None = None
    limits: list[LimitItem] = Field(default_factory=list)
    dt: float = Field(default=0.01, gt=0.0, description="s")
    horizon: float | None = Field(default=None, gt=0.0, description="s; default: the longest task path")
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
    #: where the converted task: came from: (task file or None when inline)
    _task_form: bool = PrivateAttr(default=False)
    _task_file: Path | None = PrivateAttr(default=None)
    #: command-line overrides (:func:`apply_overrides`): dotted field -> the option that set it
    _options: dict[str, str] = PrivateAttr(default_factory=dict)

    _finite = finite_validator(
        "dt", "horizon", "damping", "tolerance", "singular_threshold", "settle_timeout",
        message="must be a finite number",
    )  # fmt: skip

    @field_validator("robot", mode="before")
    @classmethod
    def _robot_form(cls, v: Any) -> Any:
        if not isinstance(v, (str, dict, RobotSpec)):
            raise ValueError(f"robot must be a file path or a mapping {{path, compiler, base}}, got {v!r}")
        return v

    @field_validator("task", mode="before")
    @classmethod
    def _task_value(cls, v: Any) -> Any:
        if v is not None and not isinstance(v, str | dict):
            raise ValueError(f"task must be a task file (path) or a mapping {{frame, track, path}}, got {v!r}")
        return v

    @field_validator("measure", mode="before")
    @classmethod
    def _measure_form(cls, v: Any) -> Any:
        if not isinstance(v, dict | list | MeasureSpec):
            raise ValueError(f"measure must be a mapping {{kind, weights, scale, joints}} or a list of them, got {v!r}")
        return v

    @field_validator("tasks")
    @classmethod
    def _some_tasks(cls, v):
        if v is not None and not v:
            raise ValueError("needs at least one task (hard or soft)")
        return v

    @model_validator(mode="after")
    def _task_or_tasks(self) -> RunConfig:
        if (self.task is None) == (self.tasks is None):
            raise ValueError("give exactly one of `task:` (one hard frame task) or `tasks:` (a list)")
        if self.tasks is not None:
            names = [t.name for t in self.tasks]
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise ValueError(f"task names must be unique; repeated: {', '.join(dup)}")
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
    def terms(self) -> list[MeasureSpec]:
        return self.measure if isinstance(self.measure, list) else [self.measure]

    @property
    def stem(self) -> str:
        return self._source.stem if self._source is not None else (self.name or "run")

    @property
    def task_file(self) -> Path | None:
        """The task file a ``task:`` named (None: inline, or a ``tasks:`` config)."""
        return self._task_file

    @property
    def task_form(self) -> bool:
        """The config was written with ``task:`` (its one task is ``tasks[0]``)."""
        return self._task_form

    def where(self, fld: str | None) -> tuple[Path | None, str | None]:
        """(file, dotted field) where the user wrote `fld`: the fields of a converted ``task:``
        (``tasks.0.…``) are in its task file, or under ``task.`` inline."""
        if self._task_form and fld is not None and (fld == "tasks.0" or fld.startswith("tasks.0.")):
            rest = fld[len("tasks.0") :].lstrip(".")
            if self._task_file is not None:
                return self._task_file, rest or None
            return self._source, f"task.{rest}" if rest else "task"
        return self._source, fld

    def option_error(self, exc: ConfigError) -> ConfigError:
        """`exc` naming the command-line option when an override set what it is about: a field
        set by an option (``failures.0.at`` by ``--fail q2@5``, ``plant.type`` by ``--plant``)
        starts its message with the option; any other field's message ends with the options
        given (``--horizon`` only for a failure's field or ``dt``). The file and field stay (the
        field the option overrides). Without overrides, `exc`."""
        if not self._options or not isinstance(exc, ConfigError):
            return exc
        fld = exc.field or ""
        for prefix, opt in self._options.items():  # the most specific first
            if fld == prefix or fld.startswith(prefix + "."):
                return ConfigError(f"{opt}: {exc.message}", file=exc.file, field=exc.field)
        # --horizon only where it counts (a failure's time, the step count), the others always
        related = fld.startswith("failures") or fld == "dt"
        given = " ".join(dict.fromkeys(v for k, v in self._options.items() if k != "horizon" or related))
        return ConfigError(f"{exc.message} (with {given})", file=exc.file, field=exc.field) if given else exc

    def error(self, message: str, fld: str | None = None) -> ConfigError:
        """A :class:`ConfigError` at field `fld` (mapped by :meth:`where`)."""
        file, f = self.where(fld)
        return ConfigError(message, file=file, field=f)


def parse_config(raw: Any, file: Path | str | None = None, base: Path | None = None) -> RunConfig:
    """Validate a run-config mapping; relative paths resolve against `base` (default: cwd)."""
    file = Path(file) if file is not None else None
    if not isinstance(raw, dict):
        raise ConfigError("a run config must be a mapping with keys robot, task or tasks, measure, ...", file=file)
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
            raise ConfigError(exc.message, file=file, field=fld) from None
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
    if cfg.task is not None:  # one hard frame task: its tasks: item
        if isinstance(cfg.task, str):
            tfile = (base / cfg.task).resolve()
            if not tfile.exists():
                raise ConfigError(
                    f"task file {tfile} does not exist (relative paths start at {base})", file=file, field="task"
                )
            cfg._task_file = tfile
            spec = load_task(tfile)
        else:
            spec = parse_task(cfg.task, file, prefix="task")
        cfg.tasks = [task_item(spec)]
        cfg.task = None
        cfg._task_form = True
    cfg._source = file.resolve() if file is not None else None
    level_defaults(cfg)
    check_plant(cfg)
    return cfg


def level_defaults(cfg: RunConfig) -> None:
    """The defaults that depend on ``controller.level``: at ``acceleration`` the plant is
    ``mujoco`` with ``actuation: torque`` and ``dt`` is the plant's timestep (the controller at
    the physics rate) unless given; at ``velocity`` the mujoco plant's actuation is ``servo``."""
    p = cfg.plant
    if cfg.controller.level == "acceleration":
        if "type" not in p.model_fields_set:
            p.type = "mujoco"
        if p.actuation is None:
            p.actuation = "torque"
        if "dt" not in cfg.model_fields_set:
            cfg.dt = p.timestep
        for f in cfg.failures:  # the tasks go on (hold: the controller brakes every other joint)
            if "response" not in f.model_fields_set:
                f.response = "continue"
    elif p.actuation is None:
        p.actuation = "servo"


def _given(model, f: str) -> bool:
    """Field `f` of `model` was given with a value other than its default (a config written back
    in full, as ``ftqp bench compare`` does, still loads)."""
    if f not in model.model_fields_set:
        return False
    return getattr(model, f) != type(model).model_fields[f].get_default(call_default_factory=True)


def check_level(cfg: RunConfig) -> None:
    """Every field belongs to the run's ``controller.level`` and ``plant.actuation``: a field of
    the other one is a ConfigError at that field (never silently ignored)."""
    c, p = cfg.controller, cfg.plant
    acc = c.level == "acceleration"

    def refuse(fld: str, why: str) -> None:
        raise cfg.error(why, fld)

    if acc:
        for f in VELOCITY_ONLY:
            if _given(c, f):
                refuse(
                    f"controller.{f}",
                    f"{f} belongs to controller.level: velocity (the joint-rate QP); the acceleration level "
                    "bounds rates by the model's velocity limits and follows tasks with kp/kd: leave it out",
                )
        if c.type == "gradient_projection":
            refuse(
                "controller.type",
                "gradient_projection (the paper's velocity-level baseline) has no acceleration level; allowed at "
                "controller.level acceleration: qp, minimum_norm",
            )
        for i, it in enumerate(cfg.tasks or []):
            if it.feedback_gain is not None:
                refuse(
                    f"tasks.{i}.feedback_gain",
                    "feedback_gain belongs to controller.level: velocity; at the acceleration level give kp "
                    "(1/s²) and kd (1/s) (contacts: kd, the drift gain)",
                )
        if p.type != "mujoco":
            refuse(
                "plant.type",
                f"controller.level: acceleration commands torques: it needs plant: {{type: mujoco}} (its default), "
                f"got {p.type}",
            )
        if p.actuation != "torque":
            refuse(
                "plant.actuation",
                f"controller.level: acceleration commands torques; allowed: actuation: torque, got {p.actuation}",
            )
        for f in SERVO_ONLY:
            if _given(p, f):
                refuse(f"plant.{f}", f"{f} belongs to plant.actuation: servo; the torque plant has none: leave it out")
        return
    for f in ACCELERATION_ONLY:
        if getattr(c, f) is not None:
            refuse(
                f"controller.{f}",
                f"{f} belongs to controller.level: acceleration; at the velocity level leave it out "
                "(or set controller.level: acceleration)",
            )
    for i, it in enumerate(cfg.tasks or []):
        names = CONTACT_ACCELERATION_ONLY if it.type == "contact" else ("kp", "kd")
        for f in names:
            if getattr(it, f, None) is not None:
                refuse(
                    f"tasks.{i}.{f}",
                    f"{f} belongs to controller.level: acceleration; at the velocity level leave it out "
                    "(or set controller.level: acceleration)",
                )
    if p.actuation == "torque":
        refuse(
            "plant.actuation",
            "actuation: torque needs torques: controller.level: acceleration; allowed at the velocity level: servo",
        )
    for f in TORQUE_ONLY:
        if _given(p, f):
            refuse(
                f"plant.{f}", f"{f} belongs to plant.actuation: torque (controller.level: acceleration): leave it out"
            )


def check_plant(cfg: RunConfig) -> None:
    """Cross-section checks of ``controller.level``, ``plant`` and ``failures`` (joint names are
    checked against the robot when the run is built)."""
    check_level(cfg)
    if cfg.plant.type == "mujoco":
        k = round(cfg.dt / cfg.plant.timestep)
        if k < 1 or abs(k * cfg.plant.timestep - cfg.dt) > 1e-9:
            raise ConfigError(
                f"dt = {cfg.dt:g} s is not a multiple of plant.timestep = {cfg.plant.timestep:g} s; "
                f"allowed: dt = k·timestep (k = 1, 2, ...), e.g. dt = {max(k, 1) * cfg.plant.timestep:g}",
                file=cfg.source,
                field="plant.timestep",
            )
    # a free_swinging failure on the kinematic plant is refused when the run is built, where the
    # robot is known: a floating base needs other advice (ftqp.experiment.build.plant.check_physics)


def load_config(path: str | Path) -> RunConfig:
    """Read and validate a run config (a file, or the name of a shipped config such as ``fig5``:
    :func:`ftqp.files.shipped.resolve_config`); the robot and task paths resolve against its folder."""
    path = resolve_config(path)
    return parse_config(read_yaml(path, "run config"), path, path.resolve().parent)


def apply_overrides(cfg: RunConfig, plant: str | None = None, fail=None, **spec) -> None:
    """Command-line overrides of a loaded config, checked as the config is: ``plant`` (kinematic |
    mujoco), ``fail`` (a list of ``JOINT@TIME``) with ``spec`` (mode, damping, detect_delay,
    response: the same for each; None keeps the default). Without ``fail``, ``spec`` changes the
    config's own failures; with neither, it is refused (an option is never silently ignored)."""
    options: dict[str, str] = {}
    if plant is not None:
        if plant not in ("kinematic", "mujoco"):
            raise InputError(f"--plant {plant!r}: allowed: kinematic, mujoco")
        cfg.plant.type = plant
        options["plant.type"] = f"--plant {plant}"
    given = {k: v for k, v in spec.items() if v is not None}
    if fail or given:
        if fail:
            base = [{"joint": j, "at": t} for j, t in map(parse_fail, fail)]
        elif cfg.failures:  # the options change the config's own failures
            base = [f.model_dump() for f in cfg.failures]
        else:
            opts = ", ".join(f"--{k.replace('_', '-')}" for k in given)
            raise InputError(
                f"{opts} set{'s' if len(given) == 1 else ''} a failure's behaviour, but the run has no failure: "
                "give --fail JOINT@TIME, or failures: in the config"
            )
        try:
            cfg.failures = [FailureSpec(**{**b, **given}) for b in base]
        except ValidationError as exc:  # a bad mode / response / number: ftqp's field-level message
            err = config_error(exc, None, FailureSpec)
            opt = f"--{err.field.replace('_', '-')}" if err.field else "--fail options"
            value = given.get(err.field) if err.field else None
            raise InputError(f"{opt}{'' if value is None else f' {value!r}'}: {err.message}") from None
        for i in range(len(base)):
            options.update({f"failures.{i}.{k}": f"--{k.replace('_', '-')} {v:g}" if isinstance(v, float)
                            else f"--{k.replace('_', '-')} {v}" for k, v in given.items()})  # fmt: skip
        for i, text in enumerate(fail or []):
            options[f"failures.{i}"] = f"--fail {text}"
    cfg._options = options
    level_defaults(cfg)
    try:
        check_plant(cfg)
    except ConfigError as exc:
        raise cfg.option_error(exc) from None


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


__all__ = [
    "MAX_STEPS",
    "RunConfig",
    "apply_overrides",
    "check_level",
    "check_plant",
    "level_defaults",
    "load_config",
    "parse_config",
    "step_count",
]
