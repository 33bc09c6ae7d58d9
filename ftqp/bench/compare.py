"""Every controller on the same runs (``ftqp bench compare``): the QP with each installed solver,
the paper's gradient projection and the minimum-norm baseline.

Each run config is loaded once; for every controller a copy of it is written to
``out_dir/configs/<config>__<controller>[_<solver>].yaml`` with the ``controller`` block's
``type`` (and ``solver`` for ``qp``) replaced, every other setting kept (cost, gain, rate cap,
feedback gain, objective, start, measure), absolute robot and task paths and plots off. The copy
is run by :func:`ftqp.experiment.run.run` into ``out_dir/runs/<same name>/``, so every row of the table can
be rerun alone. Writes ``compare.md`` (one Markdown table) and ``compare.json`` (rows, machine,
versions) to ``out_dir``.

A ``tasks:`` (whole-body) config runs under ``qp`` (each solver) and ``minimum_norm`` (the same QP
without the fault term) and gets its own table (:data:`WB_COLUMNS`: raw f, hard-task error,
contact drift, CoM margin, base tilt, scaled/stuck steps, step time, verdict).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from qpsolvers.warnings import SparseConversionWarning

from ftqp.bench.step import machine_info
from ftqp.errors import FtqpError, InputError
from ftqp.files import strictjson
from ftqp.solvers import chosen_solvers

CONTROLLERS = ("qp", "gradient_projection", "minimum_norm")

#: summary keys of :func:`ftqp.experiment.run.run` reported, in table order, with their column titles
COLUMNS = {
    "worst_normalized_criterion": "worst f / f_max",
    "mean_normalized_criterion": "mean f / f_max",
    "peak_joint_rate": "peak rate (rad/s)",
    "max_task_error": "max task error",
    "infeasible_steps": "infeasible steps",
    "step_us_p50": "step p50 (µs)",
    "step_us_p99": "step p99 (µs)",
}

#: the same for ``tasks:`` (whole-body) configs, whose summaries report raw f and per-task errors
WB_COLUMNS = {
    "worst_criterion": "worst f",
    "mean_criterion": "mean f",
    "final_criterion": "final f",
    "max_hard_position_error": "max hard-task error (m)",
    "max_contact_drift": "contact drift (m)",
    "min_com_margin": "least CoM margin (m)",
    "max_base_tilt": "max base tilt (rad)",
    "peak_joint_rate": "peak rate (rad/s)",
    "infeasible_steps": "scaled steps",
    "stuck_steps": "stuck steps",
    "step_us_p50": "step p50 (µs)",
    "verdict": "verdict",
}
#: controllers of a ``tasks:`` config (gradient projection needs a single hard task)
WB_CONTROLLERS = ("qp", "minimum_norm")


def variants(
    controllers: Sequence[str] | None = None, solvers: Sequence[str] | None = None
) -> list[tuple[str, str | None]]:
    """(controller type, solver) pairs: ``qp`` once per solver, the others with no solver."""
    controllers = list(CONTROLLERS if controllers is None else controllers)
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad:
        raise InputError(f"unknown controllers {bad}; allowed: {', '.join(CONTROLLERS)}")
    solvers = chosen_solvers(solvers)
    out: list[tuple[str, str | None]] = []
    for c in controllers:
        out += [(c, s) for s in solvers] if c == "qp" else [(c, None)]
    return out


def variant_name(stem: str, type_: str, solver: str | None) -> str:
    return f"{stem}__{type_}" + (f"_{solver}" if solver else "")


def variant_config(cfg, type_: str, solver: str | None, name: str) -> dict:
    """A loaded :class:`ftqp.experiment.config.RunConfig` as a mapping with the controller type and solver
    replaced, the robot and task as absolute paths (a task given inline stays inline) and plots off."""
    raw = cfg.model_dump(mode="json", exclude_none=True)
    raw["name"] = name
    raw["robot"] = str(cfg.robot_path) if not cfg.robot_options else {**raw["robot"], "path": str(cfg.robot_path)}
    if cfg.task_file is not None:  # the task: form, naming its file (the tasks: item it became is left out)
        raw.pop("tasks", None)
        raw["task"] = str(cfg.task_file)
    raw["controller"] = {**raw.get("controller", {}), "type": type_}
    raw["controller"].pop("solver", None)
    if solver is not None:
        raw["controller"]["solver"] = solver
    raw.setdefault("plots", {})["enabled"] = False
    return raw


def _default_runner() -> Callable[..., dict]:
    try:
        from ftqp.experiment.run import run
    except ImportError as exc:  # pragma: no cover - ftqp.experiment.run ships with ftqp
        raise InputError(f"bench compare needs ftqp.experiment.run.run ({exc})") from None
    return run


def _number(v: Any) -> Any:
    """JSON-safe: NaN / inf as None, numpy scalars as Python numbers."""
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def bench_compare(
    configs: Sequence[str | Path],
    controllers: Sequence[str] | None = None,
    solvers: Sequence[str] | None = None,
    horizon: float | None = None,
    out_dir: str | Path = "bench/compare",
    *,
    progress: bool = True,
    runner: Callable[..., dict] | None = None,
) -> dict:
    """Run every config under every controller; write ``compare.md`` and ``compare.json``.

    ``horizon`` (s) shortens every run (default: each config's own). ``runner`` is
    :func:`ftqp.experiment.run.run` unless given; it is called as ``runner(variant_yaml, run_out,
    horizon=horizon, progress=False)`` and returns the summary dict. A run that fails with an
    ftqp error is recorded with its message and the others go on. Returns
    ``{"machine", "settings", "rows", "files"}``.
    """
    import yaml

    from ftqp.experiment.build.arm import why_not
    from ftqp.experiment.build.robot import load_config_robot
    from ftqp.experiment.config import load_config

    if not configs:
        raise InputError("give at least one run config")
    run = runner or _default_runner()
    pairs = variants(controllers, solvers)
    out = Path(out_dir)
    (out / "configs").mkdir(parents=True, exist_ok=True)
    jobs = []
    for c in configs:
        path = Path(c)
        cfg = load_config(path)
        whole = why_not(cfg, load_config_robot(cfg)) is not None  # outside the paper's single-task setting
        for t, s in pairs:
            if whole and t not in WB_CONTROLLERS:
                continue  # gradient projection needs the paper's setting (one hard frame task)
            name = variant_name(path.stem, t, s)
            file = out / "configs" / f"{name}.yaml"
            file.write_text(yaml.safe_dump(variant_config(cfg, t, s, name), sort_keys=False, allow_unicode=True))
            jobs.append((path, t, s, file, out / "runs" / name, whole))

    def one(path: Path, type_: str, solver: str | None, file: Path, run_out: Path, whole: bool) -> dict:
        row: dict[str, Any] = {
            "kind": "wholebody" if whole else "arm",
            "config": path.stem,
            "file": str(path),
            "controller": type_,
            "solver": solver,
            "run_config": str(file),
            "out": str(run_out),
        }
        try:
            summary = run(file, run_out, horizon=horizon, progress=False)
        except FtqpError as exc:
            row["error"] = f"{type(exc).__name__}: {exc}"
            return row
        for key in WB_COLUMNS if whole else COLUMNS:
            row[key] = _number(summary.get(key))
        if whole:  # minimum_norm is a QP too: the solver it ran on
            row["solver"] = summary.get("solver")
        row["completed"] = summary.get("completed")
        return row

    with warnings.catch_warnings():
        # qpsolvers warns on every call of a sparse-only solver fed dense matrices (clarabel)
        warnings.simplefilter("ignore", SparseConversionWarning)
        rows = _run_all(jobs, one, progress)

    used = sorted({s for _, s in pairs if s})
    result = {
        "machine": machine_info(used),
        "settings": {"configs": [str(c) for c in configs], "horizon": horizon, "variants": pairs},
        "rows": rows,
    }
    md, js = out / "compare.md", out / "compare.json"
    md.write_text(format_markdown(result))
    js.write_text(strictjson.dumps(result, indent=2, default=str) + "\n")  # NaN/inf: null, listed under "nulls"
    result["files"] = {"markdown": str(md), "json": str(js)}
    return result


def _run_all(jobs: list, one: Callable, progress: bool) -> list[dict]:
    rows: list[dict] = []
    if progress:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn()) as bar:
            task = bar.add_task("compare", total=len(jobs))
            for job in jobs:
                path, t, s = job[:3]
                bar.update(task, description=f"{path.stem}: {t}{f' ({s})' if s else ''}")
                rows.append(one(*job))
                bar.advance(task)
    else:
        rows = [one(*job) for job in jobs]
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def _table(rows: list[dict], columns: dict) -> list[str]:
    lines = [
        "| config | controller | solver | " + " | ".join(columns.values()) + " | note |",
        "| --- | --- | --- | " + " | ".join("---:" for _ in columns) + " | --- |",
    ]
    for r in rows:
        cells = [_cell(r.get(k)) for k in columns]
        note = r.get("error", "").replace("|", "\\|").replace("\n", " ")
        lines.append(
            f"| {r['config']} | {r['controller']} | {r['solver'] or '—'} | " + " | ".join(cells) + f" | {note} |"
        )
    return lines


def format_markdown(result: dict) -> str:
    """The comparison as Markdown tables (arm configs; ``tasks:`` configs), then the machine and versions."""
    s, m = result["settings"], result["machine"]
    horizon = "each config's own horizon" if s["horizon"] is None else f"horizon {s['horizon']} s"
    arm = [r for r in result["rows"] if r.get("kind", "arm") == "arm"]
    whole = [r for r in result["rows"] if r.get("kind") == "wholebody"]
    lines = [
        "# Controllers compared",
        "",
        f"Every config under every controller ({horizon}); the controller block of each config is kept "
        "except its type and solver.",
    ]
    if arm:
        lines += ["", "f / f_max: the criterion normalised by its global maximum.", "", *_table(arm, COLUMNS)]
    if whole:
        lines += [
            "",
            "Whole-body (`tasks:`) configs: f is the raw criterion Σ scale kᵀWk; `minimum_norm` is the same QP "
            "without the fault term (gradient projection needs a single hard task and is not run).",
            "",
            *_table(whole, WB_COLUMNS),
        ]
    v = m["versions"]
    sv = ", ".join(f"{k} {x}" for k, x in m["solver_versions"].items())
    lines += [
        "",
        f"Machine: {m['cpu']} ({m['cores']} cores, load {m.get('load_average')}); {m['platform']}; {m['date']}.",
        "Versions: " + ", ".join(f"{k} {x}" for k, x in v.items()) + (f"; solvers: {sv}." if sv else "."),
        "",
    ]
    return "\n".join(lines)
