"""Failure runs per minute: serial against a Dask LocalCluster of 1, 2 and all workers, and the
tuning of issue 16 side by side (``ftqp bench campaign``).

One campaign (default :func:`default_campaign`: fig6 under QP and minimum norm, joint q2 failing
at 200 times along the path, held, in MuJoCo: 400 runs; ``--number N`` for N runs) is run once
per mode, each into a fresh store, in one invocation (``--repeat R``: the list of modes R times
over, interleaved, the median per mode reported). Modes (:func:`parse_mode`):

* ``serial``: in-process, no Dask;
* ``N``: a LocalCluster of N worker processes, one thread each, tuned
  (:data:`ftqp.experiment.campaign.execute.WORKER_ENV`, ``WORKER_CONFIG``), ``chunk`` runs a task;
* ``N:untuned``: the same with Dask's defaults for the workers (their profiler on, no NUMBA limit);
* ``N:chunk=K``: the same, tuned, with K runs a task (the bench used 4 before issue 16).

The default is ``serial``, 1, 2 and ``os.cpu_count()`` workers, then ``2:untuned`` and
``2:chunk=4``. Per mode: the wall time from the first task to the last row (what runs per minute
is computed from; it includes each process building its setups once), the cluster's start-up
apart (starting the workers and importing ftqp on them), the load average before and after,
and whether every row equals the serial run's (the metrics and verdicts, bit for bit). Each
round also times the campaign's physics alone (:func:`physics_only`: every task's sweep run
in-process as the campaign runs it, each run's physics replayed right after it with ``mj_step``
alone, as ``python -m ftqp.bench.failure_loop`` does), and every mode gets the ratio of its wall
time to that physics time spread over its workers (wall × max(1, workers) / physics: 1.0 is the
physics alone on every worker). The
machine (:func:`ftqp.provenance.host`, its load and the versions) is recorded; the JSON is strict
(:mod:`ftqp.files.strictjson`). On a machine shared with other jobs the workers do not get
whole cores: the ratio to serial is only meaningful with the load average beside it.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from ftqp.errors import InputError
from ftqp.experiment.campaign.execute import clear_cache, run_campaign
from ftqp.experiment.campaign.schema import Campaign, load_campaign, parse_campaign
from ftqp.experiment.campaign.spec import DEFAULT_CHUNK, groups
from ftqp.experiment.campaign.store import METRICS, read_runs
from ftqp.provenance import host, load_average, machine, now

#: runs of the default campaign
DEFAULT_RUNS = 400
#: runs per task (:data:`ftqp.experiment.campaign.spec.DEFAULT_CHUNK`)
CHUNK = DEFAULT_CHUNK


def default_campaign(runs: int = DEFAULT_RUNS) -> dict:
    """fig6, joint q2 failing at ``runs // 2`` times evenly spread along the 10 s path (on the
    1 ms physics grid), held, QP against minimum norm (MuJoCo plant)."""
    n = max(1, runs // 2)
    step = max(0.001, math.floor(10.0 / n / 0.001) * 0.001)
    start = round(step / 2, 3)
    times = {"from": start, "to": round(start + step * (n - 1), 3), "count": n} if n > 1 else [start]
    return {
        "name": "bench_campaign",
        "description": f"fig6, joint q2 failing at {n} times along the path, held, QP against minimum norm (MuJoCo)",
        "configs": ["fig6"],
        "vary": {"controller.type": ["qp", "minimum_norm"]},
        "failures": {"joints": ["q2"], "times": times, "responses": ["hold"]},
        "plant": {"type": "mujoco"},
    }


DEFAULT_CAMPAIGN = default_campaign()


def default_modes() -> list[str | int]:
    """``serial``, then 1, 2 and all (``os.cpu_count()``) workers without repeats, then
    ``2:untuned`` and ``2:chunk=4``."""
    out: list[str | int] = ["serial"]
    for n in (1, 2, os.cpu_count() or 1):
        if n not in out:
            out.append(n)
    return [*out, "2:untuned", "2:chunk=4"]


def parse_mode(mode: str | int, chunk: int = CHUNK) -> dict:
    """``serial``, ``N``, ``N:untuned`` or ``N:chunk=K`` as {label, workers (0: serial), tuned, chunk}."""
    text = str(mode).strip()
    head, _, opt = text.partition(":")
    out = {"label": text, "workers": 0, "tuned": True, "chunk": chunk}
    if head != "serial":
        try:
            out["workers"] = int(head)
        except ValueError:
            raise InputError(f"bench campaign mode {text!r}: allowed: serial, N, N:untuned, N:chunk=K") from None
        if out["workers"] < 1:
            raise InputError(f"bench campaign mode {text!r}: the number of workers must be >= 1")
    if opt == "untuned" and head != "serial":
        out["tuned"] = False
    elif opt.startswith("chunk=") and opt[6:].isdigit() and int(opt[6:]) >= 1:
        out["chunk"] = int(opt[6:])
    elif opt:
        raise InputError(f"bench campaign mode {text!r}: allowed: serial, N, N:untuned, N:chunk=K")
    out["label"] = "serial" if head == "serial" else f"LocalCluster({out['workers']})" + (f":{opt}" if opt else "")
    if head == "serial" and opt:
        out["label"] = f"serial:{opt}"
    return out


def _compare(a, b) -> bool:
    cols = ["key", *METRICS, "verdict", "error"]
    if len(a) != len(b):
        return False
    x = a.sort_values("key")[cols].reset_index(drop=True)
    y = b.sort_values("key")[cols].reset_index(drop=True)
    return bool(x.equals(y))


def physics_only(camp: Campaign, chunk: int = CHUNK) -> dict:
    """The campaign's runs as its tasks run them (:func:`ftqp.experiment.campaign.spec.groups` of
    `chunk` runs: one simulated run per task from t = 0, its failures branching from it), in this
    process, each run's physics replayed with ``mj_step`` alone right after it
    (:func:`ftqp.bench.failure_loop.timed_branches`): {physics_s, wall_s, runs, steps}."""
    from ftqp.bench.failure_loop import timed_branches
    from ftqp.experiment.build import FailureEvent, build
    from ftqp.experiment.campaign.execute import base_config
    from ftqp.experiment.loop import Run

    physics = wall = 0.0
    runs = steps = 0
    for group in groups(camp.runs(), chunk):
        cfg = base_config(group.first)
        cfg.plant.type, cfg.failures = "mujoco", []
        failures = [s.failure() for s in group.specs]
        periodic = bool(failures[0].pop("periodic_stop", False))
        for f in failures[1:]:
            f.pop("periodic_stop", None)
        main = Run(build(cfg), (), periodic_stop=periodic)
        res = timed_branches(main, [FailureEvent(**f) for f in failures], cfg.controller.type)
        physics += sum(res["replays"])
        wall += sum(res["walls"])
        runs += len(res["rows"])
        steps += sum(res["steps"])
    return {"physics_s": physics, "wall_s": wall, "runs": runs, "steps": steps}


def bench_campaign(
    campaign: str | Path | Campaign | None = None,
    *,
    modes: list[str | int] | None = None,
    chunk: int = CHUNK,
    runs: int | None = None,
    repeat: int = 1,
    runner: Callable | None = None,
    progress: Callable[[str], None] | None = None,
    physics: bool | None = None,
) -> dict:
    """Runs per minute of `campaign` in each mode (module docstring); ``runs``: the size of the
    default campaign; ``runner`` as in :func:`ftqp.experiment.campaign.execute.run_campaign`
    (tests only); ``physics``: time the physics alone each round (:func:`physics_only`; default:
    with the production runner only)."""
    if campaign is None:
        camp = parse_campaign(default_campaign(runs or DEFAULT_RUNS))
    elif runs is not None:
        raise InputError("bench campaign: give a campaign file or a number of runs (--number), not both")
    elif isinstance(campaign, Campaign):
        camp = campaign
    else:
        camp = load_campaign(campaign)
    if repeat < 1:
        raise InputError(f"bench campaign: repeat must be >= 1, got {repeat}")
    plan = [parse_mode(m, chunk) for m in (modes or default_modes())]
    say = progress or (lambda msg: None)
    measured: dict[str, list[dict]] = {p["label"]: [] for p in plan}
    serial_rows = None
    physics = runner is None if physics is None else physics
    phys_rounds: list[dict] = []
    load_before = load_average()
    with tempfile.TemporaryDirectory(prefix="ftqp-bench-campaign-") as tmp:
        for r in range(repeat):
            if physics:
                say(f"bench campaign: {len(camp)} runs, the physics alone (mj_step), round {r + 1}/{repeat}")
                clear_cache()
                phys_rounds.append(physics_only(camp, chunk))
            for i, p in enumerate(plan):
                store = Path(tmp) / f"store-{r}-{i}"
                clear_cache()  # serial builds its setups itself, as each new worker does
                say(
                    f"bench campaign: {len(camp)} runs, {p['label']} ({p['chunk']} runs a task), round {r + 1}/{repeat}"
                )
                l0 = (load_average() or [None])[0]
                res = run_campaign(
                    camp, store, serial=p["workers"] == 0, workers=p["workers"] or None, tuned=p["tuned"],
                    runner=runner, chunk=p["chunk"], progress=False, report=False, scheduler=None,
                )  # fmt: skip
                rows = read_runs(store)
                if serial_rows is None and p["workers"] == 0:
                    serial_rows = rows
                measured[p["label"]].append(
                    {
                        "runs": res.computed,
                        "errors": res.errors,
                        "wall_s": res.wall_s,
                        "startup_s": res.startup_s,
                        "runs_per_minute": res.runs_per_minute,
                        "load": [l0, (load_average() or [None])[0]],
                        "same_as_serial": None if serial_rows is None else _compare(serial_rows, rows),
                        "physics_s": phys_rounds[r]["physics_s"] if physics else None,
                    }
                )
                m = measured[p["label"]][-1]
                m["ratio_to_physics"] = res.wall_s * max(1, p["workers"]) / m["physics_s"] if m["physics_s"] else None
    results = []
    for p in plan:
        ms = measured[p["label"]]
        med = sorted(ms, key=lambda m: m["runs_per_minute"])[len(ms) // 2]
        results.append(
            {
                "mode": p["label"],
                "workers": p["workers"],
                "tuned": p["tuned"],
                "chunk": p["chunk"],
                **med,
                "runs_per_minute_all": [m["runs_per_minute"] for m in ms],
                "same_as_serial": None
                if all(m["same_as_serial"] is None for m in ms)
                else all(m["same_as_serial"] is not False for m in ms),
            }
        )
    base = next((r["runs_per_minute"] for r in results if r["workers"] == 0), None)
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
            "modes": [p["label"] for p in plan],
            "repeat": repeat,
            "runner": "production" if runner is None else "injected",
        },
        "machine": info,
        "physics": phys_rounds,
        "results": results,
    }


def format_markdown(result: dict) -> str:
    m = result["machine"]
    c = result["campaign"]
    lines = [
        f"# Campaign throughput: {c['name']} ({c['runs']} failure runs per mode)",
        "",
        "| mode | runs a task | runs | errors | wall (s) | runs/min | vs serial | wall / physics per worker "
        "| cluster start (s) | load (1 min) | same rows as serial |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["results"]:
        same = {True: "yes", False: "NO", None: "–"}[r["same_as_serial"]]
        sp = "–" if r["speedup_vs_serial"] is None else f"{r['speedup_vs_serial']:.2f}x"
        load = "–" if None in (r.get("load") or [None]) else f"{r['load'][0]:.1f}–{r['load'][1]:.1f}"
        ratio = "–" if r.get("ratio_to_physics") is None else f"{r['ratio_to_physics']:.2f}"
        lines.append(
            f"| {r['mode']} | {r.get('chunk', '–')} | {r['runs']} | {r['errors']} | {r['wall_s']:.1f} | "
            f"{r['runs_per_minute']:.1f} | {sp} | {ratio} | {r['startup_s']:.1f} | {load} | {same} |"
        )
    lines += [
        "",
        "Runs per minute from the first task to the last row (cluster start-up apart), the median of "
        f"{result['settings'].get('repeat', 1)} interleaved round(s); load: the 1-minute load average before and "
        "after the mode; wall / physics per worker: the wall time × max(1, workers) over the same runs' "
        "mj_step calls alone (timed in-process each round: "
        + ", ".join(
            f"{x['physics_s']:.1f} s for {x['runs']} runs, {x['steps']} steps" for x in result.get("physics", [])
        )
        + "). Machine: "
        f"{m.get('cpu')}, {m.get('cores')} cores, load {m.get('load_before')} -> "
        f"{m.get('load_after')}; {result['date']}; versions {m.get('versions')}",
    ]
    return "\n".join(lines)


__all__ = [
    "DEFAULT_CAMPAIGN",
    "bench_campaign",
    "default_campaign",
    "default_modes",
    "format_markdown",
    "parse_mode",
    "physics_only",
]
