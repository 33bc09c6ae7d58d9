"""Closed-loop runs of a ``tasks:`` config (nq ≠ nv): the whole-body counterpart of the arm loop
in :mod:`ftqp.experiment.runner`, which dispatches here.

Loop::

    q(0) = initial;   for t_k = k·dt:   v_k = controller.step(q_k, t_k);   q_{k+1} = advance(q_k, v_k, dt)

:func:`advance` is ``mj_integratePos`` (the one place a kinematic run moves q). With a mujoco
plant or ``failures:`` the loop is the plant loop of :mod:`ftqp.experiment.failures`
(:mod:`ftqp.experiment.wholebody_physics`: fixed-base robots), the rows the same with the
measured q and qvel; the summary then adds ``plant``, ``failures`` and ``settle_timeout``. Row k
of ``trajectory.csv``: ``t``, ``q_<qpos_name>`` (nq), ``qd_<dof_name>`` (nv, MuJoCo's qvel), ``f``,
``s``, ``stuck``, ``step_us``, then per task ``<name>_position_error`` and ``<name>_rotation_error``
(frame-like tasks, m and rad) or ``<name>_joint_error``, and ``com_margin`` (m, inside the shrunk
support polygon when ≥ 0) per ``com_support`` limit. ``summary.json`` gives each task's maximum
errors, the contacts' drift, the criterion (worst, mean, final: raw f = Σ scale kᵀWk), the
scaled and stuck steps and the verdict (every hard task against ``tolerance``; a stuck step fails).
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np

from ftqp.errors import ConfigError, RunFailed
from ftqp.experiment.records import summary_head
from ftqp.experiment.verdict import verdict

log = logging.getLogger("ftqp.run")


def advance(wb, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
    """q ⊕ v dt (``mj_integratePos``): the kinematic state advance of a run."""
    return wb.integrate(q, v, dt)


class WBRecords:
    def __init__(self, steps: int, nq: int, nv: int, tasks, nlim: int):
        self.rows = 0
        self.t = np.zeros(steps)
        self.q = np.zeros((steps, nq))
        self.qd = np.zeros((steps, nv))
        self.f = np.zeros(steps)
        self.s = np.zeros(steps)
        self.stuck = np.zeros(steps, dtype=bool)
        self.infeasible = np.zeros(steps, dtype=bool)
        self.step_us = np.zeros(steps)
        self.err = {t.name: np.zeros((steps, 2 if t.error_kind == "frame" else 1)) for t in tasks}
        self.com_margin = np.zeros((steps, nlim))


def loop(setup, steps: int, progress: bool = False) -> WBRecords:
    """Run `steps` control steps from ``setup.q0``; an exception (an interrupt too) ends the loop
    and is kept as ``rec.failure`` with the rows computed so far. ``progress``: a rich bar when
    stderr is a terminal, else a line at every 10 % (:func:`ftqp.experiment.progress.progress`)."""
    from ftqp.experiment.progress import progress as progress_bar

    ctrl, dt, wb = setup.controller, setup.config.dt, setup.wb
    rec = WBRecords(steps, wb.nq, wb.nv, ctrl.tasks, len(ctrl.limits))
    q = setup.q0.copy()
    perf = time.perf_counter_ns
    every = max(1, steps // 200)
    try:
        with progress_bar(progress) as bar:
            job = bar.add_task(setup.config.name or setup.config.stem, total=steps)
            for k in range(steps):
                _one(setup, rec, k, q, dt, perf)
                q = advance(wb, q, rec.qd[k], dt)
                if k % every == 0 or k == steps - 1:
                    bar.update(job, completed=k + 1)
    except BaseException as exc:
        rec.failure = exc
    return rec


def _one(setup, rec: WBRecords, k: int, q: np.ndarray, dt: float, perf) -> None:
    """Step k: the controller at (q, t_k), its records in row k."""
    ctrl, wb = setup.controller, setup.wb
    t = k * dt
    t0 = perf()
    v = ctrl.step(q, t)
    t1 = perf()
    if v.shape != (wb.nv,) or not np.all(np.isfinite(v)):
        raise RunFailed(f"the controller returned invalid velocities at t = {t:.6g} s")
    info = ctrl.info
    rec.t[k], rec.q[k], rec.qd[k] = t, q, v
    rec.f[k], rec.s[k], rec.stuck[k], rec.infeasible[k] = info.f, info.s, info.stuck, info.infeasible
    rec.step_us[k] = (t1 - t0) * 1e-3
    for task in ctrl.tasks:
        e = rec.err[task.name]
        if task.error_kind == "frame":
            e[k] = (task.position_error, task.rotation_error)
        else:
            e[k, 0] = task.joint_error
    for i, lim in enumerate(ctrl.limits):
        rec.com_margin[k, i] = lim.inside_margin()
    rec.rows = k + 1


def columns(setup) -> list[str]:
    wb, ctrl = setup.wb, setup.controller
    cols = ["t"] + [f"q_{n}" for n in wb.qpos_names] + [f"qd_{n}" for n in wb.dof_names]
    cols += ["f", "s", "stuck", "step_us"]
    for t in ctrl.tasks:
        cols += (
            [f"{t.name}_position_error", f"{t.name}_rotation_error"]
            if t.error_kind == "frame"
            else [f"{t.name}_joint_error"]
        )
    cols += [f"com_margin_{i}" for i in range(len(ctrl.limits))]
    return cols


def write_csv(path: Path, setup, rec: WBRecords) -> None:
    r = rec.rows
    parts = [rec.t[:r, None], rec.q[:r], rec.qd[:r], rec.f[:r, None], rec.s[:r, None], rec.stuck[:r, None]]
    parts += [rec.step_us[:r, None]] + [rec.err[t.name][:r] for t in setup.controller.tasks] + [rec.com_margin[:r]]
    data = np.column_stack(parts) if r else np.zeros((0, len(columns(setup))))
    with open(path, "w", newline="") as fh:
        np.savetxt(fh, data, delimiter=",", fmt="%.12g", header=",".join(columns(setup)), comments="")


def summarize(
    setup, rec: WBRecords, completed: bool, reason: str | None, config_path, final, extra: dict | None = None
) -> dict:
    from ftqp.provenance import host, run_versions

    cfg, ctrl, wb = setup.config, setup.controller, setup.wb
    r = max(rec.rows, 0)
    tasks = {}
    hp = hr = 0.0
    drift = 0.0
    first_over = None
    for t in ctrl.tasks:
        e = rec.err[t.name][:r]
        entry: dict = {"type": t.type, "hard": t.hard, "weight": t.weight}
        if t.error_kind == "frame":
            mp = float(e[:, 0].max()) if r else 0.0
            mr = float(e[:, 1].max()) if r else 0.0
            tracks_rot = bool(getattr(t, "has_rot", False))
            entry.update(max_position_error=mp, max_rotation_error=mr if tracks_rot else None)
            if t.hard:
                hp, hr = max(hp, mp), max(hr, mr if tracks_rot else 0.0)
                over = np.flatnonzero((e[:, 0] > cfg.tolerance) | ((e[:, 1] > cfg.tolerance) & tracks_rot))
                if over.size and (first_over is None or over[0] < first_over["step"]):
                    first_over = {"t": float(rec.t[over[0]]), "step": int(over[0]), "task": t.name}
            if t.is_contact:
                drift = max(drift, mp)
        else:
            entry["max_joint_error"] = float(e[:, 0].max()) if r else 0.0
            if t.hard:  # a hard joint or posture task is judged as the frame-like ones (rad or m)
                over = np.flatnonzero(e[:, 0] > cfg.tolerance)
                if over.size and (first_over is None or over[0] < first_over["step"]):
                    first_over = {"t": float(rec.t[over[0]]), "step": int(over[0]), "task": t.name}
        tasks[t.name] = entry
    f = rec.f[:r]
    us = rec.step_us[1:r] if r > 1 else rec.step_us[:r]
    qd = rec.qd[:r]
    vl = wb.velocity_limit
    exceeded = None
    if r and np.any(np.isfinite(vl)):
        rates = np.abs(qd[:, wb.joint_dof])
        ratio = np.where(np.isfinite(vl), rates / np.where(np.isfinite(vl), vl, 1.0), 0.0)
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if ratio[k, j] > 1.0 + 1e-6:
            exceeded = {
                "joint": wb.joint_names[j],
                "rate": float(rates[k, j]),
                "limit": float(vl[j]),
                "t": float(rec.t[k]),
            }
    tilt = None  # the floating base's tilt: angle of its z axis from world z (rad), over the run
    if r and wb.free_qpos >= 0:
        quat = rec.q[:r, wb.free_qpos + 3 : wb.free_qpos + 7]
        zz = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2) / np.sum(quat**2, axis=1)
        tilt = np.arccos(np.clip(zz, -1.0, 1.0))
    qj = rec.q[:r][:, wb.joint_qpos]
    viol = float(max(0.0, np.max(np.maximum(qj - wb.upper, wb.lower - qj)))) if r and qj.size else 0.0
    p = setup.params
    lims = [
        {"type": "com_support", "margin": lim.margin, "min_margin": float(rec.com_margin[:r, i].min()) if r else None}
        for i, lim in enumerate(ctrl.limits)
    ]
    summary = {
        **summary_head(cfg, config_path, final, completed, reason),
        "robot": wb.name,
        "nq": wb.nq,
        "nv": wb.nv,
        "qpos_names": wb.qpos_names,
        "dof_names": wb.dof_names,
        "joint_names": wb.joint_names,
        "dt": cfg.dt,
        "horizon": setup.horizon,
        "initial": {"q": setup.q0.tolist(), **setup.initial},
        "tolerance": cfg.tolerance,
        "tasks": tasks,
        "limits": lims,
        "max_contact_drift": drift,
        "min_com_margin": min((x["min_margin"] for x in lims if x["min_margin"] is not None), default=None),
        "max_base_tilt": None if tilt is None else float(tilt.max()),  # rad; floating bases only
        "final_base_tilt": None if tilt is None else float(tilt[-1]),
        "max_hard_position_error": hp,  # the verdict judges each hard task (``tasks``)
        "max_hard_rotation_error": hr,
        "tolerance_exceeded_at": first_over,
        "measure": [{"kind": m.kind, "weights": m.weights, "scale": m.scale, "joints": m.joints} for m in cfg.terms],
        "steps": r,
        "worst_criterion": float(f.max()) if r else None,
        "mean_criterion": float(f.mean()) if r else None,
        "final_criterion": float(f[-1]) if r else None,
        "peak_joint_rate": float(np.abs(qd[:, wb.joint_dof]).max()) if r and wb.joint_dof.size else None,
        "max_limit_violation": viol,
        "infeasible_steps": int(rec.infeasible[:r].sum()),
        "stuck_steps": int(rec.stuck[:r].sum()),
        "first_stuck_t": float(rec.t[np.argmax(rec.stuck[:r])]) if r and rec.stuck[:r].any() else None,
        "min_task_velocity_scale": float(rec.s[:r].min()) if r else None,
        "step_us_p50": float(np.percentile(us, 50)) if us.size else None,
        "step_us_p99": float(np.percentile(us, 99)) if us.size else None,
        "step_us_first": float(rec.step_us[0]) if r else None,
        "rate_caps": None if setup.rate_caps is None else [v if math.isfinite(v) else None for v in setup.rate_caps],
        "rate_cap_source": setup.rate_cap_source,
        "uncapped_joints": []
        if setup.rate_caps is None
        else [n for n, c in zip(wb.joint_names, setup.rate_caps, strict=True) if not math.isfinite(c)],
        "velocity_limit_exceeded": exceeded,
        "controller": {
            "type": p.type,
            "cost": p.cost,
            "gain": p.gain,
            "feedback_gain": p.feedback_gain,
            "objective": p.objective,
            "damping": p.damping,
            "dt": p.dt,
            "base_velocity_limit": None if p.base_velocity_limit is None else list(p.base_velocity_limit),
        },
        "solver": ctrl.solver_name,
        "solver_failures": int(ctrl.solver_failures),
        "versions": run_versions(ctrl.solver_name),
        "machine": host(),
        "files": {"trajectory": str(Path(final) / "trajectory.csv"), "summary": str(Path(final) / "summary.json")},
    }
    if extra:  # a plant run: plant, failures, settle_timeout (ftqp.experiment.failures.summary_part)
        summary.update(extra)
    summary["verdict"], summary["verdict_reasons"] = verdict(summary)
    return summary


def table_rows(s: dict) -> list[tuple[str, str]]:
    """(quantity, value) rows of a whole-body run's summary, for ``ftqp run``."""

    def g(v, fmt=".3g"):
        return "n/a" if v is None else format(v, fmt)

    rows = [("worst / mean criterion f", f"{g(s['worst_criterion'], '.4g')} / {g(s['mean_criterion'], '.4g')}")]
    for name, t in s["tasks"].items():
        kind = "hard" if t["hard"] else f"soft w={t['weight']:g}"
        if "max_joint_error" in t:
            val = f"{g(t['max_joint_error'])} (joint)"
        else:
            val = f"{g(t['max_position_error'])} m" + (
                f", {g(t['max_rotation_error'])} rad" if t.get("max_rotation_error") is not None else ""
            )
        rows.append((f"max error {name} ({t['type']}, {kind})", val))
    rows.append(("max contact drift (m)", g(s["max_contact_drift"])))
    if s.get("max_base_tilt") is not None:
        rows.append(
            (
                "base tilt max / at end (deg)",
                f"{math.degrees(s['max_base_tilt']):.2f} / {math.degrees(s['final_base_tilt']):.2f}",
            )
        )
    for i, lim in enumerate(s["limits"]):
        rows.append((f"com_support {i}: least margin (m)", g(lim["min_margin"])))
    rows += [
        ("scaled steps (s < 1) / stuck", f"{s['infeasible_steps']} / {s['stuck_steps']}"),
        ("step time p50 / p99 (µs)", f"{g(s['step_us_p50'], '.1f')} / {g(s['step_us_p99'], '.1f')}"),
        ("controller", f"{s['controller']['type']} ({s['controller']['cost']}), solver {s['solver']}"),
    ]
    return rows


