"""The config reference, generated from the pydantic models at build time.

``.. ftqp-config:: ftqp.experiment.config.run.RunConfig`` writes one table per model reachable
from the root model (nested sections, list items, the members of a discriminated union): every
field with its YAML key, type, default, allowed values (``Literal`` choices and numeric or length
bounds, read from the field's constraints) and description. The description is the field's
``Field(description=...)``, else its ``#:`` comment in the source (what autodoc reads too), else
the class docstring of the model it holds; a field with none of these is a build warning (and
``-W`` makes it an error), so a new field cannot land undocumented. The models are the ones the
validation uses (:func:`ftqp.experiment.config.run.parse_config`,
:func:`ftqp.experiment.campaign.schema.load_campaign`): the page cannot drift from them.

Members whose name starts with ``Unknown`` (the catch-all of a discriminated union that only
reports a bad ``type``) are left out. A model that extends another model with fields (the task
items on their common base) lists its own fields and links to the base's table.
"""

from __future__ import annotations

import importlib
import inspect
import types
import typing
from typing import Any

import annotated_types as at
from docutils import nodes
from docutils.statemachine import StringList
from pydantic import BaseModel
from pydantic_core import PydanticUndefined
from sphinx.errors import PycodeError
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)

_ROOTS = ("Strict", "BaseModel", "_Strict")


def _import(path: str) -> type[BaseModel]:
    mod, _, name = path.rpartition(".")
    return getattr(importlib.import_module(mod), name)


