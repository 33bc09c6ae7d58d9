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
