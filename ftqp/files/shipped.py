"""The configs, tasks and robots that ship with ftqp, found by name from any folder.

In a source checkout (and an editable install) they are the repository's top-level ``configs/``
(run configs, robots in ``configs/robots/``) and ``tasks/``; a wheel carries copies of both in
``ftqp/_shipped/`` (made by ``setup.py`` at build time), with the same layout, so the relative
paths inside the configs (``robot: robots/planar3.yaml``, ``task: ../tasks/horizontal_line.yaml``)
hold in both.

Names: ``resolve_config("fig5")`` is ``configs/fig5.yaml``; ``resolve_robot("planar3")`` is
``configs/robots/planar3.yaml`` (also ``k1207i``, ``panda``). A path that exists always wins over
a name; anything else is a :class:`~ftqp.errors.ConfigError` that lists the shipped names.
"""

from __future__ import annotations

import re
from pathlib import Path

from ftqp.errors import ConfigError

_PACKAGE = Path(__file__).resolve().parents[1]  # the ftqp package folder
#: config and robot file types, in the order a bare name is tried
CONFIG_SUFFIXES = (".yaml", ".yml")
ROBOT_SUFFIXES = (".yaml", ".yml", ".xml", ".urdf")
#: prefix of robots from the optional example-robot-data package (passed through unchanged)
ERD_PREFIX = "example-robot-data:"


def shipped_root() -> Path | None:
    """The folder holding ``configs/`` and ``tasks/``: ``ftqp/_shipped`` in an installed wheel,
    else the repository root next to the package (source checkout, editable install); None if
    neither has them."""
    for root in (_PACKAGE / "_shipped", _PACKAGE.parent):
        if (root / "configs").is_dir() and (root / "tasks").is_dir():
            return root
    return None


def configs_dir() -> Path | None:
    root = shipped_root()
    return None if root is None else root / "configs"


def robots_dir() -> Path | None:
    root = shipped_root()
    return None if root is None else root / "configs" / "robots"


def tasks_dir() -> Path | None:
    root = shipped_root()
    return None if root is None else root / "tasks"


def _files(folder: Path | None, suffixes: tuple[str, ...]) -> dict[str, Path]:
    if folder is None or not folder.is_dir():
        return {}
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in suffixes)
    return {p.stem: p for p in files}


def config_files() -> dict[str, Path]:
    """Shipped run configs by name (file stem), sorted by name."""
    return _files(configs_dir(), CONFIG_SUFFIXES)


def robot_files() -> dict[str, Path]:
    """Shipped robot files by name (file stem), sorted by name."""
    return _files(robots_dir(), ROBOT_SUFFIXES)


def _by_name(given: str, files: dict[str, Path]) -> Path | None:
    """`given` as a bare name (``fig5``) or bare file name (``fig5.yaml``) of a shipped file."""
    if not given or "/" in given or "\\" in given:
        return None
    if given in files:
        return files[given]
    return next((p for p in files.values() if p.name == given), None)


def _not_found(given: str, kind: str, files: dict[str, Path]) -> ConfigError:
    names = ", ".join(files) if files else "none found (no configs/ folder in this installation)"
    return ConfigError(f"{kind} file does not exist, and no shipped {kind} has that name; shipped: {names}", file=given)


def resolve_config(name_or_path: str | Path) -> Path:
    """A run config: `name_or_path` itself if that path exists, else the shipped config of that
    name (``fig5`` or ``fig5.yaml`` → ``configs/fig5.yaml``); a :class:`ConfigError` listing the
    shipped configs otherwise."""
    return _resolve(name_or_path, config_files(), "run config")


def resolve_robot(name_or_path: str | Path) -> str | Path:
    """A robot: `name_or_path` itself if that path exists (or it is ``example-robot-data:NAME``,
    returned unchanged), else the shipped robot of that name (``planar3`` →
    ``configs/robots/planar3.yaml``, ``k1207i``, ``panda``); a :class:`ConfigError` listing the
    shipped robots otherwise."""
    if isinstance(name_or_path, str) and name_or_path.startswith(ERD_PREFIX):
        return name_or_path
    return _resolve(name_or_path, robot_files(), "robot")


def _resolve(name_or_path: str | Path, files: dict[str, Path], kind: str) -> Path:
    """`name_or_path` if that path exists, else the shipped file of that name in `files`."""
    path = Path(name_or_path)
    if path.exists():
        return path
    hit = _by_name(str(name_or_path), files)
    if hit is None:
        raise _not_found(str(name_or_path), kind, files)
    return hit


_SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=[A-Z\"'`])")


def first_sentence(text: str | None) -> str:
    """The first sentence of `text` on one line (``"Fig. 5: ..."`` is not cut after ``Fig.``: a
    sentence ends at ``.``, ``!`` or ``?`` followed by a space and a capital)."""
    if not text:
        return ""
    flat = " ".join(str(text).split())
    return _SENTENCE_END.split(flat, 1)[0]


def describe_configs() -> list[tuple[str, str, Path]]:
    """(name, first sentence of its ``description``, path) of every shipped run config; the
    description is read from the YAML without validating the whole config."""
    from ftqp.schema import read_yaml

    rows = []
    for name, path in config_files().items():
        raw = read_yaml(path, "run config")
        rows.append((name, first_sentence(raw.get("description")), path))
    return rows
