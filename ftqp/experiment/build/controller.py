"""The controller of a run: the arm controllers of the paper's setting
(:func:`ftqp.control.controllers.make_controller`: ``qp``, ``gradient_projection``,
``minimum_norm``) or the whole-body controller (:class:`ftqp.control.wholebody.WholeBodyController`),
with the rate caps of ``controller.rate_cap``.

``rate_cap``: absent or ``null`` — the model's joint velocity limits (when the model gives none,
the run is uncapped, a warning says so and the verdict records it); ``none`` (the word) — no caps,
on purpose; a number — every joint capped at it (rad/s, m/s; for ``gradient_projection`` a cap on
‖q̇‖, the paper's Fig. 8).
"""

from __future__ import annotations

import logging

import numpy as np

from ftqp.errors import ConfigError, FtqpError, InputError

log = logging.getLogger("ftqp.experiment.build")


def rate_cap(cfg, velocity_limit: np.ndarray) -> tuple[float | tuple[float, ...] | None, str]:
    """(the controllers' ``rate_cap``, its source): a number ("config"); the model's velocity
    limits ("model"); None with source "none" (the config said ``none``) or "unknown" (nothing
    known: a warning, and the verdict records it)."""
    c = cfg.controller.rate_cap
    if c == "none":
        return None, "none"
    if c is not None:
        return float(c), "config"
    vl = np.asarray(velocity_limit, dtype=float)
    if not np.any(np.isfinite(vl)):
        return None, "unknown"
    return tuple(float(v) for v in vl), "model"


def warn_uncapped(name: str, joint_names, velocity_limit, source: str) -> None:
    """The one warning of a run whose rate caps are not (all) known."""
    if source == "unknown":
        log.warning(
            "no joint rate cap known: robot '%s' gives no velocity limits and the config sets no rate_cap; "
            "the run is uncapped (set controller.rate_cap to a number, or to none to say so)",
            name,
        )
    elif source == "model" and not np.all(np.isfinite(velocity_limit)):
        missing = [joint_names[i] for i in np.flatnonzero(~np.isfinite(velocity_limit))]
        log.warning("robot '%s' gives no velocity limit for joints %s: they run uncapped", name, missing)


def arm_controller(cfg, robot, arm, terms, cap):
    """(params, controller) of the paper's setting."""
    from ftqp.control.controllers import ControllerParams, make_controller

    c = cfg.controller
    try:
        params = ControllerParams(
            type=c.type, cost=c.cost, gain=c.gain, solver=c.solver, rate_cap=cap, feedback_gain=c.feedback_gain,
            objective=c.objective, dt=cfg.dt, damping=cfg.damping,
        )  # fmt: skip
        return params, make_controller(robot, arm.task, arm.path, terms, params)
    except ConfigError as exc:
        raise ConfigError(exc.message, file=cfg.source, field=exc.field) from None
    except FtqpError as exc:  # e.g. SolverNotFound: the message lists what is installed
        raise ConfigError(str(exc), file=cfg.source, field="controller") from None


def wholebody_controller(cfg, wb, tasks, terms, limits, cap, q0):
    """(params, controller) of a whole-body run, reset at q0."""
    from ftqp.control.wholebody import WholeBodyController, WholeBodyParams

    c = cfg.controller
    if c.base_velocity_limit is not None and wb.free_dof < 0:
        raise cfg.error(
            f"the robot '{wb.name}' has no floating base (free joint) to limit; allowed: base_velocity_limit on a "
            "floating-base robot (an MJCF free joint, or robot: {path, base: floating}), or leave it out",
            "controller.base_velocity_limit",
        )
    bvl = None if c.base_velocity_limit is None else (c.base_velocity_limit.linear, c.base_velocity_limit.angular)
    params = WholeBodyParams(
        type=c.type, cost=c.cost, gain=c.gain, solver=c.solver, rate_cap=cap, feedback_gain=c.feedback_gain,
        objective=c.objective, dt=cfg.dt, damping=cfg.damping, base_velocity_limit=bvl,
    )  # fmt: skip
    try:
        ctrl = WholeBodyController(wb, tasks, terms, params, limits)
        ctrl.reset(q0)
    except (InputError, ConfigError) as exc:
        raise cfg.error(str(exc), getattr(exc, "field", None) or "tasks") from None
    except FtqpError as exc:
        raise cfg.error(str(exc), "controller") from None
    return params, ctrl


def acceleration_controller(cfg, wb, tasks, terms, limits, q0):
    """(params, controller) of a ``controller.level: acceleration`` run
    (:class:`ftqp.control.acceleration.AccelerationController`), reset at q0 at rest. A contact's
    bad points, sites or friction are a ConfigError at ``tasks.<i>.<field>``."""
    from ftqp.control.acceleration import AccelerationController, AccelerationParams
    from ftqp.experiment.config.controller import ACCELERATION_ONLY

    c = cfg.controller
    if c.base_velocity_limit is not None and wb.free_dof < 0:
        raise cfg.error(
            f"the robot '{wb.name}' has no floating base (free joint) to limit; allowed: base_velocity_limit on a "
            "floating-base robot, or leave it out",
            "controller.base_velocity_limit",
        )
    bvl = None if c.base_velocity_limit is None else (c.base_velocity_limit.linear, c.base_velocity_limit.angular)
    given = {f: getattr(c, f) for f in ACCELERATION_ONLY if getattr(c, f) is not None}
    try:
        params = AccelerationParams(
            type=c.type, dt=cfg.dt, timestep=cfg.plant.timestep, gain=c.gain, solver=c.solver,
            base_velocity_limit=bvl, objective=c.objective, **given,
        )  # fmt: skip
    except ConfigError as exc:
        raise cfg.error(exc.message, exc.field or "controller") from None
    index = {t.name: i for i, t in enumerate(cfg.tasks)}
    try:
        ctrl = AccelerationController(wb, tasks, terms, params, limits)
        ctrl.reset(q0)
    except ConfigError as exc:  # a contact's field: "<task name>.<field>"
        name, _, sub = (exc.field or "").rpartition(".")
        if name in index:
            raise cfg.error(exc.message, f"tasks.{index[name]}.{sub}") from None
        raise cfg.error(exc.message, exc.field or "tasks") from None
    except InputError as exc:
        raise cfg.error(str(exc), getattr(exc, "field", None) or "tasks") from None
    except FtqpError as exc:
        raise cfg.error(str(exc), "controller") from None
    return params, ctrl


__all__ = ["acceleration_controller", "arm_controller", "rate_cap", "warn_uncapped", "wholebody_controller"]
