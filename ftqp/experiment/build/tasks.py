"""The tasks and limits of a run as controller objects (:mod:`ftqp.control.tasks`,
:mod:`ftqp.control.limits`), every name and size checked against the model: a wrong item is a
:class:`~ftqp.errors.ConfigError` naming ``tasks.<i>.<field>`` (or ``limits.<i>.<field>``) and
what is allowed."""

from __future__ import annotations

import difflib
import math
from typing import Any

import mujoco
import numpy as np

from ftqp.errors import ConfigError, FtqpError, InputError


def _names(m, obj, start: int, count: int) -> list[str]:
    return [n for n in (mujoco.mj_id2name(m, obj, k) for k in range(start, count)) if n]


def no_frame(wb, name: str) -> str:
    """The message for a frame name that is neither a site nor a body of the model."""
    m = wb.model
    names = _names(m, mujoco.mjtObj.mjOBJ_SITE, 0, m.nsite) + _names(m, mujoco.mjtObj.mjOBJ_BODY, 1, m.nbody)
    close = difflib.get_close_matches(name, names, n=3)
    return (
        f"no site or body named '{name}'"
        + (f"; close: {', '.join(close)}" if close else "")
        + f"; sites and bodies: {', '.join(names)}"
    )


def _body(cfg, wb, name: str, fld: str) -> None:
    if mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_BODY, name) < 0:
        bodies = _names(wb.model, mujoco.mjtObj.mjOBJ_BODY, 1, wb.model.nbody)
        raise cfg.error(f"no body named '{name}'; bodies: {', '.join(bodies)}", fld)


def frame_name(it, robot) -> str:
    """The frame of a frame item: its own, or the robot's end effector when it names none."""
    if it.frame is not None:
        return it.frame
    return robot.default_frame()


def check_task_names(cfg, wb, robot) -> None:
    """Every name a task item gives (frames, bodies, joints) and the sizes of its targets exist in
    the model."""
    from ftqp.model.kinematics import parse_axes

    for i, it in enumerate(cfg.tasks):
        for fld in ("frame", "relative_to"):
            name = getattr(it, fld, None)
            if fld == "frame" and it.type == "frame":
                try:
                    name = frame_name(it, robot)
                except FtqpError as exc:  # no frame named and no single end effector: the candidates
                    raise cfg.error(str(exc), f"tasks.{i}.frame") from None
            if name is not None:
                try:
                    wb.frame(name)
                except InputError:
                    raise cfg.error(no_frame(wb, name), f"tasks.{i}.{fld}") from None
        if it.type == "com" and it.body is not None:
            _body(cfg, wb, it.body, f"tasks.{i}.body")
        if it.type == "joint":
            for j in it.joints:
                if j not in wb.joint_names:
                    raise cfg.error(
                        f"unknown joint '{j}'; hinge/slide joints: {', '.join(wb.joint_names)}", f"tasks.{i}.joints"
                    )
            if it.targets is not None and len(it.targets) != len(it.joints):
                raise cfg.error(
                    f"targets needs one number per joint ({len(it.joints)}), got {len(it.targets)}",
                    f"tasks.{i}.targets",
                )
        if it.type == "posture" and it.target is not None and len(it.target) != wb.nq:
            raise cfg.error(
                f"target needs nq = {wb.nq} numbers ({', '.join(wb.qpos_names)}), got {len(it.target)}",
                f"tasks.{i}.target",
            )
        if it.type in ("frame", "relative_frame"):
            try:
                axes = parse_axes(it.track)
            except Exception as exc:
                raise cfg.error(str(exc).split(": ", 1)[-1], f"tasks.{i}.track") from None
            rot = bool(np.any(axes >= 3))
            if rot and it.target is not None and it.target.rot is None:
                raise cfg.error(
                    f"track {it.track!r} has rotation axes: the target needs rot (a rotation)", f"tasks.{i}.target"
                )
            path = getattr(it, "path", None)
            if rot and path is not None and path.poses()[0].rot is None:
                raise cfg.error(
                    f"track {it.track!r} has rotation axes but the path gives no rotation; give every path point "
                    "as {pos: [...], rot: [[...], [...], [...]]}, or track position axes only",
                    f"tasks.{i}.track",
                )


def _down(x: float, digits: int = 3) -> str:
    """`x` >= 0 to `digits` significant digits, rounded down (a bound the user can write and is
    inside: 0.089459 -> 0.0894, where ``:.3g`` gives 0.0895, past it)."""
    if x <= 0:
        return "0"
    step = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return f"{math.floor(x / step) * step:.{digits}g}"


