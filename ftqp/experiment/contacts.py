"""What a torque run (``controller.level: acceleration`` on the torque plant) adds to its summary,
computed from its records after the loop (:func:`torque_summary`):

* ``contacts`` — per contact: μ, the least normal force of its points (the QP's forces, N), the
  largest ‖f_t‖/f_n against μ, the least normal force MuJoCo's floor exerted on the contact's body
  (``mj_contactForce``, N: 0 when the body left the floor), and per contact point its largest
  horizontal slip and its largest lift above where it started (m, from the recorded q: the point
  fixed in its body); ``lifted_off`` when a point rose more than :data:`LIFT_OFF`;
* ``torques`` — per actuated joint the peak |τ| (the controller's, N m) against its limit on that
  side, and the largest fraction over all (``max_torque_fraction``); ``torque_limited`` (every
  actuated joint has limits: otherwise the verdict is degraded);
* ``base`` — the floating base's start height, least height, largest drop and drift (m);
* ``fell`` — the base dropped more than ``plant.fall_height`` below its start, or a body other than
  a contact's touched the floor (:class:`ftqp.experiment.loop.run.Run` checks after every control
  period), with ``fell_at`` (s) and ``fell_reason``: a fall is a failed verdict;
* ``plant`` — the torque plant's settings and what it added to the model (floor, collision geometry).
"""

from __future__ import annotations

import mujoco
import numpy as np

#: m: a contact point that rose more than this above its start has lifted off
LIFT_OFF = 1e-4


def _points_in_body(m, cp) -> tuple[int, np.ndarray]:
    """(body, the contact's points in the body's frame) of a controller's ContactPoints."""
    from ftqp.control.acceleration.contacts import frame_in_body

    body, pf, Rf = frame_in_body(m, cp.task.point.obj, cp.task.point.id)
    return body, pf + cp.local @ Rf.T


def point_tracks(setup, ctrl, q: np.ndarray) -> list[np.ndarray]:
    """Per contact, the world positions of its points at every row of q: (rows, k, 3)."""
    m = setup.wb.model
    d = mujoco.MjData(m)
    bodies = [_points_in_body(m, cp) for cp in ctrl.points]
    out = [np.zeros((len(q), cp.k, 3)) for cp in ctrl.points]
    for r, qr in enumerate(q):
        d.qpos[:] = qr
        mujoco.mj_kinematics(m, d)
        for c, (body, pb) in enumerate(bodies):
            out[c][r] = d.xpos[body] + pb @ d.xmat[body].reshape(3, 3).T
    return out


def _contacts(setup, run) -> dict:
    rec, ctrl, r = run.rec, run.ctrl, run.rec.rows
    tracks = point_tracks(setup, ctrl, rec.view("q")) if r else [np.zeros((0, cp.k, 3)) for cp in ctrl.points]
    out, off = {}, 0
    for c, cp in enumerate(ctrl.points):
        fn = rec.normal_force[:r, off : off + cp.k]
        ratio = rec.friction_ratio[:r, off : off + cp.k]
        measured = rec.contact_force[:r, 3 * c : 3 * c + 3]
        tr = tracks[c]
        slip = np.linalg.norm(tr[:, :, :2] - tr[:1, :, :2], axis=2).max(axis=0) if r else np.zeros(cp.k)
        lift = np.maximum(tr[:, :, 2] - tr[:1, :, 2], 0.0).max(axis=0) if r else np.zeros(cp.k)
        out[cp.name] = {
            "mu": cp.mu,
            "mu_source": cp.mu_source,
            "points_from": cp.source,
            "f_min": cp.f_min,
            "min_normal_force": float(fn.min()) if r else None,
            "max_tangential_ratio": float(ratio.max()) if r else None,
            "max_tangential_ratio_over_mu": float(ratio.max() / cp.mu) if r else None,
            "min_measured_normal_force": float(measured[:, 2].min()) if r else None,
            "max_slip": float(slip.max()),
            "max_lift": float(lift.max()),
            "lifted_off": bool(lift.max() > LIFT_OFF),
            "points": [
                {"slip": float(slip[i]), "lift": float(lift[i]), "lifted_off": bool(lift[i] > LIFT_OFF)}
                for i in range(cp.k)
            ],
        }
        off += cp.k
    return out


def _torques(setup, run) -> dict:
    rec, wb, act, r = run.rec, setup.wb, run.ctrl.actuation, run.rec.rows
    tau = rec.view("tau")
    joints, worst = {}, 0.0
    for name, dof in zip(wb.joint_names, wb.joint_dof, strict=True):
        if not act.actuated[dof]:
            continue
        col = tau[:, dof]
        hi, lo = float(col.max()) if r else 0.0, float(col.min()) if r else 0.0
        up, low = float(act.upper[dof]), float(act.lower[dof])
        frac = max(hi / up if hi > 0 and np.isfinite(up) else 0.0, lo / low if lo < 0 and np.isfinite(low) else 0.0)
        limit = up if hi >= -lo else -low
        joints[name] = {
            "peak_abs_torque": max(hi, -lo),
            "limit": limit if np.isfinite(limit) else None,
            "fraction": frac if np.isfinite(limit) else None,
        }
        worst = max(worst, frac)
    return {
        "torques": joints,
        "max_torque_fraction": worst,
        "torque_limit_exceeded": bool(worst > 1.0 + 1e-9),
        "torque_limited": bool(run.ctrl.torque_limited),
    }


