"""The robot of a run and where it starts: the model loaded with the config's options, and q(0)
from ``initial: {q}`` or ``{keyframe}`` (``{search}`` is :mod:`ftqp.experiment.build.arm`'s)."""

from __future__ import annotations

import difflib

import numpy as np

from ftqp.errors import ConfigError, InputError
from ftqp.model.robot import FloatingBase, Robot, load_robot
from ftqp.model.urdf import ERD_PREFIX


def load_config_robot(cfg) -> Robot:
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
            raise ConfigError(exc.message, file=cfg.source, field=f"robot.{exc.field}") from None
        raise


def initial_q(cfg, names: list[str], neutral: np.ndarray) -> np.ndarray:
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


def start_q(cfg, wb) -> tuple[np.ndarray, dict]:
    """q(0) of ``initial: {keyframe}`` or ``{q}`` on the model `wb`
    (:class:`~ftqp.control.state.WholeBodyModel`) and how it was found, checked inside the joint
    limits (quaternions of unit norm)."""
    spec = cfg.initial
    if spec.keyframe is not None:
        try:
            q0 = wb.keyframe(spec.keyframe)
        except InputError as exc:
            raise cfg.error(str(exc), "initial.keyframe") from None
        how = {"method": "keyframe", "keyframe": spec.keyframe}
        fld = "initial"
    else:
        q0 = initial_q(cfg, wb.qpos_names, wb.neutral())
        if q0.shape != (wb.nq,):
            raise cfg.error(
                f"q must have nq = {wb.nq} entries ({', '.join(wb.qpos_names)}), got {len(spec.q)}", "initial.q"
            )
        if wb.robot is not None:
            try:
                wb.robot.check_q(q0, "the start")
            except InputError as exc:
                raise cfg.error(str(exc), "initial.q") from None
        how = {"method": "given", "candidates": 1}
        fld = "initial.q"
    bad = [
        f"{n} = {q0[a]:.6g} not in [{lo:.6g}, {hi:.6g}]"
        for n, a, lo, hi in zip(wb.joint_names, wb.joint_qpos, wb.lower, wb.upper, strict=True)
        if not (lo - 1e-9 <= q0[a] <= hi + 1e-9)
    ]
    if bad:
        raise cfg.error(f"the start is outside the joint limits: {'; '.join(bad)}", fld)
    return q0, how


__all__ = ["initial_q", "load_config_robot", "start_q"]
