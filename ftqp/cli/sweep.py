"""``ftqp failure-sweep``: a thin layer over :func:`ftqp.experiment.sweep.failure_sweep` (run,
write, print the table; a line per failure run on stderr)."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from ftqp.errors import ConfigError, InputError
from ftqp.experiment.config import load_config
from ftqp.experiment.sweep import failure_sweep, table, write_sweep
from ftqp.viz.report import try_write, write_sweep_report

#: a sweep failure's fields and the options that set them
_OPTIONS = {"joint": "joint", "at": "times", "mode": "mode", "damping": "damping",
            "detect_delay": "detect_delay", "response": "response"}  # fmt: skip


def _option_error(exc: ConfigError, args):
    """A ConfigError about a sweep failure's field (``failures.<i>.damping``: the failures are the
    command line's, not the file's) as an InputError naming the option that set it."""
    parts = (exc.field or "").split(".")
    if parts[0] != "failures" or len(parts) < 3 or parts[2] not in _OPTIONS:
        return exc
    name = _OPTIONS[parts[2]]
    value = getattr(args, name)
    return InputError(f"--{name.replace('_', '-')} {value:g}: {exc.message}" if isinstance(value, float)
                      else f"--{name.replace('_', '-')} {value}: {exc.message}")  # fmt: skip


def cli_sweep(args, console, err_console) -> int:
    """``ftqp failure-sweep``: run, write, print the table. Exit 0 (failed verdicts are results)."""
    from ftqp.files.outdir import run_folder

    cfg = load_config(args.config)
    if args.settle_timeout is not None:
        if not (math.isfinite(args.settle_timeout) and args.settle_timeout > 0):
            raise InputError(f"--settle-timeout must be a number of seconds > 0, got {args.settle_timeout}")
        cfg.settle_timeout = float(args.settle_timeout)
    if args.horizon is not None and not (math.isfinite(args.horizon) and args.horizon > 0):
        raise InputError(f"--horizon must be a number of seconds > 0, got {args.horizon}")
    if getattr(args, "periodic_stop", False) and (
        args.response != "hold" or args.mode != "free_swinging" or args.damping or cfg.controller.level != "velocity"
    ):
        raise InputError(
            "--periodic-stop ends an undamped free swing held still (a periodic motion) after one period; this "
            f"sweep's failures are not one (response {args.response}, mode {args.mode}, damping {args.damping:g}, "
            f"controller.level {cfg.controller.level}); allowed: --response hold --mode free_swinging with no "
            "--damping, at the velocity level (the servo plant), or leave --periodic-stop out"
        )
    joints = [j.strip() for j in args.joint.split(",") if j.strip()]
    ctrls = [c.strip() for c in args.controllers.split(",") if c.strip()]
    stem = cfg.source.stem if cfg.source is not None else (cfg.name or "run")
    out = Path(args.out) if args.out else Path("results") / f"{stem}-sweep-{'-'.join(joints)}"
    total = len(joints) * args.times * len(ctrls)
    done = [0]
    t0 = time.monotonic()
    show = not args.no_progress

    def progress(row: dict) -> None:
        done[0] += 1
        if not show:
            return
        el = time.monotonic() - t0
        eta = el / done[0] * (total - done[0])
        pk = row["peak_ee_displacement"]
        msg = (
            f"[{done[0]}/{total}] {row['controller']} {row['joint']} at {row['time']:.3f} s: "
            f"peak {pk:.3g} m, {row['verdict']}  ({el:.0f} s, ~{eta:.0f} s left)"
        )
        err_console.print(msg, highlight=False, markup=False)
        sys.stderr.flush()

    with run_folder(out, kind="sweep") as stage:
        try:
            rows = failure_sweep(
                cfg,
                joints,
                args.times,
                controllers=ctrls,
                response=args.response,
                mode=args.mode,
                damping=args.damping,
                detect_delay=args.detect_delay,
                horizon=args.horizon,
                progress=progress,
                periodic_stop=bool(getattr(args, "periodic_stop", False)),
            )
        except ConfigError as exc:
            raise _option_error(exc, args) from None
        title = (
            f"{stem}: {args.mode}, {args.response}, damping {args.damping:g}, {args.times} times, "
            f"settle_timeout {cfg.settle_timeout:g} s"
        )
        files = write_sweep(rows, stage, title)
        html = try_write(write_sweep_report, rows, stage / "report.html", title=title)
        if html is not None:
            files["html"] = html
    print(table(rows))
    console.print(f"wrote {out}/: " + ", ".join(p.name for p in files.values()))
    return 0


__all__ = ["cli_sweep"]
