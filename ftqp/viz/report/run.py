"""``RUN/report.html``: one run folder (``summary.json`` + ``trajectory.csv``) in the browser.

Read only from the two files (their contract, not the run code), so arm runs, whole-body runs and
physics runs with failures all get one. At the top: the verdict and its reasons, then the
summary's scalar entries (and the ``controller``, ``plant`` and ``task`` sections); the tasks of a
whole-body run and the failures of a plant run as tables. Then one plot over time per group of ``trajectory.csv`` columns present, chosen by
name (:data:`PANELS`, first match wins):

========================  ==================================================================
panel                     columns
========================  ==================================================================
criterion                 ``f``, ``f_normalized``
task errors               ``task_error`` and every ``*_error`` (whole-body tasks)
joint rates               ``qd_*``
joint positions           ``q_*``
torques                   ``tau_*`` (N m or N)
contact forces            ``force_*``, ``lambda_*``, ``contact_*`` (N; any later plant's forces)
task velocity scale       ``s``, ``stuck``
support margin            ``com_margin_*`` (m)
end effector              ``x``, ``y``, ``z`` (m)
step time                 ``step_us``
other columns             anything else, so a new column is never hidden
========================  ==================================================================

Each failure's onset (``summary.failures[i].at``) is a dashed vertical line on every plot. Long
runs are thinned to at most :data:`MAX_POINTS` rows per plot (every k-th row; the note says k).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from ftqp.viz.report.page import Page

MAX_POINTS = 4000

#: (title, y-axis title, column pattern): a column goes to the first panel whose pattern matches
PANELS: tuple[tuple[str, str, str], ...] = (
    ("Criterion", "f", r"f|f_normalized"),
    ("Task errors", "error (m or rad)", r"task_error|.+_error"),
    ("Joint rates", "joint rate (rad/s or m/s)", r"qd_.+"),
    ("Joint positions", "joint position (rad or m)", r"q_.+"),
    ("Torques", "joint torque (N m or N)", r"tau_.+"),
    ("Contact forces", "force (N)", r"(force|lambda|contact)_.+"),
    ("Task velocity scale", "s (1: the full task velocity), stuck", r"s|stuck"),
    ("Support margin", "CoM margin inside the shrunk support polygon (m)", r"com_margin_.+"),
    ("End effector", "position (m)", r"x|y|z"),
    ("Step time", "µs per control step", r"step_us"),
)


def panels(columns: list[str]) -> list[tuple[str, str, list[str]]]:
    """The plots of a ``trajectory.csv`` with these columns: (title, y title, columns), in
    :data:`PANELS` order, then ``Other columns``; ``t`` is the x axis of all of them."""
    taken: dict[str, list[str]] = {title: [] for title, _, _ in PANELS}
    other = []
    for c in columns:
        if c == "t":
            continue
        for title, _, pat in PANELS:
            if re.fullmatch(pat, c):
                taken[title].append(c)
                break
        else:
            other.append(c)
    out = [(title, y, taken[title]) for title, y, _ in PANELS if taken[title]]
    if other:
        out.append(("Other columns", "value", other))
    return out


def _scalars(summary: dict) -> list[tuple[str, Any]]:
    """The summary's scalar entries, then those of its ``controller`` and ``plant`` sections."""
    out = []
    for k, v in summary.items():
        if k in ("verdict", "verdict_reasons", "description"):
            continue
        if v is None or isinstance(v, str | int | float | bool):
            out.append((k, v))
    for sec in ("controller", "plant", "task"):
        part = summary.get(sec)
        if isinstance(part, dict):
            out += [(f"{sec}.{k}", v) for k, v in part.items() if v is None or isinstance(v, str | int | float | bool)]
    return out


def _onsets(summary: dict) -> list[tuple[float, str]]:
    out = []
    for f in summary.get("failures") or []:
        if isinstance(f, dict) and isinstance(f.get("at"), int | float) and math.isfinite(f["at"]):
            out.append((float(f["at"]), str(f.get("joint", ""))))
    return out


