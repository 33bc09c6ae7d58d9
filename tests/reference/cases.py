"""The reference runs of the one-pipeline refactor (issue 13 §5): every shipped config, and physics
runs with a failure of each kind, as they ran on the tree before the change.

:func:`make` writes ``outputs/<case>.json.gz`` (the summary without its volatile keys, and the
CSV's columns and numbers without the wall-time column); ``tests/experiment/test_reference_outputs.py``
runs each case on today's tree and compares every number to 1e-9. Regenerate only on purpose
(``python -m tests.reference.cases``), after a change that is meant to alter results, and say so
in the commit.
"""

from __future__ import annotations

import gzip
import json
import tempfile
from pathlib import Path

OUTPUTS = Path(__file__).parent / "outputs"

#: case name -> keyword arguments of ftqp.run (config first)
CASES: dict[str, dict] = {
    **{
        c: {"config": c}
        for c in (
            "fig5",
            "fig6",
            "fig6_minimum_norm",
            "fig8",
            "fig9_min",
            "fig10_T3.25",
            "fig10_T6.5",
            "fig11_max",
            "dual_arm_carry",
            "humanoid_reach",
        )
    },
    "talos_reach": {"config": "talos_reach", "needs": "example-robot-data"},
    # the acceleration level on the torque plant (deterministic: the same numbers run after run);
    # shortened to keep the suite quick
    "humanoid_stand": {"config": "humanoid_stand", "horizon": 1.0},
    "humanoid_reach_physics": {"config": "humanoid_reach_physics", "horizon": 0.5},
    # physics, and a failure of each kind and response (short settle windows keep them quick)
    "fig6_mujoco": {"config": "fig6", "plant": "mujoco", "horizon": 3.0},
    "fig6_q2_hold": {
        "config": "fig6",
        "plant": "mujoco",
        "fail": ["q2@1.5"],
        "response": "hold",
        "horizon": 3.0,
        "settle": 3.0,
    },
    "fig6_q2_continue_damped": {
        "config": "fig6",
        "plant": "mujoco",
        "fail": ["q2@1.5"],
        "response": "continue",
        "damping": 20.0,
        "horizon": 3.0,
        "settle": 3.0,
    },
    "fig6_q3_brake": {
        "config": "fig6",
        "plant": "mujoco",
        "fail": ["q3@1.0"],
        "response": "brake_then_continue",
        "detect_delay": 0.02,
        "horizon": 3.0,
        "settle": 3.0,
    },
    "fig6_q1_locked_kinematic": {"config": "fig6", "fail": ["q1@2.0"], "mode": "locked", "plant": "kinematic"},
    "dual_arm_left_elbow_hold": {
        "config": "dual_arm_carry",
        "plant": "mujoco",
        "fail": ["left_elbow_joint@1.0"],
        "response": "hold",
        "horizon": 2.0,
        "settle": 2.0,
    },
    "dual_arm_right_elbow_continue": {
        "config": "dual_arm_carry",
        "plant": "mujoco",
        "fail": ["right_elbow_joint@1.0"],
        "response": "continue",
        "damping": 5.0,
        "horizon": 2.0,
        "settle": 2.0,
    },
}

#: summary keys that change from run to run (wall times, versions, paths) or name files
VOLATILE = ("step_us_p50", "step_us_p99", "step_us_max", "step_us_first", "versions", "machine", "config", "out")
VOLATILE_TOP = (*VOLATILE, "files", "plot_error")


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in VOLATILE_TOP}


def run_case(name: str, out: Path) -> dict:
    """Run case `name` into `out`; returns {"summary": ..., "columns": [...], "data": [[...]]}."""
    import numpy as np

    import ftqp
    from ftqp.files.shipped import resolve_config
    from ftqp.schema import read_yaml

    spec = dict(CASES[name])
    spec.pop("needs", None)
    config = spec.pop("config")
    settle = spec.pop("settle", None)
    if settle is not None:  # a shorter settle window: a copy of the config with settle_timeout set
        src = resolve_config(config)
        raw = read_yaml(src, "run config")
        raw["settle_timeout"] = settle
        import yaml

        cfile = src.parent / f".{name}.reference.yaml"
        cfile.write_text(yaml.safe_dump(raw))
        config = cfile
    try:
        summary = ftqp.run(config, out, progress=False, plots=False, **spec)
    finally:
        if settle is not None:
            Path(config).unlink()
    with open(out / "trajectory.csv") as fh:
        columns = fh.readline().strip().split(",")
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    keep = [i for i, c in enumerate(columns) if c != "step_us"]
    return {
        "summary": _strip(summary),
        "columns": [columns[i] for i in keep],
        "data": data[:, keep].tolist(),
    }


#: failure sweeps (ftqp.experiment.sweep.failure_sweep): case name -> (config, joints, times, controllers, settle_timeout)
SWEEPS: dict[str, tuple] = {
    "fig6_q2_sweep": ("fig6", "q2", 4, ("qp", "gradient_projection", "minimum_norm"), 3.0),
}


def run_sweep(name: str) -> list[dict]:
    from ftqp.experiment.sweep import failure_sweep

    config, joints, times, controllers, settle = SWEEPS[name]
    cfg = _loaded(config)
    cfg.settle_timeout = settle
    return failure_sweep(cfg, joints, times, controllers=controllers)


def _loaded(config):
    from ftqp.experiment.config import load_config

    return load_config(config)


def make(names=None) -> None:
    OUTPUTS.mkdir(exist_ok=True)
    for name in names or (*CASES, *SWEEPS):
        if name in SWEEPS:
            with gzip.open(OUTPUTS / f"{name}.json.gz", "wt") as fh:
                json.dump({"rows": run_sweep(name)}, fh)
            print(name, "sweep")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            res = run_case(name, Path(tmp) / "out")
        with gzip.open(OUTPUTS / f"{name}.json.gz", "wt") as fh:
            json.dump(res, fh)
        print(name, len(res["data"]), "rows")


if __name__ == "__main__":
    import sys

    make(sys.argv[1:] or None)
