"""Running a campaign: in-process (``serial``) or on Dask, into a resumable store.

:func:`run_campaign` takes a validated :class:`~ftqp.experiment.campaign.schema.Campaign`:

1. opens the store (locked; :class:`~ftqp.experiment.campaign.store.Store`) and skips every run
   whose key is already there (and says how many);
2. groups the other runs (:func:`ftqp.experiment.campaign.spec.groups`: runs sharing a config and
   every override, at most ``chunk`` per group) and runs each group as one task,
   :func:`execute_group`, which calls the runner once for the group: the production runner
   (:func:`sweep_runner`) hands the group's failures to :func:`ftqp.experiment.sweep.failure_sweep`,
   one simulated run whose failures branch from its snapshots;
3. stores the rows as they arrive (at least every 10 rows or 10 s), shows progress (runs done,
   errors, failed verdicts, runs per minute, ETA, the Dask dashboard when there is one), and
   writes ``STORE/report.md`` (:mod:`ftqp.experiment.campaign.report`) at the end.

**Where.** ``serial=True``: in this process, no Dask, worker ``serial``. ``scheduler=ADDRESS``
(or the ``DASK_SCHEDULER_ADDRESS`` environment variable): an existing Dask cluster (its workers
must run the same ftqp version, checked first, and see the configs at the same paths or by
their shipped names). Otherwise a ``distributed.LocalCluster`` of ``workers`` processes (default:
the CPU count), one thread each. Serial and Dask run the same groups through the same
:func:`execute_group`, so their rows are the same, bit for bit (a test).

**On a cluster.** The process running the campaign is the only one that touches the store: the
workers send their rows back to it, and it writes them (so the store can live on any folder this
process can write; put it on a shared or backed-up one to resume from another machine). The
workers need ftqp (the same version) and the configs, at the same paths or by their shipped names;
on each machine of the cluster::

    dask scheduler --port 8786                          # one machine
    dask worker tcp://SCHEDULER:8786 --nthreads 1       # every machine, once per core
    ftqp campaign fig56 --scheduler tcp://SCHEDULER:8786 --store /shared/fig56

(``--nthreads 1``: one run per process; Dask's nanny already sets ``OMP/MKL/OPENBLAS_NUM_THREADS=1``
in the workers it starts.) A worker lost mid-campaign loses no run: the scheduler runs its tasks
again on the others, and each run's row is stored once (a test kills one of two ``dask worker``
processes on localhost mid-task).

**Waits, each with a limit.** Reaching the scheduler and reading its answer: ``connect_timeout``
(default :data:`CONNECT_TIMEOUT`, 30 s; Dask's own connect would wait for ever on a port that
accepts and never answers); the workers asked for (``--workers N`` with a scheduler, default 1)
to be there: ``worker_timeout`` (:data:`WORKER_TIMEOUT`, 60 s), also the longest the campaign
goes on with no worker at all (it then stops, the rows kept, to be resumed); another campaign's
lock on the store: ``lock_timeout`` (0 s: refused at once). Each message names the address or the
file and the option that changes the limit.

**Tuning (issue 16).** A run costs about 0.4-0.7 s of one core and the fixed cost of a task is a
few milliseconds (its config read and checked, the setup copied from the cache, a MuJoCo plant
made, the rows written), so Dask's own overhead is small; what matters is that the workers get
whole cores: the LocalCluster's workers run with one thread per numeric library
(:data:`WORKER_ENV`) and without Dask's statistical profiler (:data:`WORKER_CONFIG`), and a task
of ``chunk`` runs (default 8) shares one nominal run among its failures (each task simulates the
path up to its last failure time). ``ftqp bench campaign`` measures serial, 1 and 2 workers and
these settings side by side.

**Worker-local cache.** Each process (a Dask worker, or this one in serial) builds the robot and
controller of each base config (config + overrides + plant) once (:func:`cached_build`, which the
sweep's ``build`` is while :func:`sweep_runner` runs) and keeps it; every group gets a deep copy
of the pristine setup, so no state (solver warm starts) leaks
from one group to the next and results do not depend on which worker ran what. A config that
cannot be built (e.g. its start is unreachable) is cached as its error: every run of it becomes
an error row at once.

**Errors.** A group whose runner raises is run again one run at a time, so only the runs that
raise become error rows (``verdict`` ``error``, ``error`` = the exception's type and message); a
task lost with its worker (``KilledWorker``) gives error rows for its runs. Neither ends the
campaign. :class:`CampaignFailed` (exit status 1) is for the campaign itself: the cluster cannot
start or be reached, workers run another ftqp, or runs are left without a row.

**Testing.** ``runner=`` replaces the production runner: a picklable callable taking a
:class:`~ftqp.experiment.campaign.spec.RunGroup` and returning one metrics dict per run (keys of
:data:`~ftqp.experiment.campaign.store.METRICS` and ``verdict``), or raising. The tests use it
to drive the store, resume and Dask mechanics with fast, controllable runs; everything else
(grouping, caching of errors, rows, store, progress) is the production path.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math
import os
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ftqp.errors import RunFailed
from ftqp.experiment.campaign.cluster import (
    CONNECT_TIMEOUT,
    SCHEDULER_ENV,
    WORKER_CONFIG,
    WORKER_ENV,
    WORKER_TIMEOUT,
    Watch,
    connect,
    within,
)
from ftqp.experiment.campaign.errors import CampaignFailed, SetupFailed, error_text
from ftqp.experiment.campaign.progress import Progress
from ftqp.experiment.campaign.schema import Campaign, run_config_raw
from ftqp.experiment.campaign.spec import DEFAULT_CHUNK, RunGroup, RunSpec, canonical_json, file_digest, groups
from ftqp.experiment.campaign.store import METRICS, Store

log = logging.getLogger("ftqp.experiment.campaign")

#: base setups a process keeps (least recently used dropped beyond this)
CACHE_SIZE = 16


# -- worker side ------------------------------------------------------------------------------------

_CACHE: OrderedDict[str, Any] = OrderedDict()
_CACHE_LOCK = threading.Lock()
#: (builds, hits) of this process's cache, for tests and the bench
CACHE_STATS = {"builds": 0, "hits": 0}


def _config_file(spec: RunSpec) -> Path:
    """The spec's config file here: its recorded path, else the shipped config of its name; its
    digest must match (a worker that sees another file refuses)."""
    from ftqp.files.shipped import resolve_config

    p = Path(spec.config_path)
    if not p.exists():
        p = resolve_config(spec.config)
    return p


def base_config(spec: RunSpec):
    """The run config of a spec's base: its config file with the overrides and the plant (no
    failures), checked against the digest the campaign was made from."""
    from ftqp.experiment.config import parse_config

    path = _config_file(spec)
    raw = run_config_raw(path, spec.override_dict, spec.plant_dict)
    cfg = parse_config(raw, path, path.parent)
    files = [path, cfg.robot_path, cfg.task_file]
    if file_digest(*sorted(str(f) for f in files if f is not None)) != spec.config_digest:
        raise SetupFailed(
            f"config {spec.config} at {path} (or its robot or task file) differs from the one the campaign was made "
            "from; give every worker the same files"
        )
    return cfg


def _config_key(cfg) -> str:
    return canonical_json([str(cfg.source), cfg.model_dump(mode="json")])


def cached_build(cfg, horizon=None, events=None):
    """:func:`ftqp.experiment.build.build` of `cfg` (and `horizon`, `events`), served from this process's cache: the
    pristine setup is built on first use and every call gets a deep copy of it; a config that
    cannot be built raises :class:`SetupFailed` (remembered, not retried)."""
    from ftqp.experiment.build import build

    key = canonical_json([_config_key(cfg), horizon, None if events is None else [repr(e) for e in events]])
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
            CACHE_STATS["hits"] += 1
    if hit is None:
        CACHE_STATS["builds"] += 1
        try:
            hit = build(cfg, horizon, events)
        except Exception as exc:
            hit = SetupFailed(f"config {cfg.stem} cannot be built: {error_text(exc)}")
        with _CACHE_LOCK:
            _CACHE[key] = hit
            while len(_CACHE) > CACHE_SIZE:
                _CACHE.popitem(last=False)
    if isinstance(hit, BaseException):
        raise hit
    return copy.deepcopy(hit)


def cached_setup(spec: RunSpec):
    """The setup of a spec's base (:func:`base_config`, :func:`cached_build`)."""
    return cached_build(_checked_base_config(spec))


