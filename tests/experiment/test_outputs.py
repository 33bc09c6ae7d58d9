"""Output folders (staging, replace, refuse, lock), strict JSON, progress lines when not a terminal.

Issue 6, section 4 and the progress line of section 7.
"""

from __future__ import annotations

import json
import logging
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp.experiment.run as runmod
import ftqp.files.outdir as outdir
from ftqp.cli.main import main
from ftqp.errors import ConfigError, InputError, OutputBusy
from ftqp.experiment.outputs import columns
from ftqp.experiment.run import run
from ftqp.files import strictjson
from tests.conftest import ROOT
from tests.helpers.runs import patch_step

FIG5 = ROOT / "configs" / "fig5.yaml"
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "300"}
PROGRESS = re.compile(r"^fig5: (\d+)% \((\d+)/1001 steps, \d+\.\d s\)$")


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "ftqp.cli.main", *args]


def strict_load(path: Path):
    """json.load refusing NaN / Infinity (parse_constant raises)."""

    def refuse(word):
        raise AssertionError(f"{path} is not strict JSON: {word}")

    return json.loads(path.read_text(), parse_constant=refuse)


def one_line(text: str) -> str:
    return " ".join(text.split())


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if ".staging-" in p.name or ".old-" in p.name)


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


# -- staging, replace, refuse -------------------------------------------------------------------------


def test_rerun_replaces_an_ftqp_folder_completely(tmp_path):
    out = tmp_path / "fig5"
    s1 = run(FIG5, out, horizon=0.1, progress=False, plots=True)
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "criterion.png" in pngs and "snapshots.png" in pngs
    assert outdir.made_by_ftqp(out) and strict_load(out / outdir.MARKER)["kind"] == "run"
    assert Path(s1["files"]["criterion_plot"]) == out / "criterion.png"  # the final place, not the staging one
    (out / "notes.txt").write_text("mine\n")  # anything in an ftqp folder goes with it
    s2 = run(FIG5, out, horizon=0.05, progress=False, plots=False)
    assert sorted(p.name for p in out.iterdir()) == [outdir.MARKER, "summary.json", "trajectory.csv"]
    assert s2["steps"] == 6 and strict_load(out / "summary.json")["steps"] == 6
    assert s2["out"] == str(out) and s2["files"]["trajectory"] == str(out / "trajectory.csv")
    assert leftovers(tmp_path) == [] and not (tmp_path / "fig5.lock").exists()


