"""The README's front door stays true: CI runs its quick start verbatim, its commands exist."""

from __future__ import annotations

import re
import subprocess

from ftqp.cli.main import build_parser
from ftqp.files.shipped import resolve_config
from tests.conftest import ROOT

README = (ROOT / "README.md").read_text()


def _quick_start() -> list[str]:
    section = README.split("## Quick start", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block, "no bash block in the quick start"
    return [ln for ln in block.group(1).splitlines() if ln.strip()]


def test_quick_start_is_exactly_two_commands():
    """The first line makes a venv, installs ftqp and runs a shipped config (a path or a name);
    the second is the test command."""
    lines = _quick_start()
    assert len(lines) == 2, lines
    assert lines[0].startswith("python3 -m venv .venv && . .venv/bin/activate && ")
    assert "pip install . && ftqp run " in lines[0]
    config = lines[0].split("ftqp run ", 1)[1].split()[0]
    assert resolve_config(config).resolve() == (ROOT / "configs/fig5.yaml").resolve()
    assert lines[1] == 'pip install -e ".[test,solvers,robots]" && pytest -q'


def test_ci_runs_the_readme_quick_start_verbatim():
    """.ci/run runs exactly the README quick-start lines, in order (it reads them from README.md
    with the same extraction that `--print` shows), after deleting an old .venv; it captures their
    output and checks the test command's skips (tests/skips_allowed.py) before the linters."""
    proc = subprocess.run(["bash", str(ROOT / ".ci/run"), "--print"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == _quick_start()
    ci = (ROOT / ".ci/run").read_text()
    assert ci.index("rm -rf .venv") < ci.index('eval "$line"')
    assert ci.index('eval "$line" > >(tee -a "$log") 2>&1') < ci.index('python -m tests.skips_allowed "$log"')
    assert ci.index('python -m tests.skips_allowed "$log"') < ci.index("ruff check ftqp tests")
    assert ci.index("ruff check ftqp tests") < ci.index("ruff format --check ftqp tests")


def test_readme_ftqp_commands_parse():
    parser = build_parser()
    blocks = "\n".join(re.findall(r"```bash\n(.*?)```", README, re.S))
    cmds = re.findall(r"^(ftqp [^\n#]+?)\s*(?:#.*)?$", blocks, re.M)
    assert len(cmds) >= 4
    for cmd in cmds:
        argv = cmd.split()[1:]
        parser.parse_args(argv)  # raises SystemExit on an unknown command or option


def test_readme_has_no_unfilled_placeholders():
    for marker in ("RESULTS_TABLE", "SPEED_TABLES", "FIG4_NUMBERS", "TBD"):
        assert marker not in README, marker


def test_readme_is_a_short_front_door_whose_links_exist():
    """At most ~200 lines (issue 17: the detail lives on the site's pages), and every relative link
    and picture points at a file of the repository (the site's sources under docs/)."""
    assert len(README.splitlines()) <= 200, len(README.splitlines())
    targets = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README)
    local = [t for t in targets if not re.match(r"^[a-z]+://", t)]
    assert len(local) >= 10, local
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, missing
    for page in ("docs/guide/reproduction.md", "docs/guide/physics.md", "docs/guide/campaigns.md"):
        assert page in local, page
