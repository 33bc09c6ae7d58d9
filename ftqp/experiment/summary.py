"""The summary of a run (``summary.json``): one function, :func:`summarize`, over the records of
any run, with the sections that apply to it.

Every run: the head (name, completed, reason, verdict and its reasons, filled in last from the
whole summary by :func:`ftqp.experiment.verdict.verdict`), the model's names, the start, each
task's largest errors (``tasks``; the verdict judges every hard task against ``tolerance``), the
criterion (worst, mean, final f = Σ scale·kᵀWk), joint rates against the rate caps and the model's
velocity limits, joint-limit violations, scaled and stuck steps, the step's wall time (the first,
warm-up step reported apart as ``step_us_first``), the controller and solver, versions and machine.
``limits`` and ``min_com_margin`` (com_support), ``max_contact_drift`` (contacts), the base tilt
(floating base), ``plant`` / ``failures`` / ``settle_timeout`` (a physics plant or failures:
:mod:`ftqp.experiment.loop.failures`; ``warnings`` when a failure's detection came after the run
ended, so that its response never happened) where they apply; a torque run (the acceleration level)
its contacts, torques, base and fall (:mod:`ftqp.experiment.contacts`). Runs in the paper's setting
(:mod:`ftqp.experiment.build.arm`) also give ``task``, ``start_check``, the criterion normalised by
its global maximum (``*_normalized_criterion``) and the inverse-dynamics torques
(:mod:`ftqp.experiment.torques`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ftqp.experiment.build.arm import tracked_axes
from ftqp.experiment.verdict import verdict
from ftqp.provenance import host, run_versions

log = logging.getLogger(__name__)


@dataclass
class Summary:
    """A run's summary and the derived arrays its CSV and plots need."""

    data: dict
    fmax: float = float("nan")  #: the criterion's global maximum (paper setting), else nan
    fmax_q: np.ndarray | None = None
    tau: np.ndarray | None = None  #: inverse-dynamics torques per row (paper setting)
    taug: np.ndarray | None = None
    nulls: dict = field(default_factory=dict)  #: key -> why it is null


def summary_head(cfg, config_path, final, completed: bool, reason: str | None) -> dict:
    """The first keys of every run's ``summary.json``."""
    return {
        "name": cfg.name or cfg.stem,
        "description": cfg.description,
        "config": str(Path(config_path).resolve()),
        "out": str(final),
        "completed": completed,
        "reason": reason,
        "verdict": None,  # filled in from the whole summary
        "verdict_reasons": [],
    }


def _finite_or_none(values) -> list:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def _peak(x: np.ndarray) -> float | None:
    finite = x[np.isfinite(x)]
    return float(np.max(np.abs(finite))) if finite.size else None


def _tasks(setup, rec, tol: float) -> tuple[dict, dict | None, float, float, float]:
    """Per task its largest errors; the first row a hard task left the tolerance; the largest
    hard position and rotation errors; the contacts' drift."""
    r = rec.rows
    out, first = {}, None
    hp = hr = drift = 0.0
    for j, t in enumerate(setup.tasks):
        e = rec.err[:r, j]
        entry: dict = {"type": t.type, "hard": t.hard, "weight": t.weight}
        if t.error_kind == "frame":
            mp = float(e[:, 0].max()) if r else 0.0
            mr = float(e[:, 1].max()) if r else 0.0
            entry.update(max_position_error=mp, max_rotation_error=mr if t.has_rot else None)
            over = (e[:, 0] > tol) | ((e[:, 1] > tol) & t.has_rot)
            if t.hard:
                hp, hr = max(hp, mp), max(hr, mr if t.has_rot else 0.0)
            if t.is_contact:
                drift = max(drift, mp)
        else:
            entry["max_joint_error"] = float(e[:, 0].max()) if r else 0.0
            over = e[:, 0] > tol
        if t.hard:
            rows = np.flatnonzero(over)
            if rows.size and (first is None or rows[0] < first["step"]):
                first = {"t": float(rec.t[rows[0]]), "step": int(rows[0]), "task": t.name}
                if rec.x.shape[1]:
                    first["x"] = rec.x[rows[0], :3].tolist()
        out[t.name] = entry
    return out, first, hp, hr, drift