def test_foreign_folder_refused_before_anything_runs(tmp_path, monkeypatch, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("keep me\n")
    monkeypatch.setattr(runmod, "build", lambda c: pytest.fail("computed before the folder was checked"))
    with pytest.raises(InputError, match="not empty and was not made by ftqp") as ei:
        run(FIG5, out, progress=False)
    assert str(out) in str(ei.value)
    assert main(["run", str(FIG5), "--out", str(out), "--no-progress"]) == 2
    err = one_line(capsys.readouterr().err)
    assert str(out) in err and "not made by ftqp" in err and "Traceback" not in err
    assert [p.name for p in out.iterdir()] == ["thesis.tex"] and (out / "thesis.tex").read_text() == "keep me\n"
    assert leftovers(tmp_path) == [] and not (tmp_path / "mine.lock").exists()


def test_out_naming_a_file_is_an_input_error(tmp_path, capsys):
    f = tmp_path / "results.txt"
    f.write_text("x\n")
    with pytest.raises(InputError, match="is a file, not a folder"):
        run(FIG5, f, progress=False)
    assert main(["run", str(FIG5), "--out", str(f), "--no-progress"]) == 2
    err = one_line(capsys.readouterr().err)
    assert str(f) in err and "is a file" in err
    assert f.read_text() == "x\n"
    under = tmp_path / "results.txt" / "sub"  # a file in the way of the parents
    with pytest.raises(InputError, match="cannot create the output folder"):
        run(FIG5, under, progress=False)


def test_empty_existing_folder_is_used(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    run(FIG5, out, horizon=0.05, progress=False, plots=False)
    assert (out / "trajectory.csv").exists() and outdir.made_by_ftqp(out)


def test_working_folder_as_out_is_replaced_in_place(tmp_path, monkeypatch):
    """--out . : the working folder cannot be renamed away; its contents are replaced instead."""
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    run(FIG5, ".", horizon=0.1, progress=False, plots=True)
    assert (here / "criterion.png").exists()
    run(FIG5, ".", horizon=0.05, progress=False, plots=False)
    assert Path.cwd() == here.resolve()
    assert sorted(p.name for p in here.iterdir()) == [outdir.MARKER, "summary.json", "trajectory.csv"]
    assert leftovers(tmp_path) == []


def test_folder_from_before_markers_is_replaced(tmp_path):
    """A run folder written before folders were marked (CSV, summary naming ftqp, PNGs) is ftqp's."""
    out = tmp_path / "old"
    out.mkdir()
    (out / "trajectory.csv").write_text("t\n0\n")
    (out / "summary.json").write_text(json.dumps({"versions": {"ftqp": "0.0.9"}, "x": float("nan")}))
    (out / "criterion.png").write_bytes(b"\x89PNG")
    run(FIG5, out, horizon=0.05, progress=False, plots=False)
    assert not (out / "criterion.png").exists() and outdir.made_by_ftqp(out)
    other = tmp_path / "other"
    other.mkdir()
    (other / "summary.json").write_text(json.dumps({"versions": {"numpy": "2"}}))
    with pytest.raises(InputError, match="not made by ftqp"):
        run(FIG5, other, progress=False)


def test_interrupted_rerun_moves_partial_results_into_place(tmp_path, monkeypatch, capsys):
    out = tmp_path / "fig5"
    run(FIG5, out, horizon=0.1, progress=False, plots=True)
    assert (out / "criterion.png").exists()
    patch_step(monkeypatch, 1, KeyboardInterrupt())  # one row: no plots this time
    rc = main(["run", str(FIG5), "--out", str(out), "--no-progress"])
    assert rc == 130
    err = one_line(capsys.readouterr().err)
    assert "interrupted" in err and f"{out}/" in err and "completed false" in err
    s = strict_load(out / "summary.json")
    assert s["completed"] is False and "KeyboardInterrupt" in s["reason"] and s["steps"] == 1
    assert s["out"] == str(out)
    assert not (out / "criterion.png").exists(), "a file of the previous run survived"
    assert len((out / "trajectory.csv").read_text().splitlines()) == 1 + 1
    assert outdir.made_by_ftqp(out) and leftovers(tmp_path) == [] and not (tmp_path / "fig5.lock").exists()


def test_failed_run_says_where_its_partial_results_are(tmp_path, monkeypatch, capsys):
    from ftqp.errors import RunFailed

    out = tmp_path / "fig5"
    patch_step(monkeypatch, 3, RunFailed("solver exploded"))
    with pytest.raises(RunFailed) as ei:
        run(FIG5, out, progress=False)
    assert ei.value.partial_results == out
    assert strict_load(out / "summary.json")["completed"] is False
    assert main(["run", str(FIG5), "--out", str(out), "--no-progress"]) == 1  # a failed run
    err = one_line(capsys.readouterr().err)
    assert "stopped early" in err and f"{out}/" in err and "solver exploded" in err
    assert "completed false" in err and "verdict: failed" in err


def test_failure_before_anything_is_written_keeps_the_previous_results(tmp_path, monkeypatch):
    out = tmp_path / "fig5"
    run(FIG5, out, horizon=0.05, progress=False, plots=False)
    before = (out / "summary.json").read_text()

    def broken(config, *args, **kw):
        raise ConfigError("no such robot", file="x.yaml", field="robot")

    monkeypatch.setattr(runmod, "build", broken)
    with pytest.raises(ConfigError) as ei:
        run(FIG5, out, progress=False)
    assert not hasattr(ei.value, "partial_results")
    assert (out / "summary.json").read_text() == before
    assert leftovers(tmp_path) == [] and not (tmp_path / "fig5.lock").exists()


def test_leftovers_of_a_killed_run_are_removed(tmp_path):
    out = tmp_path / "fig5"
    for name in (".fig5.staging-999999", ".fig5.old-999999"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "trajectory.csv").write_text("t\n")
    (tmp_path / ".other.staging-1").mkdir()  # another folder's: not touched
    run(FIG5, out, horizon=0.05, progress=False, plots=False)
    assert leftovers(tmp_path) == [".other.staging-1"]


# -- the lock -----------------------------------------------------------------------------------------


@pytest.fixture(params=["flock", "exclusive-create"])
def lock_kind(request, monkeypatch):
    if request.param == "exclusive-create":
        monkeypatch.setattr(outdir, "fcntl", None)
    elif outdir.fcntl is None:  # pragma: no cover - Windows
        pytest.skip("no fcntl on this platform")
    return request.param


def test_second_writer_in_process_is_refused(tmp_path, lock_kind):
    out = tmp_path / "fig5"
    with outdir.run_folder(out) as stage:
        (stage / "a.txt").write_text("first\n")
        with pytest.raises(OutputBusy) as ei:
            run(FIG5, out, progress=False)
        msg = str(ei.value)
        assert str(out) in msg and f"pid {os.getpid()}" in msg and socket.gethostname() in msg
        assert "started" in msg and str(tmp_path / "fig5.lock") in msg
    assert (out / "a.txt").read_text() == "first\n" and not (tmp_path / "fig5.lock").exists()


def test_lock_released_when_the_body_raises(tmp_path, lock_kind):
    out = tmp_path / "x"
    with pytest.raises(ZeroDivisionError):
        with outdir.run_folder(out):
            raise ZeroDivisionError
    assert not (tmp_path / "x.lock").exists() and leftovers(tmp_path) == [] and not out.exists()
    with outdir.run_folder(out, kind="sweep") as stage:
        (stage / "rows.csv").write_text("a\n")
    assert strict_load(out / outdir.MARKER)["kind"] == "sweep"


def test_interrupt_just_after_the_staging_folder_is_made_leaves_nothing(tmp_path, lock_kind, monkeypatch):
    """Ctrl-C / SIGTERM landing between the staging folder's mkdir and the body (the window a
    signal sent right after the lock appears can hit): no staging folder left, the lock released."""
    real = Path.mkdir

    def mkdir_then_interrupted(self, *args, **kw):
        real(self, *args, **kw)
        if ".staging-" in self.name:
            raise KeyboardInterrupt

    monkeypatch.setattr(Path, "mkdir", mkdir_then_interrupted)
    out = tmp_path / "fig5"
    with pytest.raises(KeyboardInterrupt) as ei:
        with outdir.run_folder(out):
            pytest.fail("the body must not run")
    assert not hasattr(ei.value, "partial_results")
    assert leftovers(tmp_path) == [] and not (tmp_path / "fig5.lock").exists() and not out.exists()


def test_staging_folder_that_cannot_be_made_is_not_touched(tmp_path, lock_kind, monkeypatch):
    out = tmp_path / "fig5"
    monkeypatch.setattr(os, "getpid", lambda: 4242)
    theirs = tmp_path / ".fig5.staging-4242"  # cannot be made: a file is in its place
    theirs.write_text("not a folder\n")
    monkeypatch.setattr(outdir, "_leftovers", lambda target: [])
    with pytest.raises(InputError, match="cannot create a staging folder"):
        with outdir.run_folder(out):
            pytest.fail("the body must not run")
    assert theirs.read_text() == "not a folder\n" and not out.exists() and not (tmp_path / "fig5.lock").exists()


def test_stale_lock_of_a_dead_process_is_taken_over(tmp_path, lock_kind, caplog):
    pid = dead_pid()
    lock = tmp_path / "fig5.lock"
    lock.write_text(json.dumps({"pid": pid, "host": socket.gethostname(), "started": "2026-01-01 00:00:00 UTC"}))
    with caplog.at_level(logging.WARNING, logger="ftqp.files.outdir"):
        s = run(FIG5, tmp_path / "fig5", horizon=0.05, progress=False, plots=False)
    assert s["completed"] is True
    warned = " ".join(r.getMessage() for r in caplog.records)
    assert "taking over" in warned and f"pid {pid}" in warned and "no longer running" in warned
    assert not lock.exists()


def test_fallback_lock_of_a_live_process_is_respected(tmp_path, monkeypatch):
    """Without flock, a lock whose process is alive on this host holds (here: the test's parent)."""
    monkeypatch.setattr(outdir, "fcntl", None)
    lock = tmp_path / "fig5.lock"
    lock.write_text(json.dumps({"pid": os.getppid(), "host": socket.gethostname(), "started": "then"}))
    with pytest.raises(OutputBusy, match=f"pid {os.getppid()} on"):
        run(FIG5, tmp_path / "fig5", progress=False)
    assert lock.exists()  # not ours to remove


@pytest.mark.skipif(not hasattr(signal, "SIGSTOP"), reason="needs SIGSTOP/SIGCONT (POSIX)")
def test_two_real_runs_into_one_folder(tmp_path):
    """The first run holds the lock (paused with SIGSTOP, so no timing matters); the second exits
    with status 2 naming the folder and the first run; the first then completes with a valid CSV."""
    out = tmp_path / "fig5"
    lock = tmp_path / "fig5.lock"
    args = cli("run", str(FIG5), "--out", str(out), "--no-progress")
    first = subprocess.Popen(args, env=ENV, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300  # a bound for a loaded machine, not a measurement
        while True:
            assert first.poll() is None, f"the first run ended before its lock was seen: {first.communicate()}"
            info = outdir._read_info(lock)
            if info is not None and info["pid"] == first.pid:
                break
            assert time.monotonic() < deadline, "the first run never took its lock"
            time.sleep(0.05)
        os.kill(first.pid, signal.SIGSTOP)
        try:
            second = subprocess.run(args, env=ENV, cwd=tmp_path, capture_output=True, text=True, timeout=300)
        finally:
            os.kill(first.pid, signal.SIGCONT)
        _, err1 = first.communicate(timeout=600)
    finally:
        if first.poll() is None:
            first.kill()
    err = one_line(second.stderr)
    assert second.returncode == 2, second.stderr
    assert str(out) in err and f"pid {first.pid}" in err and "started" in err and "in use" in err
    assert "Traceback" not in second.stderr
    assert first.returncode == 0, err1
    assert "% (" not in err1, "--no-progress printed progress lines"
    rows = (out / "trajectory.csv").read_text().splitlines()
    header = rows[0].split(",")
    s = strict_load(out / "summary.json")
    from ftqp.experiment.build import build

    assert header == columns(build(s["config"])) and len(rows) == 1 + 1001 and s["completed"] is True
    data = np.array([r.split(",") for r in rows[1:]], dtype=float)
    np.testing.assert_allclose(data[:, 0], np.arange(1001) * 0.01, atol=1e-9)
    assert not lock.exists() and leftovers(tmp_path) == []


@pytest.mark.skipif(not hasattr(signal, "SIGSTOP"), reason="needs SIGSTOP/SIGCONT (POSIX)")
def test_sigterm_ends_a_run_like_ctrl_c(tmp_path):
    """SIGTERM from another process (a batch system's time limit) as soon as the run holds its lock:
    exit 143, the lock released, no staging folder left. Where the signal lands in the run's setup
    depends on the machine's load; every place from the lock on is covered (the window right after
    the staging folder is made: :func:`test_interrupt_just_after_the_staging_folder_is_made_leaves_nothing`;
    mid-run, deterministically: :func:`test_sigterm_mid_run_keeps_the_steps_so_far`)."""
    out = tmp_path / "fig5"
    lock = tmp_path / "fig5.lock"
    args = cli("run", str(FIG5), "--out", str(out), "--no-progress")
    p = subprocess.Popen(args, env=ENV, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while (info := outdir._read_info(lock)) is None or info["pid"] != p.pid:
            assert p.poll() is None and time.monotonic() < deadline, p.communicate()
            time.sleep(0.05)
        os.kill(p.pid, signal.SIGSTOP)  # hold it just after it took the lock: SIGTERM lands during the run
        os.kill(p.pid, signal.SIGTERM)
        os.kill(p.pid, signal.SIGCONT)
        _, err = p.communicate(timeout=600)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 143, err
    assert "terminated (SIGTERM)" in err and "Traceback" not in err
    assert not lock.exists() and leftovers(tmp_path) == []
    assert not out.exists() or outdir.made_by_ftqp(out)


#: ``ftqp run`` in a child that sends itself SIGTERM when the controller reaches step 50: the
#: signal lands mid-run at a point fixed by the run, not by the machine's load
_SELF_TERM = """
import os, signal, sys
import ftqp.experiment.run as runmod
from ftqp.cli.main import main

real = runmod.build


def build(config, *args, **kw):
    setup = real(config, *args, **kw)
    inner, calls = setup.controller.step, [0]

    def step(q, t, *args, **kw):
        calls[0] += 1
        if calls[0] == 50:
            os.kill(os.getpid(), signal.SIGTERM)
        return inner(q, t, *args, **kw)

    setup.controller.step = step
    return setup


runmod.build = build
sys.exit(main(sys.argv[1:]))
"""


def test_sigterm_mid_run_keeps_the_steps_so_far(tmp_path):
    """SIGTERM while stepping: exit 143, the steps so far in place (completed false), the lock
    released, no staging folder left, no traceback."""
    out = tmp_path / "fig5"
    args = [sys.executable, "-c", _SELF_TERM, "run", str(FIG5), "--out", str(out), "--no-progress"]
    p = subprocess.run(args, env=ENV, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert p.returncode == 143, p.stderr
    assert "terminated (SIGTERM)" in p.stderr and "completed false" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "fig5.lock").exists() and leftovers(tmp_path) == [] and outdir.made_by_ftqp(out)
    s = strict_load(out / "summary.json")
    assert s["completed"] is False and 0 < s["steps"] < 1001


# -- strict JSON --------------------------------------------------------------------------------------


def test_zero_criterion_summary_is_strict_json(tmp_path):
    """W = 0 makes f ≡ 0: nothing to normalise by. The summary says null, and why."""
    raw = yaml.safe_load(FIG5.read_text())
    raw["robot"] = str(ROOT / "configs" / "robots" / "planar3.yaml")
    raw["task"] = str(ROOT / "tasks" / "horizontal_line.yaml")
    raw["measure"] = {"kind": "torque", "weights": {"diag": [0, 0, 0]}}
    cfg = tmp_path / "zero.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    s = run(cfg, tmp_path / "zero", horizon=0.1, progress=False, plots=True)
    on_disk = strict_load(tmp_path / "zero" / "summary.json")
    why = "criterion identically zero: not normalised"
    for key in ("criterion_global_max", "worst_normalized_criterion", "mean_normalized_criterion"):
        assert on_disk[key] is None and on_disk["nulls"][key] == why and s[key] is None
    assert on_disk == json.loads(json.dumps(s))  # run() returns what it wrote
    assert "plot_error" not in on_disk and (tmp_path / "zero" / "criterion.png").exists()


def test_ordinary_summary_has_no_nulls(tmp_path):
    s = run(FIG5, tmp_path / "r", horizon=0.05, progress=False, plots=False)
    assert s["nulls"] == {} and strict_load(tmp_path / "r" / "summary.json")["criterion_global_max"] > 0


def test_strictjson_clean_paths_and_reasons():
    obj = {
        "a": float("nan"),
        "b": {"c": [1.0, np.inf, np.float32(2.5)], "d": np.array([[0.0, -np.inf]])},
        "e": (np.int64(3), np.bool_(True), Path("x/y")),
    }
    out, nulls = strictjson.clean(obj, {"b.d": "no bound"})
    assert out == {"a": None, "b": {"c": [1.0, None, 2.5], "d": [[0.0, None]]}, "e": [3, True, "x/y"]}
    assert nulls == {"a": "not a finite number (nan)", "b.c[1]": "not a finite number (inf)", "b.d[0][1]": "no bound"}
    text = strictjson.dumps(obj, reasons={"a": "why"})
    back = strictjson.loads(text)
    assert back["nulls"]["a"] == "why" and back["b"]["c"][1] is None
    with pytest.raises(ValueError, match="NaN"):
        strictjson.loads('{"x": NaN}')
    with pytest.raises(TypeError):
        strictjson.dumps({"x": object()})


def test_bench_json_is_strict(tmp_path):
    from ftqp.bench import compare as bc
    from ftqp.bench import measures as bm

    result = {"benchmark": "measures", "ratio": float("nan"), "rows": [{"us": np.float64(np.inf)}]}
    _, js = bm.write(result, "text", tmp_path)
    back = strict_load(js)
    assert back["ratio"] is None and set(back["nulls"]) == {"ratio", "rows[0].us"}

    def fake_run(config, out, **kw):
        return {"completed": True, "worst_normalized_criterion": float("nan"), "steps": 3}

    res = bc.bench_compare([FIG5], ["qp"], ["daqp"], out_dir=tmp_path / "cmp", progress=False, runner=fake_run)
    strict_load(Path(res["files"]["json"]))


def test_every_json_writer_in_ftqp_is_strict():
    """Each json.dump(s) call in the package says allow_nan=False, or goes through ftqp.files.strictjson."""
    loose = []
    for f in sorted((ROOT / "ftqp").rglob("*.py")):
        if f.name == "strictjson.py":
            continue
        for m in re.finditer(r"\bjson\.dumps?\(", src := f.read_text()):
            depth, i = 1, m.end()
            while depth and i < len(src):
                depth += {"(": 1, ")": -1}.get(src[i], 0)
                i += 1
            if "allow_nan=False" not in src[m.end() : i]:
                loose.append(f"{f.relative_to(ROOT)}:{src.count(chr(10), 0, m.start()) + 1}")
    assert loose == [], f"JSON written without allow_nan=False: {loose}"


def test_cli_measure_json_is_strict(capsys):
    assert main(["measure", str(ROOT / "configs/robots/planar3.yaml"), "--q", "0.3,0.2,-0.5", "--json"]) == 0
    out = capsys.readouterr().out
    assert strictjson.loads(out)["robot"]


# -- progress lines -----------------------------------------------------------------------------------


def test_progress_lines_when_stderr_is_not_a_terminal(tmp_path):
    p = subprocess.run(
        cli("run", str(FIG5), "--out", str(tmp_path / "fig5")), env=ENV, capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, p.stderr
    lines = [m for m in (PROGRESS.match(line) for line in p.stderr.splitlines()) if m]
    assert 9 <= len(lines) <= 11, p.stderr
    pct = [int(m.group(1)) for m in lines]
    assert pct == sorted(pct) and pct[-1] == 100 and int(lines[-1].group(2)) == 1001
    assert all(abs(int(m.group(1)) - 10 * (i + 1)) <= 1 for i, m in enumerate(lines))


def test_no_progress_lines_with_progress_off(tmp_path, capsys):
    run(FIG5, tmp_path / "a", horizon=0.3, progress=False, plots=False)
    assert capsys.readouterr().err == ""
    run(FIG5, tmp_path / "b", horizon=0.3, progress=True, plots=False)  # capsys: not a terminal
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 10 and err[-1].startswith("fig5: 100% (31/31 steps, ")


def test_sigterm_inside_a_ctypes_callback_is_recorded_not_printed(monkeypatch):
    """SIGTERM landing inside a ctypes callback (numba loading its cache calls back into Python):
    the handler's exception cannot propagate there; ftqp records it (the run then ends as
    terminated, exit 143) and prints no traceback for it, while other unraisable errors still print."""
    import ctypes

    from ftqp.cli.main import _sigterm_as_interrupt

    @ctypes.CFUNCTYPE(None)
    def callback():
        os.kill(os.getpid(), signal.SIGTERM)  # the handler raises here, inside the callback

    @ctypes.CFUNCTYPE(None)
    def broken():
        raise ValueError("an unrelated error in a callback")

    seen = []  # what reaches the hook in place before (Python's default prints a traceback)
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(type(u.exc_value).__name__))
    before = signal.getsignal(signal.SIGTERM)
    with _sigterm_as_interrupt() as got:
        callback()
        broken()
    assert got == [signal.SIGTERM]
    assert seen == ["ValueError"]  # the lost _Terminated is not passed on; other errors are
    assert signal.getsignal(signal.SIGTERM) == before and sys.unraisablehook.__name__ == "<lambda>"
