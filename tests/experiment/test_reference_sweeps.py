"""The shipped sweeps and the fig56 campaign (reduced) give the metrics they gave on the tree
before the failure loop was compiled (issue 16 §1), every one to 1e-9
(``tests/reference/sweeps.py`` made the references; its docstring lists the cases)."""

from __future__ import annotations

import pytest

from tests.experiment.test_reference_outputs import assert_same
from tests.reference.sweeps import CAMPAIGNS, SWEEPS, reference, run


@pytest.mark.parametrize("name", [*SWEEPS, *CAMPAIGNS])
def test_sweep_metrics_match_reference(name):
    ref, got = reference(name), run(name)
    assert len(got) == len(ref)
    for i, (a, b) in enumerate(zip(ref, got)):
        assert_same(a, b, f"{name}.{i}")
