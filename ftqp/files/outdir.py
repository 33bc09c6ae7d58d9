"""Output folders: one writer at a time, written aside and moved into place whole.

``with run_folder(out) as stage:`` is how every ftqp command that writes a folder of results does
it (``ftqp run`` today; any command, since nothing here knows what the files are):

* **Lock.** ``<parent>/<name>.lock`` (a sibling of `out`, so the lock outlives the folder it
  guards) holds the process id, host and start time of the writer and is locked with ``flock``
  (where the platform or filesystem has no ``flock``: created with ``O_CREAT | O_EXCL``). A
  second writer into the same folder gets :class:`~ftqp.errors.OutputBusy` at once, naming the
  folder and the other process. A lock file left by a process that died (``kill -9``, power cut)
  is taken over with a warning: with ``flock`` the kernel dropped the dead process's lock; with
  the fallback, the process id is not alive on this host. The lock is released on every way out.
* **Target.** `out` must be absent, an empty folder or a folder ftqp made (it holds the marker
  file ``.ftqp``; folders written by ``ftqp run`` before markers existed are recognised by their
  files). A non-empty folder ftqp did not make, or a file, is refused
  (:class:`~ftqp.errors.InputError` naming it) before anything is computed.
* **Staging.** The body writes into ``<parent>/.<name>.staging-<pid>`` (same filesystem), which
  is then renamed into place: a folder ftqp made is replaced whole, so no file of an earlier run
  survives. When the body raises after writing something (an interrupted or failed run with
  partial results), the staging folder is moved into place all the same and the exception gets
  ``partial_results`` (the folder, as given); when it raises before writing anything, the staging
  folder is discarded and `out` keeps what it had. Staging folders left by a killed process are
  removed by the next writer. Paths written into the files should name `out`, not the staging
  folder (``ftqp.experiment.run`` records ``out``'s).
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import os
import shutil
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from ftqp.errors import InputError, OutputBusy

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

log = logging.getLogger("ftqp.files.outdir")

#: the file that marks a folder as made by ftqp (JSON: ftqp version, kind, when, by whom)
MARKER = ".ftqp"


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")


def _host() -> str:
    return socket.gethostname()


def _me() -> dict:
    return {"pid": os.getpid(), "host": _host(), "started": _now(), "command": " ".join(sys.argv)}


# -- is this folder ftqp's? ---------------------------------------------------------------------------


def made_by_ftqp(path: str | Path) -> bool:
    """True when `path` is a folder holding ftqp's marker file (see :data:`MARKER`)."""
    try:
        info = json.loads((Path(path) / MARKER).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(info, dict) and "ftqp" in info


def legacy_run(path: str | Path) -> bool:
    """True for a folder written by ``ftqp run`` before folders were marked: only
    ``trajectory.csv``, ``summary.json`` and PNG plots, and a summary naming ftqp's version."""
    try:
        with os.scandir(path) as it:
            for e in it:
                if not e.is_file(follow_symlinks=False):
                    return False
                if e.name not in ("trajectory.csv", "summary.json") and not e.name.endswith(".png"):
                    return False
        summary = json.loads((Path(path) / "summary.json").read_text())  # old ones may hold NaN: lenient
    except (OSError, ValueError):
        return False
    versions = summary.get("versions") if isinstance(summary, dict) else None
    return isinstance(versions, dict) and "ftqp" in versions


def _write_marker(folder: Path, kind: str) -> None:
    from ftqp import __version__

    info = {"ftqp": __version__, "kind": kind, **_me()}
    (folder / MARKER).write_text(json.dumps(info, indent=2, allow_nan=False) + "\n")


# -- the lock -----------------------------------------------------------------------------------------


def _alive(pid: int) -> bool:
    """Whether process `pid` exists on this host (unknown counts as alive)."""
    if os.name == "nt":  # pragma: no cover - os.kill(pid, 0) would terminate it on Windows
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: it exists, owned by someone else
        return True
    return True


def _read_info(path: Path, tries: int = 1) -> dict | None:
    """The lock file's JSON, retried `tries` times 50 ms apart (its writer may be mid-write)."""
    for i in range(tries):
        try:
            info = json.loads(path.read_text())
            if isinstance(info, dict) and "pid" in info:
                return info
        except (OSError, ValueError):
            pass
        if i + 1 < tries:
            time.sleep(0.05)
    return None


def _who(info: dict | None) -> str:
    if not info:
        return "another ftqp process (it has not written its process id yet)"
    return f"another ftqp process: pid {info.get('pid')} on {info.get('host')}, started {info.get('started')}"


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_ino, a.st_dev) == (b.st_ino, b.st_dev)


