"""Failure runs per minute: serial against a Dask LocalCluster of 1, 2 and all workers (``ftqp bench campaign``).

One campaign (default :data:`DEFAULT_CAMPAIGN`: fig6 under QP and minimum norm, joint q2 failing at
16 times along the path, held, in MuJoCo: 32 runs) is run once per mode, each into a fresh store,
in one invocation: ``serial`` (in-process, no Dask) and a ``LocalCluster`` of 1, 2 and
``os.cpu_count()`` worker processes (one thread each; a count already measured is not repeated).
Per mode: the wall time from the first task to the last row (what runs per minute is computed
from; it includes each process building its setups once), the cluster's start-up apart (starting
the workers and importing ftqp on them), and whether every row equals the serial run's (the metrics
and verdicts, bit for bit). The machine (:func:`ftqp.provenance.host`, its load and the versions)
is recorded; the JSON is strict (:mod:`ftqp.files.strictjson`).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from ftqp.experiment.campaign.execute import clear_cache, run_campaign
from ftqp.experiment.campaign.schema import Campaign, load_campaign, parse_campaign
from ftqp.experiment.campaign.store import METRICS, read_runs
from ftqp.provenance import host, load_average, machine, now

DEFAULT_CAMPAIGN = {
    "name": "bench_campaign",
    "description": "fig6, joint q2 failing at 16 times along the path, held, QP against minimum norm (MuJoCo plant)",
    "configs": ["fig6"],
    "vary": {"controller.type": ["qp", "minimum_norm"]},
    "failures": {"joints": ["q2"], "times": {"from": 0.3125, "to": 9.6875, "count": 16}, "responses": ["hold"]},
    "plant": {"type": "mujoco"},
}
#: runs per task in the bench (4: the 32 default runs make 8 tasks, enough to keep 2 workers busy)
CHUNK = 4


def default_modes() -> list[str | int]:
    """``serial``, then 1, 2 and all (``os.cpu_count()``) workers, without repeats."""
    out: list[str | int] = ["serial"]
    for n in (1, 2, os.cpu_count() or 1):
        if n not in out:
            out.append(n)
    return out


def _compare(a, b) -> bool:
    cols = ["key", *METRICS, "verdict", "error"]
    if len(a) != len(b):
        return False
    x = a.sort_values("key")[cols].reset_index(drop=True)
    y = b.sort_values("key")[cols].reset_index(drop=True)
    return bool(x.equals(y))


def bench_campaign(
    campaign: str | Path | Campaign | None = None,
    *,
    modes: list[str | int] | None = None,
    chunk: int = CHUNK,
    runner: Callable | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Runs per minute of `campaign` in each mode (module docstring); ``runner`` as in
    :func:`ftqp.experiment.campaign.execute.run_campaign` (tests only)."""
    if campaign is None:
        camp = parse_campaign(DEFAULT_CAMPAIGN)
    elif isinstance(campaign, Campaign):
        camp = campaign
    else:
        camp = load_campaign(campaign)
    modes = modes or default_modes()
    say = progress or (lambda msg: None)
    results, serial_rows = [], None
    load_before = load_average()
    with tempfile.TemporaryDirectory(prefix="ftqp-bench-campaign-") as tmp:
        for mode in modes:
            store = Path(tmp) / f"store-{mode}"
            clear_cache()  # serial builds its setups itself, as each new worker does
            say(f"bench campaign: {len(camp)} runs, {'serial' if mode == 'serial' else f'{mode} workers'}")
            res = run_campaign(
                camp, store, serial=mode == "serial", workers=None if mode == "serial" else int(mode),
                runner=runner, chunk=chunk, progress=False, report=False, scheduler=None,
            )  # fmt: skip
            rows = read_runs(store)
            if serial_rows is None and mode == "serial":
                serial_rows = rows
            results.append(
                {
                    "mode": "serial" if mode == "serial" else f"LocalCluster({mode})",
                    "workers": 0 if mode == "serial" else int(mode),
                    "runs": res.computed,
                    "errors": res.errors,
                    "wall_s": res.wall_s,
                    "startup_s": res.startup_s,
                    "runs_per_minute": res.runs_per_minute,
                    "same_as_serial": None if serial_rows is None else _compare(serial_rows, rows),
                }
            )
    base = next((r["runs_per_minute"] for r in results if r["mode"] == "serial"), None)
    for r in results:
        r["speedup_vs_serial"] = r["runs_per_minute"] / base if base else None
    info = machine("dask", "distributed", "pyarrow", "pandas")
    info["host"] = host()
    info["load_before"], info["load_after"] = load_before, load_average()
    return {
        "benchmark": "campaign",
        "date": now(),
        "campaign": {"name": camp.name, "runs": len(camp), "file": str(camp.file) if camp.file else None},
        "settings": {
            "chunk": chunk,
            "modes": [str(m) for m in modes],
            "runner": "production" if runner is None else "injected",
        },
        "machine": info,
        "results": results,
    }


def format_markdown(result: dict) -> str:
    m = result["machine"]
    c = result["campaign"]
    lines = [
        f"# Campaign throughput: {c['name']} ({c['runs']} failure runs per mode)",
        "",
        "| mode | runs | errors | wall (s) | runs/min | vs serial | cluster start (s) | same rows as serial |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result["results"]:
        same = {True: "yes", False: "NO", None: "–"}[r["same_as_serial"]]
        sp = "–" if r["speedup_vs_serial"] is None else f"{r['speedup_vs_serial']:.2f}x"
        lines.append(
            f"| {r['mode']} | {r['runs']} | {r['errors']} | {r['wall_s']:.1f} | {r['runs_per_minute']:.1f} | {sp} | "
            f"{r['startup_s']:.1f} | {same} |"
        )
    lines += [
        "",
        f"Runs per minute from the first task to the last row (cluster start-up apart); {result['settings']['chunk']} "
        "runs per task. Machine: "
        f"{m.get('cpu')}, {m.get('cores')} cores, load {m.get('load_before')} -> "
        f"{m.get('load_after')}; {result['date']}; versions {m.get('versions')}",
    ]
    return "\n".join(lines)


__all__ = ["DEFAULT_CAMPAIGN", "bench_campaign", "default_modes", "format_markdown"]
