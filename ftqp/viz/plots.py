"""Pictures (matplotlib, headless): arms drawn from MuJoCo kinematics, and the paper's figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ftqp.model.robot import Robot


def arm_points(robot: Robot, q: np.ndarray, frame: str | None = None) -> np.ndarray:
    """Joint anchors in tree order followed by the end-effector point (world coordinates)."""
    import mujoco

    robot._qpos[:] = q
    mujoco.mj_kinematics(robot.model, robot.data)
    pts = [robot.data.xanchor[i].copy() for i in range(robot.nq)]
    if frame or robot.ee_frame:
        obj, idx = robot.frame(frame or robot.ee_frame)
        pts.append((robot.data.site_xpos[idx] if obj == mujoco.mjtObj.mjOBJ_SITE else robot.data.xpos[idx]).copy())
    return np.array(pts)


def draw_arm(ax, robot: Robot, q, *, plane=(0, 1), color="k", alpha=1.0, lw=3.0, label=None) -> None:
    """Draw a serial arm as a polyline through its joints, projected on world axes `plane`."""
    p = arm_points(robot, np.asarray(q, float))
    a, b = plane
    ax.plot(p[:, a], p[:, b], "-", color=color, lw=lw, alpha=alpha, label=label, solid_capstyle="round")
    ax.plot(p[:-1, a], p[:-1, b], "o", color=color, ms=5, alpha=alpha, mfc="white")


def image_path(path: str | Path) -> Path:
    """The file :func:`save` writes for `path`: `path` itself, or `path` + ``.png`` when its name has no
    suffix (what matplotlib does); an :class:`~ftqp.errors.InputError` when `path` is a folder."""
    from ftqp.errors import InputError

    path = Path(path)
    if path.is_dir():
        raise InputError(f"--out {path} is a folder; give an image file, e.g. {path / 'figure.png'}")
    return path if path.suffix else path.with_name(path.name + ".png")


def save(fig, path: str | Path) -> str:
    """Lay out `fig`, write it to :func:`image_path` of `path` (PNG unless the suffix says otherwise,
    110 dpi) and close it; returns the path written, as a string."""
    path = image_path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def figure4(robot: Robot, target, Q: np.ndarray, f: np.ndarray, fmax: float, path: str | Path) -> Path:
    """The paper's Fig. 4: f over the self-motion, and the worst and best configurations."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iw, ib = int(np.argmax(f)), int(np.argmin(f))
    fig = plt.figure(figsize=(11, 4.2))
    ax0 = fig.add_subplot(1, 3, 1)
    ax0.plot(Q[:, 0], f / fmax, "k.", ms=2)
    ax0.plot(Q[iw, 0], f[iw] / fmax, "rv", label=f"worst {f[iw] / fmax:.1%}")
    ax0.plot(Q[ib, 0], f[ib] / fmax, "g^", label=f"best {f[ib] / fmax:.1%}")
    ax0.set_xlabel("joint 1 angle q1 (rad) along the self-motion")
    ax0.set_ylabel("f_g / global max f_g")
    ax0.set_title("f_g over the self-motion")
    ax0.legend(loc="best", fontsize=8)
    for k, (idx, title, col) in enumerate(((iw, "worst case", "tab:red"), (ib, "best case", "tab:green"))):
        ax = fig.add_subplot(1, 3, 2 + k)
        draw_arm(ax, robot, Q[idx], color=col)
        ax.plot([target[0]], [target[1]], "kx", ms=9)
        ax.axhline(0.0, color="0.8", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlim(-3.2, 3.2)
        ax.set_ylim(-3.2, 1.5)
        ax.set_title(f"{title}: f_g = {f[idx] / fmax:.1%} of max\nq = {np.round(Q[idx], 3).tolist()}", fontsize=9)
        ax.annotate(
            "gravity", xy=(2.6, -2.4), xytext=(2.6, -1.2), arrowprops=dict(arrowstyle="->"), ha="center", fontsize=8
        )
    fig.suptitle(f"{robot.name}: end effector at ({target[0]}, {target[1]}), W_g of eq (46)")
    return Path(save(fig, path))
