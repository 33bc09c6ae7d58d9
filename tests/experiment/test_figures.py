"""The multi-run figure reads each run's CSV and reports the peak joint-2 torque it plots."""

from __future__ import annotations

import numpy as np

from ftqp.viz.figures import FIG10_12, figure10_12


def test_figure10_12_from_csvs(tmp_path):
    peaks_in = {}
    for k, (stem, _) in enumerate(FIG10_12):
        d = tmp_path / "results" / stem
        d.mkdir(parents=True)
        t = np.linspace(0, 1, 11)
        tau = (k + 1) * np.sin(3 * t) - 0.5
        peaks_in[stem] = float(np.max(np.abs(tau)))
        rows = ["t,x,y,z,tau_s2"] + [f"{a},-0.678,{0.6 - 0.6 * a},0.65,{b}" for a, b in zip(t, tau)]
        (d / "trajectory.csv").write_text("\n".join(rows) + "\n")
        (d / "summary.json").write_text('{"completed": true, "horizon": 1.0, "task": {"duration": 1.0}}')

    def no_run(*args, **kw):
        raise AssertionError("all results exist: nothing should run")

    out = tmp_path / "fig.png"
    peaks = figure10_12(tmp_path / "configs", tmp_path / "results", out, run=no_run)
    assert out.stat().st_size > 10_000
    for stem, value in peaks_in.items():
        assert peaks[stem] == value
