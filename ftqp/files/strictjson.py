"""Strict JSON for every file and ``--json`` output ftqp writes: no ``NaN``, ``Infinity`` or ``-Infinity``.

Python's :mod:`json` writes non-finite floats as the bare words ``NaN`` and ``Infinity``, which are
not JSON (RFC 8259): ``jq``, JavaScript's ``JSON.parse`` and most other readers reject the file.
:func:`clean` turns every non-finite number into ``null`` and says where (a dotted path such as
``worst_at.x[1]``) and why; :func:`dumps` then serialises with ``allow_nan=False``, so a value
that slips through raises instead of writing a broken file. :func:`loads` is the matching strict
reader (it refuses ``NaN`` and ``Infinity``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: the reason recorded for a non-finite number nobody explained
NOT_FINITE = "not a finite number"


def _default(o: Any) -> Any:
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _reason(path: str, reasons: Mapping[str, str]) -> str | None:
    """The reason registered for `path` or for the nearest enclosing key (``a`` covers ``a.b[2]``)."""
    while True:
        if path in reasons:
            return reasons[path]
        cut = max(path.rfind("."), path.rfind("["))
        if cut <= 0:
            return None
        path = path[:cut]


def clean(
    obj: Any,
    reasons: Mapping[str, str] | None = None,
    default: Callable[[Any], Any] | None = None,
) -> tuple[Any, dict[str, str]]:
    """(a copy of `obj` that is valid JSON, {path: reason} for every number made ``null``).

    Mappings, lists, tuples and numpy arrays are walked; numpy scalars become Python numbers;
    ``NaN``, ``inf`` and ``-inf`` become ``None``. A number's reason is ``reasons[path]`` (or the
    reason of an enclosing key), else ``"not a finite number (nan)"``. Other objects go through
    `default` (Paths become strings), whose result is walked too.
    """
    reasons = reasons or {}
    conv = default or _default
    nulls: dict[str, str] = {}

    def walk(o: Any, path: str) -> Any:
        if o is None or isinstance(o, (bool, str)):
            return o
        if isinstance(o, (int, np.integer)) and not isinstance(o, np.bool_):
            return int(o)
        if isinstance(o, np.bool_):
            return bool(o)
        if isinstance(o, (float, np.floating)):
            v = float(o)
            if math.isfinite(v):
                return v
            why = _reason(path, reasons)
            nulls[path or "."] = why if why is not None else f"{NOT_FINITE} ({v})"
            return None
        if isinstance(o, Mapping):
            return {str(k): walk(v, f"{path}.{k}" if path else str(k)) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [walk(v, f"{path}[{i}]") for i, v in enumerate(o)]
        if isinstance(o, np.ndarray):
            return walk(o.tolist(), path)
        return walk(conv(o), path)

    return walk(obj, ""), nulls


def dumps(
    obj: Any,
    *,
    reasons: Mapping[str, str] | None = None,
    nulls_key: str | None = "nulls",
    default: Callable[[Any], Any] | None = None,
    **kwargs: Any,
) -> str:
    """Strict JSON text of `obj` (see :func:`clean`).

    When `obj` is a mapping and some numbers became ``null``, the mapping gains
    ``nulls_key: {path: reason}`` (merged with one already there; ``nulls_key=None``: not added).
    """
    out, nulls = clean(obj, reasons, default)
    if nulls and nulls_key and isinstance(out, dict):
        out[nulls_key] = {**(out.get(nulls_key) or {}), **nulls}
    return json.dumps(out, allow_nan=False, **kwargs)


def write(path: str | Path, obj: Any, **kwargs: Any) -> Path:
    """Write ``dumps(obj, indent=2, **kwargs)`` and a newline to `path`."""
    path = Path(path)
    kwargs.setdefault("indent", 2)
    path.write_text(dumps(obj, **kwargs) + "\n")
    return path


def _refuse(word: str) -> Any:
    raise ValueError(f"not strict JSON: {word}")


def loads(text: str | bytes) -> Any:
    """Parse JSON, refusing ``NaN``, ``Infinity`` and ``-Infinity`` (ValueError)."""
    return json.loads(text, parse_constant=_refuse)


__all__ = ["NOT_FINITE", "clean", "dumps", "loads", "write"]
