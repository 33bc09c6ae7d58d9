"""The acceleration step's guessed-active-set solve (:mod:`ftqp.solvers.active_set`) gives DAQP's
optimum: on a sequence of random strictly convex QPs whose active set changes (inequality rows and
bounds), with a trailing diagonal block in H as the contact forces' regularisation."""

from __future__ import annotations

import numpy as np
import pytest

from ftqp.control.qp import WholeBodyQP
from ftqp.solvers.active_set import GuessedDaqp

pytest.importorskip("daqp")
from ftqp.solvers.inequality import DaqpInequality


def _qp(rng, n=14, nf=6, m=4, p=12, drift=None):
    J = rng.standard_normal((8, n - nf))
    H = np.zeros((n, n))
    H[: n - nf, : n - nf] = J.T @ J + 1e-6 * np.eye(n - nf)
    H[n - nf :, n - nf :] = 1e-5 * np.eye(nf)
    c = rng.standard_normal(n)
    A = rng.standard_normal((m, n))
    b = rng.standard_normal(m)
    G = rng.standard_normal((p, n))
    h = rng.uniform(0.0, 1.0, p)
    lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    lb[:4], ub[:4] = -0.3, 0.3
    return WholeBodyQP(H, c, A, b, G, h, lb, ub)


def test_guess_matches_daqp_along_a_drifting_sequence():
    rng = np.random.default_rng(3)
    base = _qp(rng)
    guessed, ref = GuessedDaqp(), DaqpInequality()
    for i in range(60):
        qp = base.copy()
        s = 0.02 * i  # slow drift: the active set changes now and then
        qp.c = base.c + s * np.sin(np.arange(qp.n) + s)
        qp.h = base.h + 0.1 * np.cos(np.arange(qp.p) + s)
        x, y = guessed.solve(qp), ref.solve(qp)
        assert (x is None) == (y is None)
        if y is not None:
            assert np.max(np.abs(x - y)) <= 1e-9 * (1.0 + np.max(np.abs(y)))
    assert guessed.guessed > 20 and guessed.daqp_solves >= 1  # the guess held most of the time


def test_an_infeasible_qp_gives_none():
    rng = np.random.default_rng(5)
    qp = _qp(rng)
    qp.G = np.vstack([qp.G, qp.A[:1], -qp.A[:1]])
    qp.h = np.r_[qp.h, -1.0, -1.0]  # a x <= -1 and a x >= 1
    assert GuessedDaqp().solve(qp) is None
