"""The failure-loop benchmark (``python -m ftqp.bench.failure_loop``) measures honestly: every
run's physics is replayed with ``mj_step`` alone, as many steps as the run took, and the compiled
modes give the Python loop's rows."""

from __future__ import annotations

from ftqp.bench import failure_loop as fl


def test_sweep_replays_each_runs_steps():
    fl._set("compiled")
    try:
        res = fl._sweep(fl._setups("fig6", ("minimum_norm",)), "q2", 2, True)
    finally:
        fl._set("compiled")
    assert len(res["rows"]) == len(res["walls"]) == len(res["steps"]) == 2
    assert sum(res["steps"]) == sum(res["n"]) and res["n"][1] > res["n"][0] > 0
    assert 0 < res["replay"] and 0 < res["wall"] == sum(res["walls"])
    assert all(r["end_reason"] == "periodic" for r in res["rows"])


def test_modes_give_the_python_loops_rows():
    out = fl.bench_case("fig6", "q2", 1, ("qp",), modes=("python", "compiled"), repeat=1)
    assert out["compiled"]["rows_equal_to_python"] and out["compiled"]["runs"] == 1
    assert out["python"]["ratio_wall_to_mj_step"] > out["compiled"]["ratio_wall_to_mj_step"] > 0
    assert all(m.ENABLED for m in fl.SWITCHES)


def test_torque_replay_follows_the_runs_motion():
    """An acceleration-level run's replay puts its recorded τ back period by period: mj_step alone
    then goes where the run went (the time measured is that motion's physics, not a held torque's)."""
    import numpy as np

    from ftqp.experiment.loop import Run

    ((_, setup),) = fl._setups("humanoid_reach_physics", ("qp",), horizon=0.05)
    run = Run(setup, ())
    start = run.plant.snapshot()
    run.run_to(0.03)
    k, rows = round(run.plant.time / run.h), run.rec.rows
    replay = fl._Replay(run.plant)
    assert replay(start, k, run.rec.tau[:rows].copy(), run.plant.ratio) > 0
    np.testing.assert_allclose(replay.data.qpos, run.plant.data.qpos, rtol=0, atol=1e-9)
    held = fl._Replay(run.plant)  # the servo plant's way (the torque at the start held) goes elsewhere
    held(start, k)
    assert np.abs(held.data.qpos - run.plant.data.qpos).max() > 1e-6


def test_a_bad_config_name_is_refused_before_anything_runs(capsys):
    assert fl.main(["--accel", "nosuch", "--times", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: nosuch: run config file does not exist") and "shipped: " in err


def test_bad_counts_and_joints_are_refused_before_anything_runs(capsys):
    import pytest

    for opt in ("--times", "--repeat", "--wb-times", "--accel-times"):
        with pytest.raises(SystemExit) as exc:
            fl.main([opt, "0"])
        assert exc.value.code == 2
        assert f"argument {opt}: allowed: an integer >= 1, got '0'" in capsys.readouterr().err
    assert fl.main(["--accel-joint", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith("error: humanoid_reach_physics: unknown joint 'nosuch'; joints: ") and "right_elbow_joint" in err
    )
