"""Pictures of a whole-body run (any run outside the paper's single-task setting), next to its ``trajectory.csv``.

* ``criterion.png`` — the fault measure f = Σ scale kᵀWk (2) against time, worst and mean marked;
* ``task_errors.png`` — every task's error against time (frame-like tasks: position in m, and
  rotation in rad where it is tracked; joint-space tasks: ‖e‖), the hard tasks beside ``tolerance``;
* ``joint_rates.png`` — |q̇| of every hinge/slide joint as a fraction of its rate cap (the raw
  rates when no joint is capped), and the steps that were scaled (s < 1) or stuck;
* ``com_margin.png`` — per ``com_support`` limit, the CoM's distance inside the shrunk support
  polygon (≥ 0 inside), when the run has such a limit;
* torque runs (the acceleration level): ``normal_forces.png`` — the QP's normal force of every
  contact point and MuJoCo's floor force on each contact's body, with ``f_min``;
  ``torque_fractions.png`` — |τ| of every actuated joint as a fraction of its limit on that side.

Each function takes a setup and its records (:class:`ftqp.experiment.records.Records`) and returns the file it wrote.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_wholebody_plots(setup, rec, out_dir: Path) -> dict:
    """Draw the run's pictures into `out_dir`; returns ``{"<name>_plot": path}``."""
    import matplotlib

    matplotlib.use("Agg")
    title = setup.config.name or setup.config.stem
    r = rec.rows
    files = {
        "criterion_plot": _criterion(rec, r, title, out_dir),
        "task_errors_plot": _task_errors(setup, rec, r, title, out_dir),
        "joint_rates_plot": _joint_rates(setup, rec, r, title, out_dir),
    }
    if setup.limits:
        files["com_margin_plot"] = _com_margin(setup, rec, r, title, out_dir)
    if getattr(setup, "torque", False):
        files["normal_forces_plot"] = _normal_forces(setup, rec, r, title, out_dir)
        files["torque_fractions_plot"] = _torque_fractions(setup, rec, r, title, out_dir)
    return files


def _normal_forces(setup, rec, r: int, title: str, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    t = rec.t[:r]
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True)
    off = 0
    for c, cp in enumerate(setup.controller.points):
        for i in range(cp.k):
            ax.plot(t, rec.normal_force[:r, off + i], lw=0.7, label=f"{cp.name} {i}")
        off += cp.k
        bx.plot(t, rec.contact_force[:r, 3 * c + 2], lw=1.0, label=cp.name)
    fmin = min((cp.f_min for cp in setup.controller.points), default=0.0)
    ax.axhline(fmin, color="r", ls="--", lw=0.8, label=f"f_min {fmin:g} N")
    ax.set_ylabel("QP normal force (N)")
    ax.legend(loc="best", fontsize=6, ncol=4)
    bx.set_ylabel("MuJoCo floor force z (N)")
    bx.set_xlabel("t (s)")
    bx.legend(loc="best", fontsize=7)
    ax.set_title(f"{title}: contact normal forces per point (QP) and per contact (MuJoCo)", fontsize=10)
    return save(fig, out_dir / "normal_forces.png")


