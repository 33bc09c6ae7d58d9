"""A ``tasks:`` (whole-body) config's bad inputs, each refused with the file, the field and what is
allowed (and no run folder), and runs that did not do their task never reported ``ok``."""

import copy
import math
from pathlib import Path

import pytest
import yaml

from ftqp.errors import ConfigError
from ftqp.experiment.build import build
from ftqp.experiment.config import parse_config
from ftqp.experiment.run import run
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


def _index(raw, name: str) -> int:
    return next(i for i, t in enumerate(raw["tasks"]) if t["name"] == name)


def _task(raw, name, **fields):
    raw["tasks"][_index(raw, name)].update(fields)
    return raw


def _fields(raw) -> dict:
    """Indices of the humanoid's tasks by role, for the expected field names (``{hand}`` ...)."""
    return {"hand": _index(raw, "right_hand"), "posture": _index(raw, "posture"), "new": len(raw["tasks"])}


def _add(raw, item):
    raw["tasks"].append(item)
    return raw


H = "humanoid_reach"


@pytest.mark.parametrize(
    "mutate, field, words",
    [
        # names a task gives: each at its own field (before: `tasks`, and a contact's at measure.joints)
        (lambda r: _task(r, "right_hand", frame="right_hnd"), "tasks.{hand}.frame", ["right_hnd", "close: right_hand"]),
        (lambda r: _task(r, "left_foot", frame="left_fot"), "tasks.0.frame", ["left_fot", "close: left_foot"]),
        (
            lambda r: _add(r, {"type": "relative_frame", "name": "rel", "frame": "left_hand", "relative_to": "nope",
                               "weight": 1.0}),
            "tasks.{new}.relative_to", ["'nope'", "sites and bodies"],
        ),
        (lambda r: _add(r, {"type": "com", "name": "c", "body": "nobody", "weight": 1.0}), "tasks.{new}.body", ["nobody", "torso_link"]),
        (
            lambda r: _add(r, {"type": "joint", "name": "j", "joints": ["floating_base"], "weight": 1.0}),
            "tasks.{new}.joints", ["floating_base", "hinge/slide joints: left_hip_yaw_joint"],
        ),
        (lambda r: _task(r, "posture", target=[0.0, 1.0]), "tasks.{posture}.target", ["nq = 35", "got 2"]),
        (
            lambda r: _task(r, "right_hand", path=None, track="pose", target={"pos": [0.3, -0.17, 0.9]}),
            "tasks.{hand}.target", ["rotation axes", "rot"],
        ),
        # a posture task with both a target and a keyframe (before: the keyframe silently won)
        (lambda r: _task(r, "posture", keyframe="stand", target=[0.0] * 35), "tasks.{posture}", ["target", "keyframe", "not both"]),
        # com_support: points are [x, y] (before: an internal error, and inf accepted)
        (
            lambda r: r["limits"][0].clear() or r["limits"][0].update(type="com_support", points=[[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
            "limits.0", ["points.0", "[x, y]"],
        ),
        (
            lambda r: r["limits"][0].clear() or r["limits"][0].update(type="com_support", points=[[0, 0], [math.inf, 0], [0, 1]]),
            "limits.0", ["points.1", "finite"],
        ),
        # the polygon and the body of com_support at their own field (before: `tasks`)
        (lambda r: r["limits"][0].update(sites=["left_foot_c0", "left_foot_c1"]), "limits.0", ["at least 3"]),
        (lambda r: r["limits"][0].update(body="nobody"), "limits.0.body", ["nobody", "torso_link"]),
        # measure joints: empty or repeated (before: no file, no field)
        (lambda r: r["measure"].update(joints=[]), "measure.joints", ["empty", "leave joints out"]),
        (
            lambda r: r["measure"].update(joints=["right_elbow_joint", "right_elbow_joint"]),
            "measure.joints", ["named twice: right_elbow_joint"],
        ),
        # controller numbers: finite (before: inf accepted, the run degraded or nothing limited)
        (lambda r: r["controller"].update(gain=math.inf), "controller.gain", ["finite"]),
        (lambda r: r["controller"].update(feedback_gain=math.inf), "controller.feedback_gain", ["finite"]),
        (
            lambda r: r["controller"]["base_velocity_limit"].update(linear=math.inf),
            "controller.base_velocity_limit.linear", ["finite"],
        ),
    ],
)  # fmt: skip
def test_bad_task_limit_measure_and_controller_fields_are_named(mutate, field, words):
    raw = _raw(H)
    field = field.format(**_fields(raw))
    mutate(raw)
    hand = raw["tasks"][_index(raw, "right_hand")]
    if hand.get("path", 1) is None:
        del hand["path"]
    _refused(raw, field, *words)


def test_base_velocity_limit_on_a_fixed_base_names_the_controller_field():
    raw = _raw("dual_arm_carry")
    raw["controller"]["base_velocity_limit"] = {"linear": 1.0, "angular": 1.0}
    _refused(raw, "controller.base_velocity_limit", "no floating base", "robot: {path, base: floating}")
    raw = _raw(H)
    raw["robot"]["base"] = "fixed"
    _refused(raw, "controller.base_velocity_limit", "no floating base")


@pytest.mark.parametrize(
    "item, words",
    [
        ({"name": "g", "weight": 1.0}, ["needs a type", "frame, relative_frame, com, posture, joint, contact"]),
        ({"type": "gaze", "name": "g", "weight": 1.0}, ["unknown task type 'gaze'", "allowed: frame"]),
    ],
)
def test_a_task_item_without_a_known_type_says_so_and_only_that(item, words):
    """Before: a missing type read ``tasks.4.name: unknown key``, an unknown one added
    "(and 2 more problem(s))" for the item's other keys."""
    raw = _raw(H)
    field = f"tasks.{len(raw['tasks'])}.type"
    e = _refused(_add(raw, item), field, *words)
    assert "more problem" not in str(e) and "unknown key" not in str(e)
    raw = _raw(H)
    raw["limits"][0] = {"sites": ["left_foot_c0"], "margin": 0.01}
    e = _refused(raw, "limits.0.type", "needs a type", "com_support")
    assert "more problem" not in str(e)


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda r: r.update(singular_threshold=0.5), "singular_threshold"),
        (lambda r: r["initial"].update(samples=7), "initial.samples"),
        (lambda r: r["initial"].update(margin=0.1), "initial.margin"),
        (lambda r: r.update(plots={"against": "x"}), "plots.against"),
        (lambda r: r.update(plots={"plane": "xz"}), "plots.plane"),
        (lambda r: r.update(plots={"snapshots": 3}), "plots.snapshots"),
        (lambda r: r.update(plots={"torque_joint": "right_elbow_joint"}), "plots.torque_joint"),
    ],
)
def test_fields_a_wholebody_run_does_not_use_are_refused(mutate, field):
    """Before, each was accepted and had no effect (a typo'd torque_joint too)."""
    raw = _raw(H)
    mutate(raw)
    _refused(raw, field, "has no effect on this run", "not one hard frame task", "leave it out")