class _Lock:
    """``<name>.lock`` beside the target folder (see the module docstring)."""

    def __init__(self, path: Path, shown: str):
        self.path, self.shown = path, shown
        self.fd: int | None = None
        self.flocked = False

    def _busy(self, info: dict | None) -> OutputBusy:
        return OutputBusy(
            f"output folder {self.shown} is in use by {_who(info)} (lock file {self.path}); "
            "wait for that run to finish or choose another output folder"
        )

    def _stale(self, info: dict | None) -> None:
        if info is None:
            log.warning("taking over the lock file %s (unreadable; the process that wrote it is gone)", self.path)
            return
        gone = info.get("host") == _host() and isinstance(info.get("pid"), int) and not _alive(info["pid"])
        log.warning(
            "taking over the lock on %s left by pid %s on %s (started %s), which %s",
            self.shown,
            info.get("pid"),
            info.get("host"),
            info.get("started"),
            "is no longer running" if gone else "no longer holds it",
        )

    def _open(self, flags: int) -> int:
        try:
            return os.open(self.path, flags, 0o644)
        except FileExistsError:
            raise
        except OSError as exc:
            raise InputError(f"cannot create the lock file {self.path} for {self.shown}: {exc.strerror}") from None

    def _write(self, fd: int) -> None:
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, (json.dumps(_me(), allow_nan=False) + "\n").encode())

    def acquire(self) -> None:
        if fcntl is not None and self._acquire_flock():
            return
        self._acquire_excl()

    def _acquire_flock(self) -> bool:
        """True when locked; False when this filesystem has no flock (use the fallback)."""
        for _ in range(100):
            fd = self._open(os.O_RDWR | os.O_CREAT)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise self._busy(_read_info(self.path, tries=20)) from None
            except OSError:  # ENOLCK, EOPNOTSUPP: no flock here
                os.close(fd)
                return False
            if _same_file(fd, self.path):  # not unlinked by its last holder meanwhile
                break
            os.close(fd)
        else:  # pragma: no cover - 100 holders in a row released under us
            raise self._busy(_read_info(self.path))
        self.fd, self.flocked = fd, True  # from here on, release() cleans up
        old = b""
        while chunk := os.read(fd, 65536):
            old += chunk
        if old.strip():
            try:
                info = json.loads(old)
            except ValueError:
                info = None
            self._stale(info if isinstance(info, dict) else None)
        self._write(fd)
        return True

    def _acquire_excl(self) -> None:
        for _ in range(3):
            try:
                fd = self._open(os.O_RDWR | os.O_CREAT | os.O_EXCL)
            except FileExistsError:
                info = _read_info(self.path, tries=20)
                dead = info is None or (
                    info.get("host") == _host() and isinstance(info.get("pid"), int) and not _alive(info["pid"])
                )
                if not dead:
                    raise self._busy(info) from None
                self._stale(info)
                try:
                    os.unlink(self.path)
                except FileNotFoundError:
                    pass
                continue
            self.fd = fd
            self._write(fd)
            return
        raise self._busy(_read_info(self.path))

    def release(self) -> None:
        fd, self.fd = self.fd, None
        if fd is None:
            return
        ours = _same_file(fd, self.path)  # still the file this process created or locked
        try:
            if self.flocked and ours:  # unlink while still holding it: no one locks a file about to vanish
                with suppress(FileNotFoundError):
                    os.unlink(self.path)
        finally:
            os.close(fd)
        if not self.flocked and ours:  # exclusive-create: closed first (Windows cannot unlink open files)
            with suppress(FileNotFoundError):
                os.unlink(self.path)


# -- the folder ---------------------------------------------------------------------------------------


def check_out_folder(path: str | Path, shown: str | None = None) -> Path:
    """`path` as a Path, or an :class:`~ftqp.errors.InputError` when it exists and is not a folder
    (a file, or a link to one): the one check of every ``--out`` folder (``ftqp bench``, and
    :func:`run_folder` for ``ftqp run`` and ``ftqp failure-sweep``), made before anything is computed."""
    p = Path(path)
    if os.path.lexists(p) and not p.is_dir():
        raise InputError(f"output folder {shown or p} exists and is a file, not a folder; give a folder")
    return p


def _canonical(out: str | Path, shown: str) -> Path:
    """The real path of the target folder (its parent created; a symlinked target followed)."""
    p = Path(os.path.abspath(out))
    if not p.name:
        raise InputError(f"output folder {shown} has no name (the root folder cannot be replaced)")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder {shown}: {exc.strerror} ({exc.filename})") from None
    target = p.parent.resolve() / p.name
    if target.is_symlink():
        real = target.resolve()
        if not real.is_dir():
            raise InputError(f"output folder {shown} is a symbolic link to {real}, which is not a folder")
        target = real
    return target


