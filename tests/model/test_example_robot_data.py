"""Robots from the optional example-robot-data package (`pip install 'ftqp[robots]'`)."""

from __future__ import annotations

from importlib import metadata

import numpy as np
import pytest

import ftqp
from tests.conftest import ROOT

HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())


def test_missing_package_says_which_extra(monkeypatch):
    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "distribution", missing)
    with pytest.raises(ftqp.ConfigError, match=r"pip install 'ftqp\[robots\]'"):
        ftqp.load_robot("example-robot-data:panda")


@pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")
def test_panda_from_example_robot_data_matches_the_shipped_mjcf():
    erd = ftqp.load_robot("example-robot-data:panda")
    ours = ftqp.load_robot(ROOT / "configs/robots/panda.xml")
    arm = [erd.joint_names.index(f"panda_joint{k}") for k in range(1, 8)]
    rng = np.random.default_rng(5)
    lo, hi = ours.joint_ranges()
    for _ in range(5):
        q = rng.uniform(lo, hi)
        qe = np.zeros(erd.nq)
        qe[arm] = q
        g_erd = ftqp.jointwise(erd, qe).g[arm]
        np.testing.assert_allclose(g_erd, ftqp.jointwise(ours, q).g, atol=1e-9 * max(1.0, np.abs(g_erd).max()))
    with pytest.raises(ftqp.ConfigError, match=r"no robot 'nope'.*panda"):
        ftqp.load_robot("example-robot-data:nope")