def _base(setup, run) -> dict:
    wb, rec, r = setup.wb, run.rec, run.rec.rows
    if wb.free_qpos < 0 or not r:
        return {"base": None}
    p = rec.q[:r, wb.free_qpos : wb.free_qpos + 3]
    z = p[:, 2]
    return {
        "base": {
            "start_height": float(z[0]),
            "min_height": float(z.min()),
            "final_height": float(z[-1]),
            "max_drop": float(max(0.0, z[0] - z.min())),
            "max_drift": float(np.linalg.norm(p - p[0], axis=1).max()),
            "final_drift": float(np.linalg.norm(p[-1] - p[0])),
        }
    }


#: what a failure of a torque run adds to its metrics (:func:`failure_aftermath`)
TORQUE_FAILURE_METRICS = (
    "fell",
    "fell_at",
    "min_com_margin_after",
    "max_slip_after",
    "max_lift_after",
    "peak_torque_fraction_after",
    "min_scale_after",
    "scaled_time",
    "scaled_fraction",
    "demoted_tasks",
    "final_task_errors",
)


def failure_aftermath(setup, run, metrics: list[dict]) -> list[dict]:
    """Per failure of a torque run, from its records after the onset (issue 15 §2): ``fell`` and
    ``fell_at`` (the run's), the least CoM margin over its ``com_support`` limits (m; None without
    one), the largest slip and lift of any contact point from where it was at the onset (m), the
    peak |τ|/limit of the joints that had not failed (the controller's torques), and how much of
    the hard tasks the robot gave up after the detection: the lowest s, the time with s < 1 (s) and
    that time as a fraction of the window; ``demoted_tasks``, the hard frame tasks the controller
    followed as weighted terms because the joint left their chain
    (:meth:`~ftqp.control.acceleration.AccelerationController.fail_joint`); ``final_task_errors``,
    each hard frame task's position error at the end of the window (m)."""
    rec, ctrl, r = run.rec, run.ctrl, run.rec.rows
    act, wb = ctrl.actuation, setup.wb
    failed = {int(wb.joint_dof[wb.joint_index(f.event.joint)]) for f in run.live if f.state != "pending"}
    keep = np.array([act.actuated[d] and d not in failed for d in range(wb.nv)])
    up = np.where(np.isfinite(act.upper) & (act.upper > 0), act.upper, np.inf)
    low = np.where(np.isfinite(act.lower) & (act.lower < 0), act.lower, -np.inf)
    out = []
    for f, m in zip(run.live, metrics, strict=True):
        extra = dict.fromkeys(TORQUE_FAILURE_METRICS)
        extra["fell"], extra["fell_at"] = run.fell_at is not None, run.fell_at
        if f.row_on is None or f.row_on >= r:
            out.append({**m, **extra})
            continue
        a, b = f.row_on, r
        if rec.com_margin.shape[1]:
            extra["min_com_margin_after"] = float(rec.com_margin[a:b].min())
        tracks = point_tracks(setup, ctrl, rec.q[a:b])
        slip = [float(np.linalg.norm(t[:, :, :2] - t[:1, :, :2], axis=2).max()) for t in tracks]
        lift = [float(np.maximum(t[:, :, 2] - t[:1, :, 2], 0.0).max()) for t in tracks]
        extra["max_slip_after"] = max(slip, default=0.0)
        extra["max_lift_after"] = max(lift, default=0.0)
        tau = rec.tau[a:b][:, keep]
        frac = np.maximum(tau / up[keep], tau / low[keep])
        extra["peak_torque_fraction_after"] = float(frac.max()) if frac.size else 0.0
        d = f.row_detect if f.row_detect is not None else b
        s = rec.s[d:b]
        extra["min_scale_after"] = float(s.min()) if s.size else None
        extra["scaled_time"] = float(np.count_nonzero(s < 1.0) * run.dt)
        extra["scaled_fraction"] = float(np.count_nonzero(s < 1.0) / s.size) if s.size else None
        extra["demoted_tasks"] = sorted(t for t, j in getattr(ctrl, "demoted", {}).items() if j == f.event.joint)
        extra["final_task_errors"] = {  # the hard frame tasks' position error at the window's end (m)
            t.name: float(rec.err[b - 1, j, 0])
            for j, t in enumerate(setup.tasks)
            if t.hard and not t.is_contact and t.error_kind == "frame"
        }
        out.append({**m, **extra})
    return out


def torque_summary(setup, run) -> dict:
    """The keys a torque run adds to ``summary.json`` (see the module text)."""
    cfg = setup.config
    return {
        "contacts": _contacts(setup, run),
        **_torques(setup, run),
        **_base(setup, run),
        "fell": run.fell_at is not None,
        "fell_at": run.fell_at,
        "fell_reason": run.fell_why,
        "fall_height": cfg.plant.fall_height,
    }


__all__ = ["LIFT_OFF", "TORQUE_FAILURE_METRICS", "failure_aftermath", "point_tracks", "torque_summary"]
