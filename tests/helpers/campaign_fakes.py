"""Fake runners for the campaign tests (tests/test_campaign.py): fast, deterministic, controllable.

They replace only the simulation (``runner=`` of :func:`ftqp.experiment.campaign.execute.run_campaign`);
grouping, rows, the store, resume and Dask are the production code. Metrics are a pure function of the
run spec's key, so a run gives the same row wherever it runs.
"""

from __future__ import annotations

import os
import threading

from ftqp.experiment.campaign.store import METRICS

#: a run at this failure time raises (an error row)
RAISE_AT = 0.3


def _metrics(spec) -> dict:
    h = int(spec.key[:12], 16)
    out = {m: (h % 1000 + i) / 997.0 + spec.time for i, m in enumerate(METRICS)}
    out["task_completed"] = bool(h % 2)
    out["settle_time"] = None if h % 3 == 0 else out["settle_time"]
    out["verdict"] = ("ok", "degraded", "failed")[h % 3]
    return out


#: environment variable: :func:`blocking_runner` blocks after this many calls
BLOCK_AFTER = "FTQP_FAKE_BLOCK_AFTER"
#: the line :func:`blocking_runner` prints on stdout when it blocks
BLOCKED = "ftqp-fake-runner: blocked"


def fake_runner(group) -> list[dict]:
    """Metrics from the key; a group holding a run at :data:`RAISE_AT` raises."""
    if any(abs(s.time - RAISE_AT) < 1e-12 for s in group.specs):
        raise ValueError(f"fake failure at t = {RAISE_AT}")
    return [_metrics(s) for s in group.specs]


def blocking_runner(group) -> list[dict]:
    """As fake_runner for the first $FTQP_FAKE_BLOCK_AFTER calls in this process; the next one
    prints :data:`BLOCKED` on stdout and blocks until the process is killed (the kill test: the
    kill lands mid-run by construction, not by timing)."""
    blocking_runner.calls = getattr(blocking_runner, "calls", 0) + 1
    if blocking_runner.calls > int(os.environ[BLOCK_AFTER]):
        print(BLOCKED, flush=True)
        threading.Event().wait()
    return fake_runner(group)


def calls_runner(group) -> list[dict]:
    """As fake_runner, and counts calls per process (worker cache and grouping tests)."""
    calls_runner.calls = getattr(calls_runner, "calls", 0) + 1
    return fake_runner(group)


def setup_runner(group) -> list[dict]:
    """Builds (or takes from this process's cache) the group's setup first, as the production
    runner does: a config that cannot be built raises SetupFailed (error rows)."""
    from ftqp.experiment.campaign.execute import cached_setup

    cached_setup(group.first)
    return [_metrics(s) for s in group.specs]
