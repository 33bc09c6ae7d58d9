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

import asyncio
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

from ftqp.errors import FtqpError, RunFailed
from ftqp.experiment.campaign.schema import Campaign, run_config_raw
from ftqp.experiment.campaign.spec import DEFAULT_CHUNK, RunGroup, RunSpec, canonical_json, file_digest, groups
from ftqp.experiment.campaign.store import METRICS, Store

log = logging.getLogger("ftqp.experiment.campaign")

#: base setups a process keeps (least recently used dropped beyond this)
CACHE_SIZE = 16
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: s to reach a Dask scheduler and get its answer (``--connect-timeout``)
CONNECT_TIMEOUT = 30.0
#: s to wait for the workers asked for, and at most without any worker while runs are left (``--worker-timeout``)
WORKER_TIMEOUT = 60.0


class CampaignFailed(RunFailed):
    """The campaign itself could not finish (exit status 1): no cluster, mismatched workers, or
    runs left without a row."""


class SetupFailed(FtqpError):
    """The base config of a group could not be built: every run of it is an error row."""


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
            hit = SetupFailed(f"config {cfg.stem} cannot be built: {_error_text(exc)}")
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
        raise SetupFailed(f"config {spec.config}: {_error_text(exc)}") from None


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


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".strip()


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
        return [row_of(s, None, _error_text(exc), wall, worker) for s in group.specs]
    except Exception as exc:
        if len(group) == 1:
            return [row_of(group.first, None, _error_text(exc), time.perf_counter() - t0, worker)]
        rows = []
        for i in range(len(group)):
            t1 = time.perf_counter()
            try:
                (res,) = _call(runner, group.single(i))
                rows.append(row_of(group.specs[i], res, "", time.perf_counter() - t1, worker))
            except Exception as exc1:
                rows.append(row_of(group.specs[i], None, _error_text(exc1), time.perf_counter() - t1, worker))
        log.debug("group of %d runs raised %s; run one by one", len(group), _error_text(exc))
        return rows
    wall = (time.perf_counter() - t0) / len(group)
    return [row_of(s, r, "", wall, worker) for s, r in zip(group.specs, results)]


def _ftqp_version() -> str:
    import ftqp

    return ftqp.__version__


def _warm() -> bool:
    """On each worker before the first task: import what the runs need (counted as start-up)."""
    import importlib.util

    import ftqp.experiment.campaign.execute
    import ftqp.experiment.config

    if importlib.util.find_spec("ftqp.experiment.sweep") is not None:
        import ftqp.experiment.sweep  # noqa: F401
    return True


# -- progress -----------------------------------------------------------------------------------------


class Progress:
    """Runs done, errors, failed verdicts, runs per minute and ETA: a rich bar on a terminal,
    else a plain line at every 10 % (and at least every 30 s) and at the end."""

    def __init__(self, name: str, total: int, *, enabled: bool = True, stream=None):
        self.name, self.total, self.enabled = name, total, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.done = self.errors = self.failed = 0
        self.t0 = time.perf_counter()
        self._bar = None
        self._last_tenth, self._last_line = 0, self.t0  # the first line at 10 % (or after 30 s)

    def say(self, text: str) -> None:
        if self.enabled:
            if self._bar is not None:
                self._bar.console.print(text, highlight=False, markup=False)
            else:
                print(text, file=self.stream, flush=True)

    def start(self) -> None:
        self.t0 = self._last_line = time.perf_counter()
        if not self.enabled or self.total == 0:
            return
        isatty = getattr(self.stream, "isatty", None)
        if isatty is not None and isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(),
                console=Console(file=self.stream),
                transient=False,
            )
            self._bar.start()
            self._job = self._bar.add_task(self.name, total=self.total, info="")

    def rate(self) -> float:
        """Runs per minute so far (runs computed by this invocation)."""
        dt = time.perf_counter() - self.t0
        return 60.0 * self.done / dt if dt > 0 and self.done else 0.0

    def line(self) -> str:
        rate = self.rate()
        left = self.total - self.done
        eta = f"{left / rate:.1f} min" if rate > 0 else "?"
        return (
            f"{self.name}: {self.done}/{self.total} runs, {self.errors} errors, {self.failed} failed verdicts, "
            f"{rate:.1f} runs/min, ETA {eta if left else '0 min'}"
        )

    def update(self, rows: list[dict]) -> None:
        self.done += len(rows)
        self.errors += sum(1 for r in rows if r.get("error"))
        self.failed += sum(1 for r in rows if r.get("verdict") == "failed")
        if not self.enabled or self.total == 0:
            return
        if self._bar is not None:
            rate = self.rate()
            left = self.total - self.done
            info = f"{self.errors} error rows, {self.failed} failed, {rate:.1f} runs/min, ETA " + (
                f"{left / rate:.1f} min" if rate > 0 else "?"
            )
            self._bar.update(self._job, completed=self.done, info=info)
            return
        tenth = 10 * self.done // self.total
        now = time.perf_counter()
        if tenth > self._last_tenth or now - self._last_line >= 30 or self.done == self.total:
            self._last_tenth, self._last_line = tenth, now
            print(self.line(), file=self.stream, flush=True)

    def stop(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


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


#: the environment of every LocalCluster worker process: one thread for each numeric library, so
#: N single-threaded workers use N cores and no library spawns threads of its own on top of them
#: (Dask sets the first three already; NUMBA is ours)
WORKER_ENV = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1, "NUMBA_NUM_THREADS": 1}
#: Dask settings of the LocalCluster's workers: no statistical profiler (it samples the running
#: task's stack every 10 ms, for the dashboard's profile page)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


