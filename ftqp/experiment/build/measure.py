"""The criterion of a run (paper eqs. 2, 46, 47): the weight matrix W of each ``measure:`` term on
its joints, for the arm controllers (:class:`~ftqp.control.controllers.MeasureTerm`, every joint)
and for the whole-body one (:class:`~ftqp.control.wholebody.WholeBodyMeasure`, a joint subset)."""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp.errors import InputError
from ftqp.measures.weights import check_weights, weights_matrix


def _where(cfg, i: int) -> str:
    return f"measure.{i}" if isinstance(cfg.measure, list) else "measure"


def arm_terms(cfg, robot) -> list:
    """The terms on every joint of a fixed-base robot (W of :func:`ftqp.measures.weights.weights_matrix`)."""
    from ftqp.control.controllers import MeasureTerm

    out = []
    for i, m in enumerate(cfg.terms):
        try:
            W = weights_matrix(robot, m.weights, m.kind)
        except InputError as exc:
            raise cfg.error(str(exc), f"{_where(cfg, i)}.weights") from None
        out.append(MeasureTerm(m.kind, W, m.scale))
    return out


def wholebody_terms(cfg, robot, wb, contacts: list[str]) -> list:
    """The terms of a whole-body controller: W on each term's joints (default all hinge/slide
    joints), none of which may carry a contact (``math.md``, general dofs §7)."""
    from ftqp.control.wholebody import WholeBodyMeasure
    from ftqp.measures.general import check_contacts

    out = []
    for i, m in enumerate(cfg.terms):
        W = _weights(cfg, robot, wb, m, i)
        out.append(WholeBodyMeasure(m.kind, W, None if m.joints is None else tuple(m.joints), m.scale))
        try:
            check_contacts(wb.model, m.joints, contacts)
        except InputError as exc:
            raise cfg.error(str(exc), f"{_where(cfg, i)}.joints") from None
    return out


def _weights(cfg, robot, wb, spec, i: int) -> np.ndarray:
    """W of one measure term on its joints (``joints`` None: every hinge/slide joint): symmetric
    positive semidefinite and finite, of the joints' size (the check of arm configs)."""
    where = _where(cfg, i)
    joints = spec.joints if spec.joints is not None else wb.joint_names
    if spec.joints is not None:
        twice = sorted({j for j in joints if joints.count(j) > 1})
        if not joints or twice:
            what = f"named twice: {', '.join(twice)}" if twice else "an empty list"
            raise cfg.error(
                f"joints is {what}; give each measured hinge/slide joint once (leave joints out: all of them)",
                f"{where}.joints",
            )
    for j in joints:
        if j not in wb.joint_names:
            raise cfg.error(f"unknown joint '{j}'; hinge/slide joints: {', '.join(wb.joint_names)}", f"{where}.joints")
    n = len(joints)
    if spec.joints is None and not isinstance(robot, mujoco.MjModel) and wb.nq == wb.nv == robot.nq:
        try:  # a fixed arm: exactly the W of the arm controllers
            return weights_matrix(robot, spec.weights, spec.kind)
        except InputError as exc:
            raise cfg.error(str(exc), f"{where}.weights") from None
    w = spec.weights
    if w == "identity":
        return np.eye(n)
    if w == "normalized":
        return _sampled_normalized(wb, joints, spec.kind)
    arr = np.asarray(w, dtype=float) if isinstance(w, list) else None
    if arr is not None and arr.shape == (n,):
        arr = np.diag(arr)
    if arr is None or arr.shape != (n, n):
        raise cfg.error(
            f"weights on {n} joints: normalized, identity, {n} numbers (a diagonal) or an {n}×{n} matrix",
            f"{where}.weights",
        )
    try:
        return check_weights(arr, n, "weights")
    except InputError as exc:
        raise cfg.error(str(exc), f"{where}.weights") from None


def _sampled_normalized(wb, joints, kind: str, samples: int = 512, seed: int = 0) -> np.ndarray:
    """diag(1 / max|k_i|²) with max over a seeded sample of the hinge/slide joints in their ranges
    (unlimited ones in [−π, π]), the base at the neutral pose: the normalised weights of (46) on a
    joint subset (a sampled maximum, not the arm's multi-start search)."""
    from ftqp.measures.general import GeneralModel

    gm = GeneralModel(wb.model, list(joints))
    out = gm.empty()
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(wb.lower), wb.lower, -np.pi)
    hi = np.where(np.isfinite(wb.upper), wb.upper, np.pi)
    q = wb.neutral()
    best = np.zeros(len(joints))
    for _ in range(samples):
        q[wb.joint_qpos] = rng.uniform(lo, hi)
        gm.compute(q, out)
        best = np.maximum(best, np.abs(out.measure(kind)[0]))
    best[best <= 0] = 1.0
    return np.diag(1.0 / best**2)


__all__ = ["arm_terms", "wholebody_terms"]
