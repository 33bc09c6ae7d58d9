"""Every "allowed: ..." hint of an ftqp message is followed by a test that does what it says and
checks that it is accepted (issue 18). The hints are read from ftqp's source (every string of a
message, f-strings and implicit concatenations joined), so a new hint without its entry in
:data:`HINTS` fails :func:`test_every_hint_has_its_follow_up`.

Each entry names the test that follows the hint: one here (``CASES`` below, a bad value whose
message gives the hint, then the value the hint allows, accepted), or one elsewhere."""

from __future__ import annotations

import ast
import copy
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftqp.errors import ConfigError, InputError
from ftqp.experiment.build import build
from ftqp.experiment.config import load_config
from tests.conftest import ROOT
from tests.experiment.test_config_fields import _base, put, write

#: the hint in a message: "allowed: ...", "allowed here: ...", "allowed (installed): ..."
HINT = re.compile(r"allowed(?: [^:;,]{1,45}| \([^)]*\))?: ")
HERE = "tests/experiment/test_allowed_hints.py"
OPTS = "tests/cli/test_options_apply.py"
CAMP = "tests/experiment/test_campaign_inputs.py"


def _text(node) -> str | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr):
        return "".join(v.value if isinstance(v, ast.Constant) else "{}" for v in node.values)
    return None


