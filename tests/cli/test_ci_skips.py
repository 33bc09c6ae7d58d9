"""CI's skip check (tests/skips_allowed.py, run by .ci/run on the test command's output): a skip
whose reason is not documented fails it, on pytest's real report; the documented reasons are the
suite's own."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from tests import skips_allowed
from tests.conftest import ROOT

ALLOWED_REASON = next(iter(skips_allowed.ALLOWED))
OTHER_REASON = "example-robot-data not installed (pip install '.[robots]')"

TESTS = """
import pytest

@pytest.mark.skipif(True, reason={allowed!r})
def test_marked():
    pass

def test_passes():
    pass
"""
SKIPPING = """
def test_skips_inside():
    import pytest
    pytest.skip({other!r})
"""


def _pytest_report(tmp_path, source: str) -> str:
    """The output of `pytest -q -rs` on `source` (a test file in its own folder, no ftqp config)."""
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    (tmp_path / "test_x.py").write_text(textwrap.dedent(source))
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", "test_x.py"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTEST_ADDOPTS": "", "PYTHONDONTWRITEBYTECODE": "1"},
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def _check(tmp_path, report: str) -> subprocess.CompletedProcess:
    log = tmp_path / "ci.log"
    log.write_text(report)
    return subprocess.run(
        [sys.executable, "-m", "tests.skips_allowed", str(log)], cwd=ROOT, capture_output=True, text=True, timeout=60
    )


def test_an_undocumented_skip_reason_fails_the_check(tmp_path):
    """pytest's own report of two skips, one allowed and one not: the check exits 1 naming the
    other one (file, line, reason) and not the allowed one; without it the check passes."""
    report = _pytest_report(tmp_path, TESTS.format(allowed=ALLOWED_REASON) + SKIPPING.format(other=OTHER_REASON))
    assert skips_allowed.counts(report) == {"passed": 1, "skipped": 2}
    assert [r for _, _, r in skips_allowed.skips(report)] == [ALLOWED_REASON, OTHER_REASON]
    proc = _check(tmp_path, report)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    bad = [ln for ln in proc.stderr.splitlines() if "is not an allowed skip" in ln]
    assert len(bad) == 1 and OTHER_REASON in bad[0] and "test_x.py:" in bad[0], proc.stderr
    assert ALLOWED_REASON not in proc.stderr

    report = _pytest_report(tmp_path, TESTS.format(allowed=ALLOWED_REASON))
    proc = _check(tmp_path, report)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert ALLOWED_REASON in proc.stdout and "NOT ALLOWED" not in proc.stdout


def test_a_report_without_a_result_line_fails_the_check(tmp_path):
    """A test command that stopped before pytest's last line (or never ran pytest) is no pass."""
    proc = _check(tmp_path, "+ pip install -e .\nSuccessfully installed ftqp\n")
    assert proc.returncode == 1 and "no pytest result line" in proc.stderr


def test_every_allowed_reason_is_a_skip_of_the_suite():
    """Each documented reason is given verbatim by a test of this suite (the list cannot go stale),
    and says why it can occur in CI."""
    sources = {
        p: p.read_text()
        for p in (ROOT / "tests").rglob("*.py")
        if p.name not in ("skips_allowed.py", "test_ci_skips.py")
    }
    for reason, why in skips_allowed.ALLOWED.items():
        assert any(repr(reason) in text or f'"{reason}"' in text for text in sources.values()), reason
        assert len(why) > 40, reason
