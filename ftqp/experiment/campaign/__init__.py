"""Failure campaigns (issue 9): thousands of failure runs over configs, varied keys, joints, times
and responses, in-process or on Dask, into a resumable Parquet store.

* :mod:`.schema` — campaign files (YAML), validated before anything runs;
* :mod:`.spec` — :class:`RunSpec` (one failure run, pure and serialisable, keyed by a hash) and
  :class:`RunGroup` (runs that share one simulated run);
* :mod:`.store` — ``STORE/runs.parquet``, written as results arrive, resumable;
* :mod:`.execute` — serial or Dask execution, worker-local setup cache, progress;
* :mod:`.report` — ``STORE/report.md`` with plots.
"""

from ftqp.experiment.campaign.schema import Campaign, load_campaign
from ftqp.experiment.campaign.spec import RunGroup, RunSpec

__all__ = ["Campaign", "RunGroup", "RunSpec", "load_campaign"]
