"""Command line: ``ftqp measure``, ``ftqp figure``, ``ftqp bench`` (:mod:`ftqp.cli.bench`), ``ftqp run``, ``ftqp campaign``, ``ftqp configs``.

A thin layer over the library: parses arguments, configures logging and progress display, and
turns every ftqp error into one clear line (never a bare traceback; ``--debug`` shows it).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ftqp.errors import FtqpError, InputError
from ftqp.files import strictjson
from ftqp.measures.kinds import KINDS

#: columns of the tables and text when the output is not a terminal and COLUMNS is not set
PIPE_WIDTH = 100


def _width(stream) -> int | None:
    """None (rich takes the terminal's width, or COLUMNS) on a terminal or with COLUMNS set; else
    :data:`PIPE_WIDTH`."""
    tty = getattr(stream, "isatty", None)
    return None if os.environ.get("COLUMNS") or (tty is not None and tty()) else PIPE_WIDTH


console = Console(width=_width(sys.stdout))
err_console = Console(stderr=True, width=_width(sys.stderr))


def _print_table(table: Table, **kwargs) -> None:
    """Print `table` within the console width without cutting anything.

    A table wider than the console gets fixed column widths: each column at least as wide as its
    longest word (numbers never break; headers wrap at spaces), the rest of the width shared in
    proportion to what each column would need on one line. When even the longest words do not
    fit, the table first drops its outer border and edge padding, then its cell padding; a cell
    still too wide then wraps (overflow "fold") rather than being cut with an ellipsis."""
    from rich.cells import cell_len

    cols = table.columns
    texts = [[str(col.header), *(str(c) for c in col.cells)] for col in cols]
    longest_word = [max((cell_len(w) for t in ts for w in t.split()), default=1) for ts in texts]
    one_line = [max((cell_len(t) for t in ts), default=1) for ts in texts]

    def overhead() -> int:
        _, right, _, left = table.padding
        n = len(cols)
        borders = 0 if table.box is None else (n + 1 if table.show_edge else n - 1)
        return borders + n * (left + right) - (0 if table.pad_edge else left + right)

    width = console.width
    if sum(one_line) + overhead() > width:
        if sum(longest_word) + overhead() > width:
            table.show_edge = False
            table.pad_edge = False
        if sum(longest_word) + overhead() > width:
            table.padding = (0, 0)
        spare = width - overhead() - sum(longest_word)
        want = [w1 - w0 for w0, w1 in zip(longest_word, one_line)]
        if spare >= 0 and sum(want) > 0:
            for col, w0, d in zip(cols, longest_word, want):
                col.width = w0 + min(d, spare * d // sum(want))
    for col in cols:
        col.overflow = "fold"
    console.print(table, **kwargs)


def _floats(text: str, what: str) -> np.ndarray:
    try:
        return np.array([float(v) for v in text.replace(" ", "").split(",") if v != ""])
    except ValueError:
        raise InputError(f"{what} must be comma-separated numbers, got '{text}'") from None


def _positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (``--repeat``, ``--number``)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got '{text}'") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer (>= 1), got {v}")
    return v


def _robot_options(args) -> dict:
    """load_robot keyword arguments from ``--base`` and ``--compiler KEY=VALUE,...``."""
    from ftqp.schema import load_yaml_text

    opts: dict = {}
    if getattr(args, "base", None):
        opts["base"] = args.base
    if getattr(args, "compiler", None):
        comp = {}
        for item in args.compiler.split(","):
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                raise InputError(f"--compiler takes KEY=VALUE[,KEY=VALUE], e.g. balanceinertia=true; got '{item}'")
            comp[key.strip()] = load_yaml_text(value.strip())
        opts["compiler"] = comp
    return opts


def _load_cli_robot(args):
    """load_robot(args.robot) with ``--base``/``--compiler``; ``--compiler`` on a robot that is not a
    URDF is an :class:`InputError` about the option (load_robot would blame a ``compiler`` field)."""
    from ftqp import load_robot
    from ftqp.files.shipped import ERD_PREFIX, resolve_robot

    opts = _robot_options(args)
    if opts.get("compiler") and not str(args.robot).startswith(ERD_PREFIX):
        path = Path(resolve_robot(args.robot))
        if path.suffix.lower() != ".urdf":
            kind = "an MJCF file" if path.suffix.lower() == ".xml" else "a DH file"
            raise InputError(
                f"--compiler applies to URDF robots only; {args.robot} is {kind} ({path}), "
                "which sets its own compiler options"
            )
    return load_robot(args.robot, **opts)


def _add_robot_options(p) -> None:
    p.add_argument(
        "--base",
        choices=["fixed", "floating"],
        default=None,
        help="fixed: weld the root to the world; floating: a free joint at the root (a URDF of a floating-base "
        "robot needs one of them)",
    )
    p.add_argument(
        "--compiler",
        default=None,
        metavar="KEY=VALUE,...",
        help="URDF: MuJoCo compiler options, e.g. balanceinertia=true,boundmass=1e-4,boundinertia=1e-6",
    )


def cmd_measure(args) -> int:
    from ftqp import jointwise
    from ftqp.measures.weights import criterion, weights_matrix

    robot = _load_cli_robot(args)
    q = robot.check_q(_floats(args.q, "--q"), "--q")
    jw = jointwise(robot, q)
    W = None
    if args.weights:
        spec = args.weights
        if spec.startswith("focus:"):
            spec = {"focus": spec.split(":", 1)[1].split(",")}
        W = weights_matrix(robot, spec, args.kind)
    if args.json:
        out = {"robot": robot.name, "joint_names": robot.joint_names, "q": q.tolist(), **jw.as_dict()}
        if W is not None:
            k, dk = jw.measure(args.kind)
            f, grad = criterion(k, dk, W)
            out["criterion"] = {
                "kind": args.kind,
                "weights": args.weights,
                "W": W.tolist(),
                "f": f,
                "grad": grad.tolist(),
            }
        print(strictjson.dumps(out, indent=2))
        return 0
    table = Table(title=f"{robot.name}: jointwise measures at q = {np.round(q, 4).tolist()}")
    for col in ("joint", "type", "q", "g (N m | N)", "M_ii", "a (rad/s² | m/s²)", "swing (rad)"):
        table.add_column(col, justify="right")
    for i, name in enumerate(robot.joint_names):
        table.add_row(
            name,
            "revolute" if robot.jtype[i] == 0 else "prismatic",
            f"{q[i]:.4f}",
            f"{jw.g[i]:.6g}",
            f"{jw.mii[i]:.6g}",
            f"{jw.a[i]:.6g}",
            f"{jw.swing[i]:.6g}",
        )
    _print_table(table)
    console.print(escape("Jacobians dX[i, j] = ∂X_i/∂q_j are in --json (dg, dmii, da, dswing)."))
    if W is not None:
        k, dk = jw.measure(args.kind)
        f, grad = criterion(k, dk, W)
        console.print(f"f_{args.kind} = kᵀWk = {f:.6g} (weights {args.weights}); ∇f = {np.round(grad, 6).tolist()}")
    return 0


def cmd_figure(args) -> int:
    from ftqp import load_robot
    from ftqp.control.selfmotion import trace
    from ftqp.files.shipped import configs_dir as shipped_configs_dir
    from ftqp.measures.weights import Term, criterion_values, global_max, normalized
    from ftqp.model.kinematics import FrameTask
    from ftqp.viz.figures import DEFAULT_OUT
    from ftqp.viz.plots import figure4, image_path

    if args.name not in DEFAULT_OUT:
        raise InputError(f"unknown figure '{args.name}'; available: fig4, fig10")
    args.out = args.out or str(DEFAULT_OUT[args.name])
    written = image_path(args.out)  # a folder is refused here, before anything is computed
    if args.name == "fig10":
        from ftqp.viz.figures import figure10_12

        out = args.out
        configs = args.configs or ("configs" if Path("configs").is_dir() else shipped_configs_dir())
        peaks = figure10_12(configs, args.results, out)
        for stem, peak in peaks.items():
            console.print(f"{stem}: peak |joint-2 torque| = {peak:.3f} N m")
        console.print(f"wrote {written}")
        return 0
    if args.name != "fig4":
        raise InputError(f"unknown figure '{args.name}'; available: fig4, fig10")
    robot = load_robot(args.robot)
    target = _floats(args.target, "--target")
    if target.shape != (2,) or not np.all(np.isfinite(target)):
        raise InputError(f"--target needs two numbers x,y (the hand position in m), got '{args.target}'")
    task = FrameTask(robot, "ee", ["x", "y"])
    pos = np.array([target[0], target[1], 0.0])
    Q = trace(task, pos)
    W = normalized(robot, "torque")
    f = criterion_values(robot, [Term("torque", W)], Q)
    fmax = global_max(robot, "torque", W).value
    path = figure4(robot, target, Q, f, fmax, args.out)
    iw, ib = int(np.argmax(f)), int(np.argmin(f))
    console.print(f"self-motion at ({target[0]}, {target[1]}): {len(Q)} configurations traced")
    console.print(f"worst f_g = {f[iw] / fmax:.1%} of the global maximum at q = {np.round(Q[iw], 4).tolist()}")
    console.print(f"best  f_g = {f[ib] / fmax:.1%} of the global maximum at q = {np.round(Q[ib], 4).tolist()}")
    console.print(f"wrote {path}")
    return 0


def cmd_bench(args) -> int:
    from ftqp.cli.bench import cli_bench

    return cli_bench(args, console, err_console)


def cmd_failure(args) -> int:
    from ftqp import jointwise
    from ftqp.sim.failure import simulate_failure

    if args.robot is not None and args.run is not None:
        raise InputError("give either ROBOT with --q or --run DIR, not both")
    if args.robot is None and args.run is None:
        raise InputError("give either ROBOT with --q or --run DIR (a folder written by ftqp run)")
    if args.run is not None:
        import csv
        import json
        from pathlib import Path

        from ftqp.experiment.build.robot import load_config_robot
        from ftqp.experiment.config import load_config

        run_dir = Path(args.run)
        if not run_dir.is_dir():
            raise InputError(f"--run {run_dir}: no such folder (give a folder written by ftqp run)")
        summary_path, csv_path = run_dir / "summary.json", run_dir / "trajectory.csv"
        if not summary_path.exists() or not csv_path.exists():
            raise InputError(f"{run_dir} has no summary.json and trajectory.csv (make it with ftqp run)")
        summary = json.loads(summary_path.read_text())
        robot = load_config_robot(load_config(summary["config"]))
        with csv_path.open() as fh:
            rows = list(csv.DictReader(fh))
        picks = np.unique(np.linspace(0, len(rows) - 1, args.samples).round().astype(int))
        states = [
            (float(rows[k]["t"]), float(rows[k]["x"]), np.array([float(rows[k][f"q_{j}"]) for j in robot.joint_names]))
            for k in picks
        ]
    else:
        robot = _load_cli_robot(args)
        if args.q is None:
            raise InputError("--q is needed with a robot file")
        states = [(float("nan"), float("nan"), robot.check_q(_floats(args.q, "--q"), "--q"))]
    joints = args.joint.split(",") if args.joint else [n for n, t in zip(robot.joint_names, robot.jtype) if t == 0]
    table = Table(title=f"{robot.name}: simulated free-swinging failures (MuJoCo; other joints held)")
    along = args.run is not None  # t and x exist along a run only, not at one --q
    for col in (
        *(("t (s)", "x (m)") if along else ()),
        "joint",
        "a_i (22)",
        "sim. a",
        "swing (38-39)",
        "sim. θ",
        "ee moved (m)",
        "settled",
    ):
        table.add_column(col, justify="right")
    worst = 0.0
    unstable = []
    for t, x, q in states:
        jw = jointwise(robot, q)
        for name in joints:
            res = simulate_failure(robot, q, name)
            i = robot.joint_names.index(name)
            worst = max(worst, res.ee_displacement)
            mark = " (unstable eq.)" if res.unstable_equilibrium else ""
            if res.unstable_equilibrium:
                unstable.append((t, name, jw.swing[i]))
            table.add_row(
                *((f"{t:.2f}", f"{x:.3f}") if along else ()), name, f"{jw.a[i]:.4g}", f"{res.first_acceleration:.4g}", f"{jw.swing[i]:.4g}",
                f"{res.displacement:.4g}{mark}", f"{res.ee_displacement:.3g}",
                "yes" if res.settled else f"no ({res.time:.0f} s)",
            )  # fmt: skip
    _print_table(table)
    console.print(
        "a: first acceleration (rad/s²), θ: settled displacement (rad), predicted by the measures and simulated; "
        "ee moved: how far the end effector ends up (m)"
    )
    from ftqp.sim.failure import PERTURBATION

    for t, name, swing in unstable:
        when = "" if np.isnan(t) else f" at t = {t:.2f} s"
        console.print(
            f"{name}{when} is at an unstable equilibrium: its gravity torque is zero (the centre of mass it moves is "
            f"directly above its axis), but any disturbance swings it through the predicted {swing:.4g} rad; "
            f"simulated from a {PERTURBATION:g} rad perturbation towards that swing."
        )
    console.print(f"largest end-effector displacement after a failure: {worst:.4g} m")
    return 0


def _percent(summary: dict, key: str) -> str:
    """A summary fraction as a percentage; ``n/a`` when null (the reason is under ``nulls``)."""
    v = summary.get(key)
    return "n/a" if v is None else f"{v:.2%}"


def _nulls_note(summary: dict) -> str | None:
    """One line per reason: which summary numbers are null (strict JSON has no NaN) and why."""
    by_reason: dict[str, list[str]] = {}
    for key, why in (summary.get("nulls") or {}).items():
        by_reason.setdefault(why, []).append(key)
    lines = [f"null in summary.json ({why}): {', '.join(keys)}" for why, keys in by_reason.items()]
    return "\n".join(lines) or None


class _Terminated(KeyboardInterrupt):
    """SIGTERM during ``ftqp run``: ends the run as Ctrl-C does (partial results moved into place,
    lock released), then exit status 143."""


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """Yields a list that gets an entry when SIGTERM arrived. The exception the handler raises is
    lost when the signal lands inside a ctypes callback (numba compiling, for one); the caller then
    finds the entry after a run that went on to its end."""
    got: list[int] = []
    if not hasattr(signal, "SIGTERM") or threading.current_thread() is not threading.main_thread():
        yield got
        return

    def terminate(signum, frame):
        got.append(signum)
        raise _Terminated()

    hook = sys.unraisablehook

    def quiet(unraisable):  # the lost _Terminated: recorded in `got`, not printed as a traceback
        if not isinstance(unraisable.exc_value, _Terminated):
            hook(unraisable)

    prev = signal.signal(signal.SIGTERM, terminate)
    sys.unraisablehook = quiet
    try:
        yield got
    finally:
        signal.signal(signal.SIGTERM, prev)
        sys.unraisablehook = hook


def _interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt (Ctrl-C, or SIGTERM as :class:`_Terminated`) `exc` is or comes from."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def _caps_text(summary: dict) -> str:
    caps, src = summary.get("rate_caps"), summary.get("rate_cap_source")
    if caps is None:
        return {"none": "none (rate_cap: none)", "unknown": "none known"}.get(src, "none")
    known = sorted({c for c in caps if c is not None})
    vals = "/".join(f"{c:.4g}" for c in known) if known else "none"
    return f"{vals} ({'velocity limits' if src == 'model' else 'config'})"


_VERDICT_STYLE = {"ok": "bold green", "degraded": "bold yellow", "failed": "bold red"}


def print_verdict(summary: dict, con: Console | None = None) -> None:
    """The verdict of a run and its reasons (the last lines ``ftqp run`` prints)."""
    con = con or console
    v = summary.get("verdict") or "failed"
    con.print(f"verdict: [{_VERDICT_STYLE.get(v, 'bold')}]{v}[/]", highlight=False)
    for reason in summary.get("verdict_reasons") or []:  # one line each, never wrapped
        con.print(f"  - {escape(reason)}", highlight=False, soft_wrap=True)


def _partial_summary(folder: Path) -> dict | None:
    """The summary a run that stopped early left in `folder` ({} if unreadable), None if none."""
    f = folder / "summary.json"
    if not f.exists():
        return None
    try:
        return strictjson.loads(f.read_text())
    except (OSError, ValueError):
        return {}


def cmd_run(args) -> int:
    """Exit status: 0 for a run whose verdict is ok or degraded, 1 for failed (also a run that
    stopped on an error mid-run), 2 for input errors, 130 when interrupted."""
    from ftqp.errors import RunFailed
    from ftqp.experiment.run import default_out, run

    out = args.out or default_out(args.config)
    try:
        with _sigterm_as_interrupt() as terminated:
            summary = run(
                args.config,
                out,
                horizon=args.horizon,
                progress=not args.no_progress,
                plant=args.plant,
                fail=args.fail,
                mode=args.mode,
                damping=args.damping,
                detect_delay=args.detect_delay,
                response=args.response,
            )
    except BaseException as exc:
        # the staging folder is moved into place also when a run stops early (ftqp.files.outdir.run_folder)
        where = getattr(exc, "partial_results", None)
        stopped = _interrupt_in(exc)  # also when it hit an import ("ImportError: initialization failed")
        if isinstance(stopped, _Terminated):
            what = "terminated (SIGTERM)"
        else:
            what = "[yellow]interrupted[/]" if stopped else "stopped early"
        if where is None:
            if stopped:
                # on a new line (a terminal echoed ^C after the progress bar), then the verdict as always
                err_console.print(
                    ("\n" if err_console.is_terminal else "") + f"{what} before any step was computed", highlight=False
                )
                reason = f"{'terminated' if isinstance(stopped, _Terminated) else 'interrupted'} before the first step"
                print_verdict(
                    {"verdict": "failed", "verdict_reasons": [f"{reason}; nothing written to {out}"]}, err_console
                )
                sys.stderr.flush()
                return 143 if isinstance(stopped, _Terminated) else 130
            raise
        done = _partial_summary(Path(where))
        said = "summary.json: completed false" if done is not None else "no summary.json: stopped while writing"
        if isinstance(exc, FtqpError) and not stopped:
            err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        err_console.print(f"{what}: the steps computed so far are in {escape(str(where))}/ ({said})", highlight=False)
        if stopped or isinstance(exc, FtqpError):
            if done is not None:
                print_verdict(done, err_console)
            if stopped:
                return 143 if isinstance(stopped, _Terminated) else 130
            return 1 if isinstance(exc, RunFailed) else 2
        raise
    if terminated:  # the handler's exception was swallowed (see _sigterm_as_interrupt): say so, exit as SIGTERM
        err_console.print(
            f"terminated (SIGTERM) while a compiled call could not be interrupted; the run went on to its end "
            f"and its results are in {escape(str(out))}/",
            highlight=False,
        )
        return 143
    table = Table(
        title=f"ftqp run {summary['name']}: {summary['robot']}, {summary['steps']} steps of {summary['dt']} s"
    )
    table.add_column("quantity")
    table.add_column("value", justify="right")
    if "task" not in summary:  # a whole-body run (outside the paper's single-task setting)
        from ftqp.cli.tables import table_rows

        for r in table_rows(summary):
            table.add_row(*r)
        _print_table(table)
        console.print(f"wrote {escape(str(out))}/: " + ", ".join(Path(f).name for f in summary["files"].values()))
        print_verdict(summary)
        return 1 if summary.get("verdict") == "failed" else 0
    rows = [
        ("worst normalised criterion", _percent(summary, "worst_normalized_criterion")),
        ("mean normalised criterion", _percent(summary, "mean_normalized_criterion")),
        ("peak joint rate (rad/s)", f"{summary['peak_joint_rate']:.4g} ({summary['peak_joint_rate_at']['joint']})"),
        ("peak joint-rate norm (rad/s)", f"{summary['peak_joint_rate_norm']:.4g}"),
        *(
            [("max position error (m)", f"{summary['max_position_error']:.3g}")]
            if summary.get("max_position_error") is not None
            else []
        ),
        *(
            [("max rotation error (rad)", f"{summary['max_rotation_error']:.3g}")]
            if summary.get("max_rotation_error") is not None
            else []
        ),
        ("rate caps (rad/s)", _caps_text(summary)),
        ("infeasible steps (s < 1)", str(summary["infeasible_steps"])),
        *(
            [("solver failures (arm held still)", str(summary["solver_failures"]))]
            if summary.get("solver_failures", 0) > 0
            else []
        ),
        ("step time p50 / p99 (µs)", f"{summary['step_us_p50']:.1f} / {summary['step_us_p99']:.1f}"),
        (
            "controller",
            f"{summary['controller']['type']} ({summary['controller'].get('cost', 'acceleration level')}), "
            f"solver {summary['solver']}",
        ),
    ]
    for name, v in summary["peak_abs_torque"].items():
        rows.append((f"peak |τ| {name} (inverse dynamics)", "n/a" if v is None else f"{v:.4g}"))
    for r in rows:
        table.add_row(*r)
    _print_table(table)
    if note := _nulls_note(summary):
        console.print(f"[dim]{escape(note)}[/]", highlight=False)
    if summary.get("paper"):
        console.print(f"[dim]paper:[/] {escape(summary['paper'])}", highlight=False)
    console.print(f"wrote {escape(str(out))}/: " + ", ".join(Path(f).name for f in summary["files"].values()))
    print_verdict(summary)
    return 1 if summary.get("verdict") == "failed" else 0


def cmd_render(args) -> int:
    """Offscreen MuJoCo movie of a run folder (ftqp.viz.render)."""
    from ftqp.files.progress import progress as _progress
    from ftqp.viz.render import render_run

    out = Path(args.out) if args.out else Path(args.run_dir) / "render.gif"
    with _progress(not args.no_progress) as bar:
        job = None

        def tick(done: int, total: int) -> None:
            nonlocal job
            if job is None:
                job = bar.add_task(f"render {Path(args.run_dir).name}", total=total)
            bar.update(job, completed=done)

        res = render_run(
            args.run_dir, out, camera=args.camera, beside=args.beside, fps=args.fps, width=args.width,
            height=args.height, progress=tick,
        )  # fmt: skip
    console.print(f"{res.out}: {res.frames} frames, {res.width}×{res.height}, {res.fps:.3g} fps", highlight=False)
    return 0


def _add_failure_options(r) -> None:
    r.add_argument("--plant", default=None, choices=["kinematic", "mujoco"], help="override the config's plant.type")
    r.add_argument(
        "--fail",
        action="append",
        default=None,
        metavar="JOINT@TIME",
        help="a joint fails at a time (s), e.g. q2@4.25 (repeatable; replaces the config's failures)",
    )
    r.add_argument(
        "--response",
        default=None,
        choices=["hold", "brake_then_continue", "continue"],
        help="response to a --fail: hold (others locked), brake_then_continue (failed joint braked, task goes on), "
        "continue (others keep tracking while it swings; experimental)",
    )
    r.add_argument("--mode", default=None, choices=["free_swinging", "locked"], help="failure mode of --fail")
    r.add_argument("--damping", type=float, default=None, help="N m s/rad on a --fail joint after its failure")
    r.add_argument("--detect-delay", type=float, default=None, help="s before the controller knows of a --fail")


def cmd_failure_sweep(args) -> int:
    from ftqp.cli.sweep import cli_sweep

    return cli_sweep(args, console, err_console)


def _seconds(zero_ok: bool):
    """argparse type: a finite number of seconds, > 0 (or >= 0 when `zero_ok`)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number of seconds, got '{text}'") from None
        if not (np.isfinite(v) and (v >= 0 if zero_ok else v > 0)):
            raise argparse.ArgumentTypeError(
                f"must be a finite number of seconds {'>=' if zero_ok else '>'} 0, got {text}"
            )
        return v

    return parse


def _campaign_unused(args) -> None:
    """Options that cannot apply together are refused, not ignored."""
    from ftqp.experiment.campaign.execute import SCHEDULER_ENV

    if args.serial:
        given = [f for f, v in (("--workers", args.workers), ("--scheduler", args.scheduler),
                                ("--connect-timeout", args.connect_timeout), ("--worker-timeout", args.worker_timeout))
                 if v is not None]  # fmt: skip
        if given:
            raise InputError(f"--serial runs in this process, without Dask: {', '.join(given)} cannot apply; drop them")
    elif args.connect_timeout is not None and not (args.scheduler or os.environ.get(SCHEDULER_ENV)):
        raise InputError(
            f"--connect-timeout applies to --scheduler ADDRESS (or ${SCHEDULER_ENV}); a LocalCluster is started here"
        )


def cmd_campaign(args) -> int:
    """Exit status: 0 when every run of the campaign has its row (error rows included), 1 when the
    campaign itself could not finish, 2 for a bad campaign file or argument, 130/143 when
    interrupted (the rows stored so far are kept: run it again to resume)."""
    from ftqp.experiment.campaign.execute import CONNECT_TIMEOUT, WORKER_TIMEOUT, CampaignFailed, run_campaign
    from ftqp.experiment.campaign.schema import load_campaign

    _campaign_unused(args)
    campaign = load_campaign(args.file)
    try:
        with _sigterm_as_interrupt():
            res = run_campaign(
                campaign, args.store, workers=args.workers, scheduler=args.scheduler, serial=args.serial,
                chunk=args.chunk, progress=not args.no_progress,
                connect_timeout=CONNECT_TIMEOUT if args.connect_timeout is None else args.connect_timeout,
                worker_timeout=WORKER_TIMEOUT if args.worker_timeout is None else args.worker_timeout,
                lock_timeout=args.lock_timeout, skip_damaged=args.skip_damaged,
            )  # fmt: skip
    except CampaignFailed as exc:
        err_console.print(f"[bold red]campaign could not finish:[/] {escape(str(exc))}", highlight=False)
        return 1
    except KeyboardInterrupt as exc:
        what = "terminated (SIGTERM)" if isinstance(exc, _Terminated) else "interrupted"
        err_console.print(f"{what}: the rows stored so far are kept; run the campaign again to resume", highlight=False)
        return 143 if isinstance(exc, _Terminated) else 130
    console.print(
        f"campaign {escape(res.name)}: {res.total} runs; {res.skipped} already in the store (skipped), "
        f"{res.computed} computed on {escape(res.where)} in {res.wall_s:.1f} s ({res.runs_per_minute:.1f} runs/min"
        f"{f', cluster start {res.startup_s:.1f} s' if res.startup_s else ''}); "
        f"{res.errors} error rows, {res.failed} failed verdicts",
        highlight=False,
    )
    for part in res.damaged:
        console.print(f"moved a damaged part file aside: {escape(part)} (its runs ran again)", highlight=False)
    console.print(f"wrote {escape(str(res.store))}/runs.parquet and {escape(str(res.report))}", highlight=False)
    return 0


def cmd_configs(args) -> int:
    from ftqp.files import shipped

    rows = shipped.describe_configs()
    if not rows:
        raise InputError("this installation has no shipped configs (no configs/ folder found)")
    table = Table(title=f"shipped run configs ({shipped.configs_dir()})")
    table.add_column("name")
    table.add_column("description")
    for name, description, _ in rows:
        table.add_row(name, description)
    _print_table(table, highlight=False)
    console.print(f"robots: {', '.join(shipped.robot_files())} (in {shipped.robots_dir()})", highlight=False)
    console.print(
        "run one with: ftqp run NAME (e.g. ftqp run fig5); a robot by name: ftqp measure planar3 --q 0,0,0",
        highlight=False,
    )
    return 0


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows "(default: ...)" after an option's help when it has a real default (not None or
    False) that the help text does not already state."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default in (None, False, argparse.SUPPRESS) or "default" in text or action.option_strings == []:
            return text
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ftqp",
        description="Fault-tolerant control of redundant arms (English & Maciejewski 1998) by QP.",
        epilog="Shipped configs and robots can be named instead of given as files: ftqp run fig5, "
        "ftqp measure planar3 --q 0,0,0 (a file that exists wins); ftqp configs lists them.",
        formatter_class=_HelpFormatter,
    )
    p.add_argument("--debug", action="store_true", help="show full tracebacks and debug logs")
    sub = p.add_subparsers(dest="command", required=True, help="ftqp COMMAND --help shows its options")

    m = sub.add_parser("measure", help="jointwise measures and Jacobians of a robot at a configuration")
    m.add_argument(
        "robot",
        help="robot file (DH .yaml, MJCF .xml or .urdf), a shipped robot's name (planar3, k1207i, panda) "
        "or example-robot-data:NAME",
    )
    m.add_argument("--q", required=True, help="joint values, comma separated (rad / m), e.g. 0.3,0.2,-0.5")
    m.add_argument("--json", action="store_true", help="print JSON with keys g, dg, mii, dmii, a, da, swing, dswing")
    m.add_argument("--weights", help="also print f = kᵀWk: normalized | identity | focus:NAME[,NAME]")
    m.add_argument(
        "--kind",
        default="torque",
        choices=list(KINDS),
        help="which measure k the criterion f = kᵀWk of --weights uses",
    )
    _add_robot_options(m)
    m.set_defaults(func=cmd_measure)

    f = sub.add_parser("figure", help="make one of the paper's figures")
    f.add_argument(
        "name",
        choices=["fig4", "fig10"],
        help="fig4: f_g over the self-motion, worst and best arms; "
        "fig10: K-1207i joint-2 torques of Figs. 10 and 12 (runs the configs if their results are missing)",
    )
    f.add_argument(
        "--configs",
        default=None,
        help="fig10: folder of the run configs (default: ./configs if there is one, else the shipped configs)",
    )
    f.add_argument(
        "--results",
        default="results",
        help="fig10: folder of the run results, one subfolder per config (default: results); a run that "
        "did not complete is refused, naming the ftqp run command that completes it",
    )
    f.add_argument("--robot", default="planar3", help="fig4: the robot, a file or shipped name (default: %(default)s)")
    f.add_argument("--target", default="0.6,-1.9", help="fig4: end-effector position x,y in m (default: %(default)s)")
    f.add_argument(
        "--out",
        default=None,
        help="image file to write (default: results/figures/fig4.png or results/figures/fig10_12.png; "
        "the README's pictures are regenerated with --out docs/fig4.png and --out docs/fig10_12.png)",
    )
    f.set_defaults(func=cmd_figure)

    from ftqp.cli.bench import add_bench_parser

    add_bench_parser(sub, _positive_int).set_defaults(func=cmd_bench)

    fl = sub.add_parser("failure", help="simulate free-swinging failures in MuJoCo (at q, or along a run)")
    fl.add_argument("robot", nargs="?", default=None, help="robot file or shipped robot name (with --q)")
    fl.add_argument("--q", default=None, help="joint values, comma separated (rad / m)")
    fl.add_argument("--run", default=None, help="a folder written by ftqp run: sample its trajectory")
    fl.add_argument("--joint", default=None, help="failed joint(s), comma separated (default: every revolute joint)")
    fl.add_argument("--samples", type=_positive_int, default=11, help="--run: configurations sampled along the path")
    _add_robot_options(fl)
    fl.set_defaults(func=cmd_failure)

    r = sub.add_parser("run", help="run a config in closed loop: trajectory.csv, summary.json, plots")
    r.add_argument(
        "config", help="run config (YAML file) or a shipped config's name, e.g. fig5 (ftqp configs lists them)"
    )
    r.add_argument("--out", default=None, help="output folder (default: results/<config stem>/)")
    r.add_argument(
        "--horizon", type=float, default=None, help="seconds to run (default: the config's, else the path duration)"
    )
    r.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress on stderr (without it: a bar on a terminal, else a line about every 10 %% of the steps)",
    )
    _add_failure_options(r)
    r.set_defaults(func=cmd_run)

    rd = sub.add_parser("render", help="offscreen MuJoCo movie (GIF or MP4) of a run folder written by ftqp run")
    rd.add_argument("run_dir", help="a folder written by ftqp run (summary.json, trajectory.csv)")
    rd.add_argument(
        "--out", default=None, help="FILE.gif or FILE.mp4 (MP4 needs ftqp[render]) (default: RUN_DIR/render.gif)"
    )
    rd.add_argument(
        "--camera", default=None, help="a camera of the robot's model by name (default: one framing the whole run)"
    )
    rd.add_argument("--beside", default=None, metavar="RUN_DIR2", help="a second run folder, drawn to the right")
    rd.add_argument("--fps", type=float, default=30.0, help="frames per second of run time: plays in real time")
    rd.add_argument("--width", type=_positive_int, default=320, help="width of one run's picture, pixels")
    rd.add_argument("--height", type=_positive_int, default=240, help="height, pixels")
    rd.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress on stderr (without it: a bar on a terminal, else a line about every 10 %% of the steps)",
    )
    rd.set_defaults(func=cmd_render)
    fs = sub.add_parser(
        "failure-sweep",
        help="a joint fails at N times along a run's path, in MuJoCo; damage per controller (sweep.csv, plot, table)",
    )
    fs.add_argument("config", help="run config (YAML file) or a shipped config's name")
    fs.add_argument("--joint", required=True, help="failed joint(s), comma separated (one sweep each)")
    fs.add_argument("--times", type=_positive_int, default=40, help="N failure times t_k = (k + 1/2)·T/N")
    fs.add_argument(
        "--controllers", default="qp,minimum_norm", help="controller types, comma separated (qp, minimum_norm, ...)"
    )
    fs.add_argument(
        "--response",
        default="hold",
        choices=["hold", "brake_then_continue", "continue"],
        help="response to each failure (hold: every other joint locked)",
    )
    fs.add_argument(
        "--mode", default="free_swinging", choices=["free_swinging", "locked"], help="failure mode of the joint"
    )
    fs.add_argument("--damping", type=float, default=0.0, help="N m s/rad on the failed joint")
    fs.add_argument("--detect-delay", type=float, default=0.0, help="s before the controller knows")
    fs.add_argument(
        "--settle-timeout", type=float, default=None, help="s after a failure at most (default: the config's, 30)"
    )
    fs.add_argument("--horizon", type=float, default=None, help="seconds of path (default: the config's)")
    fs.add_argument(
        "--periodic-stop",
        action="store_true",
        help="an undamped held free swing ends after one period (end_reason periodic; settled fields empty)",
    )
    fs.add_argument("--out", default=None, help="output folder (default: results/<config stem>-sweep-<joint>)")
    fs.add_argument(
        "--no-progress", action="store_true", help="no progress on stderr (without it: one line per failure run)"
    )
    fs.set_defaults(func=cmd_failure_sweep)

    cp = sub.add_parser(
        "campaign", help="failure runs over configs, controllers, joints and times, serial or on Dask, resumable"
    )
    cp.add_argument("file", help="campaign file (YAML) or a shipped campaign's name, e.g. fig56")
    cp.add_argument(
        "--store", default=None, help="store folder (default: results/campaigns/<name>); rerun into it to resume"
    )
    cp.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        help="LocalCluster worker processes (default: the CPU count); with --scheduler: the workers to wait for "
        "before starting (default 1)",
    )
    cp.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="connect to this Dask scheduler (tcp://host:port) instead of a LocalCluster "
        "(default: $DASK_SCHEDULER_ADDRESS when set)",
    )
    cp.add_argument("--serial", action="store_true", help="run in this process, no Dask (the same results)")
    cp.add_argument(
        "--chunk", type=_positive_int, default=8, help="runs per task (they share one simulated run; default 8)"
    )
    cp.add_argument(
        "--connect-timeout",
        type=_seconds(False),
        default=None,
        metavar="SECONDS",
        help="--scheduler: seconds to reach the scheduler and get its answer (default 30)",
    )
    cp.add_argument(
        "--worker-timeout",
        type=_seconds(False),
        default=None,
        metavar="SECONDS",
        help="seconds to wait for the workers, and at most without any worker while runs are left (default 60)",
    )
    cp.add_argument(
        "--lock-timeout",
        type=_seconds(True),
        default=0.0,
        metavar="SECONDS",
        help="seconds to wait for another campaign writing into the same store (default 0: refused at once)",
    )
    cp.add_argument(
        "--skip-damaged",
        action="store_true",
        help="move a store part file that cannot be read aside into STORE/damaged/ and run its runs again "
        "(default: refused, naming the file)",
    )
    cp.add_argument("--no-progress", action="store_true", help="no progress display")
    cp.set_defaults(func=cmd_campaign)

    c = sub.add_parser("configs", help="list the shipped run configs and robots (usable by name)")
    c.set_defaults(func=cmd_configs)

    for sp in sub.choices.values():
        sp.formatter_class = _HelpFormatter
    return p


