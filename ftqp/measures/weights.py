"""Comprehensive measure f_k = kᵀ W k (2), its gradient 2[Dk]ᵀWk (3), weight presets and maxima.

Weight presets (``weights`` in a run config, or :func:`weights_matrix`):

* ``normalized`` — eq (46): W = diag(1/k_max,i²) scaled so the largest entry is 1, where
  k_max,i = max |k_i| over the joint ranges is *found numerically* (:func:`jointwise_max`);
* ``{focus: [joint names]}`` — eq (47): ones on the chosen joints, zeros elsewhere;
* ``{diag: [w_1, ..., w_n]}`` or a list of n numbers — a diagonal;
* an n×n nested list — a full symmetric positive semidefinite matrix.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ftqp.errors import WeightsError
from ftqp.measures import kernels
from ftqp.measures.jointwise import Jointwise, compute, jointwise_batch, workspace
from ftqp.measures.kinds import measure_kind
from ftqp.measures.maxima import Maximum, multistart_max
from ftqp.model.robot import Robot


def check_weights(W, n: int, what: str = "W") -> np.ndarray:
    """W as an n×n float array, or a :class:`WeightsError` saying why it is not symmetric PSD."""
    try:
        arr = np.array(W, dtype=float)
    except (TypeError, ValueError):
        raise WeightsError(f"{what} must be a numeric n×n matrix (n = {n}), got {W!r}") from None
    if arr.shape != (n, n):
        raise WeightsError(f"{what} must be {n}×{n} for this robot, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise WeightsError(f"{what} has non-finite entries")
    scale = max(float(np.max(np.abs(arr))), 1e-300)
    if np.max(np.abs(arr - arr.T)) > 1e-12 * scale:
        raise WeightsError(f"{what} must be symmetric")
    eig = np.linalg.eigvalsh(0.5 * (arr + arr.T))
    if eig[0] < -1e-12 * scale:
        raise WeightsError(f"{what} must be positive semidefinite; smallest eigenvalue {eig[0]:.3g}")
    return np.ascontiguousarray(0.5 * (arr + arr.T))


def criterion(k: np.ndarray, dk: np.ndarray, W: np.ndarray, grad: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """f = kᵀWk (2) and ∇f = 2[Dk]ᵀWk (3)."""
    n = k.shape[0]
    if dk.shape != (n, n) or W.shape != (n, n) or (grad is not None and grad.shape != (n,)):
        raise WeightsError(f"criterion needs k (n), Dk (n×n), W (n×n) with one n; got {k.shape}, {dk.shape}, {W.shape}")
    if grad is None:
        grad = np.empty(n)
    tmp = np.empty(n)
    f = kernels.criterion(k, dk, W, grad, tmp)
    return f, grad


def jointwise_max(
    robot: Robot, kind: str = "torque", *, samples: int = 512, starts: int = 6, seed: int = 0
) -> np.ndarray:
    """k_max,i = max over the joint ranges of |k_i(q)| for every joint (the τ_max,i of eq 46).

    Unlimited joints range over [−π, π] (hinges) — a full turn covers every orientation.
    """
    _check_kind(kind)
    cache = robot.__dict__.setdefault("_kmax_cache", {})  # lives and dies with the robot
    key = (kind, samples, starts, seed)
    if key not in cache:
        cache[key] = _jointwise_max(robot, kind, samples, starts, seed)
    return cache[key].copy()


def _jointwise_max(robot: Robot, kind: str, samples: int, starts: int, seed: int, rows=None) -> np.ndarray:
    """k_max,i = max |k_i| for each joint i (or each of `rows`):
    :func:`~ftqp.measures.maxima.multistart_max` of ½k_i²."""
    rows = range(robot.nq) if rows is None else rows
    kmax = np.zeros(len(rows))
    ws = workspace(robot)
    out = Jointwise.empty(robot.nq)
    attr = _attr(kind)
    for r, i in enumerate(rows):

        def half_square(q, i=i):
            compute(ws, q, out.block)
            k, dk = out.measure(kind)
            return 0.5 * k[i] ** 2, k[i] * dk[i]

        def abs_values(Q, i=i):
            return np.abs(getattr(jointwise_batch(robot, Q), attr)[:, i])

        best = multistart_max(robot, half_square, abs_values, samples=samples, starts=starts, seed=seed + i)
        kmax[r] = np.sqrt(max(2.0 * best.value, 0.0))
    return kmax


def _attr(kind: str) -> str:
    return measure_kind(kind, WeightsError).value


def _check_kind(kind: str) -> None:
    measure_kind(kind, WeightsError)


def normalized(robot: Robot, kind: str = "torque") -> np.ndarray:
    """Eq (46): diag(1/k_max,i²) scaled so that its largest entry is 1.

    Joints whose measure is identically zero over the range get weight 0.
    """
    kmax = jointwise_max(robot, kind)
    if not np.max(kmax) > 0:
        raise WeightsError(
            f"normalized weights are undefined: the {kind} measure of robot '{robot.name}' is zero for every joint "
            "over the joint ranges (e.g. swing angles with every axis parallel to gravity)"
        )
    scale = np.max(kmax)
    w = np.zeros(robot.nq)
    nz = kmax > 1e-12 * scale
    w[nz] = 1.0 / kmax[nz] ** 2
    return np.diag(w / np.max(w))


def focus(robot: Robot, joints: list[str]) -> np.ndarray:
    """Eq (47): ones on the chosen joints, zeros elsewhere."""
    W = np.zeros((robot.nq, robot.nq))
    for name in joints:
        if name not in robot.joint_names:
            raise WeightsError(f"focus: unknown joint '{name}'; joints of this robot: {', '.join(robot.joint_names)}")
        k = robot.joint_names.index(name)
        W[k, k] = 1.0
    return W


def weights_matrix(robot: Robot, spec, kind: str = "torque", joints=None) -> np.ndarray:
    """The m×m W for a weight spec over the measured hinge/slide `joints` (names; default all n
    of ``robot.joint_names``, then m = n): ``"normalized"``, ``"identity"``, ``{"focus": [...]}``
    (names among `joints`), ``{"diag": [...]}``, a list of m numbers (a diagonal) or an m×m
    nested list / array.

    ``normalized`` (46) on a joint subset is the full robot's normalized W restricted to the
    subset and rescaled so its largest entry is 1 (k_max,i is a property of joint i over the
    joint ranges, whichever joints are measured). On a floating base, k_max,i is taken with the
    base (and any ball joint) at the model's reference pose ``qpos0``, the hinges and slides over
    their ranges: the robot standing as written in its file.
    """
    _check_kind(kind)
    names = _subset(robot, joints)
    if names is None:
        return _weights_all(robot, spec, kind)
    m = len(names)
    rows = [robot.joint_names.index(j) for j in names]
    if isinstance(spec, str):
        if spec == "normalized":
            kmax = _kmax_rows(_fixed_twin(robot), kind, rows)
            scale = float(np.max(kmax))
            w = np.zeros(m)
            nz = kmax > 1e-12 * scale
            w[nz] = 1.0 / kmax[nz] ** 2
            if not scale > 0:
                raise WeightsError(
                    f"normalized weights are undefined: the {kind} measure of joints {', '.join(names)} is zero over "
                    "the joint ranges"
                )
            return np.diag(w / np.max(w))
        if spec == "identity":
            return np.eye(m)
    if isinstance(spec, dict) and set(spec) == {"focus"}:
        chosen = [spec["focus"]] if isinstance(spec["focus"], str) else list(spec["focus"])
        bad = [j for j in chosen if j not in names]
        if bad:
            raise WeightsError(f"focus: joints {bad} are not measured; measured joints: {', '.join(names)}")
        return np.diag([1.0 if j in chosen else 0.0 for j in names])
    if isinstance(spec, (str, dict)):
        return _weights_all(robot, spec, kind, m)
    arr = np.asarray(spec, dtype=float) if not isinstance(spec, np.ndarray) else spec
    if arr.ndim == 1:
        return check_weights(np.diag(arr), m, "diag")
    return check_weights(arr, m)


def _kmax_rows(robot: Robot, kind: str, rows: list[int]) -> np.ndarray:
    """k_max,i of :func:`jointwise_max` (same samples, starts and seeds) for the joints `rows` only."""
    cache = robot.__dict__.get("_kmax_cache", {})
    full = cache.get((kind, 512, 6, 0))
    if full is not None:
        return full[rows].copy()
    return _jointwise_max(robot, kind, 512, 6, 0, list(rows))


def _subset(robot: Robot, joints) -> list[str] | None:
    """`joints` as a list of hinge/slide names, None for all of them (on a fixed-base arm)."""
    if joints is None:
        if robot.nq == robot.nv == len(robot.joint_names):
            return None
        joints = robot.joint_names
    names = [joints] if isinstance(joints, str) else list(joints)
    bad = [j for j in names if j not in robot.joint_names]
    if bad:
        raise WeightsError(f"joints {bad} are not hinge/slide joints of this robot: {', '.join(robot.joint_names)}")
    if len(set(names)) != len(names):
        raise WeightsError(f"joints named twice: {names}")
    return None if names == robot.joint_names and robot.nq == len(names) else names


def _fixed_twin(robot: Robot) -> Robot:
    """The robot itself on a fixed base of hinges and slides; on a floating base, the robot
    loaded again with ``base="fixed"`` (the root welded where it stands: the free joint at
    qpos0), kept on the robot."""
    if robot.nq == robot.nv == len(robot.joint_names):
        return robot
    twin = robot.__dict__.get("_fixed_twin")
    if twin is None:
        load = robot.__dict__.get("_load")
        if robot.base != "floating" or load is None:
            raise WeightsError(
                f"normalized weights of robot '{robot.name}' need k_max over the joint ranges, found on the robot "
                "with its base fixed at qpos0; "
                + (
                    "this robot has ball joints: give the weights as identity, {focus: [...]}, {diag: [...]} or a matrix"
                    if robot.base != "floating"
                    else "this robot was not loaded from a file (ftqp.load_robot): give identity, focus, diag or a matrix"
                )
            )
        from ftqp.model.robot import load_robot

        path, kwargs = load
        twin = load_robot(path, **{**kwargs, "base": "fixed"})
        if twin.nq != len(twin.joint_names) or twin.joint_names != robot.joint_names:
            raise WeightsError(
                f"normalized weights of robot '{robot.name}': with the base fixed the robot still has ball joints; "
                "give identity, focus, diag or a matrix"
            )
        robot.__dict__["_fixed_twin"] = twin
    return twin


def _weights_all(robot: Robot, spec, kind: str, n: int | None = None) -> np.ndarray:
    n = robot.nq if n is None else n
    if isinstance(spec, str):
        if spec == "normalized":
            return normalized(robot, kind)
        if spec == "identity":
            return np.eye(n)
        raise WeightsError(
            f"unknown weights preset '{spec}'; allowed: normalized, identity, {{focus: [...]}}, {{diag: [...]}}, a matrix"
        )
    if isinstance(spec, dict):
        if set(spec) == {"focus"}:
            joints = spec["focus"]
            if isinstance(joints, str):
                joints = [joints]
            return focus(robot, list(joints))
        if set(spec) == {"diag"}:
            d = np.asarray(spec["diag"], dtype=float)
            if d.shape != (n,):
                raise WeightsError(f"diag must have {n} entries, got {d.shape}")
            return check_weights(np.diag(d), n)
        raise WeightsError(
            f"weights mapping must be {{focus: [joint names]}} or {{diag: [...]}}, got keys {sorted(spec)}"
        )
    arr = np.asarray(spec, dtype=float) if not isinstance(spec, np.ndarray) else spec
    if arr.ndim == 1:
        return check_weights(np.diag(arr), n, "diag")
    return check_weights(arr, n)


def global_max(
    robot: Robot, kind: str, W: np.ndarray, *, samples: int = 2048, starts: int = 12, seed: int = 0
) -> Maximum:
    """The global maximum of f_k = kᵀWk over the joint ranges (for normalised plots, Figs 5–6):
    :func:`~ftqp.measures.maxima.multistart_max` with the analytic gradient (3)."""
    _check_kind(kind)
    W = check_weights(W, robot.nq)
    return mixed_max(robot, [Term(kind, W)], samples=samples, starts=starts, seed=seed)


class Term(NamedTuple):
    """One term scale·kᵀWk of the comprehensive measure (2) (the fields of
    :class:`ftqp.control.controllers.MeasureTerm`, which the functions here accept too)."""

    kind: str
    W: np.ndarray
    scale: float = 1.0


def criterion_batch(batch, kind: str, W: np.ndarray) -> np.ndarray:
    """f_k = kᵀWk (2) at every row of a :class:`~ftqp.measures.jointwise.JointwiseBatch`."""
    K = getattr(batch, _attr(kind))
    return np.einsum("mi,ij,mj->m", K, W, K)


def criterion_values(robot: Robot, terms, Q: np.ndarray) -> np.ndarray:
    """f(q) = Σ_t scale_t·k_tᵀ W_t k_t (2) at every row of Q (`terms`: objects with kind, W, scale)."""
    b = jointwise_batch(robot, Q)
    f = np.zeros(len(Q))
    for t in terms:
        f += t.scale * criterion_batch(b, t.kind, t.W)
    return f


def mixed_max(robot: Robot, terms, *, samples: int = 2048, starts: int = 12, seed: int = 0) -> Maximum:
    """The global maximum of f = Σ_t scale_t·k_tᵀ W_t k_t over the joint ranges (`terms`: objects with
    kind, W, scale): :func:`~ftqp.measures.maxima.multistart_max` with the analytic gradient (3)."""
    ws = workspace(robot)
    out = Jointwise.empty(robot.nq)
    grad = np.empty(robot.nq)
    tmp = np.empty(robot.nq)

    def f_and_grad(q):
        compute(ws, q, out.block)
        if len(terms) == 1 and terms[0].scale == 1.0:  # one term (global_max): f and ∇f as they are
            k, dk = out.measure(terms[0].kind)
            return kernels.criterion(k, dk, terms[0].W, grad, tmp), grad.copy()
        f, g = 0.0, np.zeros(robot.nq)
        for t in terms:
            k, dk = out.measure(t.kind)
            f += t.scale * kernels.criterion(k, dk, t.W, grad, tmp)
            g += t.scale * grad
        return f, g

    return multistart_max(
        robot, f_and_grad, lambda Q: criterion_values(robot, terms, Q), samples=samples, starts=starts, seed=seed
    )
