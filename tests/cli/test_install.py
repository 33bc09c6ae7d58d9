"""Installing and first use: numba's cache stays out of the package (issue 6 §1), ftqp runs from a
read-only site-packages, shipped configs and robots work by name from any folder, and the wheel
carries configs/ and tasks/."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import ftqp
from ftqp import _numba_cache
from ftqp.cli.main import main
from ftqp.files import shipped
from tests.conftest import ROOT

NUMBA_SUFFIXES = (".nbi", ".nbc")


def _env(**extra: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # so "nothing written into the package" is checkable
    for k, v in extra.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    return env


def _files(folder: Path) -> dict[str, tuple[int, int] | None]:
    """Every path under `folder`; size and mtime of the files (a folder's mtime changes when the
    probe below tries a write, so folders are compared by name only)."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) if p.is_file() else None
        for p in folder.rglob("*")
    }


def _numba_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.suffix in NUMBA_SUFFIXES]


def _copy_package(dest: Path) -> Path:
    """A copy of the ftqp package (no caches) in `dest`, as site-packages would hold it."""
    shutil.copytree(ROOT / "ftqp", dest / "ftqp", ignore=shutil.ignore_patterns("__pycache__", "_shipped"))
    return dest


# a jointwise call in a fresh interpreter: prints where ftqp and the cache are, g, and whether the
# package folder can be written to
PROBE = """
import json, os, sys
from pathlib import Path
import numpy as np, ftqp
robot = ftqp.load_robot(sys.argv[1])
g = ftqp.jointwise(robot, np.array([0.3, 0.2, -0.5])).g
pkg = Path(ftqp.__file__).parent
try:
    (pkg / "probe.tmp").write_text("x")
    (pkg / "probe.tmp").unlink()
    writable = True
except OSError:
    writable = False
print(json.dumps({"file": ftqp.__file__, "cache": os.environ.get("NUMBA_CACHE_DIR"), "g": g.tolist(),
                  "writable": writable}))
"""


def _probe(site: Path, cwd: Path, env: dict[str, str], read_only: bool = False) -> dict:
    argv = [sys.executable, "-c", PROBE, str(ROOT / "configs/robots/planar3.yaml")]
    env = {**env, "PYTHONPATH": str(site)}
    if read_only:
        argv = _read_only(site, argv)
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _read_only(folder: Path, argv: list[str]) -> list[str]:
    """`argv` run with `folder` read-only: chmod for a normal user; as root (who writes through
    file modes) a read-only bind mount in a private mount namespace when unshare allows it."""
    for p in [folder, *folder.rglob("*")]:
        p.chmod(p.stat().st_mode & ~0o222)
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return argv
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
    if probe.returncode != 0:
        return argv
    script = 'd=$1; shift; mount --bind "$d" "$d" && mount -o remount,ro,bind "$d" "$d" && exec "$@"'
    return ["unshare", "-m", "sh", "-c", script, "sh", str(folder), *argv]


#: the skip reason where a folder cannot be made read-only (listed in tests/skips_allowed.py)
READ_ONLY_UNENFORCEABLE = "root without a private mount namespace (unshare -m): a folder cannot be made read-only"


def _read_only_enforced() -> bool:
    if os.geteuid() != 0:
        return True
    return shutil.which("unshare") is not None and subprocess.run(["unshare", "-m", "true"]).returncode == 0


# -- numba's cache ---------------------------------------------------------------------------------