def run_wholebody(
    cfg, config_path, out_dir: Path, horizon: float | None, progress: bool, plots: bool | None = None
) -> dict:
    """Build, run and write a ``tasks:`` config (called by :func:`ftqp.experiment.runner.run`):
    ``trajectory.csv``, ``summary.json`` and, unless ``plots`` (default ``plots.enabled``) is off,
    the pictures of :mod:`ftqp.viz.wholebody_plots` (also for a run that failed or was interrupted)."""
    import json

    from ftqp.experiment import failures, strictjson
    from ftqp.experiment.config import build, step_count
    from ftqp.experiment.outdir import run_folder
    from ftqp.experiment.runner import _json_default

    with run_folder(out_dir) as stage:
        setup = build(cfg)
        T = horizon if horizon is not None else (cfg.horizon if cfg.horizon is not None else setup.horizon)
        if T is None:
            raise ConfigError("no task follows a path: give the run a horizon (s)", file=cfg.source, field="horizon")
        setup.horizon = float(T)
        steps = step_count(cfg, float(T))
        prun = None
        if failures.in_loop(cfg):  # a mujoco plant or failures: the plant loop (ftqp.experiment.wholebody_physics)
            from ftqp.experiment.wholebody_physics import plant_run

            prun = plant_run(setup, float(T), steps)
            try:
                failures.loop(prun, progress)
                rec = prun.wb_records()
            except BaseException as err:
                rec = prun.wb_records()
                rec.failure = err
        else:
            rec = loop(setup, steps, progress)
        exc = getattr(rec, "failure", None)
        reason = None
        if exc is not None:
            reason = (
                "interrupted (KeyboardInterrupt)"
                if isinstance(exc, KeyboardInterrupt)
                else f"{type(exc).__name__}: {exc}"
            )
        write_csv(stage / "trajectory.csv", setup, rec)
        extra = None if prun is None else failures.summary_part(prun)
        summary = summarize(setup, rec, exc is None, reason, config_path, out_dir, extra)

        def write() -> dict:
            clean, nulls = strictjson.clean(summary, {}, default=_json_default)
            clean["nulls"] = nulls
            (stage / "summary.json").write_text(json.dumps(clean, indent=2, allow_nan=False) + "\n")
            return clean

        clean = write()  # before the pictures: an interrupt while drawing keeps the summary
        if (cfg.plots.enabled if plots is None else plots) and rec.rows > 1:
            try:
                from ftqp.viz.wholebody_plots import write_wholebody_plots

                drawn = write_wholebody_plots(setup, rec, stage)
                if prun is not None:
                    drawn.update(failures.write_failure_plots(prun, stage))
                summary["files"].update({k: str(Path(out_dir) / Path(v).name) for k, v in drawn.items()})
                clean = write()  # with the pictures' names
            except Exception as err:  # a picture must not lose the run's data
                log.warning("plots not written: %s", err)
        if exc is not None:
            if hasattr(exc, "add_note"):
                exc.add_note(f"ftqp: the {rec.rows} steps computed are written to {out_dir}")
            raise exc
        return clean


__all__ = ["advance", "columns", "loop", "run_wholebody", "summarize", "write_csv"]
