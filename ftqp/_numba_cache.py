"""Where numba keeps ftqp's compiled kernels: a per-user cache folder, never the package itself.

``ftqp.measures.kernels`` compiles with ``cache=True``. Left alone, numba writes its ``.nbi``/``.nbc``
files into ``ftqp/__pycache__`` next to the source: inside ``site-packages`` after ``pip install .``.
A later ``pip install -e .`` removes the package's files but not those, and the leftover folder
turns ``ftqp`` into a namespace package whose imports fail. A read-only ``site-packages`` cannot
hold them at all.

:func:`configure` runs when this module is imported, first thing in ``ftqp/__init__.py``, before anything in ftqp imports
numba: if ``NUMBA_CACHE_DIR`` is unset (or empty) it sets it to
``platformdirs.user_cache_dir("ftqp")/numba`` (on Linux ``~/.cache/ftqp/numba``, or under
``$XDG_CACHE_HOME``), falling back to a folder in the temporary directory when that cannot be
created. A ``NUMBA_CACHE_DIR`` the user set is kept as it is.

**One folder per kernel source.** numba checks a cached function against its own file only: a
kernel that calls a jitted function of another file keeps the old code when only that other file
changed (an edit, a ``git pull``, a branch switched in an editable install), silently. So the
default folder is ``…/numba/<key>``, the key a digest of the contents of every ftqp source file
that uses numba (:func:`sources_key`): any change to a kernel gives a new folder, compiled
afresh. The :data:`KEEP` most recently used folders are kept, older ones removed.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

ENV = "NUMBA_CACHE_DIR"
#: kernel-source folders kept in the cache (the most recently used)
KEEP = 4


def sources_key(package: Path | None = None) -> str:
    """A digest (12 hex digits) of the contents of the package's ``.py`` files that use numba, with
    their paths: the name of the cache folder those kernels compile into."""
    root = Path(package) if package is not None else Path(__file__).resolve().parent
    h = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        try:
            text = path.read_bytes()
        except OSError:
            continue
        if b"numba" in text:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + text + b"\0")
    return h.hexdigest()[:12]


def _prune(base: Path, keep: Path) -> None:
    """Remove all but the :data:`KEEP` most recently used key folders of `base` (best effort)."""
    try:
        keep.touch()
        folders = sorted((p for p in base.iterdir() if p.is_dir()), key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return
    for old in folders[KEEP:]:
        if old != keep:
            shutil.rmtree(old, ignore_errors=True)


def default_cache_dir() -> Path:
    """``user_cache_dir("ftqp")/numba``: the per-user platform cache folder (not created here)."""
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("ftqp", appauthor=False)) / "numba"


def _usable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK | os.X_OK)


def configure() -> str:
    """Point numba's cache at a per-user folder (its kernel-source key's) unless ``NUMBA_CACHE_DIR`` is set; returns the
    folder in use. Also effective when numba was imported before ftqp (its ``config.CACHE_DIR``
    is read when each cached function is compiled)."""
    chosen = os.environ.get(ENV, "")
    if not chosen:
        base = default_cache_dir()
        if not _usable(base):
            uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
            base = Path(tempfile.gettempdir()) / f"ftqp-numba-{uid}"
            _usable(base)
        path = base / sources_key()
        if _usable(path):
            _prune(base, path)
        chosen = str(path)
        os.environ[ENV] = chosen
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None and not getattr(numba_config, "CACHE_DIR", ""):
        numba_config.CACHE_DIR = chosen
    return chosen


configure()