def _checked_base_config(spec: RunSpec):
    """:func:`base_config`, any error it meets reported as :class:`SetupFailed` naming the config."""
    try:
        return base_config(spec)
    except SetupFailed:
        raise
    except Exception as exc:
        raise SetupFailed(f"config {spec.config}: {error_text(exc)}") from None


def clear_cache() -> None:
    with _CACHE_LOCK:
        _CACHE.clear()
        CACHE_STATS.update(builds=0, hits=0)


@contextlib.contextmanager
def _sweep_builds_cached(sweep_module):
    """While the sweep runs, its ``build`` is :func:`cached_build` (this process's setups)."""
    with _CACHE_LOCK:
        original = sweep_module.build
        sweep_module.build = cached_build
    try:
        yield
    finally:
        with _CACHE_LOCK:
            sweep_module.build = original


def _match(group: RunGroup, rows: list[dict]) -> list[dict]:
    """The sweep's rows (sorted by failure time, each time rounded to the physics step) in the
    order of the group's runs."""
    if len(rows) != len(group):
        raise RunFailed(f"the failure sweep returned {len(rows)} rows for {len(group)} failures")
    order = sorted(range(len(group)), key=lambda i: group.specs[i].time)  # stable, as the sweep's sort
    out: list[dict | None] = [None] * len(group)
    for i, row in zip(order, rows):
        s = group.specs[i]
        if row.get("joint") != s.joint or abs(float(row.get("time", s.time)) - s.time) > 1e-2:
            raise RunFailed(f"the failure sweep returned {row.get('joint')}@{row.get('time')} for {s.joint}@{s.time}")
        out[i] = row
    return out  # type: ignore[return-value]


