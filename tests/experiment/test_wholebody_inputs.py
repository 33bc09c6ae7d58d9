"""A ``tasks:`` (whole-body) config's bad inputs, each refused with the file, the field and what is
allowed (and no run folder), and runs that did not do their task never reported ``ok``."""

import copy
from pathlib import Path

import pytest
import yaml

from ftqp.errors import ConfigError
from ftqp.experiment.config import build, parse_config
from ftqp.experiment.runner import run
from ftqp.schema import read_yaml
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"


def _raw(name: str) -> dict:
    return copy.deepcopy(read_yaml(CONFIGS / f"{name}.yaml", "run config"))


def _parse(raw: dict):
    return parse_config(raw, CONFIGS / "bad.yaml", CONFIGS)


def _write(tmp_path, raw: dict):
    """`raw` as a config file in tmp_path (robot paths made absolute)."""
    raw = copy.deepcopy(raw)
    if isinstance(raw["robot"], dict):
        raw["robot"]["path"] = str(CONFIGS / raw["robot"]["path"])
    else:
        raw["robot"] = str(CONFIGS / raw["robot"])
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def _refused(raw: dict, field: str, *words: str) -> ConfigError:
    """The config is refused (when parsed or built) with `field` and every word in the message."""
    with pytest.raises(ConfigError) as ei:
        build(_parse(raw))
    e = ei.value
    assert e.field == field, (e.field, str(e))
    assert e.file is not None and Path(e.file).name == "bad.yaml"
    for w in words:
        assert w in str(e), (w, str(e))
    return e


def test_a_hard_joint_task_that_misses_its_target_fails_the_verdict(tmp_path):
    """The verdict judges every hard task: a hard joint task held off its target by the joint's
    limit (the target 0.3 rad beyond it) fails the run; before, only frame-like tasks were judged."""
    raw = _raw("dual_arm_carry")
    setup = build(_parse(copy.deepcopy(raw)))
    j = setup.wb.joint_names.index("left_elbow_joint")
    raw["tasks"].append(
        {"type": "joint", "name": "elbow", "hard": True, "joints": ["left_elbow_joint"],
         "targets": [float(setup.wb.upper[j]) + 0.3]}
    )  # fmt: skip
    s = run(_write(tmp_path, raw), tmp_path / "run", horizon=0.1, progress=False, plots=False)
    assert s["tasks"]["elbow"]["max_joint_error"] > 0.29
    assert s["verdict"] == "failed"
    assert any("task 'elbow'" in r for r in s["verdict_reasons"]), s["verdict_reasons"]
    assert s["tolerance_exceeded_at"]["task"] == "elbow"


def test_a_floating_base_that_cannot_be_added_is_refused_not_dropped():
    """``robot: {base: floating}`` on the dual arm (its keyframes have no base coordinates) is an
    error at robot.base; before, the run went on with the fixed model (nq 14) as if it were asked."""
    raw = _raw("dual_arm_carry")
    raw["robot"] = {"path": raw["robot"], "base": "floating"}
    _refused(raw, "robot.base", "keyframes", "freejoint")
