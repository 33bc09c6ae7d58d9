"""Reading YAML inputs and turning pydantic validation errors into one :class:`ConfigError`.

Shared by the robot (:mod:`ftqp.model.dh`), task (:mod:`ftqp.trajectory.paths`) and run-config
(:mod:`ftqp.experiment.config`) schemas: every error names the file, the dotted field
(``joints.2.link.mass``) and, for an unknown key, the keys allowed there.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import get_args, get_origin

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from ftqp.errors import ConfigError


class Strict(BaseModel):
    """A schema model whose unknown keys are errors."""

    model_config = ConfigDict(extra="forbid")


def finite(values, what: str):
    """`values` (numbers, nested lists), or a ``ValueError`` naming `what` if one is not finite."""
    if not all(math.isfinite(v) for v in np.ravel(values)):
        raise ValueError(f"{what} must be finite numbers, got {values}")
    return values


def finite_validator(*fields: str, message: str | None = None):
    """A pydantic field validator (assign it in the class body): every number of `fields`' values
    must be finite (None passes). The error says `message`, by default "<field> must be finite
    numbers, got <value>"."""

    def check(cls, v, info):
        if v is not None and not all(math.isfinite(x) for x in np.ravel(v)):
            raise ValueError(message or f"{info.field_name} must be finite numbers, got {v}")
        return v

    return field_validator(*fields)(check)


class UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader, except that a key given twice in one mapping is an error (plain
    PyYAML keeps the last value silently). Every YAML file ftqp reads goes through it
    (:func:`read_yaml`, :func:`load_yaml_text`)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: construct_mapping below reports it
                    continue
                if first is not None:
                    raise DuplicateKey(key, first, key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


class DuplicateKey(yaml.YAMLError):
    """A mapping of a YAML file gives one key twice."""

    def __init__(self, key, first: yaml.Mark, mark: yaml.Mark):
        super().__init__(f"duplicate key '{key}' (first given at line {first.line + 1})")
        self.key, self.first, self.problem_mark = key, first, mark
        self.problem = str(self)


def load_yaml_text(text: str):
    """The YAML document in `text`, read with :class:`UniqueKeyLoader` (duplicate keys are errors)."""
    return yaml.load(text, Loader=UniqueKeyLoader)  # a SafeLoader subclass: no arbitrary objects


def read_text(path: Path, what: str) -> str:
    """The text of a file, or a :class:`ConfigError` naming it when it is a folder, cannot be read
    (permissions) or is not UTF-8 text (a binary file)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"a {what} file is needed, but this is a folder", file=path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read {what} file: {exc.strerror or exc}", file=path) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError(
            f"not a text file: byte {exc.start} (line {line}) is not UTF-8; a {what} file must be UTF-8 text",
            file=path,
        ) from None
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise ConfigError(f"not a text file: a NUL byte at line {line}; a {what} file must be text", file=path)
    return text


def read_yaml(path: Path, what: str, shape: str = "of keys to values") -> dict:
    """A YAML mapping from a file, or a :class:`ConfigError` naming the file (and line).

    `what` names the kind of file in the messages; `shape` says what the mapping should hold
    ("a <what> file must be a mapping <shape>"). A key given twice in one mapping, a folder, an
    unreadable file and a binary (non-UTF-8) file are errors too."""
    text = read_text(path, what)
    try:
        raw = load_yaml_text(text)
    except DuplicateKey as exc:
        m = exc.problem_mark
        raise ConfigError(
            f"duplicate key '{exc.key}' at line {m.line + 1}, column {m.column + 1} (first given at line "
            f"{exc.first.line + 1}); a key may appear once in a mapping",
            file=path,
        ) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ConfigError(f"not valid YAML{where}: {getattr(exc, 'problem', None) or exc}", file=path) from None
    if not isinstance(raw, dict):
        raise ConfigError(f"a {what} file must be a mapping {shape}", file=path)
    return raw


def _models_in(annotation) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, Union, list, dict)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    origin = get_origin(annotation)
    if origin is None:
        return []
    out: list[type[BaseModel]] = []
    for arg in get_args(annotation):
        out += _models_in(arg)
    return out


def _allowed_keys(root: type[BaseModel], loc: tuple) -> list[str]:
    """Keys allowed in the mapping that holds the last element of `loc` (for unknown keys)."""
    models = [root]
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        nxt: list[type[BaseModel]] = []
        for m in models:
            f = m.model_fields.get(str(part))
            if f is not None:
                nxt += _models_in(f.annotation)
        if nxt:
            models = nxt
    keys: list[str] = []
    for m in models:
        keys += [k for k in m.model_fields if k not in keys]
    return keys


def _models(root: type[BaseModel]) -> dict[str, type[BaseModel]]:
    """Every model reachable from `root` through its fields, by class name."""
    seen: dict[str, type[BaseModel]] = {}
    todo = [root]
    while todo:
        m = todo.pop()
        if m.__name__ in seen:
            continue
        seen[m.__name__] = m
        for f in m.model_fields.values():
            todo += _models_in(f.annotation)
    return seen


def _clean_loc(loc: tuple, root: type[BaseModel]) -> tuple:
    """Drop pydantic's union-member tags (``str``, ``list[str]``, model names) from a location."""
    tags = set(_models(root)) | {"str", "int", "float", "bool", "none"}
    out = [
        p
        for p in loc
        if isinstance(p, int) or not (str(p) in tags or str(p).startswith(("list[", "dict[", "literal[", "function-")))
    ]
    return tuple(out)


#: pydantic's number-bound error types: (the relation, the key of its bound in ``ctx``)
_BOUNDS = {
    "greater_than": (">", "gt"),
    "greater_than_equal": (">=", "ge"),
    "less_than": ("<", "lt"),
    "less_than_equal": ("<=", "le"),
}


def _model_keys(root: type[BaseModel], name: str | None) -> str:
    """The keys of the model called `name` reachable from `root` (for "must be a mapping")."""
    model = _models(root).get(name or "")
    return ", ".join(model.model_fields) if model is not None else ""


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def config_error(exc: ValidationError, file: Path | str | None, root: type[BaseModel], prefix: str = "") -> ConfigError:
    """The first problem of a pydantic ValidationError as one ConfigError (file, dotted field, what
    is allowed)."""
    errs = exc.errors()
    # Prefer the most specific error (deepest location) when a union reports one per member.
    err = max(errs, key=lambda e: len(e["loc"])) if errs else {"loc": (), "msg": str(exc), "type": ""}
    loc = _clean_loc(tuple(err["loc"]), root)
    field = ".".join(str(p) for p in (tuple(prefix.split(".")) if prefix else ()) + loc) or None
    msg = err["msg"]
    bound = _BOUNDS.get(err["type"])
    value = err.get("input")
    if bound is not None and isinstance(value, float) and not math.isfinite(value):
        # NaN fails `gt`/`ge` with "should be greater than 0", inf passes `ge`: say finite in both
        limit = (err.get("ctx") or {}).get(bound[1])
        limit = f"{limit:g}" if isinstance(limit, int | float) else limit
        msg = f"got {value}; allowed: a finite number {bound[0]} {limit}"
    elif err["type"] == "model_type":
        keys = _model_keys(root, (err.get("ctx") or {}).get("class_name"))
        msg = f"must be a mapping{f' with keys {keys}' if keys else ''}, got {_short(value)}"
    elif err["type"] == "extra_forbidden":
        msg = f"unknown key; allowed keys here: {', '.join(_allowed_keys(root, loc))}"
    elif err["type"] == "missing":
        msg = "required field is missing"
    elif err["type"] in ("bool_parsing", "bool_type"):
        msg = f"got {_short(value)}; allowed: true, false"
    elif msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    elif msg.startswith("Assertion failed, "):
        msg = msg[len("Assertion failed, ") :]
    more = len({tuple(e["loc"]) for e in errs}) - 1
    if more > 0 and err["type"] != "extra_forbidden":
        msg += f" (and {more} more problem(s))"
    return ConfigError(msg, file=file, field=field)


__all__ = [
    "Strict",
    "UniqueKeyLoader",
    "config_error",
    "finite",
    "finite_validator",
    "load_yaml_text",
    "read_text",
    "read_yaml",
]
