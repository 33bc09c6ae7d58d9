"""Failure sweeps along a path (issue 8 §4): a joint fails at N times along a run, in MuJoCo.

The run is simulated once per controller; each failure branches from a snapshot of the physics
and controller state at its time (:meth:`ftqp.experiment.loop.run.Run.snapshot`; the
branch's controller is a copy, see :class:`ftqp.control.controllers.Controller` on copies), runs to
its end (the failed joint settled or ``settle_timeout``) and the main run goes on from the
snapshot. A branch equals a fresh run with that failure (to 1e-9 relative; bit for bit with a
stateless QP solver such as daqp, the default: a stateful one is reset by the copy).

Failure times: t_k = (k + ½)·T/N, k = 0 … N − 1, strictly inside the path (T its duration or the
config's horizon), each rounded down to the physics timestep.

:func:`failure_sweep` returns one dict per (controller, failure): ``controller``, ``joint``,
``time``, every metric of :data:`ftqp.experiment.loop.failures.METRICS` and ``verdict`` (a failed
verdict — the robot left its path — is a result here, not an error). Every config a run takes on a
fixed-base robot can be swept (``task:`` and ``tasks:`` alike); ``gradient_projection`` only in the
paper's setting (one hard frame task following a path). :func:`write_sweep` writes
``sweep.csv``, ``sweep.png`` (peak and settled displacement along the path per controller) and
``sweep.md`` (median and worst per controller and joint). ``ftqp failure-sweep`` (:mod:`ftqp.cli.sweep`) does both.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from ftqp.errors import InputError
from ftqp.experiment.build import FailureEvent, build, check_failures
from ftqp.experiment.config import RunConfig, load_config
from ftqp.experiment.contacts import TORQUE_FAILURE_METRICS, failure_aftermath
from ftqp.experiment.loop import METRICS, Run
from ftqp.experiment.summary import branch_verdict

#: sweep.csv columns
COLUMNS = (
    "controller", "joint", "time", *[m for m in METRICS if m not in ("joint", "at")], "end_reason", "swing_period",
    "verdict",
)  # fmt: skip
#: what the rows of an acceleration-level sweep add (the torque plant: :func:`failure_aftermath`)
TORQUE_COLUMNS = tuple(m for m in TORQUE_FAILURE_METRICS if m not in ("demoted_tasks", "final_task_errors"))
CONTROLLERS = ("qp", "gradient_projection", "minimum_norm")


def sweep_times(T: float, n: int) -> list[float]:
    """t_k = (k + ½)·T/N, k = 0 … N − 1."""
    if not (isinstance(n, int) and n >= 1):
        raise InputError(f"the number of failure times must be an integer >= 1, got {n!r}")
    return [(k + 0.5) * T / n for k in range(n)]


def _events(joints, times, failures, mode, damping, detect_delay, response) -> list[FailureEvent]:
    if failures is not None:
        out = []
        for f in failures:
            if isinstance(f, FailureEvent):
                out.append(f)
            elif isinstance(f, dict):
                try:
                    out.append(FailureEvent(**f))
                except TypeError as exc:
                    raise InputError(
                        f"a failure spec has the keys joint, at, mode, damping, detect_delay, response; got {f!r}"
                    ) from exc
            else:
                out.append(
                    FailureEvent(f.joint, float(f.at), f.mode, float(f.damping), float(f.detect_delay), f.response)
                )
        return out
    js = [joints] if isinstance(joints, str) else list(joints or [])
    if not js:
        raise InputError("give the joint(s) to fail (joints=...) or a list of failure specs (failures=...)")
    return [FailureEvent(j, float(t), mode, float(damping), float(detect_delay), response) for j in js for t in times]


def _config(config) -> RunConfig:
    if isinstance(config, RunConfig):
        return _copy(config)
    return load_config(config)


def _copy(cfg: RunConfig) -> RunConfig:
    out = cfg.model_copy(deep=True)
    out._source, out._task_form, out._task_file = cfg._source, cfg._task_form, cfg._task_file
    return out


def failure_sweep(
    config,
    joints: str | Iterable[str] | None = None,
    times: int | Iterable[float] = 40,
    *,
    controllers: Iterable[str] = ("qp", "minimum_norm"),
    response: str = "hold",
    mode: str = "free_swinging",
    damping: float = 0.0,
    detect_delay: float = 0.0,
    failures=None,
    horizon: float | None = None,
    progress: Callable[[dict], None] | None = None,
    periodic_stop: bool = False,
) -> list[dict]:
    """Failures along the path of `config` (a file, a shipped name or a :class:`RunConfig`),
    branched from one run per controller (see the module docstring).

    `joints` × `times` (N evenly spaced times, or a list of times in s) with one `mode`,
    `damping`, `detect_delay` and `response`; or `failures`: a list of failure specs
    (:class:`FailureEvent`, dicts with its fields, or :class:`ftqp.experiment.config.FailureSpec`),
    one branch each. The plant is the config's when it is ``mujoco``, else the default mujoco
    plant. `progress` is called after each branch with its row. `periodic_stop`: a conservative
    free swing after a hold ends after one period (:mod:`ftqp.experiment.loop.settle`; its rows
    say ``end_reason: periodic``).
    """
    base = _config(config)
    if base.plant.type != "mujoco":
        base.plant.type = "mujoco"
    base.failures = []
    ctrls = [controllers] if isinstance(controllers, str) else list(controllers)
    for c in ctrls:
        if c not in CONTROLLERS:
            raise InputError(f"unknown controller '{c}'; allowed: {', '.join(CONTROLLERS)}")
    if not ctrls:
        raise InputError(f"no controllers given; allowed: {', '.join(CONTROLLERS)}")
    plans = []
    for c in ctrls:  # every controller's setup and failures checked before anything is simulated
        cfg = _copy(base)
        cfg.controller.type = c
        if c != "qp":
            cfg.controller.solver = None
        setup = build(cfg, horizon)
        ts = sweep_times(setup.horizon, times) if isinstance(times, int) else [float(t) for t in times]
        events = _events(joints, ts, failures, mode, damping, detect_delay, response)
        check_failures(cfg, setup.wb.joint_names, events, once=False, horizon=setup.horizon)
        plans.append((c, setup, events))
    rows: list[dict] = []
    for c, setup, events in plans:
        main = Run(setup, (), periodic_stop=periodic_stop)
        for e in sorted(events, key=lambda e: e.at):
            rows.append(_branch(main, e, c))
            if progress is not None:
                progress(rows[-1])
    return rows


def _branch(main: Run, e: FailureEvent, controller: str) -> dict:
    main.run_to(round(e.at / main.h) * main.h)
    snap = main.snapshot()
    try:
        main.fork()
        main.add(e)
        main.finish()
        m = main.metrics()[0]
        if main.torque:  # a robot on its feet: whether it fell, its margins, slip, torques (issue 15 §2)
            m = failure_aftermath(main.setup, main, [m])[0]
        v, reasons = branch_verdict(main.setup, main)
    finally:
        main.restore(snap)
    return {"controller": controller, "time": m.pop("at"), **m, "verdict": v, "verdict_reasons": reasons}


def fresh_failure_run(config, event: FailureEvent, controller: str | None = None, horizon: float | None = None) -> Run:
    """A fresh run of `config` (on the mujoco plant) with the one failure `event`, to its end:
    what a sweep branch must equal."""
    cfg = _config(config)
    cfg.plant.type = "mujoco"
    cfg.failures = []
    if controller is not None:
        cfg.controller.type = controller
        if controller != "qp":
            cfg.controller.solver = None
    setup = build(cfg, horizon, events=[event])
    return Run(setup).finish()


# -- writing ------------------------------------------------------------------------------------------
def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def _stats(vals: list) -> tuple[float | None, float | None]:
    x = np.array([v for v in vals if v is not None and math.isfinite(v)], dtype=float)
    return (float(np.median(x)), float(np.max(x))) if x.size else (None, None)


def table(rows: list[dict]) -> str:
    """Markdown: per controller and joint, median and worst peak and settled displacement, the
    settled runs, the completed tasks and the verdicts."""

    def g(v):
        return "n/a" if v is None else f"{v:.3g}"

    lines = [
        "| controller | joint | runs | peak displacement median (m) | worst (m) | settled displacement median (m) "
        "| worst (m) | settled | task completed | verdict failed |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    torque = any("fell" in r for r in rows)  # an acceleration-level sweep: the falls too
    if torque:
        lines[0] += " fell |"
        lines[1] += " --- |"
    keys = list(dict.fromkeys((r["controller"], r["joint"]) for r in rows))
    for c, j in keys:
        rs = [r for r in rows if r["controller"] == c and r["joint"] == j]
        pm, pw = _stats([r["peak_ee_displacement"] for r in rs])
        sm, sw = _stats([r["settled_ee_displacement"] for r in rs])
        settled = sum(r["settle_time"] is not None for r in rs)
        done = sum(bool(r["task_completed"]) for r in rs)
        failed = sum(r["verdict"] == "failed" for r in rs)
        lines.append(
            f"| {c} | {j} | {len(rs)} | {g(pm)} | {g(pw)} | {g(sm)} | {g(sw)} | {settled} | {done} | {failed} |"
            + (f" {sum(bool(r.get('fell')) for r in rs)} |" if torque else "")
        )
    return "\n".join(lines)


def write_sweep(rows: list[dict], folder: str | Path, title: str = "") -> dict:
    """``sweep.csv``, ``sweep.md`` and ``sweep.png`` into `folder` (which exists); their paths."""
    folder = Path(folder)
    csv_path, md_path, png_path = folder / "sweep.csv", folder / "sweep.md", folder / "sweep.png"
    cols = COLUMNS + (TORQUE_COLUMNS if any("fell" in r for r in rows) else ())
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(k)) for k in cols])
    md_path.write_text((f"{title}\n\n" if title else "") + table(rows) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    joints = list(dict.fromkeys(r["joint"] for r in rows))
    fig, axes = plt.subplots(len(joints), 1, figsize=(8, 3.2 * len(joints)), squeeze=False)
    for ax, j in zip(axes[:, 0], joints):
        for i, c in enumerate(dict.fromkeys(r["controller"] for r in rows)):
            rs = sorted((r for r in rows if r["controller"] == c and r["joint"] == j), key=lambda r: r["time"])
            t = [r["time"] for r in rs]
            ax.plot(t, [r["peak_ee_displacement"] for r in rs], "o-", color=f"C{i}", ms=3, label=f"{c}: peak")
            settled = [np.nan if r["settled_ee_displacement"] is None else r["settled_ee_displacement"] for r in rs]
            ax.plot(t, settled, "s--", color=f"C{i}", ms=3, alpha=0.7, label=f"{c}: settled")
        ax.set_title(f"{title}\njoint {j} fails" if title else f"joint {j} fails", fontsize=10)
        ax.set_xlabel("failure time along the path (s)")
        ax.set_ylabel("end-effector displacement (m)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return {"csv": csv_path, "md": md_path, "png": png_path}


__all__ = ["COLUMNS", "failure_sweep", "fresh_failure_run", "sweep_times", "table", "write_sweep"]
