"""ftqp's acceleration-level QP against TSID's on one state (issue 14 §5's same-problem check, run by
``ftqp bench wbc`` when TSID's python is given; :mod:`ftqp.bench.wbc` has the figures): TSID solves
its problem once at its first state (:mod:`ftqp.bench.tsid_problem` in TSID's venv: Talos
half-sitting, v = 0) and ftqp's ``minimum_norm`` QP is solved at the same state as the bench
builds it, with TSID's terms where the formulations differ (:func:`tsid_terms`), and without
ftqp's joint-position bounds too; :func:`same_problem` reports the differences of v̇, λ and τ."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np

from ftqp.bench.wbc_problem import problem, tsid_env


def tsid_terms(ctl, qp) -> None:
    """Make ftqp's step QP TSID's where their formulations differ (the same-problem check only):
    TSID 1.10's ``Contact6d`` regularises each sole's wrench (its 4 corner forces, in the sole's
    frame, mapped to the sole frame's force and moment, weights 1, 1, 1e-3, 2, 2, 2, times the
    contact's 1e-5) instead of each corner force, ``SolverHQuadProgFast`` adds 1e-8 to H's
    diagonal, the pyramid is |f_x|, |f_y| ≤ μ f_z per corner in the sole's frame (circumscribed;
    ftqp's is inscribed), and f_min bounds each sole's summed normal force (ftqp: each corner's):
    here f_z ≥ 0 per corner (the summed bound, ~440 N here against 5, is inactive and left out).
    ftqp's forces are world-frame: the rows act on Rᵀf (R the sole's orientation, 1.7 mrad off
    the world's at half-sitting)."""
    nv = ctl.wb.nv
    H, G, h = qp.H, qp.G, qp.h
    W2 = np.diag(np.array([1.0, 1.0, 1e-3, 2.0, 2.0, 2.0]) ** 2)
    off, r = 0, 0
    for cp in ctl.points:
        Rt = cp.task.point.R().T
        F = np.zeros((6, 3 * cp.k))
        for i, pt in enumerate(cp.local):
            F[:3, 3 * i : 3 * i + 3] = Rt
            F[3:, 3 * i : 3 * i + 3] = np.array([[0, -pt[2], pt[1]], [pt[2], 0, -pt[0]], [-pt[1], pt[0], 0]]) @ Rt
        sl = slice(nv + 3 * off, nv + 3 * (off + cp.k))
        H[sl, sl] = 1e-5 * F.T @ W2 @ F + 1e-8 * np.eye(3 * cp.k)
        mu = cp.mu
        for i in range(cp.k):
            c = nv + 3 * (off + i)
            rows = G[r : r + cp.rows_per_point]
            rows[:] = 0.0
            for j, (a, sgn) in enumerate(((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))):
                rows[j, c : c + 3] = sgn * Rt[a] - mu * Rt[2]
            rows[cp.faces, c : c + 3] = -Rt[2]
            h[r : r + cp.rows_per_point] = 0.0
            r += cp.rows_per_point
        off += cp.k


def tsid_first_step(python: str) -> dict:
    """TSID's solution at its first state (:mod:`ftqp.bench.tsid_problem` run with TSID's python),
    or {"error": ...}."""
    res = subprocess.run(
        [python, str(Path(__file__).with_name("tsid_problem.py"))],
        env=tsid_env("talos", 1),
        capture_output=True,
        text=True,
        check=False,
    )
    try:
        return json.loads(res.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        return {"error": (res.stderr or res.stdout).strip()[-2000:]}


def same_problem(python: str | None = None, ref: dict | None = None) -> dict:
    """ftqp's ``minimum_norm`` step against TSID's at TSID's first state (Talos half-sitting, v = 0,
    t = 0; `ref` = :func:`tsid_first_step`, run with TSID's `python` when not given): max |v̇
    difference| (joints, and the base's 6 in TSID's local coordinates), max |λ difference| over the
    8 corners' world forces, |each sole's summed force difference|, max |τ difference| over the
    actuated joints (N m), for ftqp's QP as the bench builds it and with TSID's terms
    (:func:`tsid_terms`)."""
    if ref is None:
        ref = tsid_first_step(python)
    if "error" in ref:
        return ref
    import mujoco

    robot, _, _ = problem("talos")
    tq = np.asarray(ref["q"])
    q = robot.neutral()
    q[:3] = tq[:3]
    q[3:7] = (tq[6], tq[3], tq[4], tq[5])  # Pinocchio x y z w -> MuJoCo w x y z
    names = ref["joints"]
    for k, nm in enumerate(names):
        q[robot.qpos_names.index(nm)] = tq[7 + k]
    out = {"tsid_qp": ref["qp"]}
    tvd = np.asarray(ref["vdot"])
    ttau = np.asarray(ref["tau"])
    variants = (
        ("the bench's QP", False, True),
        ("TSID's regularisation, cone and f_min in ftqp's QP", True, True),
        # TSID bounds no joint position; at half-sitting both grippers sit at their upper limit (0),
        # where ftqp's position bounds (bounds.py) pull them limit_margin inside
        ("... and without ftqp's joint-position bounds", True, False),
    )
    for label, with_tsid_terms, position_bounds in variants:
        robot, ctl, q0 = problem("talos", q0=q, reg_acceleration=1e-8 if with_tsid_terms else 1e-6)
        if not position_bounds:
            jb = ctl.joint_bounds
            for arr, x in ((jb.lower, -np.inf), (jb.upper, np.inf), (jb.lower_in, -np.inf), (jb.upper_in, np.inf)):
                arr[:] = x
        v = np.zeros(robot.nv)
        qp = ctl.build(q0, v, 0.0)
        if with_tsid_terms:
            tsid_terms(ctl, qp)
        x = ctl.backend.solve(qp)
        # TSID's corner forces are in each sole's frame: to the world's
        Rl, Rr = (cp.task.point.R() for cp in ctl.points)
        tl = np.asarray(ref["forces"]["contact_lfoot"]).reshape(4, 3) @ Rl.T
        tr = np.asarray(ref["forces"]["contact_rfoot"]).reshape(4, 3) @ Rr.T
        tlam = np.vstack([tl, tr])
        if x is None:
            out[label] = {"error": "ftqp's QP has no solution"}
            continue
        nv = robot.nv
        vd, lam = x[:nv], x[nv:].reshape(-1, 3)  # left sole's 4 corners, then the right's
        M, h, Jl = ctl.terms.M, ctl.terms.h, ctl._Jl
        tau_all = M @ vd + h - Jl.T @ x[nv:]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q0[3:7])
        R = R.reshape(3, 3)
        base = np.r_[R.T @ vd[:3], vd[3:6]]  # MuJoCo's world linear part -> TSID's local one (v = 0)
        dofs = [robot.dof_names.index(nm) for nm in names]
        out[label] = {
            "max_abs_vdot_diff_joints": float(np.max(np.abs(vd[dofs] - tvd[6:]))),
            "max_abs_vdot_diff_base": float(np.max(np.abs(base - tvd[:6]))),
            "max_abs_vdot": float(np.max(np.abs(tvd))),
            "max_abs_force_diff_N": float(np.max(np.abs(lam - tlam))),
            "sole_force_sum_diff_N": [
                float(np.linalg.norm(lam[:4].sum(0) - tl.sum(0))),
                float(np.linalg.norm(lam[4:].sum(0) - tr.sum(0))),
            ],
            "max_abs_tau_diff_Nm": float(np.max(np.abs(tau_all[dofs] - ttau))),
            "max_abs_tau_Nm": float(np.max(np.abs(ttau))),
            "normal_force_sum_N": {"ftqp": float(lam[:, 2].sum()), "tsid": float(tlam[:, 2].sum())},
            "min_corner_normal_force_N": {"ftqp": float(lam[:, 2].min()), "tsid": float(tlam[:, 2].min())},
        }
    out["mass_kg"] = {"ftqp": float(robot.model.body_subtreemass[0]), "tsid": ref["mass"]}
    return out


__all__ = ["same_problem", "tsid_first_step", "tsid_terms"]
