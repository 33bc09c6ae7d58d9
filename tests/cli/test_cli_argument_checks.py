"""The CLI checks its arguments (figure --target, bench --repeat/--number) with one-line errors, and
the shipped robots are found by name from any working directory."""

from __future__ import annotations

import pytest

from ftqp.bench import measures as bench_measures_module
from ftqp.bench import step as bench_step_module
from ftqp.bench.measures import bench_measures, shipped_robots
from ftqp.cli.main import main
from ftqp.errors import ConfigError, InputError
from tests.conftest import PANDA, ROOT

# -- CLI input checks and the shipped robots ------------------------------------------------------------


@pytest.mark.parametrize("target", ["0.6", "0.6,-1.9,0.1", ","])
def test_cli_figure_target_needs_two_numbers(capsys, target):
    assert main(["figure", "fig4", "--target", target, "--out", "/nonexistent/x.png"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "--target needs two numbers x,y" in err and "internal" not in err


@pytest.mark.parametrize("flag, value", [("--repeat", "0"), ("--number", "0"), ("--repeat", "-3"), ("--number", "x")])
def test_cli_bench_counts_must_be_positive(capsys, flag, value):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "measures", f"{flag}={value}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and "must be a positive integer" in err


def test_bench_measures_rejects_zero_repeat():
    with pytest.raises(InputError, match=">= 1"):
        bench_measures([str(PANDA)], repeat=0)
    with pytest.raises(InputError, match=">= 1"):
        bench_measures([str(PANDA)], number=0)


def test_shipped_robots_from_any_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    names = ("configs/robots/panda.xml", "configs/robots/k1207i.yaml")
    assert shipped_robots(names) == [ROOT / n for n in names]  # not in the cwd: the repository's
    assert [p.name for p in shipped_robots()] == ["k1207i.yaml", "panda.xml"]
    local = tmp_path / "configs" / "robots"
    local.mkdir(parents=True)
    (local / "panda.xml").write_text(PANDA.read_text())
    assert shipped_robots(names) == [tmp_path / names[0], ROOT / names[1]]  # the cwd first
    with pytest.raises(ConfigError) as exc:
        shipped_robots(("configs/robots/nope.xml",))
    msg = str(exc.value)
    assert str(tmp_path / "configs/robots/nope.xml") in msg and str(ROOT / "configs/robots/nope.xml") in msg
    # both benchmarks use it
    assert bench_measures_module.DEFAULT_ROBOTS == ("configs/robots/k1207i.yaml", "configs/robots/panda.xml")
    assert [p.name for p in shipped_robots(bench_step_module.DEFAULT_ROBOTS)] == ["panda.xml", "k1207i.yaml"]


def test_bench_step_default_robots_missing_is_a_config_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench_step_module, "DEFAULT_ROBOTS", ("configs/robots/missing.xml",))
    with pytest.raises(ConfigError, match="default robot not found"):
        bench_step_module.bench_step(None, ["daqp"], repeat=1, number=1)


@pytest.mark.parametrize(
    "argv, flags",
    [
        (["bench", "wholebody", "--horizon", "1"], "--horizon"),
        (["bench", "wholebody", "--rate-cap", "0.5"], "--rate-cap"),
        (["bench", "step", "--scaling"], "--scaling"),
        (["bench", "measures", "--solvers", "daqp"], "--solvers"),
        (["bench", "compare", "configs/fig5.yaml", "--number", "3"], "--number"),
        (["bench", "campaign", "--solvers", "daqp"], "--solvers"),
    ],
)
def test_cli_bench_refuses_options_the_benchmark_does_not_use(capsys, argv, flags):
    """Before, each was accepted and silently had no effect (bench wholebody --horizon 1 timed the
    same steps as without it)."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and f"does not use {flags}" in err and "its options:" in err


def test_cli_bench_targets_may_follow_options(monkeypatch, capsys):
    """``ftqp bench wholebody --number 5 humanoid_reach`` (before: "unrecognized arguments:
    humanoid_reach"); an unknown option is still argparse's error."""
    from ftqp.bench import wholebody as bw

    seen = {}

    def fake(configs, solvers, repeat, number, progress):
        seen.update(configs=configs, repeat=repeat, number=number)
        raise InputError("stop here")

    monkeypatch.setattr(bw, "bench_wholebody", fake)
    assert main(["bench", "wholebody", "--number", "5", "humanoid_reach", "dual_arm_carry"]) == 2
    assert seen == {"configs": ["humanoid_reach", "dual_arm_carry"], "repeat": 7, "number": 5}
    with pytest.raises(SystemExit) as exc:
        main(["bench", "wholebody", "--number", "5", "humanoid_reach", "--bogus"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "unrecognized arguments:" in err and "--bogus" in err
