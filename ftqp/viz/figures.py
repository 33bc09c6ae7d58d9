"""The paper's multi-run figures, drawn from the results of ``ftqp run`` (runs made if missing).

A run folder that exists but holds no complete run (``summary.json`` missing, ``"completed":
false``, or a horizon shorter than the path) is refused with an :class:`~ftqp.errors.InputError`
naming the folder and the ``ftqp run`` command that completes it: a figure never mixes partial
runs in silently. Figures go to ``results/figures/`` by default (:data:`FIGURES_DIR`), never over
the tracked pictures in ``docs/`` unless asked for with ``--out``.
"""

from __future__ import annotations

import csv
import json
import shlex
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ftqp.errors import InputError
from ftqp.viz.plots import save

#: where ``ftqp figure`` writes by default (relative to the working directory)
FIGURES_DIR = Path("results") / "figures"
#: default file of each figure: fig4 -> results/figures/fig4.png, fig10 -> results/figures/fig10_12.png
DEFAULT_OUT = {"fig4": FIGURES_DIR / "fig4.png", "fig10": FIGURES_DIR / "fig10_12.png"}

#: Fig. 10 (minimising, T = 13, 6.5, 3.25 s) and Fig. 12 (maximising, T = 13 s): config stem, label
FIG10_12 = (
    ("fig9_min", "minimise, T = 13 s (Fig. 10)"),
    ("fig10_T6.5", "minimise, T = 6.5 s (Fig. 10)"),
    ("fig10_T3.25", "minimise, T = 3.25 s (Fig. 10)"),
    ("fig11_max", "maximise, T = 13 s (Fig. 12)"),
)


def _read(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _run_command(config: Path, run_dir: Path) -> str:
    from ftqp.experiment.run import default_out

    cmd = ["ftqp", "run", str(config)]
    if Path(run_dir) != default_out(config):
        cmd += ["--out", str(run_dir)]
    return " ".join(shlex.quote(c) for c in cmd)


def check_complete(run_dir: Path, config: Path) -> None:
    """An :class:`InputError` unless `run_dir` holds a complete run of the whole path: its
    ``summary.json`` exists, says ``"completed": true`` and its horizon covers the path."""
    summary_path = run_dir / "summary.json"
    why = None
    if not summary_path.exists():
        why = "has a trajectory.csv but no summary.json (the run did not finish)"
    else:
        try:
            summary = json.loads(summary_path.read_text())
        except (OSError, ValueError) as exc:
            summary, why = {}, f"has an unreadable summary.json ({exc})"
        if why is None and summary.get("completed") is not True:
            reason = summary.get("reason")
            why = "holds a run that did not complete" + (f" ({reason})" if reason else "")
        duration = (summary.get("task") or {}).get("duration")
        horizon = summary.get("horizon")
        if why is None and duration is not None and horizon is not None and horizon < duration - 1e-9:
            why = f"holds a run shortened to {horizon:g} s of the {duration:g} s path"
    if why is not None:
        raise InputError(f"{run_dir} {why}; complete it with: {_run_command(config, run_dir)}")


def figure10_12(configs_dir: str | Path, results_dir: str | Path, out: str | Path, joint: str = "s2", run=None) -> dict:
    """Joint-2 torque (MuJoCo inverse dynamics along the executed motion) against distance along
    the path for the four K-1207i runs; returns the peak |τ| of each. `results_dir` holds one run
    folder per config and must not be an ftqp output folder itself (refused). Missing runs are made with
    `run` (``ftqp.experiment.run.run``); a run folder without a complete run is refused
    (:func:`check_complete`), before anything is drawn."""
    from ftqp.files.outdir import legacy_run, made_by_ftqp

    configs_dir, results_dir, out = Path(configs_dir), Path(results_dir), Path(out)
    if made_by_ftqp(results_dir) or legacy_run(results_dir):
        # the runs would go inside an output folder, which the next run into it replaces whole
        raise InputError(
            f"--results {results_dir} is an output folder of ftqp (a run), not a folder of runs; "
            f"give its parent or a new folder (default: results)"
        )
    for stem, _ in FIG10_12:
        run_dir = results_dir / stem
        if (run_dir / "trajectory.csv").exists() or (run_dir / "summary.json").exists():
            check_complete(run_dir, configs_dir / f"{stem}.yaml")
    peaks = {}
    fig, ax = plt.subplots(figsize=(8, 4.2))
    styles = ("k-", "b-", "g-", "r--")
    for (stem, label), style in zip(FIG10_12, styles):
        csv_path = results_dir / stem / "trajectory.csv"
        if not csv_path.exists():
            if run is None:
                from ftqp.experiment.run import run
            run(configs_dir / f"{stem}.yaml", results_dir / stem)
            check_complete(results_dir / stem, configs_dir / f"{stem}.yaml")
        d = _read(csv_path)
        p = np.stack([d["x"], d["y"], d["z"]], axis=1)
        dist = np.linalg.norm(p - p[0], axis=1)
        tau = d[f"tau_{joint}"]
        # rows at a velocity jump (an impulse) carry no torque (nan, see ftqp.experiment.torques)
        peaks[stem] = float(np.nanmax(np.abs(tau)))
        ax.plot(dist, tau, style, lw=1.4, label=f"{label}: peak |τ| {peaks[stem]:.2f} N m")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("distance along the path (m)")
    ax.set_ylabel(f"joint {joint} torque (N m)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_title("K-1207i, pose (48) → (49): joint-2 torque, minimising vs maximising its gravity torque²")
    ax.legend(fontsize=8, loc="best")
    out.parent.mkdir(parents=True, exist_ok=True)
    save(fig, out)
    return peaks