def _time_figure(df, ytitle: str, cols: list[str], onsets):
    """One line per column against ``t``; ``f_normalized`` (f over its global maximum) on a
    second y axis at the right, as its scale differs from f's."""
    import plotly.graph_objects as go

    t = df["t"].tolist() if "t" in df else list(range(len(df)))
    fig = go.Figure()
    for c in cols:
        right = c == "f_normalized" and len(cols) > 1
        fig.add_trace(go.Scatter(x=t, y=df[c].tolist(), mode="lines", name=c, yaxis="y2" if right else "y"))
    if "f_normalized" in cols and len(cols) > 1:
        fig.update_layout(yaxis2={"title": {"text": "f / global max f"}, "overlaying": "y", "side": "right",
                                  "showgrid": False})  # fmt: skip
    for at, joint in onsets:
        fig.add_vline(x=at, line_dash="dash", line_color="#c62828", annotation_text=f"{joint} fails",
                      annotation_position="top left")  # fmt: skip
    fig.update_layout(xaxis_title="t (s)", yaxis_title=ytitle, height=340, margin={"t": 30, "b": 50},
                      legend={"x": 1.06} if "f_normalized" in cols and len(cols) > 1 else {})  # fmt: skip
    return fig


def write_run_report(run_folder: str | Path, out_path: str | Path | None = None) -> Path:
    """Write ``report.html`` of a run folder from its ``summary.json`` and ``trajectory.csv``.

    Args:
        run_folder: a folder written by ``ftqp run`` (arm or whole-body; kinematic or physics).
        out_path: the HTML file (default ``run_folder/report.html``).

    Returns:
        The path written.

    Raises:
        FileNotFoundError: the folder has no ``summary.json``. A missing or empty
            ``trajectory.csv`` gives a page without plots that says so.
    """
    import pandas as pd

    folder = Path(run_folder)
    summary = json.loads((folder / "summary.json").read_text())
    out = folder / "report.html" if out_path is None else Path(out_path)
    name = summary.get("name") or folder.name
    page = Page(f"Run {name}")
    if summary.get("description"):
        page.note(str(summary["description"]).strip())
    verdict = summary.get("verdict")
    head = f"Verdict: {verdict or 'none'}"
    if summary.get("completed") is False:
        head += f" (did not complete: {summary.get('reason') or 'no reason given'})"
    page.banner(verdict, head, [str(r) for r in summary.get("verdict_reasons") or []])
    page.facts(_scalars(summary))
    tasks = summary.get("tasks")
    if isinstance(tasks, dict) and tasks and all(isinstance(v, dict) for v in tasks.values()):
        page.heading("Tasks")  # a whole-body run: each task's type, weight and largest errors
        cols = list(dict.fromkeys(k for v in tasks.values() for k in v))
        page.table(["task", *cols], [[name, *[v.get(c) for c in cols]] for name, v in tasks.items()], name="tasks")
    fails = [f for f in summary.get("failures") or [] if isinstance(f, dict)]
    if fails:
        page.heading("Failures")
        cols = list(dict.fromkeys(k for f in fails for k, v in f.items() if not isinstance(v, dict | list)))
        page.table(cols, [[f.get(c) for c in cols] for f in fails], name="failures")
    traj = folder / "trajectory.csv"
    df = pd.read_csv(traj) if traj.is_file() and traj.stat().st_size else pd.DataFrame()
    if not len(df):
        page.note("trajectory.csv is missing or has no rows: no plots.")
        return page.write(out)
    step = max(1, math.ceil(len(df) / MAX_POINTS))
    shown = df.iloc[::step]
    if step > 1:
        page.note(f"{len(df)} steps: the plots show every {step}th.")
    onsets = _onsets(summary)
    for title, ytitle, cols in panels(list(df.columns)):
        page.heading(title)
        page.figure(_time_figure(shown, ytitle, cols, onsets))
    return page.write(out)


__all__ = ["MAX_POINTS", "PANELS", "panels", "write_run_report"]
