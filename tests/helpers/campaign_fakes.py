"""Fake runners for the campaign tests (tests/test_campaign.py): fast, deterministic, controllable.

They replace only the simulation (``runner=`` of :func:`ftqp.experiment.campaign.execute.run_campaign`);
grouping, rows, the store, resume and Dask are the production code. Metrics are a pure function of the
run spec's key, so a run gives the same row wherever it runs.
"""

from __future__ import annotations

import os
import time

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


def fake_runner(group) -> list[dict]:
    """Metrics from the key; a group holding a run at :data:`RAISE_AT` raises; sleeps
    FTQP_FAKE_SLEEP seconds per run (the kill test)."""
    pause = float(os.environ.get("FTQP_FAKE_SLEEP", "0"))
    if pause:
        time.sleep(pause * len(group))
    if any(abs(s.time - RAISE_AT) < 1e-12 for s in group.specs):
        raise ValueError(f"fake failure at t = {RAISE_AT}")
    return [_metrics(s) for s in group.specs]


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
