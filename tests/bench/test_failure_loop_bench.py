"""The failure-loop benchmark (``python -m ftqp.bench.failure_loop``) measures honestly: every
run's physics is replayed with ``mj_step`` alone, as many steps as the run took, and the compiled
modes give the Python loop's rows."""

from __future__ import annotations

from ftqp.bench import failure_loop as fl
from ftqp.control import fused
from ftqp.experiment.loop import settle
from ftqp.sim import hold


def test_sweep_replays_each_runs_steps():
    fl._set("compiled")
    try:
        res = fl._sweep(fl._setups("fig6", ("minimum_norm",)), "q2", 2, True)
    finally:
        settle.ENABLED = hold.ENABLED = fused.ENABLED = True
    assert len(res["rows"]) == len(res["walls"]) == len(res["steps"]) == 2
    assert sum(res["steps"]) == sum(res["n"]) and res["n"][1] > res["n"][0] > 0
    assert 0 < res["replay"] and 0 < res["wall"] == sum(res["walls"])
    assert all(r["end_reason"] == "periodic" for r in res["rows"])


def test_modes_give_the_python_loops_rows():
    out = fl.bench_case("fig6", "q2", 1, ("qp",), modes=("python", "compiled"), repeat=1)
    assert out["compiled"]["rows_equal_to_python"] and out["compiled"]["runs"] == 1
    assert out["python"]["ratio_wall_to_mj_step"] > out["compiled"]["ratio_wall_to_mj_step"] > 0
    assert settle.ENABLED and hold.ENABLED and fused.ENABLED