def _local_cluster(workers: int, tuned: bool = True):
    """A LocalCluster of `workers` processes, one thread each (`tuned`: :data:`WORKER_ENV` and
    :data:`WORKER_CONFIG`; ``False`` is Dask's defaults, for the bench's comparison)."""
    import dask
    from distributed import LocalCluster

    # the environment goes to each worker process only (``env``: Dask's pre-spawn environment
    # would be set in this process too); the settings are copied by each nanny as it is made
    with dask.config.set(WORKER_CONFIG if tuned else {}):
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # a free port (the dashboard needs bokeh: the dashboard extra)
            silence_logs=logging.ERROR,
            env={k: str(v) for k, v in WORKER_ENV.items()} if tuned else None,
        )


def _within(seconds: float, fn: Callable[[], Any], late: str) -> Any:
    """``fn()``, or :class:`CampaignFailed` saying `late` when it has not returned after
    `seconds` (it goes on in a daemon thread, which the process leaves behind). The calls into
    Dask that can wait for an answer go through this, so no wait is without a limit."""
    out: dict[str, Any] = {}

    def call() -> None:
        try:
            out["value"] = fn()
        except BaseException as exc:  # handed to the caller
            out["error"] = exc

    t = threading.Thread(target=call, name="ftqp-campaign-wait", daemon=True)
    t.start()
    t.join(seconds)
    if t.is_alive():
        raise CampaignFailed(late)
    if "error" in out:
        raise out["error"]
    return out.get("value")


def _probe(scheduler: str, timeout: float) -> None:
    """Connect to `scheduler` and read its handshake within `timeout` s (Dask's own connect
    retries the TCP connection until its timeout, but then waits for the handshake without
    one: a port that accepts and never answers would hang the campaign for ever)."""
    from distributed.comm import connect
    from distributed.security import Security

    async def handshake() -> None:  # with the TLS settings of Dask's config, as the Client's
        comm = await connect(scheduler, timeout=timeout, **Security().get_connection_args("client"))
        await comm.close()

    late = (
        f"{scheduler} accepted the connection but did not answer as a Dask scheduler within {timeout:g} s "
        "(--connect-timeout SECONDS)"
    )
    try:  # the TCP connection within `timeout` (connect's own limit), then a second for the answer
        _within(timeout + 2.0, lambda: asyncio.run(asyncio.wait_for(handshake(), timeout + 1.0)), late)
    except CampaignFailed:
        raise
    except (asyncio.TimeoutError, TimeoutError):
        raise CampaignFailed(late) from None
    except Exception as exc:  # OSError, ValueError (a bad address), ...
        raise CampaignFailed(f"cannot connect to the Dask scheduler at {scheduler}: {_error_text(exc)}") from None


