"""Whether a run worked: its verdict (``ok``, ``degraded`` or ``failed``) and the reasons.

A pure function of a run's summary (:func:`ftqp.experiment.summary.summarize` puts it into ``summary.json``):

* **failed** — a hard task's error exceeded the tolerance at some step (position axes in m,
  rotation axes in rad, joint tasks in rad or m, each against ``tolerance``); a step was stuck;
  the CoM left a shrunk support polygon by more than the tolerance; the run stopped early (interrupted, or an error
  mid-run: ``completed: false``); the start check failed (the start configuration is singular
  for the task: smallest singular value of the task Jacobian below ``singular_threshold``); or a
  joint left its limits (by more than 1e-9; on a ``mujoco`` plant, by more than ``tolerance``); most
  steps were unsolved (the robot held still: ``solver_failures`` > half the steps); or a torque
  run's robot fell, or a torque exceeded its limit.
* **degraded** — tracking held, but some steps were scaled (the commanded task velocity was not
  feasible under the rate caps and joint limits), no rate cap was known for some or all joints,
  or a joint rate exceeded the model's velocity limit, or (a ``mujoco`` plant) the servo passed a
  joint limit by no more than ``tolerance``: the commands stayed inside, the servo lagged them;
  or a torque run's model gave no torque limit for some actuated joint.
* **ok** — none of these.

The reasons are one-line strings, failures first.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

OK, DEGRADED, FAILED = "ok", "degraded", "failed"

#: a joint beyond its limit by more than this (rad or m) has left its range
LIMIT_SLACK = 1e-9


def _g(v: float) -> str:
    return f"{v:.3g}"


def verdict(s: Mapping[str, Any]) -> tuple[str, list[str]]:
    """(verdict, reasons) of a run summary. Keys read (a missing key is not judged):

    ``completed``, ``reason``, ``steps``; ``tolerance``, ``tolerance_exceeded_at`` ({t, step, task});
    ``start_check`` ({sigma_min, singular_threshold}); ``max_limit_violation``, ``plant`` ({type});
    ``infeasible_steps``, ``min_task_velocity_scale``, ``solver_failures``;
    ``rate_cap_source`` ("config" | "model" | "none" | "unknown"), ``uncapped_joints``;
    ``velocity_limit_exceeded`` ({joint, rate, limit, t} or None); ``stuck_steps``,
    ``first_stuck_t`` and ``tasks`` ({name: {hard, max_position_error, max_rotation_error} (None:
    no such axes tracked) or {hard, max_joint_error} for joint-space tasks}: every hard task
    against the tolerance).
    """
    failed: list[str] = []
    degraded: list[str] = []

    if s.get("completed") is False:
        why = s.get("reason") or "no reason recorded"
        failed.append(f"the run stopped early after {s.get('steps', 0)} steps: {why}")

    tol = s.get("tolerance")
    tasks = s.get("tasks") or {}
    hard = [name for name, task in tasks.items() if task.get("hard")]
    where = s.get("tolerance_exceeded_at") or {}
    for name in hard:  # every hard task against the tolerance
        task = tasks[name]
        if tol is None:
            break
        who = "" if len(hard) == 1 else f"task '{name}': "
        at = f" (first at t = {_g(where['t'])} s)" if "t" in where and where.get("task", name) == name else ""
        for key, what, unit in (
            ("max_position_error", "position error", "m"),
            ("max_rotation_error", "rotation error", "rad"),
            ("max_joint_error", "joint error", "rad or m"),
        ):
            e = task.get(key)
            if e is not None and e > tol:
                failed.append(f"{who}{what} {_g(e)} {unit} exceeded the tolerance {_g(tol)} {unit}{at}")

    stuck = s.get("stuck_steps") or 0
    if stuck > 0:
        at = s.get("first_stuck_t")
        failed.append(
            f"{stuck} step(s) stuck: the contacts and limits admitted no motion even with the other hard tasks "
            f"stopped (s = 0)" + (f", first at t = {_g(at)} s" if at is not None else "")
        )

    for i, lim in enumerate(s.get("limits") or []):  # com_support of a tasks: run
        low = lim.get("min_margin") if isinstance(lim, Mapping) else None
        if tol is not None and low is not None and low < -tol:
            failed.append(
                f"com_support {i}: the CoM ground projection left the support polygon shrunk by its margin "
                f"{_g(lim.get('margin', 0.0))} m, by up to {_g(-low)} m (more than the tolerance)"
            )

    story = [failure_story(f) for f in s.get("failures") or () if isinstance(f, Mapping) and "fell" in f]
    if s.get("fell"):  # a torque run (ftqp.experiment.contacts)
        at = s.get("fell_at")
        failed.append(
            "the robot fell"
            + (f" at t = {_g(at)} s" if at is not None else "")
            + (f": {s['fell_reason']}" if s.get("fell_reason") else "")
        )
    if s.get("torque_limit_exceeded"):
        failed.append(f"a torque exceeded its limit (up to {_g(s.get('max_torque_fraction', 0.0))} × the limit)")

    sc = s.get("start_check") or {}
    smin, thr = sc.get("sigma_min"), sc.get("singular_threshold")
    if smin is not None and thr is not None and smin < thr:
        failed.append(
            f"start check failed: the start configuration is singular for the task (smallest singular value "
            f"of the task Jacobian {smin:.3g} < singular_threshold {thr:.3g})"
        )

    viol = s.get("max_limit_violation")
    physics = isinstance(s.get("plant"), Mapping) and s["plant"].get("type") == "mujoco"
    if viol is not None and viol > LIMIT_SLACK:
        if physics and tol is not None and viol <= tol:
            # the controller's commands stay inside the limits; a servo that lags them passes a
            # limit it is driven against by a little: judged against the tolerance, not 1e-9
            if s["plant"].get("actuation") == "torque":  # the QP bounds v̇ over its period; MuJoCo integrates
                who = "the torque plant's robot (the QP bounds the limits over its control period)"
            else:
                who = "the servo"
            degraded.append(
                f"{who} passed a joint limit by up to {_g(viol)} rad or m (physics plant; within the "
                f"tolerance {_g(tol)})"
            )
        else:
            failed.append(f"a joint left its limits (by up to {_g(viol)} rad or m)")

    held = s.get("solver_failures") or 0
    steps = s.get("steps") or 0
    if steps and held > steps / 2:  # the controller did nothing useful: most steps held still
        failed.append(f"{held} of {steps} steps were unsolved (the robot held still): the run did not do its task")

    n_scaled = s.get("infeasible_steps") or 0
    if n_scaled > 0:
        smin_task = s.get("min_task_velocity_scale")
        low = f", lowest s = {_g(smin_task)}" if smin_task is not None else ""
        held = s.get("solver_failures") or 0
        held_txt = f"; {held} unsolved (arm held still)" if held else ""
        degraded.append(
            f"{n_scaled} of {s.get('steps', '?')} steps scaled the commanded task velocity "
            f"(infeasible under the rate caps and joint limits{low}{held_txt})"
        )

    src = s.get("rate_cap_source")
    if src == "unknown":
        degraded.append(
            "no joint rate cap known: the robot model gives no velocity limits and the config sets no "
            "rate_cap (set a number, or rate_cap: none to run uncapped on purpose)"
        )
    elif src == "model" and s.get("uncapped_joints"):
        joints = ", ".join(s["uncapped_joints"])
        degraded.append(f"no velocity limit known for joints {joints}: they ran uncapped")

    if s.get("torque_limited") is False:
        degraded.append(
            "no torque limit known for some actuated joints: the acceleration-level QP bounded no torque there "
            "(give the model <motor ctrlrange>, forcerange or URDF <limit effort>)"
        )

    over = s.get("velocity_limit_exceeded")
    if over:
        degraded.append(
            f"joint rate exceeded the model's velocity limit: {over['joint']} at {_g(over['rate'])} > "
            f"{_g(over['limit'])} (t = {_g(over['t'])} s)"
        )

    if failed:
        return FAILED, story + failed + degraded
    if degraded:
        return DEGRADED, story + degraded
    return OK, story


def failure_story(f: Mapping[str, Any]) -> str:
    """What one failure of a torque run did, in one line (issue 15 §2): the joint, its mode and
    time, whether the robot stayed up, what the hard tasks gave up and where they ended, e.g.
    "right_elbow_joint failed free-swinging at 2 s; the robot stayed up; right_hand followed as a
    weighted term from then on (its chain lost the joint); the hard tasks were scaled to s = 0.4
    for 1.3 s; right_hand ended 0.03 m from its path"."""
    mode = str(f.get("mode", "")).replace("_", "-")
    parts = [f"{f.get('joint')} failed {mode} at {_g(f.get('at') or 0.0)} s"]
    if f.get("detect_delay"):
        parts[0] += f" (known {_g(1e3 * f['detect_delay'])} ms later)"
    if f.get("response") == "hold":
        parts[0] += ", response hold"
    parts.append(f"the robot fell at {_g(f['fell_at'])} s" if f.get("fell") else "the robot stayed up")
    demoted = f.get("demoted_tasks") or []
    if demoted:
        parts.append(f"{', '.join(demoted)} followed as a weighted term from then on (its chain lost the joint)")
    if f.get("scaled_time"):
        parts.append(
            f"the hard tasks were scaled to s = {_g(f.get('min_scale_after') or 0.0)} for {_g(f['scaled_time'])} s"
        )
    ends = f.get("final_task_errors") or {}
    if ends:
        parts.append(", ".join(f"{name} ended {_g(err)} m from its path" for name, err in ends.items()))
    return "; ".join(parts)


__all__ = ["DEGRADED", "FAILED", "OK", "failure_story", "verdict"]
