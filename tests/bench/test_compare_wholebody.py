"""``ftqp bench compare`` on whole-body (``tasks:``) configs: qp and minimum_norm only, their own
columns (raw f, hard-task error, contact drift, CoM margin, base tilt, verdict), beside arm configs."""

from __future__ import annotations

import json

from ftqp.bench.compare import COLUMNS, WB_COLUMNS, bench_compare
from tests.conftest import ROOT


def test_compare_runs_tasks_configs_with_their_own_columns(tmp_path):
    res = bench_compare(
        [ROOT / "configs" / "humanoid_reach.yaml", ROOT / "configs" / "fig5.yaml"],
        solvers=["daqp"],
        horizon=0.05,
        out_dir=tmp_path,
        progress=False,
    )
    rows = res["rows"]
    whole = [r for r in rows if r["config"] == "humanoid_reach"]
    arm = [r for r in rows if r["config"] == "fig5"]
    assert [r["controller"] for r in whole] == ["qp", "minimum_norm"]  # no gradient projection
    assert [r["controller"] for r in arm] == ["qp", "gradient_projection", "minimum_norm"]
    for r in whole:
        assert r["kind"] == "wholebody" and "error" not in r, r
        assert r["verdict"] == "ok" and r["solver"] == "daqp"
        assert 0 < r["max_contact_drift"] < 1e-5 and r["min_com_margin"] > -1e-6
        assert 0 <= r["max_base_tilt"] < 0.1 and r["worst_criterion"] >= r["mean_criterion"] > 0
        assert set(WB_COLUMNS) <= set(r)
    for r in arm:
        assert r["kind"] == "arm" and set(COLUMNS) <= set(r)
    md = (tmp_path / "compare.md").read_text()
    assert md.count("| config | controller | solver |") == 2 and "least CoM margin (m)" in md
    assert "| humanoid_reach | minimum_norm | daqp |" in md
    js = json.loads((tmp_path / "compare.json").read_text())
    assert {r["kind"] for r in js["rows"]} == {"arm", "wholebody"}