def sweep_runner(group: RunGroup) -> list[dict]:
    """The production runner: the group's failures on one simulated run of its base config, by
    :func:`ftqp.experiment.sweep.failure_sweep` (issue 8, section 4; one run per controller, the
    failures branching from its snapshots), the setup from this process's cache
    (:func:`cached_build`); one metrics dict per run, in the group's order."""
    from ftqp.experiment import sweep

    spec = group.first
    cfg = _checked_base_config(spec)
    failures = [s.failure() for s in group.specs]
    periodic = [bool(f.pop("periodic_stop", False)) for f in failures]  # a run's flag, not the failure's
    if len(set(periodic)) > 1:
        raise RunFailed("the runs of one group differ in periodic_stop")
    with _sweep_builds_cached(sweep):
        rows = sweep.failure_sweep(cfg, failures=failures, controllers=[cfg.controller.type], periodic_stop=periodic[0])
    return _match(group, list(rows))


def worker_name() -> str:
    """The Dask worker's address, or ``serial`` outside a worker."""
    if "distributed" not in sys.modules:  # no Dask loaded: not on a worker (and no slow import)
        return "serial"
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "serial"


def row_of(spec: RunSpec, result: dict | None, error: str, wall_s: float, worker: str) -> dict:
    """The store row of one run (``result``: its metrics and verdict; None for an error row)."""
    row: dict[str, Any] = {
        "key": spec.key,
        **spec.override_dict,
        "config": spec.config,
        "joint": spec.joint,
        "time": spec.time,
        "response": spec.response,
        "mode": spec.mode,
    }
    for m in METRICS:
        v = None if result is None else result.get(m)
        if isinstance(v, float) and not math.isfinite(v):
            v = None if math.isnan(v) else v
        row[m] = v
    row["verdict"] = "error" if error else (None if result is None else result.get("verdict"))
    row["error"] = error
    row["wall_s"] = float(wall_s)
    row["worker"] = worker
    return row


def _call(runner: Callable, group: RunGroup) -> list[dict]:
    out = list(runner(group))
    if len(out) != len(group):
        raise RunFailed(f"the runner returned {len(out)} results for {len(group)} runs")
    return out


def execute_group(group: RunGroup, runner: Callable | None = None) -> list[dict]:
    """Run one group (one task) and return its store rows; never raises for a run's failure.

    The runner is called once for the whole group; if it raises, each run is tried alone so
    that only the runs that raise become error rows (a :class:`SetupFailed` base fails them all
    at once). ``wall_s`` of a run is the time of its call divided by the runs it served (the
    shared simulated run spread over them)."""
    runner = runner or sweep_runner
    worker = worker_name()
    t0 = time.perf_counter()
    try:
        results = _call(runner, group)
    except SetupFailed as exc:
        wall = (time.perf_counter() - t0) / len(group)
        return [row_of(s, None, error_text(exc), wall, worker) for s in group.specs]
    except Exception as exc:
        if len(group) == 1:
            return [row_of(group.first, None, error_text(exc), time.perf_counter() - t0, worker)]
        rows = []
        for i in range(len(group)):
            t1 = time.perf_counter()
            try:
                (res,) = _call(runner, group.single(i))
                rows.append(row_of(group.specs[i], res, "", time.perf_counter() - t1, worker))
            except Exception as exc1:
                rows.append(row_of(group.specs[i], None, error_text(exc1), time.perf_counter() - t1, worker))
        log.debug("group of %d runs raised %s; run one by one", len(group), error_text(exc))
        return rows
    wall = (time.perf_counter() - t0) / len(group)
    return [row_of(s, r, "", wall, worker) for s, r in zip(group.specs, results)]


