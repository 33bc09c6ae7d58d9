"""``STORE/report.md``: what a campaign found, with plots (``STORE/plots/*.png``); beside it
``STORE/report.html``, the same rows in the browser (:func:`ftqp.viz.report.write_campaign_report`:
interactive plots, the paired comparison, the distribution of every metric, a table to sort and
filter, the error rows; one self-contained file).

From the store's rows of the campaign's runs:

* the count of runs, rows, error rows (with their distinct messages) and verdicts;
* per config and failed joint, one plot of the peak and the settled end-effector displacement
  (m) against the failure time along the path, one line per controller (a *controller* is one
  combination of the varied keys, with the response and mode when the campaign has several);
* per config, joint and controller: runs, median and worst (largest) peak and settled
  displacement, the share of runs whose task completed, error rows;
* the comparison of controllers paired by config, joint, response, mode and failure time: for
  each controller B against the first one A, the median of the paired ratio peak_B / peak_A, in
  how many pairs B's peak is smaller, and the same for the settled displacement.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ftqp.experiment.campaign.store import read_runs


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def _label_columns(campaign, df) -> list[str]:
    cols = list(campaign.varied)
    for c in ("response", "mode"):
        if c in df and df[c].nunique(dropna=False) > 1:
            cols.append(c)
    return cols


def _labels(df, cols: list[str]) -> list[str]:
    """The controller label of every row (``controller.type=qp, horizon=2.0``; ``base`` if nothing varies)."""
    if not cols:
        return ["base"] * len(df)
    parts = [[f"{c}={v}" for v in df[c].tolist()] for c in cols]
    return [", ".join(p) for p in zip(*parts)]


def _ordered(df, campaign):
    """Rows in the campaign's order: config, variant, joint, response, time."""
    order = {s.key: i for i, s in enumerate(campaign.runs())}
    return df.assign(_order=df["key"].map(order)).sort_values("_order").drop(columns="_order")


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def _plot(sub, labels: list[str], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)
    for lab in labels:
        d = sub[sub["_label"] == lab].sort_values("time")
        for ax, col in zip(axes, ("peak_ee_displacement", "settled_ee_displacement")):
            ax.plot(d["time"], d[col], marker=".", label=lab)
    for ax, what in zip(axes, ("peak", "settled")):
        ax.set_xlabel("failure time (s)")
        ax.set_ylabel(f"{what} end-effector displacement (m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def summary_table(df, campaign) -> list[dict]:
    """Per config, joint and controller: n, medians and worst cases (also used by the README/bench)."""
    cols = _label_columns(campaign, df)
    df = df.assign(_label=_labels(df, cols)) if len(df) else df
    out = []
    for (config, joint, lab), d in df.groupby(["config", "joint", "_label"], sort=False):
        ok = d[d["error"] == ""]
        peak, settled = ok["peak_ee_displacement"].dropna(), ok["settled_ee_displacement"].dropna()
        done = ok["task_completed"].dropna()
        out.append(
            {
                "config": config,
                "joint": joint,
                "controller": lab,
                "runs": len(d),
                "errors": int((d["error"] != "").sum()),
                "failed": int((d["verdict"] == "failed").sum()),
                "peak_median": float(peak.median()) if len(peak) else None,
                "peak_worst": float(peak.max()) if len(peak) else None,
                "settled_median": float(settled.median()) if len(settled) else None,
                "settled_worst": float(settled.max()) if len(settled) else None,
                "completed": f"{int(done.sum())}/{len(done)}" if len(done) else "–",
            }
        )
    rank = (
        {c: {v: i for i, v in enumerate(dict.fromkeys(df[c]))} for c in ("config", "joint", "_label")}
        if len(df)
        else {}
    )
    out.sort(key=lambda r: (rank["config"][r["config"]], rank["joint"][r["joint"]], rank["_label"][r["controller"]]))
    return out


def paired_table(df, campaign) -> list[dict]:
    """Controllers compared pairwise on the same config, joint, response, mode and time."""
    cols = _label_columns(campaign, df)
    if not len(df):
        return []
    ok = df[df["error"] == ""]
    df = ok.assign(_label=_labels(ok, cols))
    labels = list(dict.fromkeys(df["_label"]))
    if len(labels) < 2:
        return []
    base = labels[0]
    on = ["config", "joint", "response", "mode", "time"]
    out = []
    a = df[df["_label"] == base]
    for other in labels[1:]:
        b = df[df["_label"] == other]
        m = a.merge(b, on=on, suffixes=("_a", "_b"))
        for (config, joint), d in m.groupby(["config", "joint"], sort=False):
            row = {"config": config, "joint": joint, "a": base, "b": other, "pairs": len(d)}
            for what in ("peak", "settled"):
                col = f"{what}_ee_displacement"
                pa_, pb = d[f"{col}_a"].to_numpy(float), d[f"{col}_b"].to_numpy(float)
                good = np.isfinite(pa_) & np.isfinite(pb) & (pa_ > 0)
                ratio = pb[good] / pa_[good]
                row[f"{what}_ratio_median"] = float(np.median(ratio)) if ratio.size else None
                row[f"{what}_b_smaller"] = f"{int(np.sum(pb[good] < pa_[good]))}/{int(good.sum())}"
            out.append(row)
    return out


def write_html(folder: Path, df, campaign, facts: list[tuple[str, str]]) -> Path | None:
    """``folder/report.html`` from the campaign's rows `df`; its path (None, with a warning in the
    log ``ftqp.report``, if it could not be written: report.md holds the same findings)."""
    from ftqp.viz.report import try_write, write_campaign_report

    return try_write(
        write_campaign_report,
        df,
        folder / "report.html",
        varied=list(campaign.varied),
        title=f"Campaign {campaign.name}",
        description=(campaign.spec.description or "").strip(),
        facts=facts,
    )


def write_report(folder: str | Path, campaign, result=None) -> Path:
    """Write ``folder/report.md`` and its plots, and ``folder/report.html``, from the stored rows of
    `campaign`; the path of report.md."""
    folder = Path(folder)
    df = read_runs(folder)
    keys = {s.key for s in campaign.runs()}
    if len(df):
        df = _ordered(df[df["key"].isin(keys)], campaign)
    plots = folder / "plots"
    plots.mkdir(exist_ok=True)
    lines = [f"# Campaign {campaign.name}", ""]
    if campaign.spec.description:
        lines += [campaign.spec.description.strip(), ""]
    errors = int((df["error"] != "").sum()) if len(df) else 0
    lines += [
        f"- campaign file: `{campaign.file}`" if campaign.file else "- campaign: in memory",
        f"- runs: {len(keys)}; rows stored: {len(df)}; error rows: {errors}",
    ]
    if len(df):
        counts = df["verdict"].fillna("none").value_counts()
        lines.append("- verdicts: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    facts = [("campaign file", str(campaign.file) if campaign.file else "in memory"), ("runs", str(len(keys)))]
    if result is not None:
        invocation = (
            f"{result.computed} runs on {result.where} in {result.wall_s:.1f} s "
            f"({result.runs_per_minute:.1f} runs/min), {result.skipped} skipped (already stored)"
        )
        lines.append(f"- this invocation: {invocation}")
        facts.append(("this invocation", invocation))
    lines.append("")
    write_html(folder, df.copy(), campaign, facts)
    if not len(df):
        lines.append("No rows stored yet.")
        out = folder / "report.md"
        out.write_text("\n".join(lines) + "\n")
        return out

    cols = _label_columns(campaign, df)
    df["_label"] = _labels(df, cols)
    lines += ["## Displacement per config, joint and controller", ""]
    rows = summary_table(df.drop(columns="_label"), campaign)
    lines += _table(
        ["config", "joint", "controller", "runs", "errors", "failed", "peak median (m)", "peak worst (m)",
         "settled median (m)", "settled worst (m)", "task completed"],
        [[r["config"], r["joint"], r["controller"], str(r["runs"]), str(r["errors"]), str(r["failed"]),
          _fmt(r["peak_median"]), _fmt(r["peak_worst"]), _fmt(r["settled_median"]), _fmt(r["settled_worst"]),
          r["completed"]] for r in rows],
    )  # fmt: skip
    lines.append("")
    pairs = paired_table(df.drop(columns="_label"), campaign)
    if pairs:
        lines += [
            "## Controllers compared, paired by config, joint, response, mode and failure time",
            "",
            "Ratio B/A of the displacement at the same failure; below 1: B displaces less.",
            "",
        ]
        lines += _table(
            ["config", "joint", "A", "B", "pairs", "peak B/A median", "peak B smaller", "settled B/A median",
             "settled B smaller"],
            [[r["config"], r["joint"], r["a"], r["b"], str(r["pairs"]), _fmt(r["peak_ratio_median"]),
              r["peak_b_smaller"], _fmt(r["settled_ratio_median"]), r["settled_b_smaller"]] for r in pairs],
        )  # fmt: skip
        lines.append("")
    lines += ["## Along the path", ""]
    ok = df[df["error"] == ""]
    for (config, joint), sub in ok.groupby(["config", "joint"], sort=False):
        name = f"{Path(str(config)).stem}_{joint}.png"
        _plot(sub, list(dict.fromkeys(sub["_label"])), plots / name, f"{config}, joint {joint} fails")
        lines += [f"![{config} {joint}](plots/{name})", ""]
    if errors:
        lines += ["## Errors", ""]
        msgs = df[df["error"] != ""]["error"].value_counts()
        lines += _table(["runs", "error"], [[str(n), m.replace("|", "\\|")[:300]] for m, n in msgs.head(20).items()])
        lines.append("")
    out = folder / "report.md"
    tmp = folder / ".report.md.tmp"
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(out)
    return out


__all__ = ["paired_table", "summary_table", "write_html", "write_report"]
