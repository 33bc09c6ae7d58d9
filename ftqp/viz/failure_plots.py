"""The picture of each failure of a run: its joint's angle change against the predicted swing θ̂
(38–39) and the end effector's displacement from where it was at the onset, over time."""

from __future__ import annotations

from pathlib import Path


def write_failure_plots(run, out_dir) -> dict:
    """``failure_<joint>.png`` for each failure of `run` (a
    :class:`ftqp.experiment.loop.run.Run`) into `out_dir`; returns {name: path}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ftqp.experiment.loop.failures import displacement

    out_dir = Path(out_dir)
    rec = run.rec
    t, q, x = rec.view("t"), rec.view("q"), rec.view("x")
    files = {}
    for f in run.live:
        if f.state == "pending":
            continue
        after = t >= f.t_on - 1e-12
        ta = t[after] - f.t_on
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        ang = q[after, f.qpos] - f.q_on[f.qpos]
        ax1.plot(ta, ang, label=f"{f.event.joint}: q − q(onset)")
        if f.swing_pred is not None:  # None on a floating base (the paper's θ̂ is for fixed-base arms)
            ax1.axhline(f.swing_pred, color="C3", ls="--", label=f"predicted swing θ̂ = {f.swing_pred:.3g} rad")
        ax1.set_ylabel("angle change (rad)")
        ax1.legend(loc="best", fontsize=8)
        ax1.set_title(f"{f.event.joint} fails ({f.event.mode}, {f.event.response}) at t = {f.t_on:.3g} s")
        ax2.plot(ta, displacement(x[after], f.x_on))
        ax2.set_xlabel("time after the failure (s)")
        ax2.set_ylabel("end-effector displacement (m)")
        fig.tight_layout()
        name = f"failure_{f.event.joint}.png"
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        files[f"failure_{f.event.joint}"] = str(out_dir / name)
    return files


__all__ = ["write_failure_plots"]
