"""Metrics of the paper's setting computed from the records after a run: the inverse-dynamics
torques of the executed motion (the paper's Figs 10 and 12 are *measured* torques; these are the
model's) and the global maximum of the criterion (for ``f_normalized``).

**Torques at a velocity jump.** Where the reference velocity is discontinuous — a constant-speed
path starts from rest at full speed and stops dead at its end (t = T), or turns a corner — the
commanded motion's acceleration is an impulse, Δq̇·δ(t − t_j): a finite difference across it is
Δq̇/dt, grows as 1/dt and says nothing about the motion (it made the peak of a constant-speed run
double when dt was halved). So q̈ is differentiated piecewise, never across such an instant
(:func:`joint_accelerations`, instants from ``path.velocity_jumps()``). The same holds where the
controller stops a joint dead at its limit (the QP bound (q_max − q)/dt: the step that lands on
the limit and the first one on it begin new pieces; Fig. 11's wrist joint w3 does so at
t ≈ 11.8 s). A row with no acceleration of its own (the last one, at t = T, after a dead stop; the
step that lands on a limit) gets τ = nan in the CSV, is left out of ``peak_abs_torque`` and
listed in the summary's ``torque_impulse_t``. The trapezoidal profile of Figs. 9–12 has no
velocity jump (only finite acceleration steps), so its peaks are unaffected and change by well
under 5% when dt is halved. The jump from rest into the first step's q̇ (before t = 0) is not
part of the record.
"""

from __future__ import annotations

import itertools

import mujoco
import numpy as np


def criterion_max(robot, terms) -> tuple[float, np.ndarray]:
    """max over the joint ranges of f = Σ scale·kᵀWk, and where (for ``f_normalized``).

    Terms of one kind sum into one W and use :func:`ftqp.measures.weights.global_max`. Terms of
    different kinds use the same method (seeded sample, then multi-start L-BFGS-B with the
    analytic gradient (3)) on the weighted sum."""
    from ftqp.measures.weights import global_max, mixed_max

    kinds = {t.kind for t in terms}
    if len(kinds) == 1:
        W = sum(t.scale * t.W for t in terms)
        best = global_max(robot, terms[0].kind, W)
    else:
        best = mixed_max(robot, terms)
    return best.value, best.q


def velocity_jump_rows(t: np.ndarray, q: np.ndarray, jumps=(), lower=None, upper=None) -> list[int]:
    """Rows k at which the commanded motion's velocity jumps between rows k − 1 and k: the first
    row at or after each reference jump time in `jumps`, and where a joint arrives at a joint
    limit (the QP's bound (q_max − q)/dt stops it dead: row k is the step that lands on the limit,
    row k + 1 the first one on it, so both start a new piece)."""
    rows = len(t)
    cuts = {int(np.searchsorted(t, tj, side="left")) for tj in jumps}
    if lower is not None and rows > 1:
        lo = np.where(np.isfinite(lower), lower, -np.inf)
        hi = np.where(np.isfinite(upper), upper, np.inf)
        eps = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(hi), hi, 0.0)))
        on = (q >= hi - eps) | (q <= lo + eps)
        arrive = np.flatnonzero(np.any(on[1:] & ~on[:-1], axis=1))  # step k lands on a limit
        cuts |= {int(k) for k in arrive} | {int(k) + 1 for k in arrive}
    return sorted(c for c in cuts if 0 < c < rows)


def joint_accelerations(qd: np.ndarray, dt: float, cuts=()) -> np.ndarray:
    """q̈ of the executed motion: the central difference of q̇ (one-sided at the ends), taken
    piecewise: never across a row in `cuts` (:func:`velocity_jump_rows`), where q̇ jumps. A row
    alone between two cuts has no acceleration of its own: nan."""
    rows = len(qd)
    qacc = np.full_like(qd, np.nan)
    if rows == 1:
        qacc[:] = 0.0  # a run of one row: at rest
    bounds = [0, *sorted(c for c in set(cuts) if 0 < c < rows), rows]
    for a, b in itertools.pairwise(bounds):
        if b - a > 1:
            qacc[a:b] = np.gradient(qd[a:b], dt, axis=0)
    return qacc


def joint_torques(
    robot, q: np.ndarray, qd: np.ndarray, dt: float, t: np.ndarray | None = None, jumps=()
) -> tuple[np.ndarray, np.ndarray]:
    """(τ, τ_gravity): inverse-dynamics torques of the executed motion, and their static part.

    τ_k = mj_inverse at (q_k, q̇_k, q̈_k) with q̈ from :func:`joint_accelerations` (never across
    a velocity jump: the reference's jump times `jumps` at the rows' times `t`, and joints
    arriving at their limits); τ_k is nan at a row with no acceleration of its own.
    τ_gravity_k = the same at zero velocity and acceleration (the paper's g)."""
    m = robot.model
    d = mujoco.MjData(m)
    rows = len(q)
    t = np.arange(rows) * dt if t is None else t
    qacc = joint_accelerations(qd, dt, velocity_jump_rows(t, q, jumps, robot.lower, robot.upper))
    tau = np.zeros_like(q)
    taug = np.zeros_like(q)
    for k in range(rows):
        d.qpos[:] = q[k]
        d.qvel[:] = qd[k]
        if np.all(np.isfinite(qacc[k])):
            d.qacc[:] = qacc[k]
            mujoco.mj_inverse(m, d)
            tau[k] = d.qfrc_inverse
        else:
            tau[k] = np.nan
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)
        taug[k] = d.qfrc_inverse
    return tau, taug


__all__ = ["criterion_max", "joint_accelerations", "joint_torques", "velocity_jump_rows"]
