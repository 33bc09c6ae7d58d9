"""Every public name of the API reference has a docstring (issue 17 §1).

The build checks it too (``docs/conf.py``: an undocumented public module, class, function,
method or property that autodoc renders is a warning, an error under ``-W`` in .ci/run); this test
walks the same modules without Sphinx, so that the suite says it first. Inherited docstrings count
(as in autodoc). ``DOCSTRING_PENDING`` in ``docs/conf.py`` lists the names still missing in the
rooms other work is rewriting; it may only name those rooms, and only names that still lack one.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import runpy

from tests.conftest import ROOT

CONF = runpy.run_path(str(ROOT / "docs" / "conf.py"))


def api_modules() -> list[str]:
    """The modules of the API pages: ``ftqp`` and the packages autosummary walks (docs/api/index.md)."""
    text = (ROOT / "docs" / "api" / "index.md").read_text()
    block = text.split(".. autosummary::", 1)[1].split("```", 1)[0]
    roots = [ln.strip() for ln in block.splitlines() if re.match(r"^\s+ftqp[\w.]*\s*$", ln)]
    assert roots, "no modules under the autosummary of docs/api/index.md"
    out = ["ftqp"]
    for name in roots:
        mod = importlib.import_module(name)
        out.append(name)
        if hasattr(mod, "__path__"):
            out += [info.name for info in pkgutil.walk_packages(mod.__path__, name + ".")]
    return out


def public_names(modname: str) -> list[tuple[str, object]]:
    mod = importlib.import_module(modname)
    out: list[tuple[str, object]] = [(modname, mod)]
    if hasattr(mod, "__path__") and modname != "ftqp":
        return out  # a package's page lists its modules only (docs/_templates/autosummary/module.rst)
    names = getattr(mod, "__all__", None)
    if names is None:
        names = [n for n, v in vars(mod).items() if not n.startswith("_") and getattr(v, "__module__", None) == modname]
    for n in names:
        v = getattr(mod, n)
        if not (inspect.isclass(v) or inspect.isfunction(v)):
            continue  # data: documented by its #: comment where it has one
        if not getattr(v, "__module__", "").startswith("ftqp"):
            continue
        out.append((f"{modname}.{n}", v))
        if inspect.isclass(v):
            for a, x in vars(v).items():
                if a.startswith("_"):
                    continue
                if isinstance(x, (staticmethod, classmethod)):
                    x = x.__func__
                if inspect.isfunction(x) or isinstance(x, property):
                    out.append((f"{modname}.{n}.{a}", getattr(v, a) if not isinstance(x, property) else x))
    return out


def has_doc(name: str, obj: object) -> bool:
    if isinstance(obj, property):
        cls_name, attr = name.rsplit(".", 2)[-2:]
        doc = obj.__doc__
        if not doc:  # inherited from a base class's property of the same name
            owner = next(v for n, v in public_names_cache.items() if n.endswith("." + cls_name))
            doc = next((getattr(b, attr).__doc__ for b in owner.__mro__[1:] if attr in vars(b)), None)
        return bool((doc or "").strip())
    if inspect.isclass(obj):
        return bool((obj.__doc__ or "").strip()) and not (obj.__doc__ or "").startswith(obj.__name__ + "(")
    return bool((inspect.getdoc(obj) or "").strip())


public_names_cache: dict[str, object] = {}


def test_every_public_name_of_the_api_pages_has_a_docstring():
    items = [x for m in api_modules() for x in public_names(m)]
    public_names_cache.update({n: v for n, v in items if inspect.isclass(v)})
    assert len(items) > 300, len(items)
    missing = sorted(n for n, v in items if not has_doc(n, v) and n not in CONF["DOCSTRING_PENDING"])
    assert not missing, f"public names without a docstring: {', '.join(missing)}"


def test_pending_docstrings_are_only_in_the_rooms_being_rewritten_and_still_missing():
    pending = CONF["DOCSTRING_PENDING"]
    rooms = CONF["DOCSTRING_PENDING_ROOMS"]
    assert all(n.startswith(rooms) for n in pending), sorted(n for n in pending if not n.startswith(rooms))
    items = dict(x for m in api_modules() for x in public_names(m))
    public_names_cache.update({n: v for n, v in items.items() if inspect.isclass(v)})
    gone = sorted(n for n in pending if n not in items)
    assert not gone, f"DOCSTRING_PENDING names no public name any more: {gone}"
    filled = sorted(n for n in pending if has_doc(n, items[n]))
    assert not filled, f"these have a docstring now: remove them from DOCSTRING_PENDING in docs/conf.py: {filled}"