def _connect(
    workers: int | None,
    scheduler: str | None,
    timeout: float = CONNECT_TIMEOUT,
    worker_timeout: float = WORKER_TIMEOUT,
    tuned: bool = True,
):
    """(client, cluster or None, description, dashboard, workers). With `scheduler`: reach it
    within `timeout` s, then wait at most `worker_timeout` s for `workers` workers (default 1)."""
    from distributed import Client

    quiet = logging.getLogger("distributed")
    if quiet.getEffectiveLevel() > logging.DEBUG:  # Dask's INFO lines are not ours to show (--debug shows them)
        quiet.setLevel(logging.WARNING)

    if scheduler:
        _probe(scheduler, timeout)
        late = f"the Dask scheduler at {scheduler} did not answer within {timeout:g} s (--connect-timeout SECONDS)"
        try:
            client = _within(timeout + 1.0, lambda: Client(scheduler, timeout=f"{timeout}s"), late)
        except CampaignFailed:
            raise
        except Exception as exc:  # OSError, TimeoutError, ...
            raise CampaignFailed(f"cannot connect to the Dask scheduler at {scheduler}: {_error_text(exc)}") from None
        try:
            want = workers or 1
            try:
                _within(
                    worker_timeout + timeout,
                    lambda: client.wait_for_workers(want, timeout=worker_timeout),
                    f"the Dask scheduler at {scheduler} stopped answering while waiting for workers",
                )
            except (TimeoutError, asyncio.TimeoutError):
                have = _n_workers(client, timeout)
                raise CampaignFailed(
                    f"the Dask cluster at {scheduler} has {have} of the {want} worker{'s' if want != 1 else ''} "
                    f"asked for after {worker_timeout:g} s (--worker-timeout SECONDS); start them with "
                    f"dask worker {scheduler}"
                ) from None
            versions = _within(
                timeout,
                lambda: client.run(_ftqp_version),
                f"the workers at {scheduler} did not answer within {timeout:g} s",
            )
            mine = _ftqp_version()
            other = {w: v for w, v in versions.items() if v != mine}
            if other:
                raise CampaignFailed(
                    f"workers run another ftqp version than this one ({mine}): "
                    + ", ".join(f"{w}: {v}" for w, v in sorted(other.items()))
                )
        except BaseException:
            client.close()
            raise
        return client, None, scheduler, _dashboard(client), len(versions)
    n = workers or os.cpu_count() or 1
    try:
        cluster = _local_cluster(n, tuned)
        client = Client(cluster)
    except Exception as exc:
        raise CampaignFailed(f"cannot start a Dask LocalCluster of {n} workers: {_error_text(exc)}") from None
    return client, cluster, f"LocalCluster({n} worker{'s' if n != 1 else ''})", _dashboard(client), n


def _n_workers(client, timeout: float) -> int | str:
    """The workers the scheduler knows now (``?`` when it does not answer in `timeout` s)."""
    try:
        info = _within(timeout, lambda: client.scheduler_info(n_workers=0), "")
        return int(info.get("n_workers", len(info.get("workers", {}))))
    except Exception:
        return "?"


def _dashboard(client) -> str | None:
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return None
    try:
        return client.dashboard_link
    except Exception:
        return None


class _Watch:
    """Gives up when the cluster has had no worker, or the scheduler has not answered, for
    `worker_timeout` s while runs are left (checked every 2 s; each check waits at most
    `timeout` s)."""

    def __init__(self, client, where: str, worker_timeout: float, timeout: float):
        self.client, self.where = client, where
        self.worker_timeout, self.timeout = worker_timeout, timeout
        self.last_ok = self.last_check = time.monotonic()

    def __call__(self, left: int) -> None:
        now = time.monotonic()
        if now - self.last_check < 2.0:
            return
        self.last_check = now
        n = _n_workers(self.client, self.timeout)
        if isinstance(n, int) and n > 0:
            self.last_ok = now
            return
        if now - self.last_ok >= self.worker_timeout:
            what = "had no worker" if isinstance(n, int) else "not answered (the scheduler)"
            raise CampaignFailed(
                f"the Dask cluster at {self.where} has {what} for {self.worker_timeout:g} s (--worker-timeout "
                f"SECONDS) with {left} task{'s' if left != 1 else ''} left; the rows stored so far are kept: start "
                "workers and run the campaign again to resume"
            )


def _run_dask(
    client, todo: list[RunGroup], runner, on_rows: Callable[[list[dict]], None], tick, watch: _Watch | None = None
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
                rows = [row_of(s, None, _error_text(exc), 0.0, "lost") for s in g.specs]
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
                client, cluster, where, dash, nworkers = _connect(
                    workers, scheduler, connect_timeout, worker_timeout, tuned
                )
                _within(  # imports on every worker, before the clock of the runs starts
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
                _run_dask(
                    client, todo, runner, on_rows, st.tick, _Watch(client, where, worker_timeout, connect_timeout)
                )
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