def _fix_negative_values(argv: list[str]) -> list[str]:
    """Let ``--q -0.3,0.2`` work (argparse would take -0.3,0.2 for an option)."""
    out: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        tok = argv[i]
        if tok in ("--q", "--target") and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{tok}={argv[i + 1]}")
            next(it, None)
        else:
            out.append(tok)
    return out


def main(argv: list[str] | None = None) -> int:
    argv = _fix_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and getattr(args, "func", None) is cmd_bench and not any(x.startswith("-") for x in extra):
        args.targets += extra  # targets after an option (bench wholebody --number 5 humanoid_reach)
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )
    # warnings (mimic joints welded, tendons ignored, ...) as one line each, not Python's file:line form
    warnings.showwarning = lambda message, category, *rest, **kw: err_console.print(
        f"[yellow]warning:[/] {escape(str(message))}", highlight=False
    )
    try:
        return int(args.func(args) or 0)
    except FtqpError as exc:
        if args.debug:
            raise
        err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
        return 2
    except KeyboardInterrupt:
        err_console.print("[yellow]interrupted[/]")
        return 130
    except Exception as exc:
        if args.debug:
            raise
        err_console.print(
            f"[bold red]internal error:[/] {type(exc).__name__}: {escape(str(exc))}\n"
            "This is a bug in ftqp; rerun with --debug for the traceback and report it.",
            highlight=False,
        )
        return 3


if __name__ == "__main__":
    sys.exit(main())
