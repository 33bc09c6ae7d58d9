"""Task paths (exact positions/velocities, finite differences, slerp) and config validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from ftqp.errors import ConfigError
from ftqp.experiment.build import build
from ftqp.experiment.config import installed_solvers, load_config, parse_config
from ftqp.model.kinematics import exp_rotation, rotation_error
from ftqp.trajectory.paths import Path3, TimeLaw, load_task, parse_task, path_from_spec
from tests.conftest import ROBOTS, ROOT


def rotz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def line_task(**path) -> dict:
    p = {"type": "line", "start": [2.0, -1.9, 0.0], "end": [-2.0, -1.9, 0.0], "duration": 10.0}
    p.update(path)
    return {"frame": "ee", "track": ["x", "y"], "path": p}


def fd_check(path: Path3, times, h: float = 1e-6) -> None:
    """Velocity = d position / dt and ω = d rotation / dt (world frame) by central differences."""
    for t in times:
        p0, _, R0, _ = path.sample(t - h)
        p1, _, R1, _ = path.sample(t + h)
        _, v, R, w = path.sample(t)
        np.testing.assert_allclose(v, (p1 - p0) / (2 * h), atol=1e-7, err_msg=f"t = {t}")
        if R is not None:
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
            np.testing.assert_allclose(w, rotation_error(R1, R0) / (2 * h), atol=1e-7, err_msg=f"t = {t}")


# -- paths -------------------------------------------------------------------------------------------


def test_line_constant_velocity_exact():
    path = path_from_spec(parse_task(line_task()).path)
    assert path.duration == 10.0 and path.length == pytest.approx(4.0)
    for t in (0.0, 2.5, 5.0, 9.99):
        pos, vel, rot, om = path.sample(t)
        np.testing.assert_allclose(pos, [2.0 - 0.4 * t, -1.9, 0.0], atol=1e-14)
        np.testing.assert_allclose(vel, [-0.4, 0.0, 0.0], atol=1e-14)
        assert rot is None and om is None
    # clamped to [0, T]; velocity exactly zero outside [0, T)
    for t, x in ((-1.0, 2.0), (10.0, -2.0), (12.0, -2.0)):
        pos, vel, _, _ = path.sample(t)
        np.testing.assert_allclose(pos, [x, -1.9, 0.0], atol=1e-14)
        assert np.all(vel == 0.0)
    fd_check(path, np.linspace(0.1, 9.9, 17))


def test_trapezoid_profile_exact():
    T, a, d = 13.0, 0.2, 0.2
    law = TimeLaw(T, "trapezoid", a, d)
    v = 1.0 / (T * (1 - a / 2 - d / 2))  # cruise rate: the trapezoid has unit area
    assert law.v == pytest.approx(v)
    ta = a * T
    assert law(0.0) == (0.0, 0.0)
    assert law(ta) == pytest.approx((0.5 * v * ta, v))
    assert law(T / 2) == pytest.approx((0.5, v))
    assert law(0.5 * ta) == pytest.approx((0.125 * v * ta, 0.5 * v))
    assert law(T - 0.5 * d * T) == pytest.approx((1 - 0.125 * v * d * T, 0.5 * v))
    assert law(T) == (1.0, 0.0) and law(T + 1) == (1.0, 0.0) and law(-1.0) == (0.0, 0.0)
    # uneven accel / decel: continuous σ and σ̇ at the corners
    law2 = TimeLaw(10.0, "trapezoid", 0.1, 0.5)
    for tc in (1.0, 5.0):
        lo, hi = law2(tc - 1e-9), law2(tc + 1e-9)
        assert lo == pytest.approx(hi, abs=1e-7)
    spec = parse_task(line_task(profile="trapezoid", accel=0.2, decel=0.2, duration=13.0)).path
    path = path_from_spec(spec)
    _, vel, _, _ = path.sample(6.5)
    np.testing.assert_allclose(vel, [-4.0 * v, 0.0, 0.0], atol=1e-12)
    fd_check(path, [0.3, 1.0, 2.0, 3.0, 6.5, 9.0, 11.0, 12.9])


def test_waypoints_by_arc_length():
    pts = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 1.0, 0.0]]  # lengths 3 and 1
    spec = parse_task(
        {"track": "position", "path": {"type": "waypoints", "points": pts, "duration": 4.0}}, "w.yaml"
    ).path
    path = path_from_spec(spec)
    assert path.length == pytest.approx(4.0)
    for t, p, v in ((1.5, [1.5, 0, 0], [1, 0, 0]), (3.0, [3, 0, 0], [0, 1, 0]), (3.5, [3, 0.5, 0], [0, 1, 0])):
        pos, vel, _, _ = path.sample(t)
        np.testing.assert_allclose(pos, p, atol=1e-12)
        np.testing.assert_allclose(vel, v, atol=1e-12)
    fd_check(path, [0.5, 1.0, 2.9, 3.1, 3.9])
    np.testing.assert_allclose(path.distance([0.0, 2.0, 4.0, 5.0]), [0.0, 2.0, 4.0, 4.0])


def test_slerp_and_angular_velocity():
    R0, R1 = np.eye(3), rotz(math.pi / 2)
    path = Path3([[0, 0, 0], [1, 0, 0]], [R0, R1], TimeLaw(2.0))
    _, _, R, w = path.sample(1.0)
    np.testing.assert_allclose(R, rotz(math.pi / 4), atol=1e-12)
    np.testing.assert_allclose(w, [0, 0, math.pi / 4], atol=1e-12)
    np.testing.assert_allclose(path.sample(2.0)[2], R1, atol=1e-12)
    assert np.all(path.sample(2.0)[3] == 0.0)
    # a general rotation, trapezoidal profile, waypoints: ω is the derivative of R
    rng = np.random.default_rng(3)
    Rs = [exp_rotation(rng.normal(size=3)) for _ in range(3)]
    path = Path3([[0, 0, 0], [0.5, 0.2, 0.1], [0.5, 0.9, 0.3]], Rs, TimeLaw(5.0, "trapezoid", 0.3, 0.3))
    fd_check(path, np.linspace(0.05, 4.95, 23))
    for k in (0, -1):
        np.testing.assert_allclose(path.sample(0.0 if k == 0 else 5.0)[2], Rs[k], atol=1e-12)


def test_orientation_held_when_equal():
    R = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=float)
    path = path_from_spec(
        parse_task(
            {
                "track": "pose",
                "path": {
                    "type": "line",
                    "start": {"pos": [-0.678, 0.6, 0.65], "rot": R.tolist()},
                    "end": {"pos": [-0.678, 0.0, 0.65], "rot": R.tolist()},
                    "duration": 13.0,
                    "profile": "trapezoid",
                },
            }
        ).path
    )
    for t in (0.0, 1.0, 6.5, 12.0, 13.0):
        _, _, Rt, w = path.sample(t)
        np.testing.assert_array_equal(Rt, R)
        assert np.all(w == 0.0)
    assert path.length == pytest.approx(0.6)


def _pos(end) -> np.ndarray:
    return np.asarray(end["pos"] if isinstance(end, dict) else end, dtype=float)


def test_shipped_tasks_load():
    """tasks/ holds exactly the task files the shipped configs name (none missing, none unused);
    each loads into the line its YAML states: duration, length, start and end."""
    shipped = {f.resolve() for f in (ROOT / "tasks").glob("*.yaml")}
    named = set()
    for c in (ROOT / "configs").glob("*.yaml"):
        task = yaml.safe_load(c.read_text()).get("task")
        if isinstance(task, str):
            named.add((c.parent / task).resolve())
    assert len(named) >= 4 and shipped == named, (sorted(shipped), sorted(named))
    for f in sorted(shipped):
        raw = yaml.safe_load(f.read_text())["path"]
        assert raw["type"] == "line", f
        path = path_from_spec(load_task(f).path)
        a, b = _pos(raw["start"]), _pos(raw["end"])
        assert path.duration == pytest.approx(float(raw["duration"]), rel=1e-12), f
        assert path.length == pytest.approx(float(np.linalg.norm(b - a)), rel=1e-12), f
        np.testing.assert_allclose(path.sample(0.0)[0], a, atol=1e-12)
        np.testing.assert_allclose(path.sample(path.duration)[0], b, atol=1e-12)


# -- task validation -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        (lambda t: t.update(color="red"), "color", ["unknown key", "frame", "track", "path"]),
        (lambda t: t["path"].update(speed=1), "path.speed", ["unknown key", "duration", "profile"]),
        (lambda t: t["path"].update(type="circle"), "path.type", ["'line'", "'waypoints'"]),
        (lambda t: t["path"].update(profile="sine"), "path.profile", ["'constant'", "'trapezoid'"]),
        (lambda t: t.update(track=["x", "q"]), "track", ["x, y, z, rx, ry, rz", "pose"]),
        (lambda t: t["path"].update(duration=-1), "path.duration", ["greater than 0"]),
        (lambda t: t["path"].update(start=[1.0, 2.0]), "path.start.pos", ["3"]),
        (lambda t: t["path"].update(accel=0.2), "path", ["trapezoid"]),
        (lambda t: t["path"].update(profile="trapezoid", accel=0.6, decel=0.6), "path", ["accel + decel"]),
        (lambda t: t.update(track="pose"), "track", ["rot"]),
    ],
)
def test_task_errors_name_file_field_and_allowed(change, field, words):
    t = line_task()
    change(t)
    with pytest.raises(ConfigError) as exc:
        parse_task(t, "tasks/mine.yaml")
    msg = str(exc.value)
    assert exc.value.file == "tasks/mine.yaml" and exc.value.field == field, msg
    assert msg.startswith("tasks/mine.yaml: field '" + field + "'")
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize(
    ("rot", "words"),
    [
        ([[1, 0, 0], [0, 1, 0], [0, 0, -1]], ["determinant", "+1"]),
        ([[1, 0.1, 0], [0, 1, 0], [0, 0, 1]], ["orthonormal"]),
        ([[1, 0, 0], [0, 1, 0]], ["3×3"]),
    ],
)
def test_rotation_checked(rot, words):
    t = line_task(start={"pos": [0, 0, 0], "rot": rot}, end={"pos": [1, 0, 0], "rot": np.eye(3).tolist()})
    with pytest.raises(ConfigError) as exc:
        parse_task(t, "t.yaml")
    assert exc.value.field == "path.start.rot"
    for w in words:
        assert w in str(exc.value)


def test_mixed_rotations_rejected():
    t = line_task(start={"pos": [0, 0, 0], "rot": np.eye(3).tolist()}, end=[1, 0, 0])
    with pytest.raises(ConfigError, match="every point"):
        parse_task(t, "t.yaml")


# -- run-config validation -----------------------------------------------------------------------------


def base_config(**changes) -> dict:
    cfg = {
        "robot": str(ROBOTS / "planar3.yaml"),
        "task": line_task(),
        "measure": {"kind": "torque", "weights": "identity"},
        "controller": {"type": "qp", "cost": "gradient", "gain": 1.0, "solver": "daqp"},
    }
    cfg.update(changes)
    return cfg


def write(tmp_path: Path, cfg: dict, name: str = "run.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(cfg))
    return p


def test_load_config_resolves_paths():
    cfg = load_config(ROOT / "configs" / "fig5.yaml")
    assert cfg.robot_path == (ROBOTS / "planar3.yaml").resolve()
    assert cfg.task_file == (ROOT / "tasks" / "horizontal_line.yaml").resolve()
    # the task: is read as one hard frame task (issue 13 §1); nothing later knows the difference
    (item,) = cfg.tasks
    assert (item.type, item.name, item.hard, item.frame, item.track) == ("frame", "task", True, "ee", ["x", "y"])
    assert cfg.task is None and cfg.task_form and item.path.type == "line"
    assert cfg.initial.search == "best" and cfg.dt == 0.01
    assert cfg.paper and "38%" in cfg.paper


@pytest.mark.parametrize(
    ("changes", "field", "words"),
    [
        ({"speed": 3}, "speed", ["unknown key", "robot", "task", "measure", "controller"]),
        ({"controller": {"type": "qp", "gian": 1.0}}, "controller.gian", ["unknown key", "gain", "solver"]),
        ({"measure": {"kind": "energy"}}, "measure.kind", ["'torque'", "'acceleration'", "'swing'"]),
        ({"measure": [{"kind": "torque"}, {"kind": "heat"}]}, "measure.1.kind", ["'torque'", "'swing'"]),
        ({"controller": {"solver": "nosuch"}}, "controller.solver", ["nosuch", "installed", "daqp"]),
        ({"controller": {"type": "pid"}}, "controller.type", ["'qp'", "'gradient_projection'", "'minimum_norm'"]),
        ({"controller": {"objective": "max"}}, "controller.objective", ["'minimize'", "'maximize'"]),
        ({"initial": {"search": "median"}}, "initial.search", ["'best'", "'worst'"]),
        ({"initial": {"q": [0, 0, 0], "search": "best"}}, "initial", ["exactly one"]),
        ({"dt": 0}, "dt", ["greater than 0"]),
        ({"plots": {"against": "q1"}}, "plots.against", ["'x'", "'distance'"]),
    ],
)
def test_config_errors_name_file_field_and_allowed(tmp_path, changes, field, words):
    p = write(tmp_path, base_config(**changes))
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    msg = str(exc.value)
    assert exc.value.file == str(p) and exc.value.field == field, msg
    for w in words:
        assert w in msg, msg


def test_bad_solver_lists_installed(tmp_path):
    p = write(tmp_path, base_config(controller={"solver": "gurobo"}))
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    for s in installed_solvers():
        assert s in str(exc.value)


def test_inline_task_errors_are_prefixed(tmp_path):
    t = line_task()
    t["path"]["type"] = "spiral"
    p = write(tmp_path, base_config(task=t))
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert exc.value.field == "task.path.type" and exc.value.file == str(p)


def test_task_file_errors_name_the_task_file(tmp_path):
    t = line_task()
    t["path"]["bogus"] = 1
    tf = tmp_path / "tasks" / "bad.yaml"
    tf.parent.mkdir()
    tf.write_text(yaml.safe_dump(t))
    p = write(tmp_path, base_config(task="tasks/bad.yaml"))
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert exc.value.file == str(tf.resolve()) and exc.value.field == "path.bogus"


def test_missing_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "none.yaml")
    p = write(tmp_path, base_config(robot="robots/missing.yaml"))
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert exc.value.field == "robot"
    p = write(tmp_path, base_config(task="missing_task.yaml"))
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert exc.value.field == "task"


def test_yaml_syntax_error(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("robot: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML at line"):
        load_config(p)


# -- errors that need the robot --------------------------------------------------------------------------


def test_q_outside_limits(tmp_path):
    p = write(tmp_path, base_config(initial={"q": [0.0, 4.0, 0.0]}))
    with pytest.raises(ConfigError) as exc:
        build(p)
    assert exc.value.field == "initial.q" and "q2 = 4" in str(exc.value) and "joint limits" in str(exc.value)
    p = write(tmp_path, base_config(initial={"q": [0.0, 0.0]}))
    with pytest.raises(ConfigError, match="3 entries"):
        build(p)


def test_unreachable_start_pose(tmp_path):
    p = write(tmp_path, base_config(task=line_task(start=[3.5, 0.0, 0.0])))
    with pytest.raises(ConfigError) as exc:
        build(p)
    assert exc.value.field == "task.path.start" and "not reachable" in str(exc.value)


def test_bad_weights_frame_and_torque_joint(tmp_path):
    p = write(tmp_path, base_config(measure={"kind": "swing", "weights": {"focus": ["q9"]}}))
    with pytest.raises(ConfigError) as exc:
        build(p)
    assert exc.value.field == "measure.weights" and "q1, q2, q3" in str(exc.value)
    p = write(tmp_path, base_config(task={**line_task(), "frame": "hand"}))
    with pytest.raises(ConfigError) as exc:
        build(p)
    assert exc.value.field == "task.frame" and "ee" in str(exc.value)
    p = write(tmp_path, base_config(plots={"torque_joint": "elbow"}))
    with pytest.raises(ConfigError) as exc:
        build(p)
    assert exc.value.field == "plots.torque_joint" and "q2" in str(exc.value)


def test_initial_search_best_and_worst(tmp_path):
    best = build(write(tmp_path, base_config(initial={"search": "best"}), "b.yaml"))
    worst = build(write(tmp_path, base_config(initial={"search": "worst"}), "w.yaml"))
    for s in (best, worst):
        s.arm.task.update(s.q0)
        np.testing.assert_allclose(s.arm.task.position()[:2], [2.0, -1.9], atol=1e-9)
    lo, hi = best.initial["f_range"]
    assert best.initial["f0"] == lo and worst.initial["f0"] == hi and lo < hi
    assert best.initial["method"].startswith("trace")


def test_parse_config_in_memory():
    cfg = parse_config(base_config(robot="configs/robots/planar3.yaml"), None, ROOT)
    assert cfg.source is None and cfg.robot_path == ROBOTS / "planar3.yaml"
