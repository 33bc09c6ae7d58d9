"""CLI review fixes (fresh non-editable install): optional imports, --out checks, figure paths,
help texts, interrupts, ftqp failure/measure messages. Each test fails without its fix."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import ftqp.cli.main as cli


def test_bench_measures_without_pinocchio_says_how_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pinocchio", None)  # import pinocchio -> ImportError
    monkeypatch.delitem(sys.modules, "ftqp.integrations.pinocchio", raising=False)
    assert cli.main(["bench", "measures", "--repeat", "1", "--number", "1"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "bench measures needs Pinocchio (the reference): pip install 'ftqp[test]'" in err
    assert "internal error" not in err


def test_bench_gdof_without_pinocchio_is_an_input_error(monkeypatch):

    from ftqp.bench import gdof
    from ftqp.errors import InputError

    monkeypatch.setitem(sys.modules, "pinocchio", None)
    with pytest.raises(InputError, match="bench gdof needs Pinocchio"):
        gdof.bench_gdof((8,), repeat=1, number=1)


@pytest.mark.parametrize("which", ["measures", "step", "physics", "compare"])
def test_bench_out_that_is_a_file_is_refused_before_running(which, tmp_path, monkeypatch, capsys):
    from ftqp.bench import compare, measures, physics, step

    def never(*a, **k):
        raise AssertionError("the benchmark ran although --out is a file")

    for mod, name in ((measures, "bench_measures"), (step, "bench_step"), (physics, "bench_physics")):
        monkeypatch.setattr(mod, name, never)
    monkeypatch.setattr(compare, "bench_compare", never)
    out = tmp_path / "taken"
    out.write_text("x")
    targets = ["configs/fig5.yaml"] if which == "compare" else []
    assert cli.main(["bench", which, *targets, "--out", str(out)]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert f"output folder {out} exists and is a file, not a folder" in err


def test_figure_out_without_suffix_prints_the_file_written(tmp_path, capsys):
    out = tmp_path / "fig4"
    assert cli.main(["figure", "fig4", "--out", str(out)]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert (tmp_path / "fig4.png").is_file() and not out.exists()
    assert f"wrote {out}.png" in text


@pytest.mark.parametrize("name", ["fig4", "fig10"])
def test_figure_out_that_is_a_folder_is_refused(name, tmp_path, capsys):
    assert cli.main(["figure", name, "--out", str(tmp_path), "--results", str(tmp_path / "r")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert f"--out {tmp_path} is a folder; give an image file" in err
    assert not (tmp_path / "r").exists()  # refused before any run was made


@pytest.mark.parametrize("command", ["run", "render", "failure-sweep"])
def test_no_progress_help_says_what_is_printed_without_it(command):
    import argparse

    (sub,) = [a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    (action,) = [a for a in sub.choices[command]._actions if "--no-progress" in a.option_strings]
    assert "not a terminal" not in action.help  # it is not off then: lines are printed
    assert ("every 10 %" if command != "failure-sweep" else "one line per failure run") in action.help % {}


def test_interrupt_before_the_first_step_prints_a_line_and_a_failed_verdict(tmp_path, monkeypatch, capsys):
    from ftqp.experiment import run as runmod

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(runmod, "run", interrupted)
    out = tmp_path / "r"
    assert cli.main(["run", "fig5", "--out", str(out), "--no-progress"]) == 130
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert err.endswith("\n")
    assert lines[0].strip() == "interrupted before any step was computed"
    assert "verdict: failed" in lines
    assert any(line.strip().startswith("- interrupted before the first step") for line in lines)


def test_failure_at_q_has_no_time_and_path_columns(capsys):
    assert cli.main(["failure", "planar3", "--q", "0.3,0.2,0.1", "--joint", "q2"]) == 0
    out = capsys.readouterr().out
    assert "joint" in out and "a_i (22)" in out
    assert "t (s)" not in out and "x (m)" not in out and "nan" not in out


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["failure", "planar3", "--run", "/nonexist"], "give either ROBOT with --q or --run DIR, not both"),
        (["failure", "--run", "/nonexist"], "--run /nonexist: no such folder"),
        (["measure", "planar3", "--q", "0,0,0", "--compiler", "foo=1"], "--compiler applies to URDF robots only"),
    ],
)
def test_failure_and_measure_messages_name_the_argument(argv, said, capsys):
    assert cli.main(argv) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert said in err
    assert "field 'compiler'" not in err


def test_figure10_refuses_a_run_folder_as_results(tmp_path, capsys):
    from ftqp.files.outdir import run_folder

    runs = tmp_path / "fig5"
    with run_folder(runs) as stage:  # an output folder, as ftqp run makes it (with its marker)
        (stage / "summary.json").write_text("{}")
    assert cli.main(["figure", "fig10", "--results", str(runs), "--out", str(tmp_path / "f.png")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert f"--results {runs} is an output folder of ftqp" in err
    assert sorted(p.name for p in runs.iterdir()) == [".ftqp", "summary.json"]  # no runs written inside


def test_step_breakdown_warms_up_and_clamps_a_negative_other(monkeypatch):
    from ftqp.bench import step as bs

    seen = set()

    def fake_time_calls(fn, args, number):  # a first (cold) call is slow, later ones 5 µs each
        cold = fn not in seen
        seen.add(fn)
        return 400.0 if cold else 5.0

    monkeypatch.setattr(bs, "time_calls", fake_time_calls)
    prob = bs.StepProblem(bs.shipped_robots(("configs/robots/panda.xml",))[0], weights="identity", states=3)
    b = bs.step_breakdown(prob, "daqp", repeat=1, number=1)
    us = b["us"]
    assert us["bare daqp.solve (prebuilt arrays)"] == 5.0  # the cold call was not timed
    assert us["step (whole)"] == 5.0
    assert us["other (step − build − solve − check)"] == 0.0 and b["other_raw_us"] == -10.0
    md = bs.format_markdown(
        {"machine": bs.machine_info(["daqp"]), "settings": {}, "results": [], "breakdown": {"panda": b}}
    )
    assert "| other (step − build − solve − check) | 0.00 |" in md
    assert "'other' is -10.00 µs before clamping at 0" in md


def _small_qp(seed: int):
    from ftqp.control.qp import StepQP

    rng = np.random.default_rng(seed)
    qp = StepQP.empty(5, 2)
    M = rng.standard_normal((5, 5))
    qp.H[:] = M @ M.T + np.eye(5)
    qp.c[:] = rng.standard_normal(5)
    qp.A[:] = rng.standard_normal((2, 5))
    qp.b[:] = 0.1 * rng.standard_normal(2)
    qp.lb[:], qp.ub[:] = -10.0, 10.0
    return qp


def test_daqp_backend_hands_on_daqps_array_without_a_copy():
    from ftqp.solvers.daqp import DaqpBackend

    backend = DaqpBackend(5, 2)
    real, got = backend._solve, []

    def spy(*a, **k):
        out = real(*a, **k)
        got.append(out[0])
        return out

    backend._solve = spy
    x = backend.solve(_small_qp(0))
    assert x.dtype == np.float64 and x.shape == (5,)
    assert np.shares_memory(x, got[0])  # no second copy of the solution


def test_daqp_backend_results_stay_valid_across_solves():
    from ftqp.solvers.daqp import DaqpBackend

    backend = DaqpBackend(5, 2)
    first = backend.solve(_small_qp(1))
    kept = first.copy()
    later = [backend.solve(_small_qp(k)) for k in range(2, 30)]
    assert np.array_equal(first, kept)  # not a buffer the next solve overwrites
    assert not any(np.shares_memory(first, y) for y in later)
