"""Smoke tests of the benchmarks: tiny runs, result structure, finite positive numbers.

No timing assertions: absolute times depend on the machine and its load.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ftqp.bench.compare import COLUMNS, bench_compare, variants
from ftqp.bench.compare import format_markdown as compare_markdown
from ftqp.bench.step import bench_step, format_markdown
from ftqp.errors import InputError
from tests.conftest import PANDA, ROOT

PLANAR3 = ROOT / "configs" / "robots" / "planar3.yaml"
FIG5 = ROOT / "configs" / "fig5.yaml"


def _positive(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def test_bench_step_structure():
    r = bench_step([str(PANDA)], ["daqp"], repeat=2, number=3, weights="identity", states=4)
    assert set(r) >= {"machine", "settings", "results", "breakdown"}
    assert r["machine"]["cpu"] and r["machine"]["versions"]["mink"]
    assert r["machine"]["solver_versions"]["daqp"]
    assert r["settings"]["repeat"] == 2 and r["settings"]["number"] == 3
    (row,) = r["results"]
    assert row["robot"] == "panda" and row["solver"] == "daqp" and row["nq"] == 7
    assert row["mink_error"] is None and row["ftqp_infeasible_steps"] == 0
    assert len(row["ftqp_runs_us"]) == 2 and len(row["mink_runs_us"]) == 2
    for key in ("ftqp_us", "mink_us", "ratio"):
        assert _positive(row[key]), (key, row[key])
    parts = r["breakdown"]["panda"]["us"]
    assert "step (whole)" in parts and "bare daqp.solve (prebuilt arrays)" in parts
    # "other" is a difference of medians, clamped at 0 (the raw value is kept)
    assert all(math.isfinite(v) for v in parts.values())
    assert all(_positive(v) for k, v in parts.items() if not k.startswith("other"))
    assert parts["other (step − build − solve − check)"] >= 0 and math.isfinite(r["breakdown"]["panda"]["other_raw_us"])
    md = format_markdown(r)
    assert "| panda | daqp |" in md and "## Machine" in md
    json.dumps(r)  # the result is JSON-serialisable as is


def test_bench_step_rejects_bad_input():
    with pytest.raises(InputError, match="not installed"):
        bench_step([str(PANDA)], ["no_such_solver"], repeat=1, number=1)
    with pytest.raises(InputError, match="7-DOF"):
        bench_step([str(PLANAR3)], ["daqp"], repeat=1, number=1, breakdown=False)
    with pytest.raises(InputError, match=">= 1"):
        bench_step([str(PANDA)], ["daqp"], repeat=0, number=1)


def test_variants():
    assert variants(None, ["daqp", "osqp"]) == [
        ("qp", "daqp"),
        ("qp", "osqp"),
        ("gradient_projection", None),
        ("minimum_norm", None),
    ]
    with pytest.raises(InputError, match="unknown controllers"):
        variants(["pid"], ["daqp"])


def test_bench_compare_structure(tmp_path):
    r = bench_compare([str(FIG5)], solvers=["daqp"], horizon=0.03, out_dir=tmp_path, progress=False)
    rows = r["rows"]
    assert [(x["controller"], x["solver"]) for x in rows] == [
        ("qp", "daqp"),
        ("gradient_projection", None),
        ("minimum_norm", None),
    ]
    for row in rows:
        assert "error" not in row, row.get("error")
        assert row["config"] == "fig5" and row["completed"] is True
        assert row["infeasible_steps"] == 0
        for key in ("worst_normalized_criterion", "mean_normalized_criterion", "peak_joint_rate"):
            assert _positive(row[key]), (key, row[key])
        assert math.isfinite(row["max_task_error"]) and row["max_task_error"] >= 0
        assert _positive(row["step_us_p50"]) and row["step_us_p99"] >= row["step_us_p50"]
        assert Path(row["run_config"]).exists()
    md = (tmp_path / "compare.md").read_text()
    assert md == compare_markdown(r) and md.count("| fig5 |") == 3
    assert all(title in md for title in COLUMNS.values())
    saved = json.loads((tmp_path / "compare.json").read_text())
    assert len(saved["rows"]) == 3 and saved["machine"]["versions"]["qpsolvers"]