def _rates(setup, rec) -> dict:
    """Joint rates: the peak, and against the model's velocity limits."""
    wb, r = setup.wb, rec.rows
    qd = rec.view("qd")[:, wb.joint_dof]
    out: dict = {"peak_joint_rate": None, "velocity_limit_exceeded": None}
    if not r or not wb.joint_dof.size:
        return out
    absqd = np.abs(qd)
    # ties within rounding (symmetric joints of a standing humanoid) go to the first row and joint,
    # so that a change of the last bits of the solution does not flip the name
    peak = float(absqd.max())
    kk, jj = np.unravel_index(int(np.argmax(absqd >= peak * (1.0 - 1e-9))), absqd.shape)
    out["peak_joint_rate"] = float(absqd[kk, jj])
    out["peak_joint_rate_at"] = {"t": float(rec.t[kk]), "joint": wb.joint_names[jj]}
    out["peak_joint_rate_norm"] = float(np.linalg.norm(qd, axis=1).max())
    out["velocity_limit_exceeded"] = _limit_exceeded(wb, rec, absqd)
    return out


def _limit_exceeded(wb, rec, absqd) -> dict | None:
    """The worst excursion of a joint rate (`absqd`: |q̇| of the recorded rows, per joint) beyond
    the model's velocity limit, or None (within, or no limit known)."""
    vl = np.asarray(wb.velocity_limit, dtype=float)
    known = np.isfinite(vl)
    if not np.any(known):
        return None
    ratio = absqd[:, known] / vl[known]
    k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    if not ratio[k, j] > 1.0 + 1e-6:
        return None
    i = int(np.flatnonzero(known)[j])
    return {
        "joint": wb.joint_names[i],
        "rate": float(absqd[k, i]),
        "limit": float(vl[i]),
        "t": float(rec.t[k]),
        "steps_over": int(np.sum(np.any(ratio > 1.0 + 1e-6, axis=1))),
    }


def _velocity_limit_exceeded(setup, rec) -> dict | None:
    """``_rates(setup, rec)["velocity_limit_exceeded"]`` without the peaks (what a verdict reads)."""
    wb = setup.wb
    if not rec.rows or not wb.joint_dof.size:
        return None
    return _limit_exceeded(wb, rec, np.abs(rec.view("qd")[:, wb.joint_dof]))


def _violation(wb, rec) -> float:
    """The largest excursion of a joint beyond its limits over the run (0 when within)."""
    qj = rec.view("q")[:, wb.joint_qpos]
    return float(max(0.0, np.max(np.maximum(qj - wb.upper, wb.lower - qj)))) if qj.size else 0.0


def _base(setup, rec) -> dict:
    """The floating base's tilt: the angle of its z axis from world z (rad), over the run."""
    wb, r = setup.wb, rec.rows
    if not r or wb.free_qpos < 0:
        return {"max_base_tilt": None, "final_base_tilt": None}
    quat = rec.q[:r, wb.free_qpos + 3 : wb.free_qpos + 7]
    zz = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2) / np.sum(quat**2, axis=1)
    tilt = np.arccos(np.clip(zz, -1.0, 1.0))
    return {"max_base_tilt": float(tilt.max()), "final_base_tilt": float(tilt[-1])}


def _criterion(setup, rec, fmax: float) -> dict:
    r = rec.rows
    f = rec.view("f")
    out = {
        "worst_criterion": float(f.max()) if r else None,
        "mean_criterion": float(f.mean()) if r else None,
        "final_criterion": float(f[-1]) if r else None,
    }
    if setup.arm is not None and r:
        fn = f / fmax
        iw = int(np.nanargmax(fn)) if np.any(np.isfinite(fn)) else 0
        out.update(
            worst_normalized_criterion=float(fn[iw]),
            worst_at={"t": float(rec.t[iw]), "x": rec.x[iw, :3].tolist()},
            mean_normalized_criterion=float(np.nanmean(fn)) if np.any(np.isfinite(fn)) else float("nan"),
            final_normalized_criterion=float(fn[-1]),
        )
    return out


def _controller(setup) -> dict:
    p, c = setup.params, setup.config.controller
    if c.level == "acceleration":
        from dataclasses import asdict

        out = {"level": "acceleration", **asdict(p)}
        out["base_velocity_limit"] = None if p.base_velocity_limit is None else list(p.base_velocity_limit)
        return out
    rc = getattr(p, "rate_cap", None)
    return {
        "type": p.type,
        "cost": p.cost,
        "gain": p.gain,
        "rate_cap": _finite_or_none(rc) if isinstance(rc, tuple) else rc,
        "feedback_gain": p.feedback_gain,
        "objective": p.objective,
        "damping": p.damping,
        "dt": p.dt,
        "base_velocity_limit": None
        if c.base_velocity_limit is None
        else [c.base_velocity_limit.linear, c.base_velocity_limit.angular],
    }