def _torque_fractions(setup, rec, r: int, title: str, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    act, wb = setup.controller.actuation, setup.wb
    t = rec.t[:r]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    worst = 0.0
    for name, dof in zip(wb.joint_names, wb.joint_dof, strict=True):
        if not act.actuated[dof] or not (np.isfinite(act.upper[dof]) and np.isfinite(act.lower[dof])):
            continue
        tau = rec.tau[:r, dof]
        frac = np.where(tau >= 0, tau / act.upper[dof], tau / act.lower[dof])
        worst = max(worst, float(frac.max()) if r else 0.0)
        ax.plot(t, frac, lw=0.6, alpha=0.7, label=name if frac.max() > 0.5 else None)
    ax.axhline(1.0, color="r", ls="--", lw=0.8, label="torque limit")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|τ| / limit")
    ax.set_ylim(0.0, 1.05)
    ax.set_title(f"{title}: joint torques against their limits, largest {worst:.3g}", fontsize=10)
    ax.legend(loc="best", fontsize=7, ncol=2)
    return save(fig, out_dir / "torque_fractions.png")


def _criterion(rec, r: int, title: str, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    t, f = rec.t[:r], rec.f[:r]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.fill_between(t, 0.0, f, color="0.85")
    ax.plot(t, f, "k-", lw=1.2)
    iw = int(np.argmax(f))
    ax.plot([t[iw]], [f[iw]], "rv", label=f"worst {f[iw]:.4g} at t = {t[iw]:.3g} s")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("f = Σ scale kᵀWk")
    ax.set_ylim(0.0, max(1e-12, 1.1 * float(f.max())))
    ax.set_title(f"{title}: fault measure, mean {f.mean():.4g}", fontsize=10)
    ax.legend(loc="best", fontsize=8)
    return save(fig, out_dir / "criterion.png")


def _task_errors(setup, rec, r: int, title: str, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    t = rec.t[:r]
    tasks = setup.tasks
    col_of = {k.name: j for j, k in enumerate(tasks)}
    frame = [k for k in tasks if k.error_kind == "frame"]
    joint = [k for k in tasks if k.error_kind != "frame"]
    panels = (["position"] if frame else []) + (["rotation"] if any(k.has_rot for k in frame) else [])
    panels += ["joint"] if joint else []
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.4 * len(panels) + 0.6), sharex=True, squeeze=False)
    tol = setup.config.tolerance
    for ax, panel in zip(axes[:, 0], panels, strict=True):
        if panel == "joint":
            for k in joint:
                ax.plot(t, rec.err[:r, col_of[k.name], 0], lw=1.0, label=f"{k.name} ({_kind(k)})")
            ax.set_ylabel("‖e‖ (rad, m)")
        else:
            col, unit = (0, "m") if panel == "position" else (1, "rad")
            for k in frame:
                if panel == "rotation" and not k.has_rot:
                    continue
                e = rec.err[:r, col_of[k.name], col]
                # log scale: errors of held contacts are many decades below the tolerance
                ax.plot(t, np.maximum(e, _FLOOR), lw=1.0, label=f"{k.name} ({_kind(k)}), max {e.max():.2g}")
            if any(k.hard for k in frame):
                ax.axhline(tol, color="r", ls="--", lw=0.8, label=f"tolerance {tol:g}")
            ax.set_yscale("log")
            ax.set_ylabel(f"{panel} error ({unit})")
        if panel == "joint":
            ax.set_ylim(bottom=0.0)
        ax.legend(loc="best", fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title(f"{title}: task errors", fontsize=10)
    return save(fig, out_dir / "task_errors.png")


#: errors below this are drawn at it (log scale; an exact zero has no logarithm)
_FLOOR = 1e-12


def _kind(task) -> str:
    return "hard" if task.hard else f"soft w={task.weight:g}"


def _joint_rates(setup, rec, r: int, title: str, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    wb = setup.wb
    t = rec.t[:r]
    rates = np.abs(rec.qd[:r][:, wb.joint_dof])
    caps = np.full(len(wb.joint_names), np.inf) if setup.rate_caps is None else np.asarray(setup.rate_caps, float)
    capped = np.isfinite(caps)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    few = len(wb.joint_names) <= 14
    if capped.any():  # each capped joint's rate as a fraction of its own cap: the cap is the line at 1
        frac = rates[:, capped] / caps[capped]
        for j, name in zip(np.flatnonzero(capped), np.asarray(wb.joint_names)[capped], strict=True):
            ax.plot(t, rates[:, j] / caps[j], lw=0.6, alpha=0.7, label=name if few else None)
        ax.axhline(1.0, color="r", ls="--", lw=0.8, label="rate cap")
        ax.set_ylabel("|q̇| / rate cap")
        head = f"largest {frac.max():.2g} of its cap"
        if not capped.all():
            head += f"; {int((~capped).sum())} uncapped joints not shown"
    else:
        for j, name in enumerate(wb.joint_names):
            ax.plot(t, rates[:, j], lw=0.6, alpha=0.7, label=name if few else None)
        ax.set_ylabel("|q̇| (rad/s, m/s; no caps)")
        head = f"peak {rates.max() if rates.size else 0.0:.3g}"
    scaled = rec.infeasible[:r] & ~rec.stuck[:r]
    if scaled.any():
        ax.plot(t[scaled], np.zeros(int(scaled.sum())), "|", color="orange", ms=12, label="scaled step (s < 1)")
    if rec.stuck[:r].any():
        ax.plot(t[rec.stuck[:r]], np.zeros(int(rec.stuck[:r].sum())), "x", color="r", label="stuck step")
    ax.set_xlabel("t (s)")
    ax.set_title(f"{title}: rates of {len(wb.joint_names)} joints, {head}", fontsize=10)
    ax.legend(loc="best", fontsize=7, ncol=2)
    return save(fig, out_dir / "joint_rates.png")


def _com_margin(setup, rec, r: int, title: str, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    t = rec.t[:r]
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for i, lim in enumerate(setup.limits):
        ax.plot(t, rec.com_margin[:r, i], lw=1.2, label=f"com_support {i} (margin {lim.margin:g} m)")
    ax.axhline(0.0, color="r", ls="--", lw=0.8, label="edge of the shrunk polygon")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("CoM inside by (m)")
    ax.set_title(f"{title}: CoM ground projection inside the support polygon", fontsize=10)
    ax.legend(loc="best", fontsize=8)
    return save(fig, out_dir / "com_margin.png")


__all__ = ["write_wholebody_plots"]