def hints_in_source() -> set[tuple[str, str]]:
    """(file, the hint's first 60 characters) of every message string of ftqp (docstrings left out)."""
    out = set()
    for f in sorted((ROOT / "ftqp").rglob("*.py")):
        tree = ast.parse(f.read_text())
        skip = set()
        for n in ast.walk(tree):
            if isinstance(n, ast.Module | ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                if n.body and isinstance(n.body[0], ast.Expr):
                    skip.add(id(n.body[0].value))
        for n in ast.walk(tree):
            if id(n) in skip:
                continue
            if isinstance(n, ast.JoinedStr):
                skip.update(id(v) for v in n.values)
            t = _text(n)
            m = HINT.search(t) if t else None
            if m:
                out.add((str(f.relative_to(ROOT)), t[m.start() :][:60]))
    return out


#: (file, hint) -> the test that follows it ("path::test" or "path::test[case]")
HINTS = {
    ("ftqp/bench/campaign.py", "allowed: serial, N, N:untuned, N:chunk=K"): f"{HERE}::test_api_hints_are_accepted[bench-campaign-mode]",
    ("ftqp/cli/bench.py", "allowed: serial, N, N:untuned, N:chunk=K (comma-separated)"): (
        "tests/cli/test_options_apply.py::test_bench_options_each_benchmark_does_not_use_are_refused"
    ),
    ("ftqp/bench/failure_loop.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[bench-failure-loop-modes]",
    ("ftqp/bench/failure_loop.py", "allowed: an integer >= 1, got {}"): (
        "tests/bench/test_failure_loop_bench.py::test_bad_counts_and_joints_are_refused_before_anything_runs"
    ),
    ("ftqp/cli/sweep.py", "allowed: --response hold --mode free_swinging with no --damp"): "tests/cli/test_options_apply.py::test_sweep_periodic_stop_where_it_cannot_apply",
    ("ftqp/bench/compare.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[bench-compare-controllers]",
    ("ftqp/bench/wholebody.py", "allowed (installed for ftqp and mink): {}"): "tests/bench/test_wholebody_bench.py::test_cli_refuses_a_solver_mink_does_not_have",
    ("ftqp/control/acceleration/controller.py", "allowed: free_swinging, locked"): f"{HERE}::test_api_hints_are_accepted[fail-joint-acceleration]",
    ("ftqp/control/acceleration/params.py", "allowed: qp, minimum_norm"): f"{HERE}::test_api_hints_are_accepted[acceleration-params-type]",
    ("ftqp/control/acceleration/params.py", "allowed: a finite number {}"): f"{HERE}::test_api_hints_are_accepted[acceleration-params-number]",
    ("ftqp/control/acceleration/params.py", "allowed: a finite number > 0, or null"): f"{HERE}::test_api_hints_are_accepted[acceleration-params-null]",
    ("ftqp/control/controllers.py", "allowed: free_swinging, locked"): f"{HERE}::test_api_hints_are_accepted[fail-joint-arm]",
    ("ftqp/control/controllers.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[arm-params]",
    ("ftqp/control/tasks/__init__.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[make-task]",
    ("ftqp/control/wholebody.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[wholebody-params-kind]",
    ("ftqp/control/wholebody.py", "allowed: qp, minimum_norm (gradient_projection needs a single "): f"{HERE}::test_api_hints_are_accepted[wholebody-params-type]",
    ("ftqp/control/wholebody.py", "allowed: gradient, gauss_newton, none"): f"{HERE}::test_api_hints_are_accepted[wholebody-params-cost]",
    ("ftqp/control/wholebody.py", "allowed: minimize, maximize"): f"{HERE}::test_api_hints_are_accepted[wholebody-params-objective]",
    ("ftqp/control/wholebody.py", "allowed: a number > 0 (s)"): f"{HERE}::test_api_hints_are_accepted[wholebody-params-dt]",
    ("ftqp/control/wholebody.py", "allowed: free_swinging, locked"): f"{HERE}::test_api_hints_are_accepted[fail-joint-wholebody]",
    ("ftqp/experiment/build/arm.py", "allowed here: qp, minimum_norm"): f"{HERE}::test_config_hints_are_accepted[gradient-projection-on-tasks]",
    ("ftqp/experiment/build/controller.py", "allowed: base_velocity_limit on a floating-base robot (an MJCF free jo"): f"{HERE}::test_config_hints_are_accepted[base-velocity-limit-fixed-base]",
    ("ftqp/experiment/build/controller.py", "allowed: base_velocity_limit on a floating-base robot, or leave it out"): f"{HERE}::test_config_hints_are_accepted[base-velocity-limit-acceleration]",
    ("ftqp/experiment/build/plant.py", "allowed on this robot: controller.level: acceleration{}, or plant: kin"): f"{HERE}::test_config_hints_are_accepted[floating-base-physics]",
    ("ftqp/experiment/build/plant.py", "allowed: the joints of the robot: {}"): f"{OPTS}::test_run_fail_where_it_cannot_apply",
    ("ftqp/experiment/build/plant.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[failure-event-mode-response]",
    ("ftqp/experiment/build/plant.py", "allowed: mode locked, or plant: {type: mujoco} (ftqp run --plant mujoco)"): f"{OPTS}::test_run_mode_free_swinging_on_the_kinematic_plant",
    ("ftqp/experiment/build/plant.py", "allowed: 0 <= at <= {}"): f"{OPTS}::test_run_fail_where_it_cannot_apply",
    ("ftqp/experiment/build/plant.py", "allowed: a finite number >= 0"): f"{HERE}::test_api_hints_are_accepted[failure-event-number]",
    ("ftqp/experiment/build/plant.py", "allowed: detect_delay <= {} s, or a settle_timeout longer than the det"): f"{OPTS}::test_run_detect_delay_after_the_end_is_refused_or_warned",
    ("ftqp/experiment/build/robot.py", "allowed: {}"): f"{HERE}::test_config_hints_are_accepted[coordinate-name]",
    ("ftqp/experiment/build/tasks.py", "allowed: "): f"{HERE}::test_config_hints_are_accepted[com-support-margin]",
    ("ftqp/experiment/campaign/schema.py", "allowed: configs of fixed-base robots (e.g. the shipped fig5, fig6 an"): f"{CAMP}::test_a_floating_base_config_is_refused_before_anything_runs",
    ("ftqp/control/acceleration/params.py", "allowed: true, false"): f"{HERE}::test_api_hints_are_accepted[acceleration-params-bool]",
    ("ftqp/experiment/campaign/schema.py", "allowed: a finite number of seconds >= 0"): f"{HERE}::test_campaign_hints_are_accepted[times-from]",
    ("ftqp/experiment/campaign/schema.py", "allowed: a finite number >= 0"): f"{HERE}::test_campaign_hints_are_accepted[damping]",
    ("ftqp/experiment/campaign/schema.py", "allowed: to <= {}"): f"{CAMP}::test_time_ranges_are_checked_end_by_end_and_by_spacing",
    ("ftqp/experiment/campaign/schema.py", "allowed: a count with (to - from) / (count - 1) a multiple of {} s, e."): f"{CAMP}::test_time_ranges_are_checked_end_by_end_and_by_spacing",
    ("ftqp/experiment/campaign/schema.py", "allowed: times from 0 to {} s"): f"{CAMP}::test_a_time_past_the_path_is_refused_in_the_files_seconds",
    ("ftqp/experiment/campaign/schema.py", "allowed: multiples of {} s, e.g. {} or {}"): f"{CAMP}::test_a_time_off_the_timestep_grid_is_refused_and_the_hint_is_accepted",
    ("ftqp/experiment/campaign/schema.py", "allowed: run-config keys"): f"{HERE}::test_campaign_hints_are_accepted[vary-column]",
    ("ftqp/experiment/campaign/schema.py", "allowed: a multiple of {} s, e.g. {} or {}"): f"{CAMP}::test_time_ranges_are_checked_end_by_end_and_by_spacing",
    ("ftqp/experiment/campaign/schema.py", "allowed: {}"): f"{HERE}::test_campaign_hints_are_accepted[joint]",
    ("ftqp/experiment/campaign/store.py", "allowed: --lock-timeout SECONDS (lock_timeout=) to wait for it, or ano"): f"{CAMP}::test_a_store_in_use_is_refused_at_once_and_lock_timeout_waits",
    ("ftqp/experiment/campaign/store.py", "allowed: --skip-damaged (skip_damaged=True) moves it aside into {}/ an"): f"{CAMP}::test_cli_damaged_part_exit_2_then_skip_damaged_resumes",
    ("ftqp/experiment/config/controller.py", "allowed (installed): {}"): f"{HERE}::test_config_hints_are_accepted[solver]",
    ("ftqp/experiment/config/failures.py", "allowed with mode locked: damping 0 (or leave it out), or mode free_sw"): f"{OPTS}::test_damping_on_a_locked_failure_is_refused_everywhere",
    ("ftqp/experiment/config/limits.py", "allowed: {}"): f"{HERE}::test_config_hints_are_accepted[limit-type]",
    ("ftqp/experiment/config/run.py", "allowed at the velocity level: servo"): f"{HERE}::test_config_hints_are_accepted[torque-at-velocity-level]",
    ("ftqp/experiment/config/run.py", "allowed: at most {} steps (dt >= {} s)"): f"{HERE}::test_step_count_hints_are_accepted",
    ("ftqp/experiment/config/run.py", "allowed: at least one step (dt <= {} s, the horizon)"): f"{HERE}::test_step_count_hints_are_accepted",
    ("ftqp/experiment/config/run.py", "allowed at controller.level acceleration: qp, minimum_norm"): f"{HERE}::test_config_hints_are_accepted[gradient-projection-at-acceleration]",
    ("ftqp/experiment/config/run.py", "allowed: actuation: torque, got {}"): f"{HERE}::test_config_hints_are_accepted[servo-at-acceleration]",
    ("ftqp/experiment/config/run.py", "allowed: dt = k·timestep (k = 1, 2, ...), e.g. dt = {}"): f"{HERE}::test_config_hints_are_accepted[dt-on-the-timestep]",
    ("ftqp/experiment/campaign/schema.py", "allowed: plant: {type: mujoco} with its timestep, servo and joint_limits"): f"{HERE}::test_campaign_hints_are_accepted[plant]",
    ("ftqp/experiment/campaign/schema.py", "allowed: detect_delay <= {} s, or a longer settle_timeout (vary: {settle_timeout: [...]})"): f"{HERE}::test_campaign_hints_are_accepted[detect-delay]",
    ("ftqp/experiment/config/run.py", "allowed: kinematic, mujoco"): f"{HERE}::test_api_hints_are_accepted[override-plant]",
    ("ftqp/experiment/config/tasks.py", "allowed: {}"): f"{HERE}::test_config_hints_are_accepted[task-type]",
    ("ftqp/experiment/config/tasks.py", "allowed here: {}"): f"{HERE}::test_config_hints_are_accepted[mink-task]",
    ("ftqp/experiment/summary.py", "allowed: a detect_delay that ends inside the run (the run ends when th"): f"{OPTS}::test_run_detect_delay_after_the_end_is_refused_or_warned",
    ("ftqp/bench/wbc.py", "allowed: {} or more (the first {} steps are not timed)"): "tests/bench/test_wbc.py::test_cli_bench_wbc_too_few_steps_is_refused_and_the_hint_runs",
    ("ftqp/cli/bench.py", "allowed: {}"): "tests/bench/test_wbc.py::test_cli_bench_wbc_prints_the_table_and_writes_it",
    ("ftqp/experiment/sweep.py", "allowed: {}"): f"{OPTS}::test_sweep_options_where_they_cannot_apply",
    ("ftqp/measures/kinds.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[measure-kind]",
    ("ftqp/measures/weights.py", "allowed: normalized, identity, {focus: [...]}, {diag: [...]}, a matrix"): f"{HERE}::test_config_hints_are_accepted[weights-preset]",
    ("ftqp/model/kinematics.py", "allowed: {}, or 'position' / 'pose'"): f"{HERE}::test_config_hints_are_accepted[track-axis]",
    ("ftqp/model/urdf.py", "allowed: {}"): f"{HERE}::test_config_hints_are_accepted[compiler-option]",
    ("ftqp/model/robot.py", "allowed: .yaml/.yml (DH), .xml (MJCF), .urdf"): f"{HERE}::test_config_hints_are_accepted[robot-file-type]",
    ("ftqp/schema.py", "allowed: a finite number {} {}"): f"{HERE}::test_config_hints_are_accepted[finite-number]",
    ("ftqp/schema.py", "allowed keys here: {}"): f"{HERE}::test_config_hints_are_accepted[unknown-key]",
    ("ftqp/schema.py", "allowed: true, false"): f"{HERE}::test_config_hints_are_accepted[yes-no-field]",
    ("ftqp/sim/plants.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[plant-fail-mode]",
    ("ftqp/sim/torque_plant.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[torque-plant-fail-mode]",
    ("ftqp/trajectory/paths.py", "allowed: {}"): f"{HERE}::test_api_hints_are_accepted[time-law-profile]",
    ("ftqp/viz/render.py", "allowed for a GIF: --fps up to 50, or an .mp4 (up to 120)"): f"{OPTS}::test_render_options_where_they_cannot_apply",
}  # fmt: skip


def test_every_hint_has_its_follow_up():
    found = hints_in_source()
    table = {(path, hint[:60]) for path, hint in HINTS}
    missing = sorted(found - table)
    assert not missing, f"hints without a follow-up test in HINTS: {missing}"
    assert not table - found, f"entries of hints that no longer exist: {sorted(table - found)}"
    for ref in set(HINTS.values()):
        path, name = ref.split("::")
        name, _, case = name.partition("[")
        text = (ROOT / path).read_text()
        assert f"def {name}(" in text, f"{ref}: no test {name}"
        if case:
            assert f'"{case.rstrip("]")}"' in text, f"{ref}: no case {case}"


# -- config hints: the bad value gives the hint, the value it allows is accepted ----------------------

F, H, A = "fig5", "humanoid_reach", "humanoid_stand"
Q0 = [-0.18418990627237172, -0.7841472310990956, -0.1354198901839879]  # fig5 on its path


def fast_arm(raw: dict) -> None:
    raw["initial"] = {"q": Q0}  # no search at the start: a fast build


@dataclass
class Follow:
    base: str
    bad: Callable[[dict], Any]
    says: str  #: the hint, as the message gives it
    good: Callable[[dict], Any] | list  #: the edit (or edits) the hint allows, applied to the bad config
    build: bool = True


def _both(*edits):
    def edit(raw):
        for e in edits:
            e(raw)

    return edit


def _drop(*path):
    def edit(raw):
        node = raw
        for p in path[:-1]:
            node = node[p]
        node.pop(path[-1], None)

    return edit


CASES = {
    "gradient-projection-on-tasks": Follow(H, put("controller.type", "gradient_projection"), "allowed here: qp, minimum_norm", [put("controller.type", "qp"), put("controller.type", "minimum_norm")]),
    "base-velocity-limit-fixed-base": Follow(F, _both(fast_arm, put("tasks", [{"type": "posture", "name": "p", "weight": 1.0}]), _drop("task"), put("horizon", 0.1), put("controller.base_velocity_limit", {"linear": 1.0, "angular": 1.0})),
                                             "allowed: base_velocity_limit on a floating-base robot (an MJCF free joint, or robot: {path, base: floating}), or leave it out",
                                             _drop("controller", "base_velocity_limit")),
    "base-velocity-limit-acceleration": Follow(A, _both(put("robot.base", "fixed"), put("controller.base_velocity_limit", {"linear": 1.0, "angular": 1.0})),
                                               "allowed: base_velocity_limit on a floating-base robot, or leave it out",
                                               [_drop("controller", "base_velocity_limit"), put("robot.base", "floating")]),
    "floating-base-physics": Follow(H, put("plant", {"type": "mujoco"}),
                                    "allowed on this robot: controller.level: acceleration and leave out the velocity level's controller.cost, controller.feedback_gain, or plant: kinematic with no failures",
                                    [_both(put("controller.level", "acceleration"), _drop("controller", "cost"), _drop("controller", "feedback_gain")), put("plant", {"type": "kinematic"})]),
    "coordinate-name": Follow(A, put("initial", {"q": {"right_elbo_joint": 0.3}}), "allowed: floating_base_x, ", put("initial", {"q": {"right_elbow_joint": 0.3}})),
    "com-support-margin": Follow(H, put("limits.0.margin", 0.2), "allowed: a margin ≤ 0.0894 m, or a start with the CoM over the support", put("limits.0.margin", 0.0894)),
    "solver": Follow(F, put("controller.solver", "daqpp"), "allowed (installed): daqp", put("controller.solver", "daqp"), build=False),
    "limit-type": Follow(H, put("limits.0.type", "com"), "allowed: com_support", put("limits.0.type", "com_support")),
    "torque-at-velocity-level": Follow(F, _both(fast_arm, put("plant", {"type": "mujoco", "actuation": "torque"})), "allowed at the velocity level: servo", put("plant.actuation", "servo")),
    "gradient-projection-at-acceleration": Follow(A, put("controller.type", "gradient_projection"), "allowed at controller.level acceleration: qp, minimum_norm", [put("controller.type", "qp"), put("controller.type", "minimum_norm")]),
    "servo-at-acceleration": Follow(A, put("plant.actuation", "servo"), "allowed: actuation: torque, got servo", put("plant.actuation", "torque")),
    "yes-no-field": Follow(A, put("controller.fault_after_failure", "sometimes"), "allowed: true, false",
                           [put("controller.fault_after_failure", True), put("controller.fault_after_failure", False)]),
    "dt-on-the-timestep": Follow(F, _both(fast_arm, put("plant", {"type": "mujoco", "timestep": 0.004}), put("dt", 0.01)), "allowed: dt = k·timestep (k = 1, 2, ...), e.g. dt = 0.008", put("dt", 0.008)),
    "task-type": Follow(H, put("tasks.4.type", "postures"), "allowed: frame, relative_frame, com, posture, joint, contact", put("tasks.4.type", "posture")),
    "mink-task": Follow(H, put("tasks.4.type", "mink"), "allowed here: frame, relative_frame, com, posture, joint, contact", put("tasks.4.type", "posture")),
    "weights-preset": Follow(F, _both(fast_arm, put("measure.weights", "normalised")), "allowed: normalized, identity, {focus: [...]}, {diag: [...]}, a matrix",
                             [put("measure.weights", "normalized"), put("measure.weights", "identity"), put("measure.weights", {"focus": ["q2"]}),
                              put("measure.weights", {"diag": [1.0, 2.0, 3.0]}), put("measure.weights", np.eye(3).tolist())]),
    "track-axis": Follow(H, put("tasks.3.track", ["rx", "roll"]), "allowed: x, y, z, rx, ry, rz, or 'position' / 'pose'", put("tasks.3.track", ["rx", "ry"])),
    "compiler-option": Follow(H, put("robot.compiler", {"balanceinertia": "yes"}), "allowed: ", _drop("robot", "compiler")),
    "robot-file-type": Follow(H, put("robot.path", str(ROOT / "pyproject.toml")), "allowed: .yaml/.yml (DH), .xml (MJCF), .urdf", put("robot.path", str(ROOT / "configs" / "robots" / "humanoid.xml"))),
    "finite-number": Follow(H, put("tolerance", float("nan")), "got nan; allowed: a finite number > 0", put("tolerance", 0.02)),
    "unknown-key": Follow(H, put("tolerence", 0.02), "unknown key; allowed keys here: name, description, paper, robot", _both(_drop("tolerence"), put("tolerance", 0.02))),
}  # fmt: skip


def _refusal(raw: dict, tmp_path: Path, build_it: bool) -> ConfigError | None:
    path = write(tmp_path, raw)
    try:
        cfg = load_config(path)
        if build_it:
            build(cfg, 0.02)
    except ConfigError as exc:
        return exc
    return None


@pytest.mark.parametrize("name", list(CASES))
def test_config_hints_are_accepted(tmp_path, name):
    case = CASES[name]
    raw = _base(case.base)
    case.bad(raw)
    e = _refusal(copy.deepcopy(raw), tmp_path, True)
    assert e is not None, f"{name}: the bad value was accepted"
    assert case.says in " ".join(str(e).split()), str(e)
    for good in case.good if isinstance(case.good, list) else [case.good]:
        fixed = copy.deepcopy(raw)
        good(fixed)
        e = _refusal(fixed, tmp_path, case.build)
        assert e is None, f"{name}: the hint's value was refused: {e}"


def test_step_count_hints_are_accepted(tmp_path):
    """dt giving too many or too few steps: the dt the hint names is accepted by the same check."""
    from ftqp.experiment.config import step_count

    raw = _base(F)
    fast_arm(raw)
    for dt, says in (
        (1e-7, "allowed: at most 1e+07 steps (dt >= 1e-06 s)"),
        (20.0, "allowed: at least one step (dt <= 10 s, the horizon)"),
    ):
        raw["dt"] = dt
        with pytest.raises(ConfigError) as ei:
            build(load_config(write(tmp_path, raw)))  # the run's own horizon (10 s)
        assert says in str(ei.value), ei.value
        hinted = float(re.search(r"dt [<>]= ([0-9.e+-]+) s", says).group(1))
        raw["dt"] = hinted
        cfg = load_config(write(tmp_path, raw))
        assert 2 <= step_count(cfg, 10.0) <= 10_000_001


# -- campaign hints ------------------------------------------------------------------------------------

CAMPAIGN = {"configs": ["fig6"], "failures": {"joints": ["q2"], "times": [0.5]}}


@pytest.mark.parametrize(
    ("name", "bad", "says", "good"),
    [
        ("times-from", {"times": {"from": float("nan"), "to": 1.0, "count": 2}}, "got nan; allowed: a finite number of seconds >= 0", {"times": {"from": 0.0, "to": 1.0, "count": 2}}),
        ("damping", {"damping": float("inf")}, "got inf; allowed: a finite number >= 0", {"damping": 0.5}),
        ("joint", {"joints": ["q7"]}, "allowed: q1, q2, q3", {"joints": ["q1"]}),
        ("vary-column", "joint", "allowed: run-config keys", "horizon"),
        ("detect-delay", {"detect_delay": 45.0}, "allowed: detect_delay <= 30 s, or a longer settle_timeout", {"detect_delay": 30.0}),
        ("plant", {"plant": {"type": "kinematic"}}, "allowed: plant: {type: mujoco}", {"plant": {"type": "mujoco", "timestep": 0.002}}),
    ],
)  # fmt: skip
def test_campaign_hints_are_accepted(tmp_path, name, bad, says, good):
    import yaml

    from ftqp.experiment.campaign.schema import load_campaign

    def campaign(change):
        raw = copy.deepcopy(CAMPAIGN)
        if isinstance(change, str):
            raw["vary"] = {change: [2.0]}
        elif "plant" in change:
            raw.update(change)
        else:
            raw["failures"].update(change)
        p = tmp_path / "c.yaml"
        p.write_text(yaml.safe_dump(raw))
        return p

    with pytest.raises(ConfigError) as ei:
        load_campaign(campaign(bad))
    assert says in str(ei.value), str(ei.value)
    assert len(load_campaign(campaign(good))) >= 1


# -- Python API hints ----------------------------------------------------------------------------------


def _arm_setup(tmp_path):
    raw = _base(F)
    fast_arm(raw)
    return build(load_config(write(tmp_path, raw, "arm.yaml")))


def _api_cases(tmp_path):
    """name -> (a call with the bad value, the hint, calls with the allowed values)."""
    from ftqp.bench.campaign import parse_mode
    from ftqp.bench.failure_loop import _modes

    def _loop_modes(text):  # the bench's refusal is a SystemExit with the message (a command's exit)
        try:
            return _modes(text)
        except SystemExit as exc:
            raise ValueError(str(exc)) from None

    from ftqp.bench.compare import variants
    from ftqp.control.acceleration import AccelerationParams
    from ftqp.control.controllers import ControllerParams
    from ftqp.control.tasks import make_task
    from ftqp.control.wholebody import WholeBodyMeasure, WholeBodyParams
    from ftqp.experiment.build.plant import FailureEvent, check_failures, make_plant
    from ftqp.experiment.config import apply_overrides
    from ftqp.measures.kinds import measure_kind
    from ftqp.sim.plants import KinematicPlant
    from ftqp.trajectory.paths import TimeLaw

    arm = _arm_setup(tmp_path)
    wb = build(H)
    acc = build(A)
    kin = load_config(write(tmp_path, {**_base(F), "initial": {"q": Q0}}, "k.yaml"))
    plant = KinematicPlant(arm.robot)
    plant.reset(arm.q0)
    torque = make_plant(acc.config, acc.robot, acc.controller)
    torque.reset(acc.q0)

    def events(**kw):
        return lambda: check_failures(kin, ["q1", "q2", "q3"], [FailureEvent("q2", 0.02, **kw)], horizon=1.0)

    def kin_build(**kw):
        cfg = load_config(write(tmp_path, {**_base(F), "initial": {"q": Q0}, **kw}, "kb.yaml"))
        return lambda mode: build(cfg, 0.05, events=[FailureEvent("q2", 0.02, mode=mode)])

    return {
        "bench-campaign-mode": (lambda: parse_mode("seriall"), "allowed: serial, N, N:untuned, N:chunk=K", [lambda: parse_mode("serial"), lambda: parse_mode("2:chunk=4")]),
        "bench-failure-loop-modes": (lambda: _loop_modes("python,fast"), "allowed: python, compiled, periodic", [lambda: _loop_modes("python,compiled,periodic")]),
        "bench-compare-controllers": (lambda: variants(["lqr"]), "allowed: qp", [lambda: variants(["qp", "minimum_norm"], ["daqp"])]),
        "fail-joint-acceleration": (lambda: acc.controller.fail_joint("right_elbow_joint", "broken"), "allowed: free_swinging, locked", [lambda: acc.controller.fail_joint("right_elbow_joint", "locked")]),
        "acceleration-params-type": (lambda: AccelerationParams(type="lqr"), "allowed: qp, minimum_norm", [lambda: AccelerationParams(type="minimum_norm")]),
        "acceleration-params-number": (lambda: AccelerationParams(kp=float("nan")), "allowed: a finite number >= 0", [lambda: AccelerationParams(kp=20.0)]),
        "acceleration-params-null": (lambda: AccelerationParams(lock_time=-1.0), "allowed: a finite number > 0, or null", [lambda: AccelerationParams(lock_time=0.01), lambda: AccelerationParams(lock_time=None)]),
        "acceleration-params-bool": (lambda: AccelerationParams(fault_after_failure="yes"), "allowed: true, false", [lambda: AccelerationParams(fault_after_failure=True), lambda: AccelerationParams(fault_after_failure=False)]),
        "fail-joint-arm": (lambda: arm.controller.fail_joint("q2", "broken"), "allowed: free_swinging, locked", [lambda: arm.controller.fail_joint("q2", "locked")]),
        "arm-params": (lambda: ControllerParams(cost="hessian"), "allowed: gradient, gauss_newton, none", [lambda: ControllerParams(cost="none")]),
        "make-task": (lambda: make_task("gaze", name="g", weight=1.0), "allowed: ", [lambda: make_task("posture", name="g", weight=1.0)]),
        "wholebody-params-kind": (lambda: WholeBodyMeasure("mass", np.eye(1)), "allowed: torque", [lambda: WholeBodyMeasure("torque", np.eye(1))]),
        "wholebody-params-type": (lambda: WholeBodyParams(type="gradient_projection"), "allowed: qp, minimum_norm", [lambda: WholeBodyParams(type="minimum_norm")]),
        "wholebody-params-cost": (lambda: WholeBodyParams(cost="hessian"), "allowed: gradient, gauss_newton, none", [lambda: WholeBodyParams(cost="gauss_newton")]),
        "wholebody-params-objective": (lambda: WholeBodyParams(objective="max"), "allowed: minimize, maximize", [lambda: WholeBodyParams(objective="maximize")]),
        "wholebody-params-dt": (lambda: WholeBodyParams(dt=0.0), "allowed: a number > 0 (s)", [lambda: WholeBodyParams(dt=0.01)]),
        "fail-joint-wholebody": (lambda: wb.controller.fail_joint("right_elbow_joint", "broken"), "allowed: free_swinging, locked", [lambda: wb.controller.fail_joint("right_elbow_joint", "locked")]),
        "failure-event-mode-response": (events(mode="broken"), "allowed: free_swinging, locked", [events(mode="locked"), events(mode="locked", response="continue")]),
        "failure-event-number": (events(mode="locked", detect_delay=float("nan")), "allowed: a finite number >= 0", [events(mode="locked", detect_delay=0.01)]),
        "failure-event-kinematic": (lambda: kin_build()("free_swinging"), "allowed: mode locked, or plant: {type: mujoco} (ftqp run --plant mujoco)",
                                    [lambda: kin_build()("locked"), lambda: kin_build(plant={"type": "mujoco"}, settle_timeout=0.05)("free_swinging")]),
        "override-plant": (lambda: apply_overrides(load_config(write(tmp_path, {**_base(F), "initial": {"q": Q0}}, "o.yaml")), "gazebo"), "allowed: kinematic, mujoco",
                           [lambda: apply_overrides(load_config(write(tmp_path, {**_base(F), "initial": {"q": Q0}}, "o.yaml")), "mujoco")]),
        "measure-kind": (lambda: measure_kind("mass"), "allowed: torque", [lambda: measure_kind("torque")]),
        "plant-fail-mode": (lambda: plant.fail("q2", "broken"), "allowed: free_swinging, locked", [lambda: plant.fail("q2", "locked")]),
        "torque-plant-fail-mode": (lambda: torque.fail("right_elbow_joint", "broken"), "allowed: free_swinging, locked", [lambda: torque.fail("right_elbow_joint", "locked")]),
        "time-law-profile": (lambda: TimeLaw(1.0, "smooth"), "allowed: constant, trapezoid", [lambda: TimeLaw(1.0, "trapezoid")]),
    }  # fmt: skip


API_NAMES = [
    "bench-campaign-mode", "bench-failure-loop-modes", "bench-compare-controllers", "fail-joint-acceleration", "acceleration-params-type",
    "acceleration-params-number", "acceleration-params-null", "acceleration-params-bool", "fail-joint-arm", "arm-params", "make-task",
    "wholebody-params-kind", "wholebody-params-type", "wholebody-params-cost", "wholebody-params-objective",
    "wholebody-params-dt", "fail-joint-wholebody", "failure-event-mode-response", "failure-event-number",
    "failure-event-kinematic", "override-plant", "measure-kind", "plant-fail-mode", "torque-plant-fail-mode",
    "time-law-profile",
]  # fmt: skip


@pytest.fixture(scope="module")
def api_cases(tmp_path_factory):
    return _api_cases(tmp_path_factory.mktemp("api"))


@pytest.mark.parametrize("name", API_NAMES)
def test_api_hints_are_accepted(api_cases, name):
    bad, says, goods = api_cases[name]
    with pytest.raises((ConfigError, InputError, ValueError)) as ei:
        bad()
    assert says in " ".join(str(ei.value).split()), str(ei.value)
    for good in goods:
        good()