def _plant(run) -> dict:
    """What a plant run adds: ``plant``, ``failures`` and ``settle_timeout``."""
    p = run.plant
    plant = {"type": "mujoco" if run.physics else "kinematic"}
    if run.torque:
        info = p.describe()
        # "actuation": torque; how τ reaches the model: "motors" (ctrl = τ/gear) or qfrc_applied
        plant.update(actuation="torque", torque_path=info.pop("actuation"), **info)
    elif run.physics:
        plant.update(
            timestep=p.timestep, kp=p.kp.tolist(), kd=p.kd.tolist(), joint_limits=bool(p._args["joint_limits"])
        )
    failures = run.metrics()
    if run.torque:  # what a failure cost a robot on its feet (issue 15 §2)
        from ftqp.experiment.contacts import failure_aftermath

        failures = failure_aftermath(run.setup, run, failures)
    out = {"plant": plant, "failures": failures, "settle_timeout": run.settle_timeout}
    undetected = _undetected(run)
    if undetected:
        out["warnings"] = undetected
    return out


def _undetected(run) -> list[str]:
    """A warning for each failure whose detection (``at + detect_delay``) came after the run
    ended: its ``detect_delay`` and ``response`` had no effect (the controller never knew)."""
    out = []
    end = run.k * run.dt
    for f in run.live:
        e = f.event
        if f.state == "failed" and e.detect_delay > 0:
            msg = (
                f"failures: joint '{e.joint}' failed at {e.at:g} s and would be detected at {f.t_detect:g} s "
                f"(detect_delay {e.detect_delay:g} s), after the run ended at {end:g} s: its response "
                f"({e.response}) never happened; allowed: a detect_delay that ends inside the run (the run ends "
                "when the failed joint has settled, or settle_timeout s after the failure)"
            )
            log.warning(msg)
            out.append(msg)
    return out


