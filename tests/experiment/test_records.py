"""The run records live in ftqp.experiment.records: the runner fills them, the run plots draw them,
and neither of those two modules imports the other (the old runner ↔ run_plots cycle)."""

from __future__ import annotations

import ast

import numpy as np

from ftqp.experiment import records, runner
from ftqp.viz import run_plots
from tests.conftest import ROOT


def _imported_modules(path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
    return names


def test_run_plots_does_not_import_the_runner():
    imported = _imported_modules(ROOT / run_plots.__file__)
    assert not any(m.startswith("ftqp.experiment.runner") for m in imported), imported
    assert "ftqp.experiment.records" in imported


def test_runner_uses_the_records_module():
    assert runner.Records is records.Records
    rec = records.Records(5, 3)
    assert rec.q.shape == (5, 3) and rec.rows == 0
    rec.q[:2] = 1.0
    rec.rows = 2
    assert np.array_equal(rec.view("q"), np.ones((2, 3)))
