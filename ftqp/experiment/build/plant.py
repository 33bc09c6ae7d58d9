"""The plant of a run and its failure events: what the controller's commands act on
(:mod:`ftqp.sim.plants`), and the ``failures:`` checked against the robot and the horizon."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftqp.errors import ConfigError, InputError
from ftqp.experiment.config.failures import LOCKED_DAMPING, MODES, RESPONSES
from ftqp.sim.plants import KinematicPlant, MujocoPlant, Plant

#: why a floating-base robot has no physics at the velocity level (the message after "plant.type: ...")
FLOATING_REFUSED = (
    "physics for a floating-base robot needs the acceleration-level controller (contact forces and torques): "
    "set controller.level: acceleration (its plant is {type: mujoco, actuation: torque}); a velocity QP has no "
    "contact forces to keep the unactuated base up"
)


@dataclass(frozen=True)
class FailureEvent:
    """One failure to happen (a :class:`~ftqp.experiment.config.failures.FailureSpec`, validated)."""

    joint: str
    at: float
    mode: str = "free_swinging"
    damping: float = 0.0
    detect_delay: float = 0.0
    response: str = "hold"


def events_from_config(cfg) -> list[FailureEvent]:
    return [
        FailureEvent(f.joint, float(f.at), f.mode, float(f.damping), float(f.detect_delay), f.response)
        for f in cfg.failures
    ]


def _fmt(t: float) -> str:
    """A time as the user would write it: no float artefacts (12 digits)."""
    return f"{t:.12g}"


def check_failures(cfg, joint_names, events=None, *, once: bool = True, horizon: float | None = None) -> list:
    """The failures of `cfg` (or `events`) checked against the robot's joints: a ConfigError
    naming the field and what is allowed (an unknown joint lists the joints). `once`: a joint may
    fail only once in the run (a sweep's failures are alternatives, each in its own branch).
    `horizon` (s, when given): a failure must happen within it."""
    events = events_from_config(cfg) if events is None else list(events)
    seen = set()
    for i, e in enumerate(events):
        fld = f"failures.{i}"
        if e.joint not in joint_names:
            raise ConfigError(
                f"unknown joint '{e.joint}'; allowed: the joints of the robot: {', '.join(joint_names)}",
                file=cfg.source,
                field=f"{fld}.joint",
            )
        if once and e.joint in seen:
            raise ConfigError(f"joint '{e.joint}' fails twice; a joint can fail once", file=cfg.source, field=fld)
        seen.add(e.joint)
        if e.mode not in MODES:
            raise ConfigError(f"got {e.mode!r}; allowed: {', '.join(MODES)}", file=cfg.source, field=f"{fld}.mode")
        if e.response not in RESPONSES:
            raise ConfigError(
                f"got {e.response!r}; allowed: {', '.join(RESPONSES)}", file=cfg.source, field=f"{fld}.response"
            )
        if cfg.plant.type == "kinematic" and e.mode == "free_swinging":
            raise ConfigError(
                f"a free_swinging failure of joint '{e.joint}' needs physics: the kinematic plant has no mass; "
                "allowed: mode locked, or plant: {type: mujoco} (ftqp run --plant mujoco)",
                file=cfg.source,
                field=f"{fld}.mode",
            )
        for name, v in (("at", e.at), ("damping", e.damping), ("detect_delay", e.detect_delay)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"got {v!r}; allowed: a finite number >= 0", file=cfg.source, field=f"{fld}.{name}")
        if e.mode == "locked" and e.damping > 0:
            raise ConfigError(
                f"got {e.damping:g} with mode locked; {LOCKED_DAMPING}", file=cfg.source, field=f"{fld}.damping"
            )
        if horizon is not None and e.at > horizon + 1e-9:
            raise ConfigError(
                f"a failure at {_fmt(e.at)} s is past the run's horizon of {_fmt(horizon)} s; "
                f"allowed: 0 <= at <= {_fmt(horizon)}",
                file=cfg.source,
                field=f"{fld}.at",
            )
        if horizon is not None:
            # the run ends at most settle_timeout s after the failure, or at the horizon if later
            st = float(cfg.settle_timeout)
            last = max(horizon, e.at + st)
            if e.at + e.detect_delay > last + 1e-9:
                raise ConfigError(
                    f"detect_delay {_fmt(e.detect_delay)} s puts the detection of the failure at {_fmt(e.at)} s at "
                    f"{_fmt(e.at + e.detect_delay)} s, after the run has ended (at {_fmt(last)} s at the latest: the "
                    f"horizon {_fmt(horizon)} s, or settle_timeout {_fmt(st)} s after the failure), so its response "
                    f"({e.response}) would never happen; allowed: detect_delay <= {_fmt(last - e.at)} s, or a "
                    "settle_timeout longer than the detect_delay",
                    file=cfg.source,
                    field=f"{fld}.detect_delay",
                )
    return events


def check_physics(cfg, wb) -> None:
    """A mujoco plant or failures at the velocity level need a fixed-base robot with hinge and
    slide joints only (nq = nv): a ConfigError naming ``controller.level`` (the way to physics on
    a floating base). The acceleration level on the torque plant takes any robot."""
    if cfg.controller.level == "acceleration" and cfg.plant.torque:
        return
    if wb.free_dof >= 0 or wb.nq != wb.nv or len(wb.joint_names) != wb.nv:
        from ftqp.experiment.config.controller import VELOCITY_ONLY

        what = f"plant: {cfg.plant.type}" if cfg.plant.type != "kinematic" else "failures"
        drop = [f"controller.{f}" for f in VELOCITY_ONLY if f in cfg.controller.model_fields_set]
        drop += [f"tasks.{i}.feedback_gain" for i, it in enumerate(cfg.tasks) if it.feedback_gain is not None]
        also = f" and leave out the velocity level's {', '.join(drop)}" if drop else ""
        raise ConfigError(
            f"{FLOATING_REFUSED} ({what} asked for on {wb.name}, nq = {wb.nq}, nv = {wb.nv}); allowed on this "
            f"robot: controller.level: acceleration{also}, or plant: kinematic with no failures",
            file=cfg.source,
            field="controller.level",
        )


def make_plant(cfg, robot, controller=None) -> Plant:
    """The plant of a run config (``plant:``): kinematic, the servo plant, or the torque plant
    (:class:`ftqp.sim.torque_plant.TorquePlant`: the controller's contact points give collision
    geometry to bodies without any; the controller runs every ``dt``, τ held in between)."""
    p = cfg.plant
    if p.type == "kinematic":
        return KinematicPlant(robot)
    if p.torque:
        from ftqp.sim.torque_plant import TorquePlant

        try:
            return TorquePlant(
                robot, contacts=controller.points, timestep=p.timestep, control_dt=cfg.dt,
                contact=p.contact.settings(),
            )  # fmt: skip
        except InputError as exc:
            raise ConfigError(str(exc), file=cfg.source, field="plant") from None
    try:
        return MujocoPlant(robot, timestep=p.timestep, kp=p.servo.kp, kd=p.servo.kd, joint_limits=p.joint_limits)
    except InputError as exc:
        raise ConfigError(str(exc), file=cfg.source, field="plant") from None


__all__ = ["FLOATING_REFUSED", "FailureEvent", "check_failures", "check_physics", "events_from_config", "make_plant"]
