"""Shared constants of the test suite (one place for the paths every room uses).

The test folders mirror the package's rooms (tests/model, tests/measures, tests/control ...); the
random-robot generators and the Pinocchio reference builders live in :mod:`tests.helpers`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: the repository root (the checkout holding ftqp/, configs/, tasks/)
ROOT = Path(__file__).resolve().parents[1]
#: the shipped robot models
ROBOTS = ROOT / "configs" / "robots"
PANDA = ROBOTS / "panda.xml"
PLANAR = ROBOTS / "planar3.yaml"
#: two Panda configurations away from singularities and limits
PANDA_Q1 = np.full(7, 0.3)
PANDA_Q2 = np.array([-0.7, 0.4, -0.2, -1.9, 0.5, 1.2, -0.3])
