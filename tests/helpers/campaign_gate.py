"""A Dask worker preload for the cluster test (``dask worker ... --preload tests/helpers/campaign_gate.py``).

It wraps the production runner of :mod:`ftqp.experiment.campaign.execute` on this worker: each
task first touches ``$FTQP_GATE/started-<pid>-<group key>`` (so the test knows which worker holds
which task) and then waits for the file ``$FTQP_GATE/open`` before running the real failure runs.
The test kills a worker while it holds a task, then opens the gate: files, not sleeps.
"""

from __future__ import annotations

import os
import time
from pathlib import Path


def dask_setup(worker) -> None:
    from ftqp.experiment.campaign import execute

    gate = Path(os.environ["FTQP_GATE"])
    real = execute.sweep_runner

    def gated(group):
        (gate / f"started-{os.getpid()}-{group.key[:16]}").touch()
        deadline = time.monotonic() + 300
        while not (gate / "open").exists():
            if time.monotonic() > deadline:
                raise RuntimeError(f"the test never opened {gate / 'open'}")
            time.sleep(0.02)
        return real(group)

    execute.sweep_runner = gated
