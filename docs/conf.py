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
autodoc_default_options = {"show-inheritance": True}  # members: by the page (packages list modules only)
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


def setup(app):
    app.connect("autodoc-process-docstring", _plain_math)