def _attr_docs(cls: type) -> dict[str, str]:
    """``#:`` comments of `cls`'s attributes (and its bases'), as Sphinx reads them."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not (isinstance(klass, type) and issubclass(klass, BaseModel)) or klass.__name__ in _ROOTS:
            continue
        try:
            docs = ModuleAnalyzer.for_module(klass.__module__).find_attr_docs()
        except PycodeError:  # a module without source: no comments
            continue
        for (qual, attr), lines in docs.items():
            if qual == klass.__qualname__:
                out[attr] = " ".join(line.strip() for line in lines if line.strip())
    return out


def _strip_annotated(tp: Any) -> Any:
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _models_in(tp: Any) -> list[type[BaseModel]]:
    """The models a field's type holds (through unions, lists, dicts, Annotated)."""
    tp = _strip_annotated(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(tp):
        for m in _models_in(arg):
            if m not in out:
                out.append(m)
    return out


def _shown(model: type[BaseModel]) -> bool:
    return not model.__name__.startswith("Unknown")


def _anchor(model: type[BaseModel]) -> str:
    return f"config-{model.__module__}.{model.__qualname__}".lower().replace("_", "-").replace(".", "-")


def _fmt_type(tp: Any) -> str:
    tp = _strip_annotated(tp)
    origin = typing.get_origin(tp)
    if tp is type(None):
        return "null"
    if tp is Any:
        return "any"
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return f":ref:`{tp.__name__} <{_anchor(tp)}>`" if _shown(tp) else ""
    if origin is typing.Literal:
        return "string" if all(isinstance(a, str) for a in typing.get_args(tp)) else "choice"
    if origin in (typing.Union, types.UnionType):
        parts = [p for p in (_fmt_type(a) for a in typing.get_args(tp)) if p]
        seen: list[str] = []
        for p in parts:
            if p not in seen:
                seen.append(p)
        return " | ".join(seen)
    if origin is list:
        (arg,) = typing.get_args(tp) or (Any,)
        inner = _fmt_type(arg)
        return f"list of ({inner})" if " | " in inner else f"list of {inner}"
    if origin is tuple:
        return "[" + ", ".join(_fmt_type(a) for a in typing.get_args(tp)) + "]"
    if origin is dict:
        k, v = typing.get_args(tp) or (Any, Any)
        return f"mapping {_fmt_type(k)} → {_fmt_type(v)}"
    names = {str: "string", float: "number", int: "integer", bool: "boolean"}
    if tp in names:
        return names[tp]
    return getattr(tp, "__name__", str(tp))


def _literals(tp: Any) -> list[Any]:
    tp = _strip_annotated(tp)
    if typing.get_origin(tp) is typing.Literal:
        return list(typing.get_args(tp))
    out: list[Any] = []
    if typing.get_origin(tp) in (typing.Union, types.UnionType, list):
        for a in typing.get_args(tp):
            out += [x for x in _literals(a) if x not in out]
    return out


def _bounds(metadata: list[Any]) -> list[str]:
    out = []
    for m in metadata:
        for cls, sym, attr in (
            (at.Gt, ">", "gt"),
            (at.Ge, "≥", "ge"),
            (at.Lt, "<", "lt"),
            (at.Le, "≤", "le"),
        ):
            if isinstance(m, cls):
                out.append(f"{sym} {getattr(m, attr)}")
        if isinstance(m, at.MinLen):
            out.append(f"at least {m.min_length} item(s)")
        if isinstance(m, at.MaxLen):
            out.append(f"at most {m.max_length} item(s)")
    return out


def _yaml(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, BaseModel):
        if not v.model_fields_set:
            return "every field at its default"
        return "``" + _yaml(v.model_dump(exclude_unset=True)) + "``"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_yaml(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_yaml(x) for x in v) + "]"
    return str(v)


def _default(field) -> str:
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        try:
            value = field.default_factory()
        except TypeError:
            return "computed"
        return _yaml(value) if isinstance(value, BaseModel) else f"``{_yaml(value)}``"
    if field.default is PydanticUndefined:
        return "**required**"
    return f"``{_yaml(field.default)}``"


def _cell(text: str) -> list[str]:
    lines = (text or "").splitlines() or [""]
    return lines


def _description(model: type[BaseModel], name: str, field, comments: dict[str, str]) -> str | None:
    comment, desc = comments.get(name), field.description
    if comment and desc:
        return comment if desc in comment else f"{comment} ({desc})"
    if comment or desc:
        return comment or desc
    held = [m for m in _models_in(field.annotation) if _shown(m)]
    if len(held) == 1 and held[0].__doc__:
        return inspect.cleandoc(held[0].__doc__).split("\n\n")[0].replace("\n", " ")
    return None


def _own_fields(model: type[BaseModel]) -> tuple[type[BaseModel] | None, list[str]]:
    """(the base model whose fields are listed apart, the names this model adds or changes)."""
    bases = [b for b in model.__bases__ if issubclass(b, BaseModel) and b.__name__ not in _ROOTS and b.model_fields]
    if not bases:
        return None, list(model.model_fields)
    base = bases[0]
    own = [n for n in model.model_fields if n not in base.model_fields or n in inspect.get_annotations(model)]
    return base, own


def reachable(root: type[BaseModel], done: set | frozenset = frozenset()) -> list[type[BaseModel]]:
    """`root` and every model it holds (its fields' types, their bases), breadth first."""
    order: list[type[BaseModel]] = []
    todo = [root]
    while todo:
        m = todo.pop(0)
        if m in order or m in done or not _shown(m):
            continue
        order.append(m)
        base, _ = _own_fields(m)
        if base is not None:
            todo.append(base)
        for f in m.model_fields.values():
            todo += _models_in(f.annotation)
    return order


def rows(model: type[BaseModel]) -> list[dict[str, str | None]]:
    """One row per field the model's table lists: key, type, default, allowed, description (None
    when the field has none)."""
    comments = _attr_docs(model)
    _, own = _own_fields(model)
    out = []
    for name in own:
        field = model.model_fields[name]
        allowed = [f"``{_yaml(v)}``" for v in _literals(field.annotation)] + _bounds(field.metadata)
        out.append(
            {
                "field": name,
                "key": field.alias or name,
                "type": _fmt_type(field.annotation),
                "default": _default(field),
                "allowed": ", ".join(allowed),
                "description": _description(model, name, field, comments),
            }
        )
    return out


def model_lines(model: type[BaseModel], warn) -> list[str]:
    """The reST of one model's table; `warn(message)` for a field without a description."""
    base, own = _own_fields(model)
    title = model.__name__.lstrip("_")
    doc = inspect.cleandoc(model.__doc__) if model.__doc__ and model.__doc__ != BaseModel.__doc__ else ""
    lines = [f".. _{_anchor(model)}:", "", f".. rubric:: {title}", "   :heading-level: 3", ""]
    if doc:
        lines += [*doc.splitlines(), ""]
    lines += [f"Python: :class:`{model.__module__}.{model.__qualname__}`.", ""]
    if base is not None:
        lines += [f"Also every field of :ref:`{base.__name__.lstrip('_')} <{_anchor(base)}>`.", ""]
    if not own:
        return lines
    lines += [
        ".. list-table::",
        "   :header-rows: 1",
        "   :widths: 14 18 12 16 40",
        "",
        "   * - key",
        "     - type",
        "     - default",
        "     - allowed",
        "     - description",
    ]
    for row in rows(model):
        desc = row["description"]
        if desc is None:
            warn(
                f"config field {model.__qualname__}.{row['field']} has no description: give it "
                "Field(description=...) or a #: comment"
            )
            desc = ""
        lines += [
            f"   * - ``{row['key']}``",
            f"     - {row['type']}",
            f"     - {row['default']}",
            f"     - {row['allowed']}",
        ]
        desc_lines = _cell(desc)
        lines += [f"     - {desc_lines[0]}"] + [f"       {ln}" for ln in desc_lines[1:]]
    lines.append("")
    return lines


class ConfigRefDirective(SphinxDirective):
    """``.. ftqp-config:: dotted.path.Model``: the tables of the model and every model it holds
    (a model already shown on the page by an earlier directive is linked, not repeated)."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        done = self.env.temp_data.setdefault("ftqp_config_done", set())
        order = reachable(_import(self.arguments[0]), done)
        done.update(order)
        lines: list[str] = []
        for m in order:
            lines += model_lines(m, lambda msg: logger.warning(msg, location=(self.env.docname, self.lineno)))
        out = nodes.container()
        self.state.nested_parse(StringList(lines, source=f"<ftqp-config {self.arguments[0]}>"), 0, out)
        return out.children


def _always_reread(app, env, added, changed, removed):
    """Pages with the directive are read again on every build: their source is the models, which
    Sphinx does not watch."""
    return ["config"] if "config" in env.found_docs else []


def setup(app):
    app.add_directive("ftqp-config", ConfigRefDirective)
    app.connect("env-get-outdated", _always_reread)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
