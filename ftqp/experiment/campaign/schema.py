"""Campaign files (YAML), validated before anything runs.

.. code-block:: yaml

    name: fig6_joint_failures
    configs: [fig6, fig8]                 # shipped names or paths (relative to this file, else cwd)
    vary:                                 # dotted run-config keys -> lists; the product is run
      controller.type: [qp, minimum_norm]
    failures:
      joints: [q1, q2, q3]
      times: {from: 0.5, to: 9.5, count: 40}   # both ends included (numpy.linspace), or a list
      responses: [hold]                   # hold | brake_then_continue | continue
      mode: free_swinging                 # free_swinging | locked
      damping: 0.0                        # N m s/rad on the failed joint
      detect_delay: 0.0                   # s
    plant: {type: mujoco}                 # the run configs' plant: (default {type: mujoco})

Any run-config key can be varied, also with one value to set it for the whole campaign (it is then
a column of the store too): ``horizon: [2.0]``, ``settle_timeout: [5.0]``, ``plant.timestep: [...]``
is refused (the ``plant`` section sets the plant).

The campaign is every config × every combination of the ``vary`` lists × every joint × every
response × every time: one :class:`~ftqp.experiment.campaign.spec.RunSpec` each.

:func:`load_campaign` checks everything it can without simulating: unknown keys and bad values
(a :class:`~ftqp.errors.ConfigError` naming the campaign file, the field and what is allowed; a
key given twice is refused by :func:`ftqp.schema.read_yaml`), each config with each combination
of the varied values validated as a run config (an error names the campaign field, e.g.
``vary.controller.type``, the config and the run-config message), and the failed joints against
each config's robot. Each failure time must lie inside the run (``0 <= t <=`` the config's
horizon, by default its path's duration; a varied ``horizon`` counts) and on the physics
timestep grid (a multiple of ``plant.timestep``, 1 ms by default, where the failure happens):
a time off either is refused naming the campaign file and the field, in seconds as the file
gives them. A floating-base robot's config is refused at the velocity level
(:func:`refuse_floating_base`); at ``controller.level: acceleration`` it runs on the torque plant. A config that is valid but cannot be *built* (its
start is unreachable, say) is not found here: each of its runs becomes an error row of the store.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from ftqp.errors import ConfigError
from ftqp.experiment.campaign.spec import RunSpec, canonical_json, file_digest
from ftqp.files.shipped import configs_dir, resolve_config
from ftqp.schema import Strict, config_error, read_yaml

RESPONSES = ("hold", "brake_then_continue", "continue")
MODES = ("free_swinging", "locked")
#: columns every store has; a varied key may not take one of these names
FIXED_COLUMNS = ("key", "config", "joint", "time", "response", "mode", "verdict", "error", "wall_s", "worker")
_DOTTED = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.([A-Za-z_][A-Za-z0-9_]*|[0-9]+))*$")


class TimesRange(Strict):
    """``{from, to, count}``: ``numpy.linspace(from, to, count)``, both ends included."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    #: s, the first failure time (key ``from``)
    start: float = Field(alias="from")
    #: s, the last failure time (≥ from)
    to: float
    #: number of times, both ends included
    count: int = Field(ge=1, le=100_000)

    @field_validator("start", "to", mode="before")
    @classmethod
    def _finite(cls, v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"got {v}; allowed: a finite number of seconds >= 0")
        return v

    @model_validator(mode="after")
    def _order(self) -> TimesRange:
        if self.start < 0:
            raise ValueError(f"from must be >= 0 s, got {self.start}")
        if self.to < self.start:
            raise ValueError(f"to ({self.to}) must be >= from ({self.start})")
        if self.count == 1 and self.to != self.start:
            raise ValueError("count 1 gives one time: give from = to, or a list of times")
        if self.count > 1 and self.to == self.start:
            raise ValueError(f"from = to = {self.start} with count {self.count} repeats one time: give count 1")
        return self

    def values(self) -> list[float]:
        return [float(t) for t in np.linspace(self.start, self.to, self.count)]


