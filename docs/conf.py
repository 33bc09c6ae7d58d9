"""Sphinx configuration of ftqp's documentation site.

Build (warnings are errors)::

    pip install -e ".[docs]"
    sphinx-build -W --keep-going -b html docs docs/_build/html

Markdown pages (MyST), the Furo theme, the API reference generated from the docstrings
(autodoc + autosummary, Google/NumPy sections by napoleon, type hints by
sphinx-autodoc-typehints) and the CLI reference from ``ftqp.cli.main.build_parser`` (sphinx-argparse).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import ftqp  # noqa: E402

project = "ftqp"
author = "ftqp developers"
copyright = "2026, ftqp developers"
release = version = ftqp.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_autodoc_typehints",
    "sphinxarg.ext",
    "configref",
]

smartquotes = False  # keep "--help" and quotes as typed (the CLI page)
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# Markdown files in docs/ that are data or results, not pages of the site
exclude_patterns = ["_build", "bench/**", "failures/**", "reports/**", "README.md", "**/.*"]
templates_path = ["_templates"]

myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"show-inheritance": True, "undoc-members": True}  # members: by the page (packages list modules only)
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# an attribute named like another class's (``type``, ``s``) makes Sphinx find several targets for a
# plain word in a docstring: that ambiguity is not a broken reference
suppress_warnings = ["ref.python"]
typehints_use_signature = False
typehints_use_signature_return = False
always_document_param_types = False
napoleon_google_docstring = True
napoleon_numpy_docstring = True
napoleon_use_rtype = False

html_theme = "furo"
html_title = f"ftqp {release}"
html_static_path: list[str] = []


# -- plain-text math in the docstrings ------------------------------------------------------------
# ftqp's docstrings write the paper's math as text (style.md: "math in the docstring"), with
# |x| for an absolute value or a norm; reST would read |x| as a substitution reference. Escape
# those bars when the docstring is rendered (help() keeps the plain text), except in ``literals``,
# literal blocks (after ::) and line blocks or grid tables (a line starting with '| ' or '+-').
import re  # noqa: E402

_LITERAL = re.compile(r"(``.+?``)")


def _escape_bars(line: str) -> str:
    parts = _LITERAL.split(line)
    return "".join(p if p.startswith("``") else p.replace("|", r"\|") for p in parts)


def _plain_math(app, what, name, obj, options, lines: list[str]) -> None:
    literal_indent = None
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if literal_indent is not None:
            if stripped and indent <= literal_indent:
                literal_indent = None
            else:
                continue
        if stripped.rstrip().endswith("::"):
            literal_indent = indent
        if "|" in line and not stripped.startswith(("| ", "+-", "+=")) and stripped != "|":
            lines[i] = _escape_bars(line)


# -- every public name has a docstring -------------------------------------------------------------
# autodoc shows undocumented members too (undoc-members above), and every public module, class,
# function, method or property it renders without a docstring is a warning (an error under -W).
# Inherited docstrings count (autodoc_inherit_docstrings, the default). Data and class attributes
# are documented by their ``#:`` comments where they have one and are not required.
from sphinx.util import logging as _sphinx_logging  # noqa: E402

_log = _sphinx_logging.getLogger("ftqp.docstrings")
#: kinds of objects that must have a docstring
_REQUIRED = {"module", "class", "exception", "function", "method", "property", "classmethod", "staticmethod"}
#: names without a docstring yet in rooms other work is rewriting now (docstring edits there would
#: conflict); reported as a note, not a warning, until they are filled. Only these two rooms may
#: appear here (tests/docs/test_docstrings.py checks it).
DOCSTRING_PENDING_ROOMS = ("ftqp.sim.", "ftqp.control.acceleration.")
DOCSTRING_PENDING: set[str] = set()
_missing: list[str] = []


def _require_docstring(app, what, name, obj, options, lines: list[str]) -> None:
    if what not in _REQUIRED or any(line.strip() for line in lines):
        return
    if any(part.startswith("_") for part in name.split(".")):
        return
    if what in ("class", "function", "exception") and not getattr(obj, "__module__", "ftqp").startswith("ftqp"):
        return  # a name imported from another package (typing's Callable): documented there
    if name in DOCSTRING_PENDING:
        _missing.append(name)
        return
    _log.warning("public name %s has no docstring", name, type="ftqp", subtype="docstring")


def _report_pending(app, exception) -> None:
    if exception is None and _missing:
        _log.info("docstrings still pending (DOCSTRING_PENDING): %s", ", ".join(sorted(set(_missing))))


def setup(app):
    app.connect("autodoc-process-docstring", _plain_math)
    app.connect("autodoc-process-docstring", _require_docstring, priority=100)  # before typehints adds lines
    app.connect("build-finished", _report_pending)
