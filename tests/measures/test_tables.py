"""Named kernel tables (ftqp.measures.tables): the step kernel's record names every buffer it reads.

The compiled step (:func:`ftqp.measures.kernels.assemble`) reads caller-owned buffers by address.
These tests prove that the one spec (:data:`ftqp.measures.kernels.STEP_TABLE`) lists exactly the
fields the kernel reads, that a controller fills every field with the array it names, and that
:meth:`TableSpec.build` refuses a table the kernel could read out of bounds.
"""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

from ftqp.control.controllers import ControllerParams, MeasureTerm, make_controller
from ftqp.measures import kernels
from ftqp.measures.tables import Buffer, Output, TableSpec, Value
from ftqp.measures.weights import normalized
from ftqp.model.kinematics import FrameTask
from ftqp.model.robot import load_robot
from tests.conftest import PANDA, PANDA_Q1


def _fields_read(fn) -> set[str]:
    src = inspect.getsource(fn.py_func)
    (var,) = re.findall(r"^\s*(\w+) = table\[0\]$", src, flags=re.M)
    return set(re.findall(rf"\b{var}\.(\w+)", src))


def test_step_table_lists_exactly_the_fields_the_kernel_reads():
    assert _fields_read(kernels.assemble) == set(kernels.STEP_TABLE.dtype.names)


@pytest.fixture(scope="module")
def panda_controllers():
    robot = load_robot(PANDA)
    task = FrameTask(robot, "ee", ["x", "y", "z", "rx", "ry", "rz"])

    class Still:
        def sample(self, t):
            return np.array([0.4, 0.0, 0.5]), np.zeros(3), np.eye(3), np.zeros(3)

    terms = [MeasureTerm("torque", normalized(robot)), MeasureTerm("swing", np.eye(7), 0.5)]
    out = {}
    for ctype in ("qp", "gradient_projection", "minimum_norm"):
        params = ControllerParams(type=ctype, cost="gauss_newton" if ctype == "qp" else "gradient", rate_cap=1.0)
        out[ctype] = make_controller(robot, task, Still(), terms, params)
    return out


@pytest.mark.parametrize("ctype", ["qp", "gradient_projection", "minimum_norm"])
def test_controller_fills_every_field_with_the_array_it_names(panda_controllers, ctype):
    c = panda_controllers[ctype]
    table = c._table
    named = {
        "site_pos": c.task._pos,
        "site_mat": c.task._mat,
        "jac": c._jac,
        "q": c._q,
        "lower": c.robot.lower,
        "upper": c.robot.upper,
        "caps": c.caps,
        "block": c._jw.block,
        "ref": c._ref,
        "W": c._W,
        "kinds": c._kinds,
        "scales": c._scales,
        "H": c.qp.H,
        "c": c.qp.c,
        "A": c.qp.A,
        "b": c.qp.b,
        "lb": c.qp.lb,
        "ub": c.qp.ub,
        "grad": c._grad,
    }
    for name, arr in named.items():
        assert table.address(name) == arr.ctypes.data, name
    addresses = table.addresses()
    assert set(addresses) == set(kernels.STEP_TABLE.buffers)
    assert len(set(addresses.values())) == len(addresses)  # no two fields alias one buffer
    rec = table.array[0]
    assert (rec["n"], rec["m"], rec["T"]) == (7, 6, 2)
    assert rec["cost"] == (kernels.COST_GAUSS_NEWTON if ctype == "qp" else kernels.COST_GRADIENT)
    assert rec["has_rot"] == 1 and rec["dt"] == c.params.dt and rec["damping"] == c.params.damping
    assert rec["feedback_gain"] == c.params.feedback_gain and rec["gain"] == c.params.gain
    # the kernel writes its scalar outputs into the record; the step reports them
    c.step(PANDA_Q1.copy(), 0.0)
    rec = table.array[0]
    assert c.info.f == rec["f"] > 0.0
    assert c.info.task_error == rec["task_error"] > 0.0
    assert (c.info.position_error, c.info.rotation_error) == (rec["position_error"], rec["rotation_error"])


SPEC = TableSpec(
    "demo",
    (
        Value("n", np.int64),
        Buffer("x", np.float64, lambda d: (d["n"], 2)),
        Buffer("idx", np.int64, lambda d: (d["n"],)),
        Value("k", np.float64),
        Output("y", np.float64),
    ),
)


def test_build_writes_addresses_and_values():
    x, idx = np.zeros((3, 2)), np.arange(3)
    t = SPEC.build({"x": x, "idx": idx}, n=3, k=0.5)
    assert t.array.shape == (1,) and t.array.dtype == SPEC.dtype
    assert t.address("x") == x.ctypes.data and t.address("idx") == idx.ctypes.data
    assert t.array[0]["n"] == 3 and t.array[0]["k"] == 0.5 and t.array[0]["y"] == 0.0
    view = t.view("y")
    t.array["y"] = 2.5  # what the kernel does; the view sees it
    assert view[0] == 2.5
    with pytest.raises(KeyError):
        t.view("x")


@pytest.mark.parametrize(
    ("buffers", "values", "message"),
    [
        ({"x": np.zeros((3, 2))}, {"n": 3, "k": 0.0}, "missing \\['idx'\\]"),
        ({"x": np.zeros((3, 2)), "idx": np.arange(3), "z": np.zeros(1)}, {"n": 3, "k": 0.0}, "unknown \\['z'\\]"),
        ({"x": np.zeros((3, 2)), "idx": np.arange(3)}, {"n": 3}, "missing \\['k'\\]"),
        ({"x": np.zeros((3, 2)), "idx": np.arange(3)}, {"n": 3, "k": 0.0, "y": 1.0}, "unknown \\['y'\\]"),
        ({"x": np.zeros((2, 2)), "idx": np.arange(3)}, {"n": 3, "k": 0.0}, "'x' must be .* >= 6 entries"),
        ({"x": np.zeros((3, 2)), "idx": np.zeros(3)}, {"n": 3, "k": 0.0}, "'idx' must be C-contiguous int64"),
        ({"x": np.zeros((2, 3)).T, "idx": np.arange(3)}, {"n": 3, "k": 0.0}, "contiguous=False"),
    ],
)
def test_build_refuses_a_table_the_kernel_could_misread(buffers, values, message):
    with pytest.raises(RuntimeError, match=message):
        SPEC.build(buffers, **values)


def test_spec_refuses_duplicate_names():
    with pytest.raises(ValueError, match="duplicate"):
        TableSpec("bad", (Value("n", np.int64), Buffer("n", np.float64, lambda d: (1,))))


def test_servo_table_lists_exactly_the_fields_the_kernel_reads():
    assert _fields_read(kernels.servo_into) == set(kernels.SERVO_TABLE.dtype.names)
