"""One table of measure kinds (ftqp.measures.kinds): its attributes, block slots and want bits agree
with the measures the kernels compute, and every caller refuses an unknown kind with its own error."""

from __future__ import annotations

import typing

import numpy as np
import pytest

import ftqp
from ftqp.control.controllers import MeasureTerm
from ftqp.errors import ConfigError, InputError, WeightsError
from ftqp.experiment.config import MeasureSpec
from ftqp.measures.jointwise import Jointwise, compute, workspace
from ftqp.measures.kinds import KINDS, MEASURE_KINDS, measure_kind
from ftqp.measures.weights import global_max
from tests.conftest import PANDA, PANDA_Q2


@pytest.mark.parametrize("kind", KINDS)
def test_table_row_matches_the_measures_block(kind):
    robot = ftqp.load_robot(PANDA)
    n = robot.nq
    spec = MEASURE_KINDS[kind]
    full = Jointwise.empty(n)
    compute(workspace(robot), PANDA_Q2, full.block)
    k, dk = full.measure(kind)
    assert k is getattr(full, spec.value) and dk is getattr(full, spec.jacobian)
    assert np.array_equal(full.block[spec.slot * n : (spec.slot + 1) * n], k)
    only = Jointwise.empty(n)  # the want bit alone gives this kind's numbers
    compute(workspace(robot), PANDA_Q2, only.block, spec.want)
    k1, dk1 = only.measure(kind)
    assert np.allclose(k1, k, rtol=1e-12, atol=1e-12) and np.allclose(dk1, dk, rtol=1e-12, atol=1e-12)
    assert np.any(k != 0)


def test_config_schema_offers_the_table_kinds():
    assert set(typing.get_args(MeasureSpec.model_fields["kind"].annotation)) == set(KINDS)


def test_unknown_kind_is_each_callers_error():
    robot = ftqp.load_robot(PANDA)
    with pytest.raises(ValueError, match="allowed: torque, acceleration, swing"):
        measure_kind("effort")
    with pytest.raises(ConfigError, match=r"measure\.kind"):
        MeasureTerm("effort", np.eye(robot.nq))
    with pytest.raises(WeightsError, match="unknown measure kind 'effort'"):
        global_max(robot, "effort", np.eye(robot.nq))
    with pytest.raises(InputError, match="unknown measure kind 'effort'"):
        measure_kind("effort", InputError)
