"""The step QP value (ftqp.control.qp): the arm's StepQP is a WholeBodyQP with no inequality rows."""

from __future__ import annotations

import numpy as np

from ftqp.control.qp import Residuals, StepQP, WholeBodyQP


def test_step_qp_is_a_whole_body_qp_without_inequality_rows():
    qp = StepQP.empty(4, 2)
    assert isinstance(qp, WholeBodyQP)
    assert (qp.n, qp.m, qp.p) == (4, 2, 0) and qp.G.shape == (0, 4) and qp.h.shape == (0,)
    np.testing.assert_array_equal(qp.H, np.eye(4))
    assert np.all(qp.lb == -np.inf) and np.all(qp.ub == np.inf)


def test_copy_keeps_the_class_and_owns_its_arrays():
    for qp in (StepQP.empty(3, 1), WholeBodyQP.empty(3, 1, 2)):
        snap = qp.copy()
        assert type(snap) is type(qp)
        for name in ("H", "c", "A", "b", "G", "h", "lb", "ub"):
            a, b = getattr(qp, name), getattr(snap, name)
            np.testing.assert_array_equal(a, b)
            assert not np.shares_memory(a, b) or a.size == 0
        qp.c[:] = 1.0
        assert np.all(snap.c == 0.0)


def test_residuals_name_each_violation():
    qp = WholeBodyQP.empty(2, 1, 1)
    qp.A[:] = [[1.0, 1.0]]
    qp.b[:] = [1.0]
    qp.G[:] = [[1.0, 0.0]]
    qp.h[:] = [0.25]
    qp.lb[:] = -1.0
    qp.ub[:] = 0.5
    r = qp.residuals(np.array([0.5, 0.75]))
    assert isinstance(r, Residuals)
    assert (r.eq, r.ineq, r.bounds) == (0.25, 0.25, 0.25)
    step = StepQP(qp.H, qp.c, qp.A, qp.b, qp.lb, qp.ub)
    assert step.residuals(np.array([0.5, 0.75])) == (0.25, 0.0, 0.25)  # no G rows: ineq is 0