def test_the_fields_a_wholebody_run_uses_stay_allowed():
    raw = _raw(H)
    raw.update(plots={"enabled": False}, plant={"type": "kinematic"}, tolerance=0.02, horizon=0.5)
    assert build(_parse(raw)).horizon == 0.5  # the config's horizon is the run's


@pytest.mark.parametrize(
    ("limit", "field", "says"),
    [
        ({"margin": 0.2}, "limits.0.margin", ["0.111 m outside", "shrunk by the margin 0.2 m", "a margin ≤ 0.0894 m"]),
        (  # a polygon away from the robot: the CoM is outside the polygon itself
            {"sites": None, "points": [[1.0, 1.0], [1.2, 1.0], [1.2, 1.2]], "margin": 0.0},
            "initial",
            ["outside the polygon", "a start with the CoM over the support"],
        ),
    ],
)
def test_a_start_com_outside_the_shrunk_support_polygon_is_refused(limit, field, says):
    """The start check of com_support: with the CoM outside the shrunk polygon no step exists (every
    step would be stuck); that is a config error at the margin (or the start), not a failed run."""
    raw = _raw("humanoid_reach")
    raw["limits"][0].update(limit)
    if raw["limits"][0]["sites"] is None:
        del raw["limits"][0]["sites"]
    with pytest.raises(ConfigError) as ei:
        build(_parse(raw))
    assert ei.value.field == field, ei.value
    for w in says:
        assert w in str(ei.value), ei.value