def _check(target: Path, shown: str, adopt: Callable[[Path], bool] | None) -> None:
    if not os.path.lexists(target):
        return
    check_out_folder(target, shown)
    try:
        empty = not any(target.iterdir())
    except OSError as exc:
        raise InputError(f"cannot read the output folder {shown}: {exc.strerror}") from None
    if empty or made_by_ftqp(target) or (adopt is not None and adopt(target)):
        return
    raise InputError(
        f"output folder {shown} is not empty and was not made by ftqp (it has no {MARKER} file); "
        "ftqp replaces only folders it made: give a new or empty folder, or remove this one"
    )


def _leftovers(target: Path) -> list[Path]:
    """Staging and old folders of `target` left by a killed process."""
    pre = (f".{target.name}.staging-", f".{target.name}.old-")
    try:
        with os.scandir(target.parent) as it:
            return [Path(e.path) for e in it if e.name.startswith(pre) and e.is_dir(follow_symlinks=False)]
    except OSError:
        return []


@contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold back Ctrl-C (and SIGTERM) for the few renames that swap folders, so none is left
    half-done; a signal that came meanwhile is handled right after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = [signal.SIGINT] + ([signal.SIGTERM] if hasattr(signal, "SIGTERM") else [])
    got: list[int] = []
    prev = {s: signal.signal(s, lambda n, f: got.append(n)) for s in sigs}
    try:
        yield
    finally:
        for s, h in prev.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
        for n in dict.fromkeys(got):
            h = prev[n]
            if callable(h):
                h(n, None)
            elif h == signal.SIG_DFL:
                signal.raise_signal(n)  # its default action, now that the handlers are back


def _holds_cwd(target: Path) -> bool:
    try:
        cwd = Path.cwd().resolve()
    except OSError:
        return False
    return target == cwd or target in cwd.parents or os.path.ismount(target)


def _replace_contents(staging: Path, target: Path) -> None:
    for e in list(target.iterdir()):
        if e.is_dir() and not e.is_symlink():
            shutil.rmtree(e)
        else:
            e.unlink()
    for e in list(staging.iterdir()):
        os.rename(e, target / e.name)
    staging.rmdir()


def _commit(staging: Path, target: Path, kind: str) -> None:
    """Mark `staging` and put it in the place of `target` (replacing what is there)."""
    _write_marker(staging, kind)
    old = None
    with _interrupts_deferred():
        if not os.path.lexists(target):
            os.rename(staging, target)
        elif _holds_cwd(target):  # the working folder (or a mount point) cannot be renamed away
            _replace_contents(staging, target)
        else:
            old = target.parent / f".{target.name}.old-{os.getpid()}"
            try:
                os.rename(target, old)
            except OSError:  # e.g. open files on Windows
                old = None
                _replace_contents(staging, target)
            else:
                try:
                    os.rename(staging, target)
                except OSError:
                    os.rename(old, target)
                    raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextmanager
def run_folder(
    out: str | Path, *, kind: str = "run", adopt: Callable[[Path], bool] | None = legacy_run
) -> Iterator[Path]:
    """Lock `out`, check it may be written, yield an empty staging folder, then move it into place.

    `kind` is recorded in the marker file (``"run"``, ``"sweep"``, ...). `adopt(path)` says whether
    a non-empty folder without a marker was made by ftqp all the same (default: a run folder from
    before markers); ``None``: only marked folders. See the module docstring for the contract.
    Raises :class:`~ftqp.errors.OutputBusy` (another writer) or :class:`~ftqp.errors.InputError`
    (a file, a foreign folder, a path that cannot be created) before the body runs.
    """
    shown = str(out)
    target = _canonical(out, shown)
    lock = _Lock(target.parent / f"{target.name}.lock", shown)
    try:
        lock.acquire()
        _check(target, shown, adopt)
        for p in _leftovers(target):
            shutil.rmtree(p, ignore_errors=True)
        staging = target.parent / f".{target.name}.staging-{os.getpid()}"
        # mkdir inside the try: a Ctrl-C / SIGTERM landing just after it must not leave the folder
        not_made = False
        try:
            try:
                staging.mkdir()
            except OSError as exc:
                not_made = True  # (whatever is there is not ours)
                raise InputError(f"cannot create a staging folder beside {shown}: {exc.strerror}") from None
            yield staging
        except BaseException as exc:
            if not_made:
                raise
            if staging.is_dir() and any(staging.iterdir()):
                _safe_commit(staging, target, kind, shown)
                exc.partial_results = Path(out)  # type: ignore[attr-defined]
            else:
                shutil.rmtree(staging, ignore_errors=True)
            raise
        _safe_commit(staging, target, kind, shown)
    finally:
        lock.release()


def _safe_commit(staging: Path, target: Path, kind: str, shown: str) -> None:
    try:
        _commit(staging, target, kind)
    except OSError as exc:
        raise InputError(
            f"cannot move the results into {shown}: {exc.strerror}; they are in {staging} until the next run"
        ) from None


__all__ = ["MARKER", "legacy_run", "made_by_ftqp", "run_folder"]
