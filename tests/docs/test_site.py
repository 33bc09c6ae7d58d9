"""The documentation site's sources (docs/, issue 17 §1): every page is reachable from the index's
toctrees, and every ``ftqp …`` command on a page parses.

The build itself (``sphinx-build -W``, ~20–40 s here) runs in .ci/run, not in the suite.
"""

from __future__ import annotations

import re

from ftqp.cli.main import build_parser
from tests.conftest import ROOT

DOCS = ROOT / "docs"
#: the site's pages (the other Markdown under docs/ is data: bench/, failures/, reports/)
PAGES = [
    "index.md",
    "getting-started.md",
    *(f"guide/{g}.md" for g in ("measures", "controllers", "tasks", "robots", "physics", "campaigns", "mink")),
    "guide/benchmarks.md",
    "guide/reproduction.md",
    "math.md",
    "architecture.md",
    "config.md",
    "cli.md",
    "api/index.md",
    "api/ftqp.md",
]


def toctree_entries(text: str) -> list[str]:
    out = []
    for block in re.findall(r"```\{toctree\}\n(.*?)```", text, re.S):
        out += [line.strip() for line in block.splitlines() if line.strip() and not line.startswith(":")]
    return out


def test_every_page_is_reachable_from_the_index():
    seen, todo = set(), ["index"]
    while todo:
        page = todo.pop()
        seen.add(page)
        text = (DOCS / f"{page}.md").read_text()
        base = page.rsplit("/", 1)[0] + "/" if "/" in page else ""
        todo += [base + e for e in toctree_entries(text) if base + e not in seen]
    assert {p.removesuffix(".md") for p in PAGES} == seen


def test_commands_on_the_pages_parse():
    parser = build_parser()
    cmds = []
    for page in PAGES:
        blocks = "\n".join(re.findall(r"```bash\n(.*?)```", (DOCS / page).read_text(), re.S))
        cmds += re.findall(r"^(ftqp [^\n#]+?)\s*(?:#.*)?$", blocks, re.M)
    assert len(cmds) >= 2
    for cmd in cmds:
        parser.parse_args(cmd.split()[1:])  # SystemExit on an unknown command or option