class FailuresSpec(Strict):
    """Which failures every run of a campaign gets (one failure per run)."""

    #: joints that fail (one per run), each given once
    joints: list[str] = Field(min_length=1)
    #: s: a list of failure times, or ``{from, to, count}``
    times: TimesRange | list[float]
    #: responses tried (one per run): ``hold``, ``brake_then_continue``, ``continue``
    responses: list[Literal["hold", "brake_then_continue", "continue"]] = Field(default=["hold"], min_length=1)
    #: ``free_swinging`` or ``locked`` (as a run config's ``failures[].mode``), for every run
    mode: Literal["free_swinging", "locked"] = "free_swinging"
    damping: float = Field(default=0.0, ge=0.0, description="N m s/rad on the failed joint after the failure")
    detect_delay: float = Field(default=0.0, ge=0.0, description="s before the controller knows")
    periodic_stop: bool = Field(
        default=False,
        description="an undamped held free swing ends after one period (ftqp.experiment.loop.settle)",
    )

    @field_validator("joints", "responses")
    @classmethod
    def _unique(cls, v: list) -> list:
        dup = sorted({x for x in v if v.count(x) > 1})
        if dup:
            raise ValueError(f"given twice: {', '.join(map(str, dup))}; give each once")
        return v

    @field_validator("times")
    @classmethod
    def _times(cls, v: TimesRange | list[float]) -> TimesRange | list[float]:
        if isinstance(v, list):
            if not v:
                raise ValueError("give at least one time, or {from, to, count}")
            bad = [t for t in v if not (math.isfinite(t) and t >= 0)]
            if bad:
                raise ValueError(f"times must be finite numbers of seconds >= 0, got {bad}")
            dup = sorted({t for t in v if v.count(t) > 1})
            if dup:
                raise ValueError(f"times given twice: {dup}; give each once")
        return v

    @field_validator("damping", "detect_delay", mode="before")
    @classmethod
    def _finite(cls, v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"got {v}; allowed: a finite number >= 0")
        return v

    @field_validator("damping")
    @classmethod
    def _locked_damping(cls, v: float, info) -> float:
        from ftqp.experiment.config.failures import check_damping

        return check_damping(info.data.get("mode"), v)

    def time_values(self) -> list[float]:
        return self.times.values() if isinstance(self.times, TimesRange) else [float(t) for t in self.times]


