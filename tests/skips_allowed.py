"""The skips CI may report, each with why it can occur there, and the check ``.ci/run`` applies.

CI runs the README's quick start, whose test command installs every extra the tests need
(``pip install -e ".[test,solvers,robots]" && pytest -q``). A test skipped there is a published
claim that was not tested, so it fails CI, unless its reason is listed in :data:`ALLOWED`: a
condition of the machine CI runs on (who runs it, what the kernel lets a container do) that no
install can change.

``python -m tests.skips_allowed LOG`` reads pytest's report of skips (the ``SKIPPED [n] file:line:
reason`` lines of the short test summary; ``-ra`` in pyproject's addopts includes ``-rs``) from LOG,
the captured output of the test command, prints the counts and every skip, and exits 1 when a skip's
reason is not in :data:`ALLOWED` or when LOG holds no pytest result line.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

#: skip reason (verbatim, as the test gives it) -> where it is and why it can occur in CI
ALLOWED: dict[str, str] = {
    "root reads files whatever their permissions": (
        "tests/experiment/test_inputs_refused.py, the chmod 000 test: CI containers often run as root, "
        "who reads any file; test_unreadable_file_is_an_input_error_simulated covers every user"
    ),
    "root without a private mount namespace (unshare -m): a folder cannot be made read-only": (
        "tests/cli/test_install.py, the read-only package test: as root only a read-only bind mount "
        "in a private mount namespace makes a folder read-only, and containers without CAP_SYS_ADMIN "
        "refuse `unshare -m`"
    ),
}

#: a skip line of pytest's short test summary: count, file (and line), reason
SKIP_LINE = re.compile(r"^SKIPPED \[(\d+)\] (\S+?)(?::(\d+))?: (.*)$")
#: pytest's final line: "1103 passed, 2 skipped, 20 warnings in 140.12s (0:02:20)"
RESULT_LINE = re.compile(r"^=*\s*(\d+ (passed|failed|skipped|errors?)\b.*) in [\d.]+s")
COUNT = re.compile(r"(\d+) (passed|failed|skipped|errors?|xfailed|xpassed|deselected)\b")


def skips(report: str) -> list[tuple[int, str, str]]:
    """(count, file:line, reason) of every SKIPPED line of a pytest report."""
    out = []
    for line in report.splitlines():
        m = SKIP_LINE.match(line.rstrip())
        if m:
            where = m.group(2) + (f":{m.group(3)}" if m.group(3) else "")
            out.append((int(m.group(1)), where, m.group(4)))
    return out


def counts(report: str) -> dict[str, int] | None:
    """The outcome counts of the last pytest result line ({'passed': 1103, 'skipped': 2, ...}),
    None when the report has none (the tests did not run to the end)."""
    results = [m.group(1) for line in report.splitlines() if (m := RESULT_LINE.match(line.strip()))]
    if not results:
        return None
    return {word.rstrip("s") if word.startswith("error") else word: int(n) for n, word in COUNT.findall(results[-1])}


def check(report: str) -> list[str]:
    """The problems with a CI test report: each skip whose reason is not allowed, or no result."""
    problems = []
    if counts(report) is None:
        problems.append("no pytest result line: the test command did not run to the end")
    for n, where, reason in skips(report):
        if reason not in ALLOWED:
            problems.append(f"{n} skipped at {where}: {reason!r} is not an allowed skip in CI")
    return problems


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m tests.skips_allowed LOG", file=sys.stderr)
        return 2
    report = Path(args[0]).read_text(errors="replace")
    c = counts(report)
    print(f"skips_allowed: pytest counts {c}")
    for n, where, reason in skips(report):
        print(f"skips_allowed: {n} skipped at {where}: {reason}" + ("" if reason in ALLOWED else "  <- NOT ALLOWED"))
    problems = check(report)
    for p in problems:
        print(f"skips_allowed: {p}", file=sys.stderr)
    if problems:
        print(
            "skips_allowed: CI installs every extra; a skip must name a reason in tests/skips_allowed.py",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