def build_tasks(cfg, robot) -> list:
    """Task objects of a config's ``tasks:`` list (unbound)."""
    from ftqp.control.tasks import make_task
    from ftqp.trajectory.paths import check_rotation, path_from_spec

    out = []
    for i, it in enumerate(cfg.tasks):
        kw: dict[str, Any] = {"name": it.name, "gain": it.feedback_gain}
        if it.type != "contact":
            kw["hard"] = bool(it.hard)
            kw["weight"] = it.weight
            if it.kp is not None or it.kd is not None:  # the acceleration level's gains
                kw.update(kp=it.kp, kd=it.kd)
        if it.type in ("frame", "relative_frame"):
            kw.update(frame=frame_name(it, robot) if it.type == "frame" else it.frame, track=it.track)
            if it.target is not None:
                rot = None if it.target.rot is None else check_rotation(it.target.rot)
                kw["target"] = (np.asarray(it.target.pos, dtype=float), rot)
            if it.type == "frame" and it.path is not None:
                kw["path"] = path_from_spec(it.path)
            if it.type == "relative_frame":
                kw["relative_to"] = it.relative_to
        elif it.type == "contact":
            kw.update(frame=it.frame, track=it.track)
            # the acceleration level's force points, friction and drift gain (None: the task's defaults)
            extra = {"points": it.points, "sites": it.sites, "mu": it.mu, "f_min": it.f_min, "faces": it.faces}
            kw.update({k: v for k, v in extra.items() if v is not None})
            if it.kd is not None:
                kw["kd"] = it.kd
        elif it.type == "com":
            kw.update(axes=list(it.axes), target=it.target, body=it.body)
        elif it.type == "posture":
            kw["target"] = it.target
        elif it.type == "joint":
            kw.update(joints=it.joints, targets=it.targets)
        try:
            out.append(make_task(it.type, **kw))
        except ConfigError as exc:  # a contact's field (its message names the contact)
            sub = (exc.field or "").rpartition(".")[2]
            raise cfg.error(exc.message, f"tasks.{i}.{sub}" if sub else f"tasks.{i}") from None
        except InputError as exc:
            raise cfg.error(str(exc), f"tasks.{i}") from None
    return out


def posture_keyframes(cfg, wb, tasks) -> None:
    """Posture targets given as a keyframe of the model."""
    for i, it in enumerate(cfg.tasks):
        if it.type == "posture" and it.keyframe is not None:
            try:
                tasks[i].target = wb.keyframe(it.keyframe)
            except InputError as exc:
                raise cfg.error(str(exc), f"tasks.{i}.keyframe") from None


def build_limits(cfg, wb, q0) -> list:
    """The ``limits:`` objects, bound and placed at q0 (kinematics at q0 are current), the start
    checked: a support polygon of at least 3 points, not collinear, with the CoM inside it shrunk
    by the margin."""
    from ftqp.control.limits import ComSupport

    out = []
    for i, li in enumerate(cfg.limits):
        for name in li.sites or []:
            if mujoco.mj_name2id(wb.model, mujoco.mjtObj.mjOBJ_SITE, name) < 0:
                sites = _names(wb.model, mujoco.mjtObj.mjOBJ_SITE, 0, wb.model.nsite)
                raise cfg.error(f"no site named '{name}'; sites: {', '.join(sites) or 'none'}", f"limits.{i}.sites")
        for name in li.frames or {}:
            try:
                wb.frame(name)
            except InputError:
                raise cfg.error(no_frame(wb, name), f"limits.{i}.frames.{name}") from None
        if li.body is not None:
            _body(cfg, wb, li.body, f"limits.{i}.body")
        lim = ComSupport(sites=li.sites, points=li.points, frames=li.frames, margin=li.margin, body=li.body)
        try:
            lim.bind(wb, cfg.dt)
            lim.reset(q0)
        except InputError as exc:
            raise cfg.error(str(exc), f"limits.{i}") from None
        inside = lim.inside_margin()  # the start check: a CoM outside the shrunk polygon has no step
        if inside < -1e-9:
            room = inside + lim.margin
            where = f"{room:.3g} m inside the polygon itself" if room >= 0 else f"{-room:.3g} m outside the polygon"
            raise cfg.error(
                f"the start's CoM ground projection is {-inside:.3g} m outside the support polygon shrunk by the "
                f"margin {lim.margin:g} m ({where}): no step could keep it inside; allowed: "
                + (f"a margin ≤ {_down(room)} m, or " if room >= 0 else "")
                + "a start with the CoM over the support",
                f"limits.{i}.margin" if room >= 0 else "initial",
            )
        out.append(lim)
    return out


__all__ = ["build_limits", "build_tasks", "check_task_names", "frame_name", "no_frame", "posture_keyframes"]