def test_cache_dir_defaults_to_the_user_cache_folder(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    chosen = _numba_cache.configure()
    assert Path(chosen) == tmp_path / "xdg" / "ftqp" / "numba" / _numba_cache.sources_key()
    assert os.environ["NUMBA_CACHE_DIR"] == chosen
    assert Path(chosen).is_dir()


def test_a_changed_kernel_source_gets_its_own_cache_folder(monkeypatch, tmp_path):
    """numba checks a cached kernel against its own file only; a change to any kernel source
    (here: a jitted function another file's kernel calls) gives another folder, and only the
    most recent folders are kept."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n")
    (pkg / "sub" / "b.py").write_text(
        "import numba\nfrom a import f\n@numba.njit(cache=True)\ndef g(x):\n    return f(x)\n"
    )
    (pkg / "plain.py").write_text("X = 1\n")
    key = _numba_cache.sources_key(pkg)
    (pkg / "plain.py").write_text("X = 2\n")  # no numba in it: the same folder
    assert _numba_cache.sources_key(pkg) == key
    (pkg / "a.py").write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 2\n")
    assert _numba_cache.sources_key(pkg) != key and len(key) == 12
    # the folders of older sources are removed beyond KEEP
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    base = tmp_path / "xdg" / "ftqp" / "numba"
    for i in range(_numba_cache.KEEP + 2):
        (base / f"old{i}").mkdir(parents=True)
        os.utime(base / f"old{i}", (1e9 + i, 1e9 + i))
    chosen = Path(_numba_cache.configure())
    left = sorted(p.name for p in base.iterdir())
    assert chosen.name in left and len(left) == _numba_cache.KEEP
    assert f"old{_numba_cache.KEEP + 1}" in left and "old0" not in left


def test_a_user_set_cache_dir_is_kept(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert _numba_cache.configure() == str(tmp_path / "mine")
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
    assert not (tmp_path / "xdg").exists()


def test_cache_dir_falls_back_to_the_temp_folder(monkeypatch, tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder's parent should be")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    chosen = Path(_numba_cache.configure())
    assert chosen.parent.parent == tmp_path / "tmp" and chosen.parent.name.startswith("ftqp-numba-")
    assert chosen.name == _numba_cache.sources_key() and chosen.is_dir()


def test_numba_sees_the_cache_dir_in_this_process():
    import numba.core.config

    assert numba.core.config.CACHE_DIR
    assert numba.core.config.CACHE_DIR == os.environ["NUMBA_CACHE_DIR"]
    assert Path(ftqp.__file__).parent not in Path(numba.core.config.CACHE_DIR).parents


def test_running_a_kernel_writes_no_numba_files_into_the_package(tmp_path):
    """NUMBA_CACHE_DIR unset: the compiled kernels land in the user cache folder
    ($XDG_CACHE_HOME/ftqp/numba/<the kernel sources' key>), and the package folder gets no .nbi/.nbc
    (nor anything else)."""
    site = _copy_package(tmp_path / "site")
    before = _files(site)
    xdg = tmp_path / "xdg"
    out = _probe(site, tmp_path, _env(XDG_CACHE_HOME=str(xdg)))
    assert Path(out["file"]).parent == site / "ftqp"
    assert Path(out["cache"]) == xdg / "ftqp" / "numba" / _numba_cache.sources_key(site / "ftqp")
    assert _numba_files(site) == []
    assert _files(site) == before
    cached = _numba_files(xdg / "ftqp" / "numba")
    assert {p.suffix for p in cached} == {".nbi", ".nbc"}, cached
    # the same numbers as this process's ftqp
    robot = ftqp.load_robot(ROOT / "configs/robots/planar3.yaml")
    np.testing.assert_allclose(out["g"], ftqp.jointwise(robot, np.array([0.3, 0.2, -0.5])).g, rtol=1e-12)


def test_ftqp_works_from_a_read_only_package(tmp_path):
    """A read-only package folder and a user-set NUMBA_CACHE_DIR: the kernels compile into that
    folder (not the platform cache folder), then load from it; the package is left as it was."""
    if not _read_only_enforced():
        pytest.skip(READ_ONLY_UNENFORCEABLE)
    site = _copy_package(tmp_path / "site")
    before = _files(site)
    cache = tmp_path / "cache"
    env = _env(NUMBA_CACHE_DIR=str(cache), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    for _ in range(2):  # compiling, then loading from the cache
        out = _probe(site, tmp_path, env, read_only=True)
        assert Path(out["file"]).parent == site / "ftqp"
        assert out["cache"] == str(cache)
        assert out["writable"] is False  # the package folder really is read-only
    assert _files(site) == before
    assert {p.suffix for p in _numba_files(cache)} == {".nbi", ".nbc"}
    assert not (tmp_path / "xdg" / "ftqp").exists()
    robot = ftqp.load_robot(ROOT / "configs/robots/planar3.yaml")
    np.testing.assert_allclose(out["g"], ftqp.jointwise(robot, np.array([0.3, 0.2, -0.5])).g, rtol=1e-12)


# -- shipped configs and robots by name ----------------------------------------------------------------


def test_shipped_names_in_a_source_checkout():
    assert shipped.shipped_root() == ROOT
    assert set(shipped.config_files()) == {p.stem for p in (ROOT / "configs").glob("*.yaml")}
    assert set(shipped.robot_files()) >= {"planar3", "k1207i", "panda"}
    assert shipped.resolve_config("fig5").resolve() == ROOT / "configs/fig5.yaml"
    assert shipped.resolve_config("fig6.yaml").resolve() == ROOT / "configs/fig6.yaml"
    assert Path(shipped.resolve_robot("planar3")) == ROOT / "configs/robots/planar3.yaml"
    assert Path(shipped.resolve_robot("panda")) == ROOT / "configs/robots/panda.xml"
    assert Path(shipped.resolve_robot("k1207i")) == ROOT / "configs/robots/k1207i.yaml"
    assert shipped.resolve_robot("example-robot-data:panda") == "example-robot-data:panda"


def test_a_path_that_exists_wins_over_a_name(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "fig5").write_text("robot: nowhere.yaml\n")
    (tmp_path / "planar3").write_text("not a robot")
    assert shipped.resolve_config("fig5") == Path("fig5")
    assert shipped.resolve_robot("planar3") == Path("planar3")
    with pytest.raises(ftqp.ConfigError, match=r"^fig5: "):  # this (incomplete) file, not the shipped config
        ftqp.controller_from_config("fig5")
    with pytest.raises(ftqp.ConfigError, match="unknown robot file type"):  # this file, not the shipped arm
        ftqp.load_robot("planar3")


def test_unknown_names_list_the_shipped_ones(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ftqp.ConfigError, match=r"fig55.*does not exist.*fig5, fig6, fig6_minimum_norm, fig8"):
        shipped.resolve_config("fig55")
    with pytest.raises(ftqp.ConfigError, match=r"planar4.*does not exist.*k1207i, panda, planar3"):
        ftqp.load_robot("planar4")
    with pytest.raises(ftqp.ConfigError, match="shipped"):  # a path is not a name: not looked up
        shipped.resolve_config("elsewhere/fig5.yaml")


def test_library_entry_points_take_names(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    robot = ftqp.load_robot("planar3")
    assert robot.name == "planar3" and robot.nq == 3
    ctrl = ftqp.controller_from_config("fig5")  # robot: robots/planar3.yaml, task: ../tasks/... resolve
    assert ctrl.robot.nq == 3
    assert shipped.first_sentence("Fig. 5: an arm. It moves.") == "Fig. 5: an arm."


def test_describe_configs_gives_one_line_each():
    rows = dict((name, text) for name, text, _ in shipped.describe_configs())
    assert set(rows) == set(shipped.config_files())
    assert rows["fig5"].startswith("Fig. 5: planar three-link arm") and rows["fig5"].endswith("eq (46).")
    assert rows["fig11_max"].endswith("at (2, 2).")  # the first sentence only
    assert all(text and "\n" not in text for text in rows.values())


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    return subprocess.run(
        [sys.executable, "-m", "ftqp.cli.main", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )


def test_cli_by_name_from_another_folder(tmp_path):
    """From a folder that is not the repository: ftqp run fig5 writes results/fig5 there;
    ftqp measure planar3 and ftqp configs work; an unknown name is an input error (exit 2)."""
    proc = _cli(["run", "fig5", "--horizon", "0.2", "--no-progress"], tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((tmp_path / "results/fig5/summary.json").read_text())
    assert summary["steps"] >= 20
    assert Path(summary["config"]).resolve() == ROOT / "configs/fig5.yaml"

    proc = _cli(["measure", "planar3", "--q", "0,0,0"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "planar3" in proc.stdout and "44.145" in proc.stdout  # g_1 = (0.5 + 1.5 + 2.5) g

    proc = _cli(["configs"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    for name in shipped.config_files():
        assert name in proc.stdout
    assert "Fig. 5: planar three-link arm" in proc.stdout and "planar3" in proc.stdout

    proc = _cli(["run", "fig55"], tmp_path)
    assert proc.returncode == 2 and "fig5, fig6" in proc.stderr and "Traceback" not in proc.stderr


def test_failure_and_bench_take_robot_names(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["failure", "planar3", "--q", "0.3,0.2,-0.5", "--joint", "q3"]) == 0
    assert "planar3" in capsys.readouterr().out
    from ftqp.bench.measures import DEFAULT_ROBOTS, shipped_robots

    assert [p.name for p in shipped_robots(DEFAULT_ROBOTS)] == ["k1207i.yaml", "panda.xml"]
    assert main(["bench", "measures", "planar4"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "planar4" in err and "k1207i, panda, planar3" in err


def test_figure10_defaults_to_the_shipped_configs(tmp_path, capsys, monkeypatch):
    """No configs/ in the working folder: ftqp figure fig10 takes the K-1207i configs from the
    shipped ones (here it refuses an incomplete run, naming the shipped config that completes it)."""
    monkeypatch.chdir(tmp_path)
    run_dir = tmp_path / "results" / "fig9_min"
    run_dir.mkdir(parents=True)
    (run_dir / "summary.json").write_text('{"completed": false, "reason": "interrupted"}')
    assert main(["figure", "fig10"]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert f"ftqp run {shipped.configs_dir() / 'fig9_min.yaml'}" in err


# -- the wheel ----------------------------------------------------------------------------------


def _can_build_without_isolation() -> bool:
    try:
        major = int(metadata.version("setuptools").split(".")[0])
    except metadata.PackageNotFoundError:
        return False
    return major >= 64 and (major >= 71 or importlib.util.find_spec("wheel") is not None)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built by ``pip wheel . --no-deps`` from a copy of this checkout's sources (so the
    checkout gets no build/ folder)."""
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    src.mkdir()
    for name in ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "_shipped")
    for name in ("ftqp", "configs", "tasks"):
        shutil.copytree(ROOT / name, src / name, ignore=skip)
    cmd = [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-w", str(base / "dist"), "-q"]
    if _can_build_without_isolation():
        cmd.append("--no-build-isolation")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (whl,) = (base / "dist").glob("ftqp-*.whl")
    return whl


@pytest.mark.wheel
def test_wheel_ships_configs_and_tasks(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for folder in ("configs", "tasks"):
        for f in (ROOT / folder).rglob("*"):
            if f.is_file() and "__pycache__" not in f.parts:
                assert f"ftqp/_shipped/{f.relative_to(ROOT).as_posix()}" in names, f
    assert "ftqp/files/shipped.py" in names and "ftqp/_numba_cache.py" in names
    assert not any(n.endswith(NUMBA_SUFFIXES) or "__pycache__" in n for n in names)


@pytest.mark.wheel
def test_installed_wheel_finds_its_configs_read_only(wheel, tmp_path):
    """The wheel installed into a folder (as into site-packages), that folder read-only: shipped
    configs and robots resolve inside ftqp/_shipped, a config's relative robot and task paths hold,
    and `ftqp configs` lists them; nothing is written into the installed package."""
    site = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "--target", str(site), str(wheel), "-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    shutil.rmtree(site / "bin", ignore_errors=True)
    before = _files(site)
    script = (
        "import json, ftqp, ftqp.files.shipped as s\n"
        "from ftqp.experiment.config import load_config\n"
        "c = load_config('fig5')\n"
        "r = ftqp.load_robot('panda')\n"
        "print(json.dumps({'root': str(s.shipped_root()), 'config': str(c.source), 'robot': c.robot,\n"
        "  'task': str(c.task_file), 'panda': str(r.source), 'file': ftqp.__file__}))\n"
    )
    env = _env(NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(site), COLUMNS="200")
    run = subprocess.run(
        _read_only(site, [sys.executable, "-c", script]), cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout.strip().splitlines()[-1])
    shipped_dir = site / "ftqp" / "_shipped"
    assert Path(out["file"]).parent == site / "ftqp"
    assert Path(out["root"]) == shipped_dir
    assert Path(out["config"]) == shipped_dir / "configs/fig5.yaml"
    assert Path(out["robot"]) == shipped_dir / "configs/robots/planar3.yaml"
    assert Path(out["task"]) == shipped_dir / "tasks/horizontal_line.yaml"
    assert Path(out["panda"]) == shipped_dir / "configs/robots/panda.xml"
    listing = subprocess.run(
        _read_only(site, [sys.executable, "-m", "ftqp.cli.main", "configs"]),
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert listing.returncode == 0, listing.stderr
    assert "Fig. 5: planar three-link arm" in listing.stdout and str(shipped_dir) in listing.stdout
    assert _files(site) == before