def _warm() -> bool:
    """On each worker before the first task: import what the runs need (counted as start-up)."""
    import importlib.util

    import ftqp.experiment.campaign.execute
    import ftqp.experiment.config

    if importlib.util.find_spec("ftqp.experiment.sweep") is not None:
        import ftqp.experiment.sweep  # noqa: F401
    return True


# -- the campaign -------------------------------------------------------------------------------------


@dataclass
class CampaignResult:
    """What :func:`run_campaign` did."""

    name: str
    store: Path
    where: str  #: "serial", "LocalCluster(N workers)" or the scheduler's address
    total: int  #: runs of the campaign
    skipped: int  #: already in the store
    computed: int  #: rows written by this invocation
    errors: int  #: error rows among them
    failed: int  #: rows with verdict failed among them
    wall_s: float  #: this invocation, from the first task to the last row (without cluster start)
    startup_s: float = 0.0  #: starting or connecting to the cluster
    dashboard: str | None = None
    report: Path | None = None
    workers: int = 1
    missing: int = 0  #: runs of the campaign still without a row (0 when it finished)
    extra: dict = field(default_factory=dict)
    damaged: list[str] = field(default_factory=list)  #: damaged part files moved aside (skip_damaged)

    @property
    def runs_per_minute(self) -> float:
        return 60.0 * self.computed / self.wall_s if self.wall_s > 0 and self.computed else 0.0


def _run_dask(
    client, todo: list[RunGroup], runner, on_rows: Callable[[list[dict]], None], tick, watch: Watch | None = None
) -> None:
    from distributed import as_completed

    futures = [
        client.submit(execute_group, g, runner, key=f"ftqp-campaign-{g.key}", pure=False, retries=0) for g in todo
    ]
    group_of = {f.key: g for f, g in zip(futures, todo)}
    ac = as_completed(futures)
    del futures
    while not ac.is_empty():
        batch = ac.next_batch(block=False)
        if not batch:
            time.sleep(0.1)
            tick()
            if watch is not None:
                watch(len(group_of))
            continue
        for fut in batch:
            g = group_of.pop(fut.key)
            try:
                rows = fut.result()
            except Exception as exc:  # the task itself was lost (KilledWorker, ...): its runs are error rows
                rows = [row_of(s, None, error_text(exc), 0.0, "lost") for s in g.specs]
            fut.release()
            on_rows(rows)
        tick()


