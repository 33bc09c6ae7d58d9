"""Reports one opens in a browser: one self-contained ``report.html`` (plotly.js inside, no
network, no server) per run folder, failure sweep and campaign.

* :func:`write_run_report` — a run folder (``summary.json`` + ``trajectory.csv``);
* :func:`write_sweep_report` — the rows of a failure sweep (``sweep.csv``'s);
* :func:`write_campaign_report` — a campaign store's table of runs.

They read the files' contents, not the run code. The campaign's is written by
:func:`ftqp.experiment.campaign.report.write_report` beside ``report.md``. A caller that must not
fail because of a report wraps the writer in :func:`try_write` (None and a logged warning instead
of an exception)::

    try_write(write_run_report, stage)                                    # a run's folder
    try_write(write_sweep_report, rows, stage / "report.html", title=title)  # a sweep's
"""

from ftqp.viz.report.failures import write_campaign_report, write_sweep_report
from ftqp.viz.report.page import try_write
from ftqp.viz.report.run import write_run_report

__all__ = ["try_write", "write_campaign_report", "write_run_report", "write_sweep_report"]
