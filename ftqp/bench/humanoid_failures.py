"""Humanoid joint failures in physics, the QP with the fault term against minimum norm (issue 15 §3).

``python -m ftqp.bench.humanoid_failures [--times 0.5,1.0,1.5] [--settle 1.5] [--json FILE]``
runs, on the meshless humanoid (``configs/robots/humanoid.xml``) at ``controller.level:
acceleration`` on the torque plant, through the one run pipeline (:func:`ftqp.experiment.build.build`
and :class:`ftqp.experiment.loop.run.Run`, exactly what ``ftqp run`` does):

* ``humanoid_reach_physics``: the right elbow and the right shoulder pitch failing free-swinging
  during the reach, undamped and with 2 N m s/rad, at each of `times`, response ``continue``;
* ``humanoid_stand``: the left knee and the left ankle pitch failing in double support at 0.5 s;
* with ``--robot talos``: the same on ``talos_reach_physics`` (its elbow ``arm_right_4_joint`` and
  first shoulder joint ``arm_right_1_joint``; the left knee and ankle pitch at 0.5 s of the reach);

each under ``controller.type: qp`` (the fault term until the failure is known:
``fault_after_failure`` false) and ``minimum_norm``, every other setting the shipped config's,
the failure window `settle` s. It prints one Markdown table, paired by failure: fell (and when),
peak and settled hand displacement (m), the least CoM margin after the failure (m; the reach's
``com_support``), the largest contact-point slip after it (m), with the machine and the wall
time. Nothing is asserted (``tests/experiment/test_humanoid_failures.py`` proves the parts).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from pathlib import Path

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
REACH = ("right_elbow_joint", "right_shoulder_pitch_joint")
STANCE = ("left_knee_joint", "left_ankle_pitch_joint")
KEYS = (
    "fell",
    "fell_at",
    "peak_ee_displacement",
    "settled_ee_displacement",
    "min_com_margin_after",
    "max_slip_after",
    "max_lift_after",
    "peak_torque_fraction_after",
    "final_task_errors",
    "demoted_tasks",
)


#: ``--robot talos``: example-robot-data's Talos (the robots extra), the elbow and the first shoulder
#: joint of the right arm during talos_reach_physics; no standing config: its stance failures are
#: the left knee and ankle pitch at 0.5 s of the same reach
TALOS = {
    "reach": "talos_reach_physics",
    "joints": ("arm_right_4_joint", "arm_right_1_joint"),
    "stand": "talos_reach_physics",
    "stance": ("leg_left_4_joint", "leg_left_5_joint"),
}
HUMANOID = {"reach": "humanoid_reach_physics", "joints": REACH, "stand": "humanoid_stand", "stance": STANCE}


def cases(times=(0.5, 1.0, 1.5), robot: dict = HUMANOID) -> list[tuple[str, str, float, float]]:
    """(config, joint, time, damping) of the study."""
    out = [(robot["reach"], j, float(t), d) for j in robot["joints"] for d in (0.0, 2.0) for t in times]
    return out + [(robot["stand"], j, 0.5, 0.0) for j in robot["stance"]]


def one(config: str, joint: str, at: float, damping: float, controller: str, settle: float) -> dict:
    """One failure run through the pipeline: its failures[] entry (summary.json's) and wall time."""
    from ftqp.experiment.build import build
    from ftqp.experiment.config import parse_config
    from ftqp.experiment.contacts import failure_aftermath
    from ftqp.experiment.loop.run import Run
    from ftqp.schema import read_yaml

    path = CONFIGS / f"{config}.yaml"
    raw = read_yaml(path, "run config")
    raw["controller"]["type"] = controller
    raw["settle_timeout"] = settle
    if config == "humanoid_stand":
        raw["horizon"] = at + 0.1
    raw["failures"] = [{"joint": joint, "at": at, "damping": damping, "response": "continue"}]
    t0 = time.perf_counter()
    setup = build(parse_config(raw, path, CONFIGS))
    run = Run(setup).finish()
    (m,) = failure_aftermath(setup, run, run.metrics())
    return {
        "config": config, "joint": joint, "at": at, "damping": damping, "controller": controller,
        "wall_s": time.perf_counter() - t0, **{k: m[k] for k in KEYS},
    }  # fmt: skip


def _g(v, unit: str = "") -> str:
    return "–" if v is None else f"{v:.3g}{unit}"


def table(rows: list[dict]) -> str:
    """Markdown, one line per failure, the two controllers side by side (qp / minimum_norm)."""
    lines = [
        "| config | joint | at (s) | damping | fell: qp / mn | peak hand disp. (m) | settled (m) "
        "| least CoM margin (m) | max slip (m) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    by = {(r["config"], r["joint"], r["at"], r["damping"], r["controller"]): r for r in rows}
    for cfg, joint, at, damping in dict.fromkeys((r["config"], r["joint"], r["at"], r["damping"]) for r in rows):
        a, b = by.get((cfg, joint, at, damping, "qp")), by.get((cfg, joint, at, damping, "minimum_norm"))
        if a is None or b is None:
            continue

        def fell(r):
            return f"yes ({r['fell_at']:.2f} s)" if r["fell"] else "no"

        def pair(k):
            return f"{_g(a[k])} / {_g(b[k])}"

        reach = joint not in STANCE + TALOS["stance"]
        lines.append(
            f"| {cfg} | {joint} | {at:g} | {damping:g} | {fell(a)} / {fell(b)} "
            f"| {pair('peak_ee_displacement') if reach else '–'} | {pair('settled_ee_displacement') if reach else '–'} "
            f"| {pair('min_com_margin_after') if reach else '–'} | {pair('max_slip_after')} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ftqp.bench.humanoid_failures", description=__doc__.split("\n")[0])
    ap.add_argument("--times", default="0.5,1.0,1.5", help="failure times along the reach (s), comma separated")
    ap.add_argument("--settle", type=float, default=1.5, help="the failure window (s): settle_timeout")
    ap.add_argument("--json", help="write the rows to this JSON file too")
    ap.add_argument("--robot", choices=("humanoid", "talos"), default="humanoid", help="talos: needs ftqp[robots]")
    a = ap.parse_args(argv)
    try:
        times = [float(t) for t in a.times.split(",") if t.strip()]
    except ValueError:
        ap.error(f"--times {a.times}: give failure times in s, comma separated, e.g. 0.5,1.0,1.5")
    if not times or not all(math.isfinite(t) and 0 < t < 2.5 for t in times):
        ap.error(f"--times {a.times}: every time must be inside the 2.5 s reach (0 < t < 2.5)")
    if not (math.isfinite(a.settle) and a.settle > 0):
        ap.error(f"--settle {a.settle}: the failure window must be a finite number of seconds > 0")
    rows = []
    t0 = time.perf_counter()
    for cfg, joint, at, damping in cases(times, TALOS if a.robot == "talos" else HUMANOID):
        for ctrl in ("qp", "minimum_norm"):
            rows.append(one(cfg, joint, at, damping, ctrl, a.settle))
            r = rows[-1]
            print(
                f"{cfg} {joint}@{at:g} damping {damping:g} {ctrl}: fell {r['fell']} ({r['wall_s']:.1f} s)", flush=True
            )
    print()
    print(table(rows))
    n = {c: sum(1 for r in rows if r["controller"] == c) for c in ("qp", "minimum_norm")}
    up = {c: sum(1 for r in rows if r["controller"] == c and not r["fell"]) for c in n}
    print(f"\nstayed up: qp {up['qp']}/{n['qp']}, minimum_norm {up['minimum_norm']}/{n['minimum_norm']}")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
        f"{os.getloadavg()[0]:.1f}; {len(rows)} runs in {time.perf_counter() - t0:.0f} s"
    )
    if a.json:
        from ftqp.files import strictjson

        strictjson.write(a.json, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
