"""The pictures of a run (``plots:`` of a run config), drawn next to ``trajectory.csv``.

``criterion.png`` (f / global max f), ``joint_rates.png``, ``snapshots.png`` (the arm along the
path, gravity down the page) and, with ``torque_joint``, ``torque.png`` (inverse-dynamics torque
and its gravity part against distance along the path). matplotlib is imported only when a
picture is drawn.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ftqp.experiment.build import Setup
    from ftqp.experiment.records import Records

_AX = "xyz"


def abscissa(setup: Setup, rec: Records) -> tuple[np.ndarray, str]:
    """Values and label of the plots' horizontal axis (``plots.against``)."""
    choice = setup.config.plots.against
    path = setup.arm.path
    if choice == "auto":
        d = path.points[-1] - path.points[0]
        if path.length == 0:
            choice = "t"
        elif np.linalg.norm(d) > 0 and abs(d[0]) >= 0.9 * np.linalg.norm(d):
            choice = "x"
        else:
            choice = "distance"
    if choice in _AX:
        return rec.view("x")[:, _AX.index(choice)], f"end-effector {choice} (m)"
    if choice == "distance":
        return np.asarray(path.distance(rec.view("t"))), "distance along the path (m)"
    return rec.view("t"), "t (s)"


def projection(setup: Setup, rec: Records) -> tuple[tuple[int, int], bool]:
    """World axes (horizontal, vertical) of the arm pictures, and whether to flip the vertical
    so that gravity points down the page."""
    choice = setup.config.plots.plane
    g = setup.robot.gravity
    if choice != "auto":
        a, b = (_AX.index(c) for c in choice)
        return (a, b), bool(g[b] > 0 and abs(g[b]) >= abs(g).max() - 1e-12)
    v = int(np.argmax(np.abs(g))) if np.any(g) else 2
    others = [i for i in range(3) if i != v]
    span = np.ptp(rec.view("x"), axis=0)
    h = others[int(np.argmax(span[others]))] if np.any(span[others] > 1e-9) else others[0]
    return (h, v), bool(g[v] > 0)


def write_plots(setup: Setup, rec: Records, fmax: float, tau, taug, out_dir: Path) -> dict:
    """Draw the run's pictures into `out_dir`; returns ``{"<name>_plot": path}``."""
    import matplotlib

    matplotlib.use("Agg")
    cfg = setup.config
    title = cfg.name or cfg.stem
    xs, xlabel = abscissa(setup, rec)
    files = {
        "criterion_plot": _criterion(setup, rec, fmax, title, xs, xlabel, out_dir),
        "joint_rates_plot": _joint_rates(setup, rec, title, xs, xlabel, out_dir),
    }
    if cfg.plots.snapshots > 0:
        files["snapshots_plot"] = _snapshots(setup, rec, title, out_dir)
    if cfg.plots.torque_joint is not None:
        files["torque_plot"] = _torque(setup, rec, tau, taug, title, out_dir)
    return files


def _criterion(setup, rec, fmax, title, xs, xlabel, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    normal = bool(np.isfinite(fmax))  # NaN: the criterion is identically zero, plotted as it is
    fn = rec.view("f") / fmax if normal else rec.view("f")
    kinds = "+".join(m.kind for m in setup.config.terms)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.fill_between(xs, 0.0, fn, color="0.8", step=None)
    ax.plot(xs, fn, "k-", lw=1.2)
    iw = int(np.nanargmax(fn))
    ax.plot([xs[iw]], [fn[iw]], "rv", label=f"worst {fn[iw]:.1%}" if normal else f"worst {fn[iw]:.3g}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("f / global max f" if normal else "f (identically zero: not normalised)")
    ax.set_ylim(0.0, max(1e-3, 1.1 * float(np.nanmax(fn))))
    mean = f"{np.nanmean(fn):.1%}" if normal else f"{np.nanmean(fn):.3g}"
    ax.set_title(f"{title}: {kinds} criterion, mean {mean}", fontsize=10)
    ax.legend(loc="best", fontsize=8)
    return save(fig, out_dir / "criterion.png")


def _joint_rates(setup, rec, title, xs, xlabel, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    qd = rec.view("qd")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i, name in enumerate(setup.robot.joint_names):
        ax.plot(xs, np.abs(qd[:, i]), lw=0.7, alpha=0.6, label=f"|q̇| {name}")
    ax.plot(xs, np.linalg.norm(qd, axis=1), "k-", lw=1.5, label="‖q̇‖")
    cap = setup.params.rate_cap
    if isinstance(cap, tuple):  # per-joint caps (the model's velocity limits): one line per value
        for j, c in enumerate(sorted({c for c in cap if np.isfinite(c)})):
            ax.axhline(c, color="r", ls="--", lw=0.8, label="per-joint caps" if j == 0 else None)
    elif cap is not None:
        ax.axhline(cap, color="r", ls="--", lw=0.8, label="per-joint cap")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("joint rate (rad/s)")
    ax.set_title(f"{title}: joint rates, peak norm {np.linalg.norm(qd, axis=1).max():.3g}", fontsize=10)
    ax.legend(loc="best", fontsize=7, ncol=2)
    return save(fig, out_dir / "joint_rates.png")


def _snapshots(setup, rec, title, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import draw_arm, save

    (h, v), flip = projection(setup, rec)
    fig, ax = plt.subplots(figsize=(6, 5))
    idx = np.unique(np.linspace(0, rec.rows - 1, setup.config.plots.snapshots).round().astype(int))
    cmap = plt.get_cmap("viridis")
    for j, i in enumerate(idx):
        c = cmap(j / max(1, len(idx) - 1))
        draw_arm(ax, setup.robot, rec.q[i], plane=(h, v), color=c, alpha=0.85, lw=2.0, label=f"t = {rec.t[i]:.2f} s")
    X, P = rec.view("x"), setup.arm.path.points
    ax.plot(P[:, h], P[:, v], "-", color="0.5", lw=4, alpha=0.35, label="path")
    ax.plot(X[:, h], X[:, v], "k--", lw=0.8, label="end effector")
    ax.set_aspect("equal")
    ax.set_xlabel(f"{_AX[h]} (m)")
    ax.set_ylabel(f"{_AX[v]} (m)")
    if flip:
        ax.invert_yaxis()
    ax.set_title(f"{title}: arm along the path (gravity down the page)", fontsize=10)
    ax.legend(loc="best", fontsize=7)
    return save(fig, out_dir / "snapshots.png")


def _torque(setup, rec, tau, taug, title, out_dir: Path) -> str:
    import matplotlib.pyplot as plt

    from ftqp.viz.plots import save

    joint = setup.config.plots.torque_joint
    i = setup.robot.joint_names.index(joint)
    dist = np.asarray(setup.arm.path.distance(rec.view("t")))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(dist, tau[: rec.rows, i], "k-", lw=1.2, label="inverse dynamics τ")
    ax.plot(dist, taug[: rec.rows, i], "b--", lw=1.0, label="gravity part g")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_xlabel("distance along the path (m)")
    ax.set_ylabel(f"torque of {joint} (N m)")
    ax.set_title(
        f"{title}: {joint} torque, T = {setup.arm.path.duration:g} s, peak |τ| {np.nanmax(np.abs(tau[: rec.rows, i])):.3g} N m",
        fontsize=10,
    )
    ax.legend(loc="best", fontsize=8)
    return save(fig, out_dir / "torque.png")


__all__ = ["abscissa", "projection", "write_plots"]
