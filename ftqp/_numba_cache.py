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
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ENV = "NUMBA_CACHE_DIR"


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
    """Point numba's cache at a per-user folder unless ``NUMBA_CACHE_DIR`` is set; returns the
    folder in use. Also effective when numba was imported before ftqp (its ``config.CACHE_DIR``
    is read when each cached function is compiled)."""
    chosen = os.environ.get(ENV, "")
    if not chosen:
        path = default_cache_dir()
        if not _usable(path):
            uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
            path = Path(tempfile.gettempdir()) / f"ftqp-numba-{uid}"
            _usable(path)
        chosen = str(path)
        os.environ[ENV] = chosen
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None and not getattr(numba_config, "CACHE_DIR", ""):
        numba_config.CACHE_DIR = chosen
    return chosen


configure()
