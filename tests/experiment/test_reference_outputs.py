"""Every shipped config, physics runs with a failure of each kind and a failure sweep give the
numbers they gave on the tree before the one-pipeline refactor (issue 13 §5), to 1e-9: the
``summary.json`` values (every key of the reference; new keys may be added) and every column of
``trajectory.csv`` but the wall time (new columns may be added) (``tests/reference/cases.py`` made the references)."""

from __future__ import annotations

import gzip
import json
import math
from importlib import metadata

import numpy as np
import pytest

from tests.reference.cases import CASES, OUTPUTS, SWEEPS, run_case, run_sweep

TOL = 1e-9


def _reference(name: str) -> dict:
    with gzip.open(OUTPUTS / f"{name}.json.gz", "rt") as fh:
        return json.load(fh)


def _close(a, b) -> bool:
    return math.isclose(a, b, rel_tol=TOL, abs_tol=TOL)


def assert_same(ref, got, where: str = "") -> None:
    """`got` holds every value of `ref` (numbers to 1e-9; `got` may have more keys; the verdict's
    reasons are sentences, compared by their number)."""
    if where.endswith("verdict_reasons"):  # sentences may be reworded: the same number of reasons
        assert isinstance(got, list) and len(got) == len(ref), f"{where}: {got!r} != {ref!r}"
        return
    if isinstance(ref, dict):
        assert isinstance(got, dict), f"{where}: {got!r} is not a mapping"
        missing = sorted(set(ref) - set(got))
        assert not missing, f"{where}: keys missing: {missing}"
        for k, v in ref.items():
            assert_same(v, got[k], f"{where}.{k}" if where else k)
    elif isinstance(ref, list):
        assert isinstance(got, list) and len(got) == len(ref), f"{where}: {got!r} != {ref!r}"
        for i, (a, b) in enumerate(zip(ref, got)):
            assert_same(a, b, f"{where}.{i}")
    elif isinstance(ref, bool) or ref is None or isinstance(ref, str):
        assert got == ref, f"{where}: {got!r} != {ref!r}"
    elif isinstance(ref, (int, float)):
        assert isinstance(got, (int, float)) and not isinstance(got, bool), f"{where}: {got!r} != {ref!r}"
        assert _close(float(ref), float(got)), f"{where}: {got!r} != {ref!r}"
    else:  # pragma: no cover - JSON has no other types
        raise AssertionError(f"{where}: unexpected {type(ref)}")


HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())


def _needs(spec: dict):
    if spec.get("needs") and not HAVE_ERD:
        pytest.skip("example-robot-data not installed (pip install '.[robots]')")


@pytest.mark.parametrize("name", sorted(CASES))
def test_run_matches_reference(name, tmp_path):
    _needs(CASES[name])
    ref = _reference(name)
    got = run_case(name, tmp_path / "out")
    missing = [c for c in ref["columns"] if c not in got["columns"]]
    assert not missing, f"trajectory.csv lost columns {missing}"
    a = np.asarray(ref["data"], dtype=float)
    b = np.asarray(got["data"], dtype=float)[:, [got["columns"].index(c) for c in ref["columns"]]]
    assert a.shape == b.shape
    bad = ~(np.isclose(b, a, rtol=TOL, atol=TOL) | (np.isnan(a) & np.isnan(b)))
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise AssertionError(f"trajectory.csv row {r} column {ref['columns'][c]}: {b[r, c]!r} != {a[r, c]!r}")
    assert_same(ref["summary"], got["summary"])


@pytest.mark.parametrize("name", sorted(SWEEPS))
def test_sweep_matches_reference(name):
    assert_same(_reference(name)["rows"], run_sweep(name))


def test_the_comparison_can_fail():
    with pytest.raises(AssertionError):
        assert_same({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 + 1e-6]})
    with pytest.raises(AssertionError):
        assert_same({"a": 1.0, "b": "x"}, {"a": 1.0})
