"""The torque plant's compiled row (:mod:`ftqp.experiment.loop.torque_row`) gives the Python row's
numbers: every column of the records (τ, the floor's forces on the contact bodies, the task errors,
...) bit for bit, the QP's normal forces and friction ratios (k × 3 products as loops instead of
numpy's BLAS) to 1e-15 relative, and the same fall (its time and reason), on humanoid_reach_physics
with a failure (its watched rows, a hold) and on a robot falling both ways (its base dropping, a
body that is not a contact's touching the floor)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from ftqp.experiment.build import FailureEvent, build
from ftqp.experiment.config import load_config
from ftqp.experiment.loop import Run, torque_row
from ftqp.experiment.records import _COLUMNS
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"
SUMMED = ("normal_force", "friction_ratio")


def _setup(tmp_path, raw: dict | None = None, name: str = "humanoid_reach_physics"):
    if raw is not None:
        path = tmp_path / "cfg.yaml"
        path.write_text(yaml.safe_dump(raw))
        cfg = load_config(path)
    else:
        cfg = load_config(CONFIGS / f"{name}.yaml")
    cfg.failures = []
    return build(cfg)


def _run(setup_fn, enabled: bool, until: float, events=()):
    old = torque_row.ENABLED
    torque_row.ENABLED = enabled
    try:
        r = Run(setup_fn(), events, settle_timeout=0.2)
        while not r.done() and r.k * r.dt < until - 1e-9:
            r.step()
    finally:
        torque_row.ENABLED = old
    return r


def _same(a: Run, b: Run) -> None:
    assert a._torque_row is not None and b._torque_row is None, "the compiled row must be in use (a) and not (b)"
    assert a.rec.rows == b.rec.rows and a.k == b.k
    assert (a.fell_at, a.fell_why) == (b.fell_at, b.fell_why)
    for name in _COLUMNS:
        if name == "step_us":
            continue
        x, y = a.rec.view(name), b.rec.view(name)
        if name in SUMMED:
            assert np.array_equal(np.isfinite(x), np.isfinite(y)), name
            fin = np.isfinite(y)
            d = np.abs(x[fin] - y[fin]) / np.maximum(1.0, np.abs(y[fin]))
            assert not d.size or d.max() <= 1e-15, f"{name} differs by {d.max():.3g}"
        else:
            assert np.array_equal(x, y, equal_nan=True), f"{name} differs"
    assert a.metrics() == b.metrics()


def test_compiled_row_equals_python_with_a_failure_and_hold(tmp_path):
    setup = lambda: _setup(tmp_path)  # noqa: E731
    ev = [FailureEvent("right_elbow_joint", 0.05, "free_swinging", 0.0, 0.0, "hold")]
    a, b = _run(setup, True, 0.12, ev), _run(setup, False, 0.12, ev)
    assert a.held_at is not None and a.live and a.live[0].state != "pending"
    _same(a, b)
    assert np.median(a.rec.view("contact_force")[:, 2]) > 100.0  # the left foot's floor force was recorded


@pytest.mark.parametrize("fall_height, why", [(0.05, "fall_height"), (10.0, "touched the floor")])
def test_compiled_row_equals_python_when_the_robot_falls(tmp_path, fall_height, why):
    raw = yaml.safe_load((CONFIGS / "humanoid_stand.yaml").read_text())
    raw["robot"]["path"] = str(CONFIGS / "robots" / "humanoid.xml")
    raw["initial"] = {"q": {"floating_base_z": 1.1}}
    raw["tasks"] = [{"type": "posture", "name": "posture", "weight": 1.0}]
    raw["measure"] = {"kind": "torque", "weights": "normalized", "joints": ["right_elbow_joint"]}
    raw["plant"]["fall_height"] = fall_height
    raw.pop("limits", None)
    setup = lambda: _setup(tmp_path, raw)  # noqa: E731
    a, b = _run(setup, True, 1.0), _run(setup, False, 1.0)
    assert a.fell_at is not None and why in a.fell_why
    _same(a, b)
