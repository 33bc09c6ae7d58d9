"""Reference failure sweeps and a reduced campaign (issue 16 §1): the metrics of every shipped
sweep and campaign config, as they ran on the tree before the failure loop was compiled.

Each case is a :func:`ftqp.experiment.sweep.failure_sweep` of a shipped config (the README's
sweeps: fig6 joint 2 undamped and damped, fig5 joints 1–3, the ``continue`` sweeps, and every
other shipped fixed-base config, ``dual_arm_carry`` among them) at a few failure times, with the
config's own 30 s settle window unless a case says otherwise; ``fig56_campaign`` is the shipped
campaign ``configs/campaigns/fig56.yaml`` reduced to its first and a middle failure time (its
runs through the campaign's own runner, :func:`ftqp.experiment.campaign.execute.execute_group`,
without the store's wall-time columns). :func:`make` writes ``outputs/sweeps/<case>.json.gz``;
``tests/experiment/test_reference_sweeps.py`` runs each on today's tree and compares every
metric to 1e-9. Regenerate only on purpose (``python -m tests.reference.sweeps``) after a change
meant to alter results, and say so in the commit.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

OUTPUTS = Path(__file__).parent / "outputs" / "sweeps"

BOTH = ("qp", "minimum_norm")

#: case -> keyword arguments of failure_sweep (config first; "settle": settle_timeout, s)
SWEEPS: dict[str, dict] = {
    "fig6_q2_hold": {"config": "fig6", "joints": "q2", "times": 2, "controllers": BOTH},
    "fig6_q2_hold_d20": {"config": "fig6", "joints": "q2", "times": 2, "controllers": BOTH, "damping": 20.0},
    "fig5_q123_hold": {"config": "fig5", "joints": ["q1", "q2", "q3"], "times": [3.25], "controllers": BOTH},
    "fig5_continue": {
        "config": "fig5",
        "joints": ["q1", "q3"],
        "times": [6.5],
        "controllers": BOTH,
        "response": "continue",
        "settle": 10.0,
    },
    "fig6_continue": {
        "config": "fig6",
        "joints": ["q2"],
        "times": [4.0],
        "controllers": ("qp", "gradient_projection", "minimum_norm"),
        "response": "continue",
        "settle": 10.0,
    },
    "fig6_minimum_norm_q1": {"config": "fig6_minimum_norm", "joints": "q1", "times": 1, "controllers": BOTH},
    "fig8_q3": {"config": "fig8", "joints": "q3", "times": 1, "controllers": ("qp", "gradient_projection")},
    "fig9_min_e1": {"config": "fig9_min", "joints": "e1", "times": 1, "controllers": ("qp",)},
    "fig10_T3.25_s2": {"config": "fig10_T3.25", "joints": "s2", "times": 1, "controllers": BOTH},
    "fig10_T6.5_w1_d5": {"config": "fig10_T6.5", "joints": "w1", "times": 1, "controllers": ("qp",), "damping": 5.0},
    "fig11_max_e2": {"config": "fig11_max", "joints": "e2", "times": 1, "controllers": ("qp",)},
    "dual_arm_left_elbow": {
        "config": "dual_arm_carry",
        "joints": "left_elbow_joint",
        "times": [1.5],
        "controllers": BOTH,
    },
    "dual_arm_right_elbow_d2": {
        "config": "dual_arm_carry",
        "joints": "right_elbow_joint",
        "times": [2.5],
        "controllers": ("qp",),
        "damping": 2.0,
        "settle": 10.0,
    },
}

#: reduced campaigns: case -> (shipped campaign, failure times kept)
CAMPAIGNS: dict[str, tuple[str, tuple[float, ...]]] = {
    "fig56_campaign": ("fig56", (0.125, 6.125)),
}

#: store columns that change from run to run
VOLATILE = ("wall_s", "worker")


def run_sweep(name: str) -> list[dict]:
    from ftqp.experiment.config import load_config
    from ftqp.experiment.sweep import failure_sweep

    kw = dict(SWEEPS[name])
    cfg = load_config(kw.pop("config"))
    settle = kw.pop("settle", None)
    if settle is not None:
        cfg.settle_timeout = settle
    return failure_sweep(cfg, **kw)


def run_campaign(name: str) -> list[dict]:
    from ftqp.experiment.campaign import load_campaign
    from ftqp.experiment.campaign.execute import clear_cache, execute_group
    from ftqp.experiment.campaign.spec import groups

    file, keep = CAMPAIGNS[name]
    campaign = load_campaign(file)
    specs = [s for s in campaign.runs() if any(abs(s.time - t) < 1e-9 for t in keep)]
    clear_cache()
    rows = [r for g in groups(specs) for r in execute_group(g)]
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in sorted(rows, key=lambda r: r["key"])]


def run(name: str) -> list[dict]:
    return run_campaign(name) if name in CAMPAIGNS else run_sweep(name)


def reference(name: str) -> list[dict]:
    with gzip.open(OUTPUTS / f"{name}.json.gz", "rt") as fh:
        return json.load(fh)["rows"]


def make(names=None) -> None:
    import time

    OUTPUTS.mkdir(parents=True, exist_ok=True)
    for name in names or (*SWEEPS, *CAMPAIGNS):
        t = time.perf_counter()
        rows = run(name)
        with gzip.open(OUTPUTS / f"{name}.json.gz", "wt") as fh:
            json.dump({"rows": rows}, fh)
        print(f"{name}: {len(rows)} rows, {time.perf_counter() - t:.1f} s")


if __name__ == "__main__":
    import sys

    make(sys.argv[1:] or None)
