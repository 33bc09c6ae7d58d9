"""ftqp.sim.failure: the simulated failure agrees with the measures; the CLI samples a run."""

from __future__ import annotations

import numpy as np
import pytest

import ftqp
from ftqp.cli.main import main
from ftqp.experiment.run import run
from ftqp.sim.failure import simulate_failure
from tests.conftest import PLANAR, ROOT


@pytest.fixture(scope="module")
def planar():
    return ftqp.load_robot(PLANAR)


@pytest.mark.parametrize("q", [[0.0, 0.0, 0.0], [0.3, 0.2, -0.5], [-1.2, 0.4, 0.3]])
def test_simulated_failure_matches_the_measures(planar, q):
    jw = ftqp.jointwise(planar, q)
    for i in range(3):
        res = simulate_failure(planar, q, i)
        assert res.settled
        assert res.first_acceleration == pytest.approx(jw.a[i], rel=1e-6)
        assert res.displacement == pytest.approx(jw.swing[i], abs=1e-3)
        assert res.ee_displacement > 0.1


def test_extended_arm_end_effector_falls_by_the_chord(planar):
    """Fully extended, joint 1 fails: the 3 m arm swings down by π/2, the hand moves 3·√2 m."""
    res = simulate_failure(planar, [0.0, 0.0, 0.0], "q1")
    assert res.displacement == pytest.approx(-np.pi / 2, abs=1e-3)
    assert res.ee_displacement == pytest.approx(3 * np.sqrt(2), abs=3e-3)


def test_bad_joint(planar):
    with pytest.raises(ftqp.InputError, match="unknown joint 'q7'"):
        simulate_failure(planar, [0, 0, 0], "q7")


def test_cli_failure_at_q_and_along_a_run(tmp_path, capsys):
    assert main(["failure", str(PLANAR), "--q", "0,0,0", "--joint", "q3"]) == 0
    out = capsys.readouterr().out
    assert "largest end-effector displacement after a failure: 1.414" in out
    run(ROOT / "configs/fig6.yaml", tmp_path / "fig6", horizon=0.2, progress=False, plots=False)
    assert main(["failure", "--run", str(tmp_path / "fig6"), "--joint", "q2", "--samples", "3"]) == 0
    assert "largest end-effector displacement" in capsys.readouterr().out
    assert main(["failure"]) == 2
    assert "give either ROBOT with --q or --run DIR" in capsys.readouterr().err