class CampaignSpec(Strict):
    """Schema of a campaign file; unknown keys are errors."""

    #: a short name of the campaign: the report's title and the default store folder (default: the file's stem)
    name: str | None = None
    #: free text: what the campaign asks (printed at the top of the report)
    description: str | None = None
    #: run configs (shipped names or paths relative to the campaign file), each given once
    configs: list[str] = Field(min_length=1)
    #: dotted run-config keys (``controller.type``) and the values each takes: the runs are the product of the
    #: lists
    vary: dict[str, list[Any]] = Field(default_factory=dict)
    failures: FailuresSpec
    #: the ``plant:`` section of every run (a run config's plant, checked as there)
    plant: dict[str, Any] = Field(default_factory=lambda: {"type": "mujoco"})

    @field_validator("plant")
    @classmethod
    def _physics(cls, v: dict[str, Any]) -> dict[str, Any]:
        if v.get("type") == "kinematic":  # an unknown type is the run config's error (plant.type)
            raise ValueError(
                "type 'kinematic': a campaign's failure runs are MuJoCo runs (the kinematic plant has no "
                "mass to swing); allowed: plant: {type: mujoco} with its timestep, servo and joint_limits"
            )
        return v

    @field_validator("configs")
    @classmethod
    def _configs(cls, v: list[str]) -> list[str]:
        dup = sorted({x for x in v if v.count(x) > 1})
        if dup:
            raise ValueError(f"given twice: {', '.join(dup)}; give each config once")
        return v

    @field_validator("vary")
    @classmethod
    def _vary(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in v.items():
            if not _DOTTED.match(key):
                raise ValueError(f"'{key}' is not a dotted run-config key (such as controller.type)")
            if key in FIXED_COLUMNS:
                raise ValueError(f"'{key}' is a column of the store; allowed: run-config keys")
            if key.split(".")[0] in ("failures", "plant"):
                raise ValueError(f"'{key}': the campaign's failures and plant sections set these, not vary")
            if not values:
                raise ValueError(f"{key}: give at least one value")
            texts = [canonical_json(x) for x in values]
            dup = sorted({t for t in texts if texts.count(t) > 1})
            if dup:
                raise ValueError(f"{key}: values given twice: {', '.join(dup)}")
        return v


@dataclass
class ConfigEntry:
    """One config of a campaign: as given, where it is, the digest of its files."""

    given: str
    path: Path
    digest: str


@dataclass
class Campaign:
    """A validated campaign (:func:`load_campaign`)."""

    spec: CampaignSpec
    file: Path | None
    configs: list[ConfigEntry]
    #: every combination of the varied values ({dotted key: value}), in product order
    variants: list[dict[str, Any]]
    times: list[float]
    joints_of: dict[str, list[str]] = field(default_factory=dict)  #: config -> its robot's joints

    @property
    def name(self) -> str:
        return self.spec.name or (self.file.stem if self.file is not None else "campaign")

    @property
    def varied(self) -> list[str]:
        """The varied keys (store columns), in the file's order."""
        return list(self.spec.vary)

    def runs(self) -> list[RunSpec]:
        """Every run: config × variant × joint × response × time (that order, the last fastest)."""
        f = self.spec.failures
        out = []
        for c in self.configs:
            for var in self.variants:
                for joint in f.joints:
                    for resp in f.responses:
                        for t in self.times:
                            out.append(
                                RunSpec.make(
                                    c.given, c.path, c.digest, var, self.spec.plant,
                                    joint=joint, time=t, response=resp, mode=f.mode,
                                    damping=f.damping, detect_delay=f.detect_delay,
                                    extra={"periodic_stop": True} if f.periodic_stop else None,
                                )
                            )  # fmt: skip
        return out

    def __len__(self) -> int:
        f = self.spec.failures
        return len(self.configs) * len(self.variants) * len(f.joints) * len(f.responses) * len(self.times)


# -- finding and reading ----------------------------------------------------------------------------


def campaigns_dir() -> Path | None:
    root = configs_dir()
    return None if root is None else root / "campaigns"


def campaign_files() -> dict[str, Path]:
    """Shipped campaign files by name (``configs/campaigns/*.yaml``)."""
    d = campaigns_dir()
    if d is None or not d.is_dir():
        return {}
    return {p.stem: p for p in sorted(d.iterdir()) if p.suffix in (".yaml", ".yml") and p.is_file()}


def resolve_campaign(name_or_path: str | Path) -> Path:
    """A campaign file: the path if it exists, else the shipped campaign of that name (``fig56``)."""
    p = Path(name_or_path)
    if p.exists():
        return p
    files = campaign_files()
    hit = files.get(str(name_or_path)) or next((f for f in files.values() if f.name == str(name_or_path)), None)
    if hit is None:
        names = ", ".join(files) or "none"
        raise ConfigError(
            f"campaign file does not exist, and no shipped campaign has that name; shipped: {names}", file=p
        )
    return hit


def set_dotted(raw: dict, key: str, value: Any, what: str) -> None:
    """Set ``a.b.c`` in nested mappings (created where missing; an integer part indexes a list);
    a ValueError names the part that is neither."""
    parts = key.split(".")
    node: Any = raw
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = ".".join(parts[: i + 1])
        if isinstance(node, dict):
            if last:
                node[part] = copy.deepcopy(value)
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        elif isinstance(node, list) and part.isdigit():
            k = int(part)
            if k >= len(node):
                raise ValueError(f"{what} has {len(node)} entries at {'.'.join(parts[:i])}; {here} does not exist")
            if last:
                node[k] = copy.deepcopy(value)
            else:
                node = node[k]
        else:
            kind = "a list (index it by number)" if isinstance(node, list) else f"a {type(node).__name__}"
            raise ValueError(f"{what} gives {'.'.join(parts[:i])} as {kind}; {key} cannot be set in it")


def _config_path(given: str, base: Path | None) -> Path:
    if base is not None and not Path(given).is_absolute() and (base / given).exists():
        return (base / given).resolve()
    return resolve_config(given).resolve()


def _bare(exc: ConfigError) -> str:
    where = [w for w in (exc.file, f"field '{exc.field}'" if exc.field else None) if w]
    prefix = ": ".join(where) + ": " if where else ""
    text = str(exc)
    return text[len(prefix) :] if prefix and text.startswith(prefix) else text


def run_config_raw(path: Path, variant: dict[str, Any], plant: dict[str, Any], failure: dict | None = None) -> dict:
    """The run-config mapping of one config with a variant's overrides, the plant and (when given)
    one failure; plant and failures are set only where the run-config schema has them."""
    from ftqp.experiment.config import RunConfig

    raw = copy.deepcopy(read_yaml(path, "run config"))
    if "plant" in RunConfig.model_fields:
        raw["plant"] = copy.deepcopy(plant)
    if failure is not None and "failures" in RunConfig.model_fields:
        raw["failures"] = [dict(failure)]
    for key, value in variant.items():
        set_dotted(raw, key, value, f"config {path.name}")
    return raw


def _check_config(file: Path | None, i: int, entry: ConfigEntry, variant: dict, spec: CampaignSpec):
    """Validate one config with one variant (and one failure) as a run config; the run config."""
    from ftqp.experiment.config import parse_config

    f = spec.failures
    failure = {
        "joint": f.joints[0],
        "at": f.time_values()[0],
        "mode": f.mode,
        "damping": f.damping,
        "detect_delay": f.detect_delay,
        "response": f.responses[0],
    }
    try:
        raw = run_config_raw(entry.path, variant, spec.plant, failure)
    except ValueError as exc:
        key = next(iter(variant), "")
        raise ConfigError(str(exc), file=file, field=f"vary.{key}") from None
    try:
        cfg = parse_config(raw, entry.path, entry.path.parent)
    except ConfigError as exc:
        msg = _bare(exc)
        fld = exc.field or ""
        for key, value in variant.items():
            if fld == key or fld.startswith(key + ".") or (key.startswith(fld + ".") and fld):
                raise ConfigError(
                    f"{key} = {value!r} with config {entry.given}: {msg}", file=file, field=f"vary.{key}"
                ) from None
        if fld.startswith("plant"):
            raise ConfigError(f"config {entry.given}: {msg}", file=file, field=fld) from None
        if fld.startswith("failures"):
            sub = fld.split(".")[-1]
            raise ConfigError(f"config {entry.given}: {msg}", file=file, field=f"failures.{sub}") from None
        where = f" (field '{fld}' of {exc.file})" if fld or exc.file else ""
        raise ConfigError(
            f"config {entry.given} is not a valid run config{where}: {msg}", file=file, field=f"configs.{i}"
        ) from None
    refuse_floating_base(cfg, file, i, entry)
    check_times(file, spec, entry, variant, cfg)
    return cfg


def refuse_floating_base(cfg, file: Path | None, i: int, entry: ConfigEntry) -> None:
    """The one check that keeps floating-base robots at the velocity level out of campaigns: each
    run of a campaign is a branch of :func:`ftqp.experiment.sweep.failure_sweep` in MuJoCo, and
    physics on a floating base runs at ``controller.level: acceleration`` (on the torque plant,
    whose runs branch as the servo plant's do: issue 15), which is taken."""
    from ftqp.experiment.build.robot import load_config_robot

    if cfg.controller.level == "acceleration":
        return
    robot = load_config_robot(cfg)
    if robot.nq != robot.nv or any(n.startswith("floating_base") for n in robot.qpos_names):
        raise ConfigError(
            f"config {entry.given} drives a floating-base robot ({robot.name}) at the velocity level; a "
            "campaign's failure runs are physics runs, and physics on a floating base runs at controller.level: "
            "acceleration; allowed: configs of fixed-base robots (e.g. the shipped fig5, fig6 and dual_arm_carry) "
            "or acceleration-level configs (e.g. humanoid_reach_physics)",
            file=file,
            field=f"configs.{i}",
        )


def seconds(x: float) -> str:
    """A time as the file gives it: no float artefacts (``99.00000000010866`` reads ``99``)."""
    return f"{round(float(x), 9):.12g}"


#: a failure time is on the timestep grid when it is this close to a multiple of it (in steps)
GRID_TOLERANCE = 1e-6


def _on_grid(t: float, h: float) -> bool:
    return abs(t / h - round(t / h)) <= GRID_TOLERANCE


def _nearest_count(steps: int, count: int) -> int:
    """The count nearest to `count` whose spacing divides `steps` timesteps (for the hint)."""
    small = [d for d in range(1, math.isqrt(steps) + 1) if steps % d == 0]
    divisors = small + [steps // d for d in small]
    return min(divisors, key=lambda d: (abs(d + 1 - count), d)) + 1


def check_times(file: Path | None, spec: CampaignSpec, entry: ConfigEntry, variant: dict, cfg) -> None:
    """Every failure time inside the run of `cfg` (``0 <= t <= horizon``: the config's horizon, a
    varied one, else its path's duration) and on the physics timestep grid (a multiple of
    ``plant.timestep``); else a ConfigError naming the campaign field, in the file's seconds."""
    durations = [it.path.duration for it in cfg.tasks if getattr(it, "path", None) is not None]
    if cfg.horizon is None and not durations:
        return  # no path and no horizon: the run itself is refused (give the run a horizon)
    if cfg.horizon is not None:
        T = float(cfg.horizon)
        what = (
            f"horizon = {seconds(T)} s, from vary.horizon" if "horizon" in variant else f"its horizon, {seconds(T)} s"
        )
    else:
        T = float(max(durations))
        what = f"its path's duration, {seconds(T)} s"
    h = float(cfg.plant.timestep)
    grid = f"the physics timestep grid of config {entry.given} (plant.timestep = {seconds(h)} s)"
    times = spec.failures.times
    # a run ends at most settle_timeout s after its failure (or at T, if later): a detection after
    # that never happens, and the response with it
    latest = max(times.to if isinstance(times, TimesRange) else max(times), 0.0)
    st, d = float(cfg.settle_timeout), float(spec.failures.detect_delay)
    room = max(T - latest, st)
    if d > room + 1e-9:
        raise ConfigError(
            f"detect_delay {seconds(d)} s puts the detection of the failure at {seconds(latest)} s after the end "
            f"of its run with config {entry.given} (at most {seconds(latest + room)} s: {what}, or settle_timeout "
            f"{seconds(st)} s after the failure), so its response would never happen; allowed: detect_delay <= "
            f"{seconds(room)} s, or a longer settle_timeout (vary: {{settle_timeout: [...]}})",
            file=file,
            field="failures.detect_delay",
        )
    if isinstance(times, TimesRange):
        r = f"{{from: {seconds(times.start)}, to: {seconds(times.to)}, count: {times.count}}}"
        if times.to > T + 1e-9:
            raise ConfigError(
                f"to = {seconds(times.to)} s is past the end of the run of config {entry.given} ({what}); "
                f"allowed: to <= {seconds(T)}",
                file=file,
                field="failures.times.to",
            )
        for name, t in (("from", times.start), ("to", times.to)):
            if not _on_grid(t, h):
                lo = math.floor(t / h + GRID_TOLERANCE) * h
                raise ConfigError(
                    f"{name} = {seconds(t)} s is not on {grid}; allowed: a multiple of {seconds(h)} s, "
                    f"e.g. {seconds(lo)} or {seconds(lo + h)}",
                    file=file,
                    field=f"failures.times.{name}",
                )
        bad = next((t for t in times.values() if not _on_grid(t, h)), None)
        if bad is not None:
            steps = round((times.to - times.start) / h)
            n = _nearest_count(steps, times.count)
            raise ConfigError(
                f"{r} spaces the times {seconds((times.to - times.start) / (times.count - 1))} s apart, so "
                f"{seconds(bad)} s is not on {grid}; allowed: a count with (to - from) / (count - 1) a multiple "
                f"of {seconds(h)} s, e.g. count: {n}",
                file=file,
                field="failures.times.count",
            )
        return
    for k, t in enumerate(times):
        if t > T + 1e-9:
            raise ConfigError(
                f"{seconds(t)} s is past the end of the run of config {entry.given} ({what}); "
                f"allowed: times from 0 to {seconds(T)} s",
                file=file,
                field=f"failures.times.{k}",
            )
        if not _on_grid(t, h):
            lo = math.floor(t / h + GRID_TOLERANCE) * h
            raise ConfigError(
                f"{seconds(t)} s is not on {grid}; allowed: multiples of {seconds(h)} s, "
                f"e.g. {seconds(lo)} or {seconds(lo + h)}",
                file=file,
                field=f"failures.times.{k}",
            )


def parse_campaign(raw: Any, file: Path | str | None = None) -> Campaign:
    """Validate a campaign mapping (see the module docstring); paths resolve against the file's folder."""
    from ftqp.experiment.build.robot import load_config_robot

    file = Path(file) if file is not None else None
    if not isinstance(raw, dict):
        raise ConfigError("a campaign file must be a mapping with keys name, configs, vary, failures, plant", file=file)
    try:
        spec = CampaignSpec.model_validate(raw)
    except ValidationError as exc:
        raise config_error(exc, file, CampaignSpec) from None
    base = file.resolve().parent if file is not None else None
    entries = []
    for i, given in enumerate(spec.configs):
        try:
            path = _config_path(given, base)
        except ConfigError as exc:
            raise ConfigError(f"'{given}': {_bare(exc)}", file=file, field=f"configs.{i}") from None
        entries.append(ConfigEntry(given, path, ""))
    keys = list(spec.vary)
    variants = [dict(zip(keys, combo)) for combo in itertools.product(*(spec.vary[k] for k in keys))]
    joints_of: dict[str, list[str]] = {}
    for i, entry in enumerate(entries):
        robots: dict[str, list[str]] = {}
        files: set[str] = {str(entry.path)}
        for variant in variants:
            cfg = _check_config(file, i, entry, variant, spec)
            files |= {str(cfg.robot_path)} | ({str(cfg.task_file)} if cfg.task_file else set())
            rkey = canonical_json([str(cfg.robot_path), cfg.robot_options])
            if rkey not in robots:
                try:
                    robots[rkey] = list(load_config_robot(cfg).joint_names)
                except ConfigError as exc:
                    raise ConfigError(
                        f"the robot of config {entry.given} cannot be loaded: {_bare(exc)}",
                        file=file,
                        field=f"configs.{i}",
                    ) from None
            names = robots[rkey]
            for j, joint in enumerate(spec.failures.joints):
                if joint not in names:
                    raise ConfigError(
                        f"joint '{joint}' is not a joint of the robot of config {entry.given}; allowed: {', '.join(names)}",
                        file=file,
                        field=f"failures.joints.{j}",
                    )
            joints_of[entry.given] = names
        entry.digest = file_digest(*sorted(files))
    times = spec.failures.time_values()
    return Campaign(spec, file.resolve() if file is not None else None, entries, variants, times, joints_of)


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file (or the name of a shipped campaign, ``fig56``)."""
    path = resolve_campaign(path)
    return parse_campaign(read_yaml(path, "campaign"), path)


__all__ = [
    "MODES",
    "RESPONSES",
    "Campaign",
    "CampaignSpec",
    "ConfigEntry",
    "FailuresSpec",
    "TimesRange",
    "campaign_files",
    "check_times",
    "load_campaign",
    "parse_campaign",
    "refuse_floating_base",
    "resolve_campaign",
    "run_config_raw",
    "set_dotted",
]
