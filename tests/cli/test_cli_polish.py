"""CLI polish (issue 6 §7): every option has help text, defaults are shown in --help, and the
tables fit the console width without cutting anything."""

from __future__ import annotations

import argparse
import io

import pytest
from rich.console import Console

import ftqp.cli.main as cli


def _parsers() -> dict[str, argparse.ArgumentParser]:
    root = cli.build_parser()
    (sub,) = [a for a in root._actions if isinstance(a, argparse._SubParsersAction)]
    return {"ftqp": root, **{f"ftqp {name}": p for name, p in sub.choices.items()}}


def test_every_option_of_every_command_has_help():
    parsers = _parsers()
    assert {"ftqp measure", "ftqp figure", "ftqp bench", "ftqp failure", "ftqp run", "ftqp configs"} <= set(parsers)
    missing = []
    for name, parser in parsers.items():
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if not (action.help or "").strip():
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
            if isinstance(action, argparse._SubParsersAction):
                missing += [f"{name} {c.dest}" for c in action._choices_actions if not (c.help or "").strip()]
    assert missing == []


def test_help_shows_every_default():
    """Each option with a default (other than None / off) shows it in its command's --help."""
    checked = 0
    for name, parser in _parsers().items():
        text = " ".join(parser.format_help().split())
        for action in parser._actions:
            if not action.option_strings or action.default in (None, False, argparse.SUPPRESS):
                continue
            checked += 1
            assert str(action.default) in text, f"{name} {action.option_strings[0]}: default {action.default!r}"
    assert checked >= 6
    run_help = " ".join(_parsers()["ftqp run"].format_help().split())
    assert "default: results/<config stem>/" in run_help


def test_help_formatter_does_not_repeat_a_stated_default():
    text = " ".join(_parsers()["ftqp bench"].format_help().split())
    assert "(default: every installed one)" in text and "every installed one) (default" not in text
    assert "(default: 7)" in text  # --repeat: added by the formatter


def test_console_width_when_not_a_terminal(monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)
    assert cli._width(io.StringIO()) == cli.PIPE_WIDTH
    monkeypatch.setenv("COLUMNS", "132")
    assert cli._width(io.StringIO()) is None  # rich then reads COLUMNS


@pytest.mark.parametrize(
    ("argv", "intact"),
    [
        (["measure", "panda", "--q", "0.1,-0.2,0.3,-1.5,0.2,1.4,-0.7"], ["-0.00421856", "0.00668415", "-0.472081"]),
        (["failure", "planar3", "--q", "0.3,0.2,-0.5"], ["-14.71", "settled"]),
        (["configs"], ["fig10_T3.25", "fig9_min"]),
        (["run", "fig8", "--horizon", "0.05", "--no-progress"], ["qp (gradient), solver daqp"]),
    ],
)
def test_tables_fit_80_columns(argv, intact, monkeypatch, tmp_path):
    """At 80 columns (wider tables than that are the measure table of a 7-joint arm and the
    failure table) every line fits and no number or name is cut or broken across lines."""
    monkeypatch.chdir(tmp_path)
    buf = io.StringIO()
    monkeypatch.setattr(cli, "console", Console(file=buf, width=80))
    assert cli.main(argv) == 0
    text = buf.getvalue()
    lines = text.splitlines()
    assert any("┃" in ln for ln in lines), "no table printed"
    assert max(len(ln) for ln in lines) <= 80, max(lines, key=len)
    assert "…" not in text  # nothing cut short to fit
    for word in intact:
        assert word in text, word
