"""The files of a run: ``trajectory.csv`` (:func:`write_csv`), ``summary.json`` (strict JSON:
:func:`write_summary`) and the pictures (:func:`write_plots`), written into the staging folder of
:func:`ftqp.files.outdir.run_folder`.

``trajectory.csv``, row k (one per control step): ``t``, ``q_<qpos_name>`` (nq), ``qd_<dof_name>``
(nv, MuJoCo's qvel); in the paper's setting ``x, y, z`` (the end effector) and ``task_error``;
``f`` (the criterion Σ scale·kᵀWk), in the paper's setting ``f_normalized`` (f / its global
maximum); ``s`` (the task-velocity scale), ``stuck``, ``step_us`` (the controller's step, µs);
per task ``<name>_position_error`` and ``<name>_rotation_error`` (m, rad) or
``<name>_joint_error``; ``com_margin_<i>`` per ``com_support`` limit (m, ≥ 0 inside the shrunk
polygon); in the paper's setting ``tau_<joint>`` (inverse-dynamics torques,
:mod:`ftqp.experiment.torques`; nan at a velocity jump); in a torque run (the acceleration level)
``tau_<dof>`` (the controller's τ, nv, N m), ``fn_<contact>_<i>`` (the QP's normal force of each
contact point, N) and ``contact_force_<contact>_<x|y|z>`` (MuJoCo's floor force on the contact's
body at the end of the period, world frame, N).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from ftqp.files import strictjson

log = logging.getLogger("ftqp.experiment.outputs")


def columns(setup) -> list[str]:
    """The columns of ``trajectory.csv``, in order."""
    wb, arm = setup.wb, setup.arm is not None
    cols = ["t"] + [f"q_{n}" for n in wb.qpos_names] + [f"qd_{n}" for n in wb.dof_names]
    cols += ["x", "y", "z", "task_error"] if arm else []
    cols += ["f"] + (["f_normalized"] if arm else []) + ["s", "stuck", "step_us"]
    for t in setup.tasks:
        cols += (
            [f"{t.name}_position_error", f"{t.name}_rotation_error"]
            if t.error_kind == "frame"
            else [f"{t.name}_joint_error"]
        )
    cols += [f"com_margin_{i}" for i in range(len(setup.limits))]
    cols += [f"tau_{j}" for j in wb.joint_names] if arm else []
    cols += _torque_columns(setup)
    return cols


def _torque_columns(setup) -> list[str]:
    """A torque run's columns: the controller's τ per dof, the QP's normal force per contact
    point, MuJoCo's floor force per contact body."""
    if not setup.torque:
        return []
    points = setup.controller.points
    cols = [f"tau_{n}" for n in setup.wb.dof_names]
    cols += [f"fn_{cp.name}_{i}" for cp in points for i in range(cp.k)]
    cols += [f"contact_force_{cp.name}_{a}" for cp in points for a in "xyz"]
    return cols


def write_csv(path: Path, setup, rec, result) -> None:
    """``trajectory.csv`` of the records `rec` (and the derived arrays of `result`, a
    :class:`ftqp.experiment.summary.Summary`)."""
    r = rec.rows
    arm = setup.arm is not None
    parts = [rec.view("t")[:, None], rec.view("q"), rec.view("qd")]
    if arm:
        parts += [rec.view("x")[:, :3], rec.view("task_error")[:, None]]
    parts += [rec.view("f")[:, None]]
    if arm:
        parts += [(rec.view("f") / result.fmax)[:, None]]
    parts += [rec.view("s")[:, None], rec.view("stuck")[:, None], rec.view("step_us")[:, None]]
    for j, t in enumerate(setup.tasks):
        parts += [rec.err[:r, j] if t.error_kind == "frame" else rec.err[:r, j, :1]]
    parts += [rec.com_margin[:r]]
    if arm:
        parts += [result.tau[:r]]
    if setup.torque:
        parts += [rec.tau[:r], rec.normal_force[:r], rec.contact_force[:r]]
    cols = columns(setup)
    data = np.column_stack(parts) if r else np.zeros((0, len(cols)))
    with open(path, "w", newline="") as fh:
        np.savetxt(fh, data, delimiter=",", fmt="%.12g", header=",".join(cols), comments="")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_summary(path: Path, summary: dict, reasons: dict | None = None) -> dict:
    """Write `summary` as strict JSON (non-finite numbers null, with the reasons under ``nulls``);
    return what was written."""
    clean, nulls = strictjson.clean(summary, reasons or {}, default=_json_default)
    clean["nulls"] = nulls
    path.write_text(json.dumps(clean, indent=2, allow_nan=False) + "\n")
    return clean


def write_plots(setup, run, result, stage: Path) -> dict:
    """The run's pictures into `stage`: the arm plots (:mod:`ftqp.viz.run_plots`) in the paper's
    setting, else the whole-body ones (:mod:`ftqp.viz.wholebody_plots`), and one per failure
    (:mod:`ftqp.viz.failure_plots`). Returns {name: path}; a picture that cannot be drawn is
    logged, never loses the run's data."""
    from ftqp.viz.failure_plots import write_failure_plots

    rec = run.rec
    if setup.arm is not None:
        from ftqp.viz.run_plots import write_plots as arm_plots

        drawn = arm_plots(setup, rec, result.fmax, result.tau, result.taug, stage)
    else:
        from ftqp.viz.wholebody_plots import write_wholebody_plots

        drawn = write_wholebody_plots(setup, rec, stage)
    if run.live:
        drawn.update(write_failure_plots(run, stage))
    return drawn


__all__ = ["columns", "write_csv", "write_plots", "write_summary"]
