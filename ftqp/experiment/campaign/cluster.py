"""Where a campaign's tasks run on Dask (issue 16 §2–3): a LocalCluster tuned for single-threaded
runs (:func:`local_cluster`, :data:`WORKER_ENV`, :data:`WORKER_CONFIG`), or an existing scheduler
reached with every wait limited (:func:`connect`, :func:`probe`, :func:`within`; the workers' ftqp
version checked), the dashboard's address (:func:`dashboard`) and the watch that stops a campaign
left without workers (:class:`Watch`). :mod:`ftqp.experiment.campaign.execute` runs the tasks."""

from __future__ import annotations

import asyncio
import logging
import os
import threading
import time
from collections.abc import Callable
from typing import Any

from ftqp.experiment.campaign.errors import CampaignFailed, error_text

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: s to reach a Dask scheduler and get its answer (``--connect-timeout``)
CONNECT_TIMEOUT = 30.0
#: s to wait for the workers asked for, and at most without any worker while runs are left (``--worker-timeout``)
WORKER_TIMEOUT = 60.0


def ftqp_version() -> str:
    """This process's ftqp version (run on every worker: they must match)."""
    import ftqp

    return ftqp.__version__


#: the environment of every LocalCluster worker process: one thread for each numeric library, so
#: N single-threaded workers use N cores and no library spawns threads of its own on top of them
#: (Dask sets the first three already; NUMBA is ours)
WORKER_ENV = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1, "NUMBA_NUM_THREADS": 1}
#: Dask settings of the LocalCluster's workers: no statistical profiler (it samples the running
#: task's stack every 10 ms, for the dashboard's profile page)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


def local_cluster(workers: int, tuned: bool = True):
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


def within(seconds: float, fn: Callable[[], Any], late: str) -> Any:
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


def probe(scheduler: str, timeout: float) -> None:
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
        within(timeout + 2.0, lambda: asyncio.run(asyncio.wait_for(handshake(), timeout + 1.0)), late)
    except CampaignFailed:
        raise
    except (asyncio.TimeoutError, TimeoutError):
        raise CampaignFailed(late) from None
    except Exception as exc:  # OSError, ValueError (a bad address), ...
        raise CampaignFailed(f"cannot connect to the Dask scheduler at {scheduler}: {error_text(exc)}") from None


def connect(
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
        probe(scheduler, timeout)
        late = f"the Dask scheduler at {scheduler} did not answer within {timeout:g} s (--connect-timeout SECONDS)"
        try:
            client = within(timeout + 1.0, lambda: Client(scheduler, timeout=f"{timeout}s"), late)
        except CampaignFailed:
            raise
        except Exception as exc:  # OSError, TimeoutError, ...
            raise CampaignFailed(f"cannot connect to the Dask scheduler at {scheduler}: {error_text(exc)}") from None
        try:
            want = workers or 1
            try:
                within(
                    worker_timeout + timeout,
                    lambda: client.wait_for_workers(want, timeout=worker_timeout),
                    f"the Dask scheduler at {scheduler} stopped answering while waiting for workers",
                )
            except (TimeoutError, asyncio.TimeoutError):
                have = n_workers(client, timeout)
                raise CampaignFailed(
                    f"the Dask cluster at {scheduler} has {have} of the {want} worker{'s' if want != 1 else ''} "
                    f"asked for after {worker_timeout:g} s (--worker-timeout SECONDS); start them with "
                    f"dask worker {scheduler}"
                ) from None
            versions = within(
                timeout,
                lambda: client.run(ftqp_version),
                f"the workers at {scheduler} did not answer within {timeout:g} s",
            )
            mine = ftqp_version()
            other = {w: v for w, v in versions.items() if v != mine}
            if other:
                raise CampaignFailed(
                    f"workers run another ftqp version than this one ({mine}): "
                    + ", ".join(f"{w}: {v}" for w, v in sorted(other.items()))
                )
        except BaseException:
            client.close()
            raise
        return client, None, scheduler, dashboard(client), len(versions)
    n = workers or os.cpu_count() or 1
    try:
        cluster = local_cluster(n, tuned)
        client = Client(cluster)
    except Exception as exc:
        raise CampaignFailed(f"cannot start a Dask LocalCluster of {n} workers: {error_text(exc)}") from None
    return client, cluster, f"LocalCluster({n} worker{'s' if n != 1 else ''})", dashboard(client), n


def n_workers(client, timeout: float) -> int | str:
    """The workers the scheduler knows now (``?`` when it does not answer in `timeout` s)."""
    try:
        info = within(timeout, lambda: client.scheduler_info(n_workers=0), "")
        return int(info.get("n_workers", len(info.get("workers", {}))))
    except Exception:
        return "?"


def dashboard(client) -> str | None:
    """The Dask dashboard's address, when bokeh (the ``dashboard`` extra) is installed."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return None
    try:
        return client.dashboard_link
    except Exception:
        return None


class Watch:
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
        n = n_workers(self.client, self.timeout)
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


__all__ = [
    "CONNECT_TIMEOUT",
    "SCHEDULER_ENV",
    "WORKER_CONFIG",
    "WORKER_ENV",
    "WORKER_TIMEOUT",
    "Watch",
    "connect",
    "dashboard",
    "ftqp_version",
    "local_cluster",
    "n_workers",
    "probe",
    "within",
]
