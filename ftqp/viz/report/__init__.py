"""Reports one opens in a browser: one self-contained ``report.html`` (plotly.js inside, no
network, no server) per run folder, failure sweep and campaign.

* :func:`write_run_report` — a run folder (``summary.json`` + ``trajectory.csv``);
* :func:`write_sweep_report` — the rows of a failure sweep (``sweep.csv``'s);
* :func:`write_campaign_report` — a campaign store's table of runs.

They read the files' contents, not the run code. The campaign's is written by
:func:`ftqp.experiment.campaign.report.write_report` beside ``report.md``.
"""

from ftqp.viz.report.failures import write_campaign_report, write_sweep_report
from ftqp.viz.report.run import write_run_report

__all__ = ["write_campaign_report", "write_run_report", "write_sweep_report"]
