"""``report.html`` of many failure runs: a campaign's store table or a failure sweep's rows.

Both reports read only the rows (the files' contract), never the run code:

* a **campaign** table (:func:`write_campaign_report`): the rows of ``STORE/runs.parquet`` as a
  pandas DataFrame (:func:`ftqp.experiment.campaign.store.read_runs`): ``key``, the varied keys,
  ``config``, ``joint``, ``time``, ``response``, ``mode``, the failure metrics, ``verdict``,
  ``error``, ``wall_s``, ``worker``;
* a **sweep**'s rows (:func:`write_sweep_report`): the dicts of
  :func:`ftqp.experiment.sweep.failure_sweep`, or the rows of ``sweep.csv`` read back (strings;
  empty cells are missing values): ``controller``, ``joint``, ``time``, ``mode``, ``response``,
  the failure metrics, ``verdict``.

A *controller* is one combination of the varied keys (a sweep: its ``controller`` column), with
``response`` and ``mode`` when they vary. The page holds, in order: the counts and verdicts; per
config and joint, the peak and settled end-effector displacement against the failure time, one
line per controller; the paired comparison (each controller B against the first one A on the same
config, joint, response, mode and failure time: B's value against A's, with the diagonal, and the
median ratio B/A); the distribution of every numeric metric per controller (box plots); the
verdicts per controller; a summary per config, joint and controller; every row in a table one can
sort and filter; the error rows.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ftqp.viz.report.page import Page

#: the failure metrics (issue 8 §3, issue 15 §2), in the order of the store's and sweep.csv's columns
METRICS = (
    "peak_ee_displacement",
    "settled_ee_displacement",
    "settle_time",
    "first_acceleration",
    "predicted_acceleration",
    "settled_angle",
    "predicted_swing",
    "task_completed",
    "max_task_error_after",
    # what a torque run adds (issue 15 §2): empty for fixed-base runs
    "fell",
    "fell_at",
    "min_com_margin_after",
    "max_slip_after",
    "max_lift_after",
    "peak_torque_fraction_after",
    "min_scale_after",
    "scaled_time",
    "scaled_fraction",
)
BOOL_METRICS = ("task_completed", "fell")
#: the units of the metrics, for axis titles
UNITS = {
    "peak_ee_displacement": "m",
    "settled_ee_displacement": "m",
    "settle_time": "s",
    "first_acceleration": "rad/s²",
    "predicted_acceleration": "rad/s²",
    "settled_angle": "rad",
    "predicted_swing": "rad",
    "max_task_error_after": "m",
    "fell_at": "s",
    "min_com_margin_after": "m",
    "max_slip_after": "m",
    "max_lift_after": "m",
    "peak_torque_fraction_after": "× limit",
    "min_scale_after": "",
    "scaled_time": "s",
    "scaled_fraction": "",
}
#: columns of a campaign store that are not varied keys
FIXED = (
    "key",
    "config",
    "joint",
    "time",
    "response",
    "mode",
    "verdict",
    "error",
    "wall_s",
    "worker",
    "verdict_reasons",
)
DISPLACEMENTS = ("peak_ee_displacement", "settled_ee_displacement")
PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
VERDICT_COLOURS = {"ok": "#2e8b3d", "degraded": "#d08a00", "failed": "#c62828", "error": "#5d4037", "none": "#8a93a3"}


def _frame(rows):
    import pandas as pd

    df = rows.copy() if isinstance(rows, pd.DataFrame) else pd.DataFrame([dict(r) for r in rows])
    for m in METRICS:
        if m not in df:
            df[m] = np.nan
        elif m in BOOL_METRICS:
            df[m] = df[m].map(_bool)
        else:
            df[m] = pd.to_numeric(df[m].replace("", np.nan), errors="coerce")
    df["time"] = pd.to_numeric(df["time"].replace("", np.nan), errors="coerce") if "time" in df else np.nan
    df["error"] = df["error"].fillna("").astype(str) if "error" in df else ""
    df["verdict"] = df["verdict"].fillna("none").replace("", "none").astype(str) if "verdict" in df else "none"
    if "verdict_reasons" in df:  # a sweep row's list of sentences: one text cell
        df["verdict_reasons"] = [
            "; ".join(map(str, v)) if isinstance(v, list | tuple) else ("" if v is None else str(v))
            for v in df["verdict_reasons"]
        ]
    for c in ("config", "joint", "response", "mode"):
        if c not in df:
            df[c] = ""
        df[c] = df[c].fillna("").astype(str)
    return df


def _bool(v: Any) -> Any:
    if v is None or (isinstance(v, float) and math.isnan(v)) or v == "":
        return None
    if isinstance(v, str):
        return {"true": True, "false": False, "1": True, "0": False}.get(v.strip().lower())
    return bool(v)


def _labels(df, cols: Sequence[str]) -> list[str]:
    if not cols:
        return ["base"] * len(df)
    if len(cols) == 1:
        return [str(v) for v in df[cols[0]].tolist()]
    parts = [[f"{c}={v}" for v in df[c].tolist()] for c in cols]
    return [", ".join(p) for p in zip(*parts)]


def _finite(x) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    return a[np.isfinite(a)]


def _stat(x, how) -> float | None:
    a = _finite(x)
    return float(how(a)) if a.size else None


def _go():
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    return go, make_subplots


def _displacement_figure(sub, labels: list[str], colour: dict, title: str):
    go, make_subplots = _go()
    fig = make_subplots(rows=1, cols=2, shared_xaxes=True, subplot_titles=("peak", "settled"))
    for lab in labels:
        d = sub[sub["_label"] == lab].sort_values("time")
        hover = [f"{lab}<br>t = {t:.4g} s<br>verdict {v}" for t, v in zip(d["time"], d["verdict"])]
        for col, m in enumerate(DISPLACEMENTS, start=1):
            fig.add_trace(
                go.Scatter(
                    x=d["time"].tolist(), y=d[m].tolist(), mode="lines+markers", name=lab, legendgroup=lab,
                    showlegend=col == 1, line={"color": colour[lab]}, marker={"size": 5},
                    text=hover, hovertemplate="%{text}<br>%{y:.4g} m<extra></extra>",
                ),
                row=1, col=col,
            )  # fmt: skip
    for col in (1, 2):
        fig.update_xaxes(title_text="failure time along the path (s)", row=1, col=col)
    fig.update_yaxes(title_text="end-effector displacement (m)", row=1, col=1)
    fig.update_layout(title=title, height=380, margin={"t": 70, "b": 50})
    return fig


def _paired(ok, labels: list[str], on: list[str]):
    """(A, B, merged rows of A and B on `on`) for each controller B after the first one A."""
    a = ok[ok["_label"] == labels[0]]
    out = []
    for other in labels[1:]:
        b = ok[ok["_label"] == other]
        out.append((labels[0], other, a.merge(b, on=on, suffixes=("_a", "_b"))))
    return out


def _paired_figure(m, a: str, b: str, groups: list[str]):
    go, make_subplots = _go()
    fig = make_subplots(rows=1, cols=2, subplot_titles=("peak displacement (m)", "settled displacement (m)"))
    keys = list(dict.fromkeys(m["_group"]))
    for i, g in enumerate(keys):
        d = m[m["_group"] == g]
        for col, what in enumerate(DISPLACEMENTS, start=1):
            fig.add_trace(
                go.Scatter(
                    x=d[f"{what}_a"].tolist(), y=d[f"{what}_b"].tolist(), mode="markers", name=g, legendgroup=g,
                    showlegend=col == 1, marker={"size": 7, "color": PALETTE[i % len(PALETTE)]},
                    text=[f"{g}<br>failure at {t:.4g} s" for t in d["time"]],
                    hovertemplate="%{text}<br>A %{x:.4g} m, B %{y:.4g} m<extra></extra>",
                ),
                row=1, col=col,
            )  # fmt: skip
    for col, what in enumerate(DISPLACEMENTS, start=1):
        vals = _finite(np.concatenate([m[f"{what}_a"].to_numpy(float), m[f"{what}_b"].to_numpy(float)]))
        hi = float(vals.max()) * 1.05 if vals.size else 1.0
        fig.add_trace(
            go.Scatter(
                x=[0.0, hi], y=[0.0, hi], mode="lines", name="B = A", legendgroup="diag", showlegend=col == 1,
                line={"color": "#888", "dash": "dash"}, hoverinfo="skip",
            ),
            row=1, col=col,
        )  # fmt: skip
        fig.update_xaxes(title_text=f"A: {a}", row=1, col=col)
        fig.update_yaxes(title_text=f"B: {b}", row=1, col=col)
    fig.update_layout(
        title=f"B = {b} against A = {a}, the same failures (below the diagonal: B displaces less)",
        height=420, margin={"t": 70, "b": 50},
    )  # fmt: skip
    return fig


def _distribution_figure(ok, labels: list[str], colour: dict):
    go, make_subplots = _go()
    metrics = [m for m in METRICS if m not in BOOL_METRICS and _finite(ok[m]).size]
    if not metrics:
        return None
    cols = 3
    rows = math.ceil(len(metrics) / cols)
    fig = make_subplots(rows=rows, cols=cols, subplot_titles=[f"{m} ({UNITS.get(m, '')})" for m in metrics])
    for i, m in enumerate(metrics):
        r, c = divmod(i, cols)
        for lab in labels:
            fig.add_trace(
                go.Box(
                    y=ok.loc[ok["_label"] == lab, m].tolist(), name=lab, legendgroup=lab, showlegend=i == 0,
                    marker={"color": colour[lab]}, boxpoints="outliers",
                ),
                row=r + 1, col=c + 1,
            )  # fmt: skip
    fig.update_layout(height=300 * rows + 80, margin={"t": 60}, boxmode="group")
    fig.update_xaxes(showticklabels=False)
    return fig


def _verdict_figure(df, labels: list[str]):
    go, _ = _go()
    verdicts = [v for v in ("ok", "degraded", "failed", "error", "none") if (df["verdict"] == v).any()]
    verdicts += sorted(set(df["verdict"]) - set(verdicts))
    fig = go.Figure()
    for v in verdicts:
        counts = [int(((df["_label"] == lab) & (df["verdict"] == v)).sum()) for lab in labels]
        fig.add_trace(go.Bar(x=labels, y=counts, name=v, marker={"color": VERDICT_COLOURS.get(v, "#444")}))
    fig.update_layout(barmode="stack", title="Verdicts per controller", yaxis_title="runs", height=340)
    return fig


def _summary_rows(df, group_cols: list[str]) -> list[list[Any]]:
    out = []
    for keys, d in df.groupby([*group_cols, "_label"], sort=False):
        ok = d[d["error"] == ""]
        done = ok["task_completed"].dropna()
        out.append(
            [
                *keys,
                len(d),
                int((d["error"] != "").sum()),
                int((d["verdict"] == "failed").sum()),
                _stat(ok["peak_ee_displacement"], np.median),
                _stat(ok["peak_ee_displacement"], np.max),
                _stat(ok["settled_ee_displacement"], np.median),
                _stat(ok["settled_ee_displacement"], np.max),
                f"{int(done.astype(bool).sum())}/{len(done)}" if len(done) else "",
            ]
        )
    return out


def _page(df, *, title: str, description: str, label_cols: list[str], group_cols: list[str], facts) -> Page:
    """The page of failure rows `df` (normalised by :func:`_frame`)."""
    page = Page(title)
    if description:
        page.note(description)
    df = df.assign(_label=_labels(df, label_cols))
    df = df.assign(_group=_labels(df, group_cols) if group_cols else "all")
    labels = list(dict.fromkeys(df["_label"]))
    colour = {lab: PALETTE[i % len(PALETTE)] for i, lab in enumerate(labels)}
    errors = df[df["error"] != ""]
    counts = df["verdict"].value_counts()
    worst = "failed" if counts.get("failed", 0) else "degraded" if counts.get("degraded", 0) else "ok"
    if len(errors):
        worst = "error"
    page.banner(
        worst if len(df) else None,
        f"{len(df)} rows, {len(errors)} error rows; verdicts: "
        + (", ".join(f"{k} {v}" for k, v in counts.items()) or "none"),
        [f"controllers: {', '.join(labels)}" if labels else "no rows"],
    )
    page.facts(list(facts))
    if not len(df):
        page.note("No rows yet.")
        return page
    ok = df[df["error"] == ""]
    page.heading("Displacement against the failure time")
    page.note("Per config and failed joint: the peak and the settled end-effector displacement after a failure "
              "at each time along the path, one line per controller. Error rows are left out.")  # fmt: skip
    for g, sub in ok.groupby("_group", sort=False):
        page.figure(_displacement_figure(sub, [lab for lab in labels if (sub["_label"] == lab).any()], colour, g))

    on = [*group_cols, *[c for c in ("response", "mode") if c not in label_cols and c not in group_cols], "time"]
    if len(labels) >= 2:
        page.heading("Paired comparison")
        page.note("The same failure (" + ", ".join(on) + ") under two controllers: each dot is one failure, "
                  "controller B's displacement against controller A's.")  # fmt: skip
        pair_rows = []
        for a, b, m in _paired(ok, labels, on):
            if not len(m):
                page.note(f"{b} against {a}: no failure in common.")
                continue
            m = m.assign(_group=_labels(m, group_cols) if group_cols else "all")
            page.figure(_paired_figure(m, a, b, group_cols))
            for g, d in m.groupby("_group", sort=False):
                row: list[Any] = [g, a, b, len(d)]
                for what in DISPLACEMENTS:
                    pa_, pb = d[f"{what}_a"].to_numpy(float), d[f"{what}_b"].to_numpy(float)
                    good = np.isfinite(pa_) & np.isfinite(pb) & (pa_ > 0)
                    ratio = pb[good] / pa_[good]
                    row += [
                        float(np.median(ratio)) if ratio.size else None,
                        f"{int(np.sum(pb[good] < pa_[good]))}/{int(good.sum())}",
                    ]
                pair_rows.append(row)  # fmt: skip
        if pair_rows:
            page.table(
                ["group", "A", "B", "pairs", "peak B/A median", "peak B smaller", "settled B/A median",
                 "settled B smaller"],
                pair_rows,
                name="pairs",
                caption="Ratio B/A of the displacement at the same failure; below 1: B displaces less.",
            )  # fmt: skip

    dist = _distribution_figure(ok, labels, colour)
    if dist is not None:
        page.heading("Distribution of each metric")
        page.note("Per metric, one box per controller over every failure run (error rows left out).")
        page.figure(dist)
    page.heading("Verdicts")
    page.figure(_verdict_figure(df, labels))

    page.heading("Summary per config, joint and controller")
    page.table(
        [*group_cols, "controller", "runs", "errors", "failed", "peak median (m)", "peak worst (m)",
         "settled median (m)", "settled worst (m)", "task completed"],
        _summary_rows(df, group_cols),
        name="summary",
    )  # fmt: skip

    page.heading("Every run")
    cols = [c for c in df.columns if not str(c).startswith("_") and c != "key"]
    cols = [*group_cols, *[c for c in cols if c not in group_cols]]
    page.table(
        ["controller", *cols],
        [[lab, *r] for lab, r in zip(df["_label"], df[cols].itertuples(index=False, name=None))],
        caption="Click a header to sort; type in the boxes to filter (words, or >x and <x on numbers).",
        name="runs",
    )
    page.heading("Errors")
    if len(errors):
        msgs = errors["error"].value_counts()
        page.plain_table(["runs", "error"], [[int(n), m[:500]] for m, n in msgs.items()])
        page.table(
            ["controller", *group_cols, "time", "response", "mode", "error"],
            [[lab, *r] for lab, r in zip(errors["_label"], errors[[*group_cols, "time", "response", "mode", "error"]]
                                        .itertuples(index=False, name=None))],
            name="errors",
        )  # fmt: skip
    else:
        page.note("No error rows.")
    return page


def _config_name(v: str) -> str:
    return Path(v).stem if v.endswith((".yaml", ".yml")) else v


def write_campaign_report(
    table,
    out_path: str | Path,
    *,
    varied: Sequence[str] | None = None,
    title: str = "Campaign",
    description: str = "",
    facts: Iterable[tuple[str, Any]] = (),
) -> Path:
    """Write a campaign's ``report.html`` from its store table; return its path.

    Args:
        table: the store's rows as a pandas DataFrame
            (:func:`ftqp.experiment.campaign.store.read_runs`), one row per run.
        out_path: the HTML file to write (its folder exists).
        varied: the varied keys (columns) that make up a controller's label, in order; default:
            every column that is neither fixed (``key``, ``config``, ``joint``, ``time``, …) nor
            a metric. ``response`` and ``mode`` join the label when they take several values.
        title: the page's title.
        description: a paragraph under the title.
        facts: (name, value) pairs shown at the top (the campaign file, this invocation, …).
    """
    df = _frame(table)
    if varied is None:
        varied = [c for c in df.columns if c not in FIXED and c not in METRICS and not str(c).startswith("_")]
    label_cols = list(varied) + [c for c in ("response", "mode") if df[c].nunique(dropna=False) > 1]
    df["config"] = df["config"].map(_config_name)
    group_cols = ["config", "joint"] if df["config"].nunique() > 1 else ["joint"]
    if df["config"].nunique() == 1:
        facts = [("config", df["config"].iloc[0]), *facts]
    page = _page(df, title=title, description=description, label_cols=label_cols, group_cols=group_cols,
                 facts=list(facts))  # fmt: skip
    return page.write(out_path)


def write_sweep_report(
    rows: Iterable[Mapping[str, Any]],
    out_path: str | Path,
    *,
    title: str = "Failure sweep",
    description: str = "",
    facts: Iterable[tuple[str, Any]] = (),
) -> Path:
    """Write a failure sweep's ``report.html`` from its rows; return its path.

    Args:
        rows: the rows of :func:`ftqp.experiment.sweep.failure_sweep` (dicts), or of ``sweep.csv``
            read back with :class:`csv.DictReader` (strings, empty for a missing value), or a
            pandas DataFrame of either. Columns used: ``controller``, ``joint``, ``time``,
            ``response``, ``mode``, the failure metrics, ``verdict`` (and ``error`` if any).
        out_path: the HTML file to write (its folder exists).
        title: the page's title (``write_sweep``'s title line fits).
        description: a paragraph under the title.
        facts: (name, value) pairs shown at the top.
    """
    df = _frame(rows)
    if "controller" not in df:
        df["controller"] = "base"
    label_cols = ["controller"] + [c for c in ("response", "mode") if df[c].nunique(dropna=False) > 1]
    page = _page(df, title=title, description=description, label_cols=label_cols, group_cols=["joint"],
                 facts=list(facts))  # fmt: skip
    return page.write(out_path)


__all__ = ["METRICS", "write_campaign_report", "write_sweep_report"]
