"""Every code block of the documentation site runs, from a temporary folder (issue 17 §1).

Each ```python and ```bash block of every page (docs/**/*.md, except the data folders bench/,
failures/ and reports/) is run the way a reader runs it: the blocks of one page in order, in one
temporary folder per page (with ``configs`` linked in, so that ``configs/fig6.yaml`` and the shipped
names both work), the Python blocks of a page in one namespace, every ``ftqp …`` line of a bash
block through :func:`ftqp.cli.main.main` in this process (one import for all of them).

An HTML comment on the line before a block says how it runs (invisible on the site):

- ``<!-- norun: REASON -->``: not run, and REASON says why (a cluster, minutes of physics, a
  package's install); the command lines are still parsed (tests/docs/test_site.py).
- ``<!-- run-with: SUBCOMMAND OPTIONS; ... -->``: OPTIONS are appended to each ``ftqp SUBCOMMAND``
  line of the block (argparse keeps the last value: ``--horizon 0.2`` makes a run short).
- ``<!-- tested: tests/…py -->``: the named test runs the block verbatim and checks what it does
  (it must read this page).

A bash block without ``norun`` may hold only ``ftqp`` lines (and comments). ``ftqp run`` and
``ftqp failure-sweep`` may exit 1 (a failed verdict: a hold stops the arm off its path); every other
command must exit 0.
"""

from __future__ import annotations

import os
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import ROOT

DOCS = ROOT / "docs"
DATA = ("bench", "failures", "reports", "_build", "api/generated")
#: subcommands whose exit status 1 is a verdict (the run worked, the task was left), not an error
VERDICT_EXIT = {"run", "failure-sweep"}


@dataclass
class Block:
    page: str
    line: int
    lang: str
    code: str
    note: tuple[str, str] | None  # (kind, text) of the comment before the block


def pages() -> list[Path]:
    out = []
    for p in sorted(DOCS.rglob("*.md")):
        rel = p.relative_to(DOCS).as_posix()
        if rel == "README.md" or rel.startswith(DATA):
            continue
        out.append(p)
    return out


_BLOCK = re.compile(r"^```(python|bash)\n(.*?)^```", re.S | re.M)
_NOTE = re.compile(r"^<!--\s*(norun|run-with|tested):\s*(.*?)\s*-->$")


def blocks(page: Path) -> list[Block]:
    text = page.read_text()
    out = []
    for m in _BLOCK.finditer(text):
        before = text[: m.start()].rstrip("\n").splitlines()
        note = _NOTE.match(before[-1].strip()) if before else None
        out.append(
            Block(
                page.relative_to(DOCS).as_posix(),
                text[: m.start()].count("\n") + 1,
                m.group(1),
                m.group(2),
                (note.group(1), note.group(2)) if note else None,
            )
        )
    return out


ALL = [b for p in pages() for b in blocks(p)]


def command_lines(code: str) -> list[str]:
    return [ln for ln in (re.sub(r"\s+#.*$", "", ln).strip() for ln in code.splitlines()) if ln and ln[0] != "#"]


def run_with(note: str) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for part in note.split(";"):
        sub, *opts = shlex.split(part)
        out[sub] = opts
    return out


def test_the_site_has_blocks_and_every_note_is_well_formed():
    assert len(ALL) >= 20, len(ALL)
    for b in ALL:
        where = f"docs/{b.page}:{b.line}"
        if b.note is None:
            continue
        kind, text = b.note
        if kind == "norun":
            assert len(text.split()) >= 4, f"{where}: a norun comment needs a reason of a few words, got {text!r}"
        elif kind == "tested":
            test = ROOT / text
            assert test.is_file(), f"{where}: {text} does not exist"
            assert b.page in test.read_text(), f"{where}: {text} does not read docs/{b.page}"
        else:
            subs = {ln.split()[1] for ln in command_lines(b.code) if ln.startswith("ftqp ")}
            assert set(run_with(text)) <= subs, (
                f"{where}: run-with names {set(run_with(text)) - subs}, not in the block"
            )


def test_bash_blocks_that_run_hold_only_ftqp_commands():
    for b in ALL:
        if b.lang == "bash" and (b.note is None or b.note[0] != "norun"):
            other = [ln for ln in command_lines(b.code) if not ln.startswith("ftqp ")]
            assert not other, f"docs/{b.page}:{b.line}: not an ftqp command (mark the block norun): {other}"


def _run_ftqp(line: str, extra: dict[str, list[str]], where: str) -> None:
    from ftqp.cli.main import main

    argv = shlex.split(line)[1:]
    sub = argv[0] if argv else ""
    argv += extra.get(sub, [])
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    allowed = {0, 1} if sub in VERDICT_EXIT else {0}
    assert rc in allowed, f"{where}: `ftqp {' '.join(argv)}` exited {rc}"


@pytest.mark.parametrize("page", sorted({b.page for b in ALL}))
def test_the_blocks_of_a_page_run(page, tmp_path, monkeypatch, capsys):
    """The page's blocks in order, from an empty temporary folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    os.symlink(ROOT / "configs", tmp_path / "configs")
    ns: dict = {"__name__": "__doc_block__"}
    for b in (b for b in ALL if b.page == page):
        where = f"docs/{b.page}:{b.line}"
        if b.note and b.note[0] in ("norun", "tested"):
            continue
        if b.lang == "python":
            exec(compile(b.code, where, "exec"), ns)
        else:
            extra = run_with(b.note[1]) if b.note else {}
            for line in command_lines(b.code):
                _run_ftqp(line, extra, where)
    capsys.readouterr()