def arm_metrics(setup, rec) -> tuple[float, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(f's global max, where, τ, τ_gravity) of a run in the paper's setting."""
    from ftqp.experiment.torques import criterion_max, joint_torques

    fmax, fmax_q = criterion_max(setup.robot, setup.terms)
    if not fmax > 0:
        fmax = float("nan")  # a criterion identically zero cannot be normalised
    robot, r = setup.robot, rec.rows
    if r:
        jumps = getattr(setup.arm.path, "velocity_jumps", list)()
        tau, taug = joint_torques(robot, rec.view("q"), rec.view("qd"), setup.config.dt, rec.view("t"), jumps)
    else:
        tau = taug = np.zeros((0, robot.nq))
    return fmax, fmax_q, tau, taug


#: why a number of the summary is null (strict JSON has no NaN)
UNNORMALISED = "criterion identically zero: not normalised"


def summarize(setup, run, completed: bool, reason: str | None, config_path, final) -> Summary:
    """The summary of `run` (a :class:`ftqp.experiment.loop.run.Run` of `setup`) whose files go
    to `final` (see the module text)."""
    cfg, wb, rec = setup.config, setup.wb, run.rec
    r = rec.rows
    tol = cfg.tolerance
    arm = setup.arm
    res = Summary({})
    if arm is not None:
        res.fmax, res.fmax_q, res.tau, res.taug = arm_metrics(setup, rec)
    tasks, first, hp, hr, drift = _tasks(setup, rec, tol)
    us_all = rec.view("step_us")
    us = us_all[1:] if r > 1 else us_all  # the first step pays one-off set-up (JIT, solver init)
    viol = _violation(wb, rec)
    lims = [
        {"type": "com_support", "margin": lim.margin, "min_margin": float(rec.com_margin[:r, i].min()) if r else None}
        for i, lim in enumerate(setup.limits)
    ]
    pe, re = rec.view("position_error"), rec.view("rotation_error")
    has_pos = arm is None or bool(np.any(arm.task.axes < 3))
    has_rot = arm is None or bool(arm.task.has_rot)
    s = {
        **summary_head(cfg, config_path, final, completed, reason),
        "robot": setup.robot.name if arm is not None else wb.name,
        "nq": wb.nq,
        "nv": wb.nv,
        "qpos_names": wb.qpos_names,
        "dof_names": wb.dof_names,
        "joint_names": wb.joint_names,
        "dt": cfg.dt,
        "horizon": setup.horizon,
        "initial": {"q": setup.q0.tolist(), **setup.initial},
        "tolerance": tol,
        "start_check": setup.start_check,
        "tasks": tasks,
        "limits": lims,
        "max_contact_drift": drift,
        "min_com_margin": min((x["min_margin"] for x in lims if x["min_margin"] is not None), default=None),
        **_base(setup, rec),
        "max_hard_position_error": hp,
        "max_hard_rotation_error": hr,
        # the largest errors of the hard frame-like tasks at each step (None: no such axes tracked)
        "max_position_error": (float(pe.max()) if r else 0.0) if has_pos else None,
        "max_rotation_error": (float(re.max()) if r else 0.0) if has_rot else None,
        "max_task_error": float(rec.view("task_error").max()) if r else None,
        "final_task_error": float(rec.task_error[r - 1]) if r else None,
        "tolerance_exceeded_at": first,
        "measure": [{"kind": m.kind, "weights": m.weights, "scale": m.scale, "joints": m.joints} for m in cfg.terms],
        "steps": r,
        "t_end": float(rec.t[r - 1]) if r else None,
        **_criterion(setup, rec, res.fmax),
        **_rates(setup, rec),
        "max_limit_violation": viol,
        "infeasible_steps": int(rec.view("infeasible").sum()),
        "stuck_steps": int(rec.view("stuck").sum()),
        "first_stuck_t": float(rec.t[np.argmax(rec.stuck[:r])]) if r and rec.stuck[:r].any() else None,
        "min_task_velocity_scale": float(rec.view("s").min()) if r else None,
        "step_us_p50": float(np.percentile(us, 50)) if us.size else None,
        "step_us_p99": float(np.percentile(us, 99)) if us.size else None,
        "step_us_max": float(us.max()) if us.size else None,
        "step_us_first": float(us_all[0]) if r else None,
        "rate_caps": None if setup.rate_caps is None else _finite_or_none(setup.rate_caps),
        "rate_cap_source": setup.rate_cap_source,
        "uncapped_joints": []
        if setup.rate_caps is None
        else [n for n, c in zip(wb.joint_names, setup.rate_caps, strict=True) if not math.isfinite(c)],
        "velocity_limits": _finite_or_none(wb.velocity_limit),
    }
    if arm is not None:
        it = arm.item
        s["task"] = {
            "frame": arm.task.frame,
            "track": tracked_axes(it),
            "path": it.path.type,
            "profile": it.path.profile,
            "duration": arm.path.duration,
            "length": arm.path.length,
        }
        s["criterion_global_max"] = res.fmax
        s["criterion_global_max_q"] = np.asarray(res.fmax_q).tolist()
        s["peak_abs_torque"] = {n: _peak(res.tau[:r, i]) for i, n in enumerate(wb.joint_names)}
        s["torque_impulse_t"] = [float(x) for x in rec.t[:r][np.isnan(res.tau[:r]).any(axis=1)]]
        if not math.isfinite(res.fmax):
            keys = ("criterion_global_max", "worst_normalized_criterion", "mean_normalized_criterion")
            res.nulls = dict.fromkeys((*keys, "final_normalized_criterion"), UNNORMALISED)
    ctrl = setup.controller
    solver = getattr(ctrl, "solver_name", None) if setup.params.type == "qp" or arm is None else None
    s.update(
        controller=_controller(setup),
        solver=solver,
        # scaled steps the QP solver could not solve (the robot was held still); 0 if not counted
        solver_failures=int(getattr(ctrl, "solver_failures", 0)),
        versions=run_versions(solver),
        machine=host(),
        paper=cfg.paper,
        files={"trajectory": str(Path(final) / "trajectory.csv"), "summary": str(Path(final) / "summary.json")},
    )
    if run.physics or run.live:
        s.update(_plant(run))
    if run.torque:
        from ftqp.experiment.contacts import torque_summary

        s.update(torque_summary(setup, run))
    s["verdict"], s["verdict_reasons"] = verdict(s)
    res.data = s
    return res


def branch_verdict(setup, run) -> tuple[str, list[str]]:
    """The verdict of a (sweep branch) run from its records, without the files or the paper
    setting's metrics: the hard tasks against the tolerance, stuck and scaled steps, joint limits,
    the CoM margins and the velocity limits (:func:`ftqp.experiment.verdict.verdict`)."""
    rec, wb, r = run.rec, setup.wb, run.rec.rows
    tasks, first, *_ = _tasks(setup, rec, setup.config.tolerance)
    lims = [{"margin": lim.margin, "min_margin": float(rec.com_margin[:r, i].min()) if r else None}
            for i, lim in enumerate(setup.limits)]  # fmt: skip
    s = {
        "completed": True,
        "steps": r,
        "tolerance": setup.config.tolerance,
        "start_check": setup.start_check,
        "tasks": tasks,
        "tolerance_exceeded_at": first,
        "limits": lims,
        "max_limit_violation": _violation(wb, rec),
        "infeasible_steps": int(rec.view("infeasible").sum()),
        "stuck_steps": int(rec.view("stuck").sum()),
        "min_task_velocity_scale": float(rec.view("s").min()) if r else None,
        "velocity_limit_exceeded": _velocity_limit_exceeded(setup, rec),
    }
    return verdict(s)


__all__ = ["UNNORMALISED", "Summary", "arm_metrics", "branch_verdict", "summarize", "summary_head"]
