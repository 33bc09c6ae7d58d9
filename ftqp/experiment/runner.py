"""Closed-loop runs: a controller drives the robot along a task path; results to CSV, JSON, PNG.

Loop (explicit Euler, the controller's rate bounds use the same dt)::

    q(0) = initial;   for t_k = k·dt, k = 0 … round(horizon/dt):
        q̇_k = controller.step(q_k, t_k);   q_{k+1} = q_k + dt·q̇_k

Row k of ``trajectory.csv`` holds t_k, q_k, q̇_k, the end-effector position at q_k, the task error,
the criterion f(q_k) = Σ scale·kᵀWk, f / global max (``f_normalized``), the task-velocity scale s
and the wall time of ``controller.step`` (µs; the summary's percentiles leave out the first, warm-up
step, reported as ``step_us_first``), then ``tau_<joint>``: the joint torques of the
executed motion by MuJoCo inverse dynamics (``mj_inverse`` at qpos = q_k, qvel = q̇_k and
qacc = the central finite difference of q̇; the paper's Figs 10 and 12 are *measured* torques,
these are the model's). Rows computed before an interruption or a failure are always written;
``summary.json`` then says ``"completed": false`` and why.

**Torques at a velocity jump.** Where the reference velocity is discontinuous — a constant-speed
path starts from rest at full speed and stops dead at its end (t = T), or turns a corner — the
commanded motion's acceleration is an impulse, Δq̇·δ(t − t_j): a finite difference across it is
Δq̇/dt, grows as 1/dt and says nothing about the motion (it made the peak of a constant-speed run
double when dt was halved). So q̈ is differentiated piecewise, never across such an instant
(:func:`joint_accelerations`, instants from ``path.velocity_jumps()``). The same holds where the
controller stops a joint dead at its limit (the QP bound (q_max − q)/dt: the step that lands on
the limit and the first one on it begin new pieces; Fig. 11's wrist joint w3 does so at
t ≈ 11.8 s). A row with no acceleration of its own (the last one, at t = T, after a dead stop; the
step that lands on a limit) gets τ = nan in the CSV, is left out of ``peak_abs_torque`` and
listed in the summary's ``torque_impulse_t``. The trapezoidal profile of
Figs. 9–12 has no velocity jump (only finite acceleration steps), so its peaks are unaffected and
change by well under 5% when dt is halved. The jump from rest into the first step's q̇ (before
t = 0) is not part of the record.

``summary.json`` says whether the run worked: ``verdict`` (``ok``, ``degraded`` or ``failed``) and
``verdict_reasons``, from :func:`ftqp.experiment.verdict.verdict` (the task error against the config's
``tolerance``, the start check, stopping early, scaled steps, the rate caps used: ``rate_caps``,
and the model's ``velocity_limits``). A failed verdict is not an exception: :func:`run` returns it.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import time
from pathlib import Path

import mujoco
import numpy as np

from ftqp.errors import InputError, RunFailed
from ftqp.experiment import failures, strictjson
from ftqp.experiment.config import Setup, build, load_config, step_count
from ftqp.experiment.outdir import run_folder
from ftqp.experiment.progress import progress as _progress
from ftqp.experiment.records import Records, summary_head
from ftqp.experiment.verdict import verdict
from ftqp.provenance import host, run_versions
from ftqp.viz.run_plots import abscissa, projection, write_plots

log = logging.getLogger("ftqp.experiment.runner")


def default_out(config_path: str | Path) -> Path:
    """``results/<config stem>/`` (relative to the working directory)."""
    return Path("results") / Path(config_path).stem


# -- the global maximum of the criterion --------------------------------------------------------------


def criterion_max(robot, terms) -> tuple[float, np.ndarray]:
    """max over the joint ranges of f = Σ scale·kᵀWk, and where (for ``f_normalized``).

    Terms of one kind sum into one W and use :func:`ftqp.measures.weights.global_max`. Terms of different
    kinds use the same method (seeded sample, then multi-start L-BFGS-B with the analytic
    gradient (3)) on the weighted sum.
    """
    from ftqp.measures.weights import global_max, mixed_max

    kinds = {t.kind for t in terms}
    if len(kinds) == 1:
        W = sum(t.scale * t.W for t in terms)
        best = global_max(robot, terms[0].kind, W)
    else:
        best = mixed_max(robot, terms)
    return best.value, best.q


# -- records ------------------------------------------------------------------------------------------


def velocity_jump_rows(t: np.ndarray, q: np.ndarray, jumps=(), lower=None, upper=None) -> list[int]:
    """Rows k at which the commanded motion's velocity jumps between rows k − 1 and k: the first
    row at or after each reference jump time in `jumps`, and where a joint arrives at a joint
    limit (the QP's bound (q_max − q)/dt stops it dead: row k is the step that lands on the limit,
    row k + 1 the first one on it, so both start a new piece)."""
    rows = len(t)
    cuts = {int(np.searchsorted(t, tj, side="left")) for tj in jumps}
    if lower is not None and rows > 1:
        lo = np.where(np.isfinite(lower), lower, -np.inf)
        hi = np.where(np.isfinite(upper), upper, np.inf)
        eps = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(hi), hi, 0.0)))
        on = (q >= hi - eps) | (q <= lo + eps)
        arrive = np.flatnonzero(np.any(on[1:] & ~on[:-1], axis=1))  # step k lands on a limit
        cuts |= {int(k) for k in arrive} | {int(k) + 1 for k in arrive}
    return sorted(c for c in cuts if 0 < c < rows)


def joint_accelerations(qd: np.ndarray, dt: float, cuts=()) -> np.ndarray:
    """q̈ of the executed motion: the central difference of q̇ (one-sided at the ends), taken
    piecewise: never across a row in `cuts` (:func:`velocity_jump_rows`), where q̇ jumps.

    At such a jump the acceleration is an impulse, Δq̇·δ(t − t_j): any finite difference across
    it is Δq̇/dt, an artefact that grows as 1/dt, not a torque the motion needs. A row alone
    between two cuts (e.g. the last row, at t = T, right after a constant-speed path stops dead)
    has no acceleration of its own: nan.
    """
    rows = len(qd)
    qacc = np.full_like(qd, np.nan)
    if rows == 1:
        qacc[:] = 0.0  # a run of one row: at rest
    bounds = [0, *sorted(c for c in set(cuts) if 0 < c < rows), rows]
    for a, b in itertools.pairwise(bounds):
        if b - a > 1:
            qacc[a:b] = np.gradient(qd[a:b], dt, axis=0)
    return qacc


def joint_torques(
    robot, q: np.ndarray, qd: np.ndarray, dt: float, t: np.ndarray | None = None, jumps=()
) -> tuple[np.ndarray, np.ndarray]:
    """(τ, τ_gravity): inverse-dynamics torques of the executed motion, and their static part.

    τ_k = mj_inverse at (q_k, q̇_k, q̈_k) with q̈ from :func:`joint_accelerations`: the central
    difference of q̇, never across a velocity jump (:func:`velocity_jump_rows`: the reference's
    jump times `jumps` at the rows' times `t`, and joints arriving at their limits), where the
    acceleration is an impulse; τ_k is nan at a row with no acceleration of its own.
    τ_gravity_k = the same at zero velocity and acceleration (the paper's g).
    """
    m = robot.model
    d = mujoco.MjData(m)
    rows = len(q)
    t = np.arange(rows) * dt if t is None else t
    qacc = joint_accelerations(qd, dt, velocity_jump_rows(t, q, jumps, robot.lower, robot.upper))
    tau = np.zeros_like(q)
    taug = np.zeros_like(q)
    for k in range(rows):
        d.qpos[:] = q[k]
        d.qvel[:] = qd[k]
        if np.all(np.isfinite(qacc[k])):
            d.qacc[:] = qacc[k]
            mujoco.mj_inverse(m, d)
            tau[k] = d.qfrc_inverse
        else:
            tau[k] = np.nan
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)
        taug[k] = d.qfrc_inverse
    return tau, taug


def columns(joint_names: list[str]) -> list[str]:
    """The columns of ``trajectory.csv``, in order."""
    return (
        ["t"]
        + [f"q_{j}" for j in joint_names]
        + [f"qd_{j}" for j in joint_names]
        + ["x", "y", "z", "task_error", "f", "f_normalized", "s", "step_us"]
        + [f"tau_{j}" for j in joint_names]
    )


def write_csv(path: Path, rec: Records, fmax: float, tau: np.ndarray, joint_names: list[str]) -> None:
    r = rec.rows
    data = (
        np.column_stack(
            [
                rec.view("t"),
                rec.view("q"),
                rec.view("qd"),
                rec.view("x"),
                rec.view("task_error"),
                rec.view("f"),
                rec.view("f") / fmax,
                rec.view("s"),
                rec.view("step_us"),
                tau[:r],
            ]
        )
        if r
        else np.zeros((0, len(columns(joint_names))))
    )
    with open(path, "w", newline="") as fh:
        np.savetxt(fh, data, delimiter=",", fmt="%.12g", header=",".join(columns(joint_names)), comments="")


# -- the run ------------------------------------------------------------------------------------------


def run(
    config_path: str | Path,
    out: str | Path | None = None,
    *,
    horizon: float | None = None,
    progress: bool = True,
    plots: bool | None = None,
    plant: str | None = None,
    fail=None,
    **fail_spec,
) -> dict:
    """Run a config in closed loop; write ``trajectory.csv``, ``summary.json`` and plots to `out`
    (default ``results/<config stem>/``) and return the summary.

    ``horizon`` (s) overrides the config's (default: the path duration); ``plots`` overrides
    ``plots.enabled``; ``progress`` shows a rich progress bar when stderr is a terminal, else a
    plain line at every 10 % of the steps. An interruption (KeyboardInterrupt) or a failure mid-run
    still writes the rows computed so far and a summary with ``"completed": false`` and the reason,
    then propagates (the exception's ``partial_results`` names the folder).

    `out` is written through :func:`ftqp.experiment.outdir.run_folder`: locked against a second run
    (:class:`~ftqp.errors.OutputBusy`), refused when it is a file or a non-empty folder ftqp did not
    make (:class:`~ftqp.errors.InputError`, before anything is computed), written in a staging
    folder beside it and moved into place at the end, replacing a previous run completely.
    ``summary.json`` is strict JSON: a non-finite number is ``null``, with its reason under ``nulls``.

    ``plant`` (kinematic | mujoco) and ``fail`` (a list of ``JOINT@TIME``, with ``fail_spec``:
    mode, damping, detect_delay, response) override the config's ``plant.type`` and
    ``failures`` (:func:`ftqp.experiment.failures.apply_overrides`).
    """
    if horizon is not None and not (math.isfinite(horizon) and horizon > 0):
        raise InputError(f"horizon must be a number of seconds > 0, got {horizon}")
    cfg = load_config(config_path)
    if plant is not None or fail:  # ftqp run --plant mujoco --fail q2@4.25 --response hold
        failures.apply_overrides(cfg, plant, fail, **fail_spec)
    config_path = cfg.source or config_path  # a shipped config's name ("fig5") -> its file
    out_dir = Path(out) if out is not None else default_out(config_path)
    if cfg.tasks is not None:  # the whole-body form (nq != nv): its own loop and records
        from ftqp.experiment.wholebody_run import run_wholebody

        return run_wholebody(cfg, config_path, out_dir, horizon, progress, plots)
    # locked, checked and staged before anything is computed; moved into place at the end (ftqp.experiment.outdir)
    with run_folder(out_dir) as stage:
        setup = build(cfg)
        T = float(horizon if horizon is not None else (cfg.horizon if cfg.horizon is not None else setup.path.duration))
        fmax, fmax_q = criterion_max(setup.robot, setup.terms)
        if not fmax > 0:
            fmax = float("nan")  # a criterion identically zero cannot be normalised
        steps = step_count(cfg, T)
        rec = Records(steps, setup.robot.nq)
        # a mujoco plant or failures: the plant loop of ftqp.experiment.failures
        prun = failures.plant_run(setup, T, steps) if failures.in_loop(cfg) else None
        try:
            if prun is None:
                _loop(setup, rec, steps, progress)
            else:
                failures.loop(prun, progress)
                rec = prun.records()
        except BaseException as exc:  # interrupted or failed: write what exists, say why, propagate
            if prun is not None:
                rec = prun.records()
            reason = (
                "interrupted (KeyboardInterrupt)"
                if isinstance(exc, KeyboardInterrupt)
                else f"{type(exc).__name__}: {exc}"
            )
            _finish(
                setup, rec, stage, T, fmax, fmax_q, False, reason, Path(config_path), plots, final=out_dir, prun=prun
            )
            if hasattr(exc, "add_note"):
                exc.add_note(f"ftqp: the {rec.rows} steps computed are written to {out_dir}")
            raise
        return _finish(
            setup, rec, stage, T, fmax, fmax_q, True, None, Path(config_path), plots, final=out_dir, prun=prun
        )


def _loop(setup: Setup, rec: Records, steps: int, progress: bool) -> None:
    ctrl, task, dt = setup.controller, setup.task, setup.config.dt
    q = setup.q0.copy()
    lo, hi = setup.robot.lower, setup.robot.upper
    eps = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(hi), hi, 0.0)))
    every = max(1, steps // 200)
    perf = time.perf_counter_ns
    with _progress(progress) as bar:
        job = bar.add_task(setup.config.name or setup.config.stem, total=steps)
        for k in range(steps):
            t = k * dt
            t0 = perf()
            qd = ctrl.step(q, t)
            t1 = perf()
            qd = np.asarray(qd, dtype=float)
            if qd.shape != q.shape or not np.all(np.isfinite(qd)):
                raise RunFailed(f"the controller returned invalid joint rates at t = {t:.6g} s: {qd.tolist()}")
            info = ctrl.info
            task.update(q)
            rec.t[k] = t
            rec.q[k] = q
            rec.qd[k] = qd
            rec.x[k] = task.position()
            rec.task_error[k] = info.task_error
            rec.position_error[k] = info.position_error
            rec.rotation_error[k] = info.rotation_error
            rec.f[k] = info.f
            rec.s[k] = info.s
            rec.infeasible[k] = info.infeasible
            rec.step_us[k] = (t1 - t0) * 1e-3
            rec.rows = k + 1
            q = q + dt * qd
            # A step that ends on a limit, q + dt·(q_max − q)/dt, can overshoot it by rounding (an
            # ulp), which would make q̇ = 0 infeasible next step: put such q back on the limit.
            # Larger violations (a controller that ignores limits) are kept and reported.
            np.copyto(q, hi, where=(q > hi) & (q - hi <= eps))
            np.copyto(q, lo, where=(q < lo) & (lo - q <= eps))
            if k % every == 0 or k == steps - 1:
                bar.update(job, completed=k + 1)


def _stats(setup: Setup, rec: Records, fmax: float, tau: np.ndarray) -> dict:
    r = rec.rows
    if r == 0:
        return {"steps": 0}
    names = setup.robot.joint_names
    fn = rec.view("f") / fmax
    qd = rec.view("qd")
    absqd = np.abs(qd)
    kk, jj = np.unravel_index(int(np.argmax(absqd)), absqd.shape)
    norms = np.linalg.norm(qd, axis=1)
    iw = int(np.nanargmax(fn)) if np.any(np.isfinite(fn)) else 0
    us_all = rec.view("step_us")
    us = us_all[1:] if r > 1 else us_all  # the first step pays one-off set-up (JIT, solver init)
    return {
        "steps": r,
        "t_end": float(rec.t[r - 1]),
        "worst_normalized_criterion": float(fn[iw]),
        "worst_at": {"t": float(rec.t[iw]), "x": rec.x[iw].tolist()},
        "mean_normalized_criterion": float(np.nanmean(fn)) if np.any(np.isfinite(fn)) else float("nan"),
        "final_normalized_criterion": float(fn[-1]),
        "peak_joint_rate": float(absqd[kk, jj]),
        "peak_joint_rate_at": {"t": float(rec.t[kk]), "joint": names[jj]},
        "peak_joint_rate_norm": float(norms.max()),
        "max_task_error": float(rec.view("task_error").max()),
        "max_limit_violation": _limit_violation(setup.robot, rec.view("q")),
        "final_task_error": float(rec.task_error[r - 1]),
        "infeasible_steps": int(rec.view("infeasible").sum()),
        "min_task_velocity_scale": float(rec.view("s").min()),
        "step_us_p50": float(np.percentile(us, 50)),
        "step_us_p99": float(np.percentile(us, 99)),
        "step_us_max": float(us.max()),
        "step_us_first": float(us_all[0]),
        # rows at an impulse (nan, see joint_accelerations) are left out of the peaks
        "peak_abs_torque": {n: _peak(tau[:r, i]) for i, n in enumerate(names)},
        "torque_impulse_t": [float(x) for x in rec.t[:r][np.isnan(tau[:r]).any(axis=1)]],
        **_tracking(setup, rec),
    }


def _peak(x: np.ndarray) -> float | None:
    finite = x[np.isfinite(x)]
    return float(np.max(np.abs(finite))) if finite.size else None


def _finite_or_none(values) -> list:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def _tracking(setup: Setup, rec: Records) -> dict:
    """Position and rotation errors against the tolerance, and joint rates against the model's
    velocity limits (for :func:`ftqp.experiment.verdict.verdict`)."""
    task, tol = setup.task, setup.config.tolerance
    has_pos, has_rot = bool(np.any(task.axes < 3)), bool(task.has_rot)
    pe, re = rec.view("position_error"), rec.view("rotation_error")
    over = np.zeros(rec.rows, dtype=bool)
    if has_pos:
        over |= pe > tol
    if has_rot:
        over |= re > tol
    first = int(np.argmax(over)) if np.any(over) else None
    out: dict = {
        "max_position_error": float(pe.max()) if has_pos else None,
        "max_rotation_error": float(re.max()) if has_rot else None,
        "tolerance_exceeded_at": None
        if first is None
        else {"t": float(rec.t[first]), "x": rec.x[first].tolist(), "step": first},
    }
    vl = setup.robot.velocity_limit
    known = np.isfinite(vl)
    exceeded = None
    if np.any(known):
        ratio = np.abs(rec.view("qd")[:, known]) / vl[known]
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if ratio[k, j] > 1.0 + 1e-6:
            i = int(np.flatnonzero(known)[j])
            exceeded = {
                "joint": setup.robot.joint_names[i],
                "rate": float(abs(rec.qd[k, i])),
                "limit": float(vl[i]),
                "t": float(rec.t[k]),
                "steps_over": int(np.sum(np.any(ratio > 1.0 + 1e-6, axis=1))),
            }
    out["velocity_limit_exceeded"] = exceeded
    return out


def _limit_violation(robot, q: np.ndarray) -> float:
    """Largest excursion of q beyond its joint limits over the run (0 when within)."""
    over = np.maximum(q - robot.upper, robot.lower - q)
    return float(max(0.0, np.max(over))) if over.size else 0.0


def _finish(
    setup, rec, out_dir, T, fmax, fmax_q, completed, reason, config_path, plots=None, final=None, prun=None
) -> dict:
    """Write the files into `out_dir` (the staging folder); paths in the summary name `final`.
    `prun`: the :class:`ftqp.experiment.failures.FailureRun` of a plant run (adds ``plant`` and
    ``failures`` to the summary, and the failure plots)."""
    cfg, robot = setup.config, setup.robot
    names = robot.joint_names
    r = rec.rows
    jumps = getattr(setup.path, "velocity_jumps", list)()
    tau, taug = (
        joint_torques(robot, rec.view("q"), rec.view("qd"), cfg.dt, rec.view("t"), jumps)
        if r
        else (np.zeros((0, robot.nq)),) * 2
    )
    final = out_dir if final is None else Path(final)
    files = {"trajectory": str(final / "trajectory.csv"), "summary": str(final / "summary.json")}
    write_csv(out_dir / "trajectory.csv", rec, fmax, tau, names)
    ctrl = setup.controller
    p = setup.params
    solver = getattr(ctrl, "solver_name", None) if p.type == "qp" else None
    summary = {
        **summary_head(cfg, config_path, final, completed, reason),
        "robot": robot.name,
        "joint_names": names,
        "task": {
            "frame": setup.task.frame,
            "track": cfg.task_spec.axes(),
            "path": cfg.task_spec.path.type,
            "profile": cfg.task_spec.path.profile,
            "duration": setup.path.duration,
            "length": setup.path.length,
        },
        "dt": cfg.dt,
        "horizon": T,
        "initial": {"q": setup.q0.tolist(), **setup.initial},
        "tolerance": cfg.tolerance,
        "start_check": setup.start_check,
        "rate_caps": None if setup.rate_caps is None else _finite_or_none(setup.rate_caps),
        "rate_cap_source": setup.rate_cap_source,
        "uncapped_joints": []
        if setup.rate_caps is None
        else [n for n, c in zip(names, setup.rate_caps) if not math.isfinite(c)],
        "velocity_limits": _finite_or_none(robot.velocity_limit),
        "measure": [{"kind": m.kind, "weights": m.weights, "scale": m.scale} for m in cfg.terms],
        "criterion_global_max": fmax,
        "criterion_global_max_q": np.asarray(fmax_q).tolist(),
        **_stats(setup, rec, fmax, tau),
        "controller": {
            "type": p.type,
            "cost": p.cost,
            "gain": p.gain,
            "rate_cap": _finite_or_none(p.rate_cap) if isinstance(p.rate_cap, tuple) else p.rate_cap,
            "feedback_gain": p.feedback_gain,
            "objective": p.objective,
            "damping": p.damping,
            "dt": p.dt,
        },
        "solver": solver,
        # scaled steps the QP solver could not solve (the arm was held still); 0 if not counted
        "solver_failures": int(getattr(ctrl, "solver_failures", 0)),
        "versions": run_versions(solver),
        "machine": host(),
        "paper": cfg.paper,
        "files": files,
    }
    if prun is not None:
        summary.update(failures.summary_part(prun))
    summary["verdict"], summary["verdict_reasons"] = verdict(summary)
    if (cfg.plots.enabled if plots is None else plots) and r > 1:
        try:
            drawn = write_plots(setup, rec, fmax, tau, taug, out_dir)
            if prun is not None:
                drawn.update(failures.write_failure_plots(prun, out_dir))
            summary["files"].update({k: str(final / Path(v).name) for k, v in drawn.items()})
        except (ValueError, RuntimeError, OSError) as exc:  # pictures are extras: keep the data
            log.warning("plots not written: %s", exc)
            summary["plot_error"] = f"{type(exc).__name__}: {exc}"
    return _write_summary(out_dir / "summary.json", summary, fmax)


#: why a number of the summary is null (strict JSON has no NaN): key -> reason
_UNNORMALISED = "criterion identically zero: not normalised"


def _write_summary(path: Path, summary: dict, fmax: float) -> dict:
    """Write `summary` as strict JSON (non-finite numbers null, with the reasons under ``nulls``);
    return what was written."""
    reasons = {}
    if not math.isfinite(fmax):
        keys = (
            "criterion_global_max",
            "worst_normalized_criterion",
            "mean_normalized_criterion",
            "final_normalized_criterion",
        )
        reasons = dict.fromkeys(keys, _UNNORMALISED)
    clean, nulls = strictjson.clean(summary, reasons, default=_json_default)
    clean["nulls"] = nulls
    path.write_text(json.dumps(clean, indent=2, allow_nan=False) + "\n")
    return clean


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


__all__ = [
    "RunFailed",
    "abscissa",
    "columns",
    "criterion_max",
    "default_out",
    "joint_accelerations",
    "joint_torques",
    "projection",
    "run",
    "write_plots",
]
