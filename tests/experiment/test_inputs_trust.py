"""Issue 18 on the one pipeline: values checked once for runs, sweeps and the Python API, and a run
that did nothing useful is failed. Each test names the example of the issue it answers."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

import ftqp
from ftqp.errors import ConfigError, InputError
from ftqp.experiment.build import build
from ftqp.experiment.config import parse_config
from ftqp.experiment.verdict import verdict
from ftqp.schema import read_yaml
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"


def _raw(name: str) -> dict:
    return read_yaml(CONFIGS / f"{name}.yaml", "run config")


def _parse(raw: dict):
    return parse_config(raw, CONFIGS / "bad.yaml", CONFIGS)


def test_step_at_a_non_finite_time_is_refused():
    """`controller.step(q, t=nan)` returned a step: now an InputError, arm and whole body alike."""
    for name in ("fig5", "dual_arm_carry"):
        s = build(name)
        with pytest.raises(InputError, match="t must be a finite time"):
            s.controller.step(s.q0, float("nan"))
        assert np.all(np.isfinite(s.controller.step(s.q0, 0.0)))


def test_a_wholebody_controller_without_tasks_is_refused():
    """`WholeBodyController(model, [])` built and returned zeros, where the YAML refuses an empty list."""
    from ftqp.control.wholebody import WholeBodyController

    model = build("dual_arm_carry").wb.model
    with pytest.raises(InputError, match="at least one task"):
        WholeBodyController(model, [])
    with pytest.raises(ConfigError, match="at least one task") as ei:
        _parse({**_raw("dual_arm_carry"), "tasks": []})
    assert ei.value.field == "tasks"


def test_a_wholebody_hard_task_off_its_path_is_refused_before_the_start():
    """A whole-body hard frame task whose path starts 1 m from its frame ran and failed; an arm config
    with the same fault was refused: both are refused before anything is simulated."""
    raw = _raw("dual_arm_carry")
    path = raw["tasks"][0]["path"]
    path["start"] = [path["start"][0] + 1.0, *path["start"][1:]]
    with pytest.raises(ConfigError, match=r"hard task 'left_hand' \(tasks.0\) 1 m from its path's start") as ei:
        build(_parse(raw))
    assert ei.value.field == "initial"
    s = build(_parse(_raw("dual_arm_carry")))  # on the path: the errors at the start are reported
    assert s.start_check["left_hand"]["position_error"] < 1e-9


def test_a_rotation_task_on_a_position_path_is_refused_at_its_field():
    """A rotation-only frame task given a position-only path stopped mid-run: now refused at
    tasks.<i>.track before the start."""
    raw = _raw("dual_arm_carry")
    raw["tasks"][0]["track"] = ["rz"]
    with pytest.raises(ConfigError, match="rotation axes but the path gives no rotation") as ei:
        build(_parse(raw))
    assert ei.value.field == "tasks.0.track"


@pytest.mark.parametrize(
    "weights, words",
    [
        ([-1.0] * 14, "positive semidefinite"),
        ([[1.0 if i == j else (0.5 if (i, j) == (0, 1) else 0.0) for j in range(14)] for i in range(14)], "symmetric"),
        ([float("nan")] * 14, "non-finite"),
    ],
)
def test_measure_weights_on_a_joint_subset_are_checked(weights, words):
    """measure.weights on a joint subset: a negative diagonal, a non-symmetric matrix, NaN weights
    ran (mean criterion −72; every step unsolved): now a ConfigError at measure.weights."""
    raw = _raw("dual_arm_carry")
    raw["measure"]["weights"] = weights
    with pytest.raises(ConfigError, match=words) as ei:
        build(_parse(raw))
    assert ei.value.field == "measure.weights"


def test_a_non_finite_posture_target_is_refused():
    """A posture target of NaN ran 401 unsolved steps: now a ConfigError at the target."""
    raw = _raw("humanoid_reach")
    n = build(_parse(copy.deepcopy(raw))).wb.nq
    raw["tasks"][4]["target"] = [float("nan")] * n
    with pytest.raises(ConfigError, match="finite") as ei:
        _parse(raw)
    assert ei.value.field.startswith("tasks.4")


def test_most_steps_unsolved_is_a_failed_run():
    """A run where most steps were unsolved ended degraded, exit 0: now failed."""
    s = {"completed": True, "steps": 401, "solver_failures": 401, "infeasible_steps": 401, "tolerance": 0.01}
    v, reasons = verdict(s)
    assert v == "failed" and "401 of 401 steps were unsolved" in reasons[0]
    assert verdict({**s, "solver_failures": 100})[0] == "degraded"  # some held steps: degraded, as before


def test_failure_options_without_fail_act_on_the_configs_failures_or_are_refused(tmp_path):
    """`--damping 20` on a config with its own failures (no --fail) ran with damping 0: now it sets
    their damping; with no failure at all it is refused, naming what to give."""
    raw = _raw("dual_arm_carry")
    raw["robot"] = str(CONFIGS / "robots" / "dual_arm.xml")
    raw["plant"] = {"type": "mujoco"}
    raw["settle_timeout"] = 0.3
    raw["failures"] = [{"joint": "left_elbow_joint", "at": 0.2}]
    p = tmp_path / "da.yaml"
    p.write_text(yaml.safe_dump(raw))
    s = ftqp.run(p, tmp_path / "o", horizon=0.4, progress=False, plots=False, damping=20.0)
    assert s["failures"][0]["damping"] == 20.0
    with pytest.raises(InputError, match=r"--damping sets a failure's behaviour.*--fail JOINT@TIME"):
        ftqp.run("dual_arm_carry", tmp_path / "o2", horizon=0.1, progress=False, plots=False, damping=20.0)


def test_a_non_finite_damping_is_ftqps_own_message():
    """`--damping nan` printed pydantic's raw report: now ftqp's field-level message."""
    from ftqp.experiment.config import apply_overrides, load_config

    cfg = load_config("fig6")
    with pytest.raises(InputError) as ei:
        apply_overrides(cfg, "mujoco", ["q2@1.0"], damping=math.nan)
    msg = str(ei.value)
    assert "damping" in msg and "pydantic" not in msg and "validation error" not in msg
