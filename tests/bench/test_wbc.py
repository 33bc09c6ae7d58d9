"""``python -m ftqp.bench.wbc``: ftqp's step on the peers' problem (issue 14 §5); beside TSID only
where its venv is given (``FTQP_TSID_PYTHON``)."""

from __future__ import annotations

import json
import os
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from ftqp.bench import wbc

HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())


def test_humanoid_step_is_timed_and_stands():
    r = wbc.time_ftqp("humanoid", n=80)
    assert r["qp"] == {"variables": 58, "equalities": 18, "inequalities": 96}
    assert r["stuck_steps"] == 0 and r["step_us"]["median"] > 0
    assert abs(r["normal_force_sum_N"] - r["weight_N"]) < 0.05 * r["weight_N"]


def test_parts_of_one_step():
    p = wbc.parts("humanoid", n=5)
    assert set(p) >= {"M_h_bias (MuJoCo)", "solve", "step"} and all(np.isfinite(list(p.values())))


def test_without_tsid_the_bench_says_how_to_make_its_venv(capsys, monkeypatch):
    monkeypatch.delenv("FTQP_TSID_PYTHON", raising=False)
    monkeypatch.delenv("FTQP_TSID_SCRIPT", raising=False)
    wbc.main(["--robots", "humanoid", "-n", "100"])
    out = capsys.readouterr().out
    assert "pip install --no-deps tsid==1.10.0" in out and "py3-none" in out


@pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")
def test_same_problem_as_tsid():
    """Against TSID 1.10's solution at its first state (recorded from ``ftqp/bench/tsid_problem.py``
    in TSID's venv: ``data/tsid_talos_first_step.json``; with FTQP_TSID_PYTHON, TSID is run now):
    with TSID's terms in ftqp's QP and without its joint-position bounds, the same solution."""
    py = os.environ.get("FTQP_TSID_PYTHON")
    ref = None if py else json.loads((Path(__file__).parent / "data" / "tsid_talos_first_step.json").read_text())
    from ftqp.bench.wbc_same_problem import same_problem

    r = same_problem(py, ref)
    same = r["... and without ftqp's joint-position bounds"]
    assert same["max_abs_vdot_diff_joints"] < 1e-9 and same["max_abs_vdot_diff_base"] < 1e-9
    assert same["max_abs_tau_diff_Nm"] < 1e-6 and same["max_abs_force_diff_N"] < 1e-6
    # with ftqp's position bounds: the grippers sit on their upper limit at half-sitting, and the
    # damped approach to the limit less limit_margin pulls them in at ω²δ = 400 × 1e-3 rad/s²
    near = r["TSID's regularisation, cone and f_min in ftqp's QP"]
    assert abs(near["max_abs_vdot_diff_joints"] - 0.4) < 1e-3
    built = r["the bench's QP"]
    assert built["max_abs_vdot_diff_joints"] > 10 * same["max_abs_vdot_diff_joints"]  # the terms matter


def test_cli_bench_wbc_prints_the_table_and_writes_it(tmp_path, capsys):
    """``ftqp bench wbc humanoid``: the table (QP size, ftqp's step; TSID's columns empty without
    its python), the parts with --parts, and bench.md/bench.json with --out."""
    from ftqp.cli.main import main

    monkey = os.environ.pop("FTQP_TSID_PYTHON", None)
    try:
        rc = main(["bench", "wbc", "humanoid", "--number", "100", "--repeat", "1", "--parts", "--out", str(tmp_path)])
    finally:
        if monkey is not None:
            os.environ["FTQP_TSID_PYTHON"] = monkey
    out = capsys.readouterr().out
    assert rc == 0
    assert "| humanoid | 58 / 18 / 96 |" in out and "TSID not given" in out and "tau recovery" in out
    files = sorted(p.name for p in tmp_path.iterdir())
    assert any(f.endswith(".json") for f in files) and any(f.endswith(".md") for f in files), files
    res = json.loads(next(p for p in tmp_path.iterdir() if p.suffix == ".json").read_text())
    assert res["benchmark"] == "wbc" and res["summary"]["humanoid"]["ftqp_step_us_median_of_runs"] > 0


def test_cli_bench_wbc_too_few_steps_is_refused_and_the_hint_runs(capsys):
    """The first WARMUP steps are not timed: fewer than MIN_STEPS is refused naming the option and
    what is allowed (it ended in an IndexError on an empty median before); MIN_STEPS runs."""
    from ftqp.cli.main import main

    rc = main(["bench", "wbc", "humanoid", "--number", str(wbc.WARMUP)])
    err = capsys.readouterr().err
    assert rc == 2 and f"bench wbc --number {wbc.WARMUP}: allowed: {wbc.MIN_STEPS} or more" in err, err
    rc = main(["bench", "wbc", "humanoid", "--number", str(wbc.MIN_STEPS), "--repeat", "1"])
    out = capsys.readouterr().out
    assert rc == 0 and "| humanoid | 58 / 18 / 96 |" in out