def run_campaign(
    campaign: Campaign,
    store: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    serial: bool = False,
    runner: Callable[[RunGroup], list[dict]] | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: bool = True,
    report: bool = True,
    flush_rows: int = 10,
    flush_seconds: float = 10.0,
    connect_timeout: float = CONNECT_TIMEOUT,
    worker_timeout: float = WORKER_TIMEOUT,
    lock_timeout: float = 0.0,
    skip_damaged: bool = False,
    tuned: bool = True,
    stream=None,
) -> CampaignResult:
    """Run every run of `campaign` that `store` (default ``results/campaigns/<name>``) does not
    hold yet; see the module docstring. Raises :class:`CampaignFailed` when the campaign itself
    cannot finish; a run that raises is an error row, not an exception.

    Waits, each with a limit: `connect_timeout` s to reach the scheduler (default
    :data:`CONNECT_TIMEOUT`), `worker_timeout` s for its workers to be there and at most that
    long without any worker while runs are left (:data:`WORKER_TIMEOUT`), `lock_timeout` s for
    another campaign's lock on the store (0: refused at once). `skip_damaged`: a part file of
    the store that cannot be read is moved aside (:class:`~ftqp.experiment.campaign.store.Store`)
    instead of refused. `tuned`: the LocalCluster's workers get :data:`WORKER_ENV` and
    :data:`WORKER_CONFIG` (``False``: Dask's defaults; ``ftqp bench campaign`` compares both)."""
    from ftqp.experiment.campaign.report import write_report
    from ftqp.provenance import host

    if workers is not None and workers < 1:
        raise CampaignFailed(f"workers must be >= 1, got {workers}")
    for name, v in (("connect_timeout", connect_timeout), ("worker_timeout", worker_timeout)):
        if not (math.isfinite(v) and v > 0):
            raise CampaignFailed(f"{name} must be a finite number of seconds > 0, got {v}")
    if runner is None:
        import importlib.util

        if importlib.util.find_spec("ftqp.experiment.sweep") is None:
            raise CampaignFailed("failure runs need ftqp.experiment.sweep (issue 8), which this ftqp does not have")
    scheduler = scheduler or (None if serial else os.environ.get(SCHEDULER_ENV) or None)
    folder = Path(store) if store is not None else Path("results") / "campaigns" / campaign.name
    specs = campaign.runs()
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):  # cannot happen with the schema's uniqueness checks
        raise CampaignFailed("two runs of the campaign have the same key")
    import ftqp

    info = {
        "name": campaign.name,
        "file": str(campaign.file) if campaign.file else None,
        "varied": campaign.varied,
        "runs": len(specs),
        "ftqp": ftqp.__version__,
        "machine": host(),
    }
    prog = Progress(campaign.name, 0, enabled=progress, stream=stream)
    with Store(
        folder, campaign.spec.vary, info, flush_rows=flush_rows, flush_seconds=flush_seconds,
        lock_timeout=lock_timeout, skip_damaged=skip_damaged,
    ) as st:  # fmt: skip
        for part, why in st.damaged:  # and in the result (CampaignResult.damaged: the CLI's summary)
            log.warning("moved the damaged part file aside to %s (%s); its runs run again", part, why)
        have = st.keys()
        todo_specs = [s for s in specs if s.key not in have]
        skipped = len(specs) - len(todo_specs)
        prog.total = len(todo_specs)
        if skipped:
            prog.say(f"{campaign.name}: skipping {skipped} of {len(specs)} runs already in {folder}")
        todo = groups(todo_specs, chunk)
        client = cluster = None
        where, dash, nworkers, startup = "serial", None, 1, 0.0
        try:
            if todo and not serial:
                t = time.perf_counter()
                client, cluster, where, dash, nworkers = connect(
                    workers, scheduler, connect_timeout, worker_timeout, tuned
                )
                within(  # imports on every worker, before the clock of the runs starts
                    worker_timeout,
                    lambda: client.run(_warm),
                    f"the workers of {where} did not import ftqp within {worker_timeout:g} s (--worker-timeout SECONDS)",
                )
                startup = time.perf_counter() - t
            if todo:
                prog.say(
                    f"{campaign.name}: {len(todo_specs)} runs in {len(todo)} tasks on {where}"
                    + (f"; dashboard {dash}" if dash else "")
                )
            prog.start()

            def on_rows(rows: list[dict]) -> None:
                st.add(rows)
                prog.update(rows)

            t0 = time.perf_counter()
            if client is None:
                for g in todo:
                    on_rows(execute_group(g, runner))
                    st.tick()
            else:
                _run_dask(client, todo, runner, on_rows, st.tick, Watch(client, where, worker_timeout, connect_timeout))
            wall = time.perf_counter() - t0
        finally:
            prog.stop()
            if client is not None:
                client.close()
            if cluster is not None:
                nanny = logging.getLogger("distributed.nanny")
                if nanny.getEffectiveLevel() > logging.DEBUG:  # "still alive after 4 s, killing": ours to stop
                    nanny.setLevel(logging.ERROR)
                cluster.close()
        st.flush()
        stored = st.keys()
    missing = sum(1 for k in keys if k not in stored)
    result = CampaignResult(
        campaign.name, folder, where, len(specs), skipped, prog.done, prog.errors, prog.failed, wall,
        startup, dash, None, nworkers, missing, damaged=[str(p) for p, _ in st.damaged],
    )  # fmt: skip
    if report:
        result.report = write_report(folder, campaign, result)
    if missing:
        raise CampaignFailed(f"{missing} of {len(specs)} runs have no row in {folder}; run the campaign again")
    return result


__all__ = [
    "CACHE_STATS",
    "CONNECT_TIMEOUT",
    "SCHEDULER_ENV",
    "WORKER_CONFIG",
    "WORKER_ENV",
    "WORKER_TIMEOUT",
    "CampaignFailed",
    "CampaignResult",
    "Progress",
    "SetupFailed",
    "cached_setup",
    "clear_cache",
    "execute_group",
    "row_of",
    "run_campaign",
    "sweep_runner",
]
