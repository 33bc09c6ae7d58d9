"""A run, walking down the floors once: parse (:mod:`ftqp.experiment.config`) → build
(:mod:`ftqp.experiment.build`) → loop (:mod:`ftqp.experiment.loop`) → records and summary
(:mod:`ftqp.experiment.summary`, :mod:`ftqp.experiment.verdict`) → outputs
(:mod:`ftqp.experiment.outputs`, in the staging folder of :mod:`ftqp.files.outdir`).

``summary.json`` says whether the run worked: ``verdict`` (``ok``, ``degraded`` or ``failed``)
and ``verdict_reasons``. A failed verdict is not an exception: :func:`run` returns it. Rows
computed before an interruption or a failure are always written; ``summary.json`` then says
``"completed": false`` and why, and the exception propagates.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from ftqp.errors import ConfigError, InputError
from ftqp.experiment.build import build
from ftqp.experiment.config import apply_overrides, load_config
from ftqp.experiment.loop import Run, loop
from ftqp.experiment.outputs import write_csv, write_plots, write_summary
from ftqp.experiment.summary import summarize
from ftqp.files.outdir import run_folder
from ftqp.viz.report import try_write, write_run_report

log = logging.getLogger("ftqp.experiment.run")


def default_out(config_path: str | Path) -> Path:
    """``results/<config stem>/`` (relative to the working directory)."""
    return Path("results") / Path(config_path).stem


def _reason(exc: BaseException) -> str:
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted (KeyboardInterrupt)"
    return f"{type(exc).__name__}: {exc}"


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
    """Run a config in closed loop; write ``trajectory.csv``, ``summary.json``, plots and
    ``report.html`` (:func:`ftqp.viz.report.write_run_report`, to open in a browser; drawn with the
    plots) to `out`
    (default ``results/<config stem>/``) and return the summary.

    ``horizon`` (s) overrides the config's (default: the longest task path); ``plots`` overrides
    ``plots.enabled``; ``progress`` shows a rich progress bar when stderr is a terminal, else a
    plain line at every 10 % of the steps. An interruption (KeyboardInterrupt) or a failure
    mid-run still writes the rows computed so far and a summary with ``"completed": false`` and
    the reason, then propagates (the exception's ``partial_results`` names the folder).

    `out` is written through :func:`ftqp.files.outdir.run_folder`: locked against a second
    run (:class:`~ftqp.errors.OutputBusy`), refused when it is a file or a non-empty folder ftqp did
    not make (:class:`~ftqp.errors.InputError`, before anything is computed), written in a staging
    folder beside it and moved into place at the end, replacing a previous run completely.
    ``summary.json`` is strict JSON: a non-finite number is ``null``, with its reason under ``nulls``.

    ``plant`` (kinematic | mujoco) and ``fail`` (a list of ``JOINT@TIME``, with ``fail_spec``:
    mode, damping, detect_delay, response) override the config's ``plant.type`` and ``failures``
    (:func:`ftqp.experiment.config.apply_overrides`).
    """
    if horizon is not None and not (math.isfinite(horizon) and horizon > 0):
        raise InputError(f"horizon must be a number of seconds > 0, got {horizon}")
    cfg = load_config(config_path)
    if plant is not None or fail or any(v is not None for v in fail_spec.values()):
        apply_overrides(cfg, plant, fail, **fail_spec)
    if horizon is not None:  # said with the errors of the build (a failure past it, ...)
        cfg._options["horizon"] = f"--horizon {horizon:g}"
    config_path = cfg.source or config_path  # a shipped config's name ("fig5") -> its file
    out_dir = Path(out) if out is not None else default_out(config_path)
    # locked, checked and staged before anything is computed; moved into place at the end
    with run_folder(out_dir) as stage:
        try:
            setup = build(cfg, horizon)
        except ConfigError as exc:  # a field an option set: the option's error
            raise cfg.option_error(exc) from None
        r = loop(Run(setup), progress)
        exc = r.failure
        result = summarize(setup, r, exc is None, None if exc is None else _reason(exc), config_path, out_dir)
        summary = result.data
        write_csv(stage / "trajectory.csv", setup, r.rec, result)
        clean = write_summary(stage / "summary.json", summary, result.nulls)  # before the pictures
        drawing = (cfg.plots.enabled if plots is None else plots) and r.rec.rows > 1
        if drawing:
            try:
                drawn = write_plots(setup, r, result, stage)
                summary["files"].update({k: str(out_dir / Path(v).name) for k, v in drawn.items()})
            except (ValueError, RuntimeError, OSError) as err:  # pictures are extras: keep the data
                log.warning("plots not written: %s", err)
                summary["plot_error"] = f"{type(err).__name__}: {err}"
            clean = write_summary(stage / "summary.json", summary, result.nulls)
        if drawing and try_write(write_run_report, stage) is not None:  # report.html: it reads the files written
            summary["files"]["report"] = str(out_dir / "report.html")
            clean = write_summary(stage / "summary.json", summary, result.nulls)
        if exc is not None:
            if hasattr(exc, "add_note"):
                exc.add_note(f"ftqp: the {r.rec.rows} steps computed are written to {out_dir}")
            raise exc
        return clean


__all__ = ["default_out", "run"]
