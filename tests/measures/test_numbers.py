"""Numbers that are right (issue 6, section 6): massless-but-inertial bodies in M_ii, the
unstable-equilibrium case of ``ftqp failure``, peak inverse-dynamics torques that do not depend
on dt, and ``ftqp figure`` refusing incomplete runs / writing outside ``docs/``.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

import ftqp
from ftqp.cli.main import main
from ftqp.experiment.run import run
from ftqp.model.robot import robot_from_xml
from ftqp.sim.failure import simulate_failure
from tests.conftest import PLANAR, ROOT

# --------------------------------------------------------------------------------------------
# 1. a body with zero mass but nonzero inertia
# --------------------------------------------------------------------------------------------

#: a branched tree of hinges and a slide; bodies "rotor", "tip_rotor" and "side" have no mass but
#: have inertia (welded to a moving parent: MuJoCo accepts that, it refuses massless jointed bodies)
MASSLESS_XML = """
<mujoco model="massless">
  <compiler angle="radian" balanceinertia="false" inertiafromgeom="false" autolimits="true"/>
  <option gravity="0.3 -1.2 -9.7"/>
  <worldbody>
    <body name="l1" pos="0 0 0.1" quat="0.9 0.1 0.3 0.2">
      <joint name="j1" type="hinge" axis="0.2 0.1 1"/>
      <inertial pos="0.2 0.05 0" mass="1.5" fullinertia="0.05 0.04 0.03 0.001 0.002 -0.001"/>
      <body name="rotor" pos="0.3 0.1 -0.05" quat="0.7 0.2 -0.4 0.1">
        <inertial pos="0.05 -0.02 0.1" mass="0" fullinertia="0.3 0.2 0.25 0.01 -0.02 0.015"/>
      </body>
      <body name="l2" pos="0.5 0 0">
        <joint name="j2" type="hinge" axis="0 1 0.3" pos="0.02 0 0"/>
        <inertial pos="0.25 0 0.03" mass="1.0" diaginertia="0.02 0.03 0.04"/>
        <body name="l3" pos="0.5 0 0" quat="0.8 0 0.6 0">
          <joint name="j3" type="slide" axis="1 0.2 0"/>
          <inertial pos="0.1 0 0" mass="0.7" diaginertia="0.01 0.01 0.01"/>
          <body name="tip_rotor" pos="0.2 0 0">
            <inertial pos="0 0.1 0" mass="0" diaginertia="0.25 0.1 0.2"/>
          </body>
          <body name="l4" pos="0.3 0 0">
            <joint name="j4" type="hinge" axis="1 0 0"/>
            <inertial pos="0 0.1 0" mass="0.5" diaginertia="0.01 0.02 0.01"/>
          </body>
        </body>
      </body>
      <body name="l5" pos="-0.3 0.2 0">
        <joint name="j5" type="hinge" axis="0 0 1"/>
        <inertial pos="0.1 0.1 0" mass="0.4" diaginertia="0.01 0.01 0.01"/>
        <body name="side" pos="0.2 0 0">
          <inertial pos="0.1 0 0" mass="0" diaginertia="0.2 0.1 0.3"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _mujoco_mdiag_bias(model: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(diagonal of MuJoCo's mass matrix, gravity torque qfrc_bias at zero velocity) at q."""
    d = mujoco.MjData(model)
    d.qpos[:] = q
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, full)
    return np.diag(full).copy(), d.qfrc_bias.copy()


def _fd(robot, q: np.ndarray, key: str, h: float = 1e-6) -> np.ndarray:
    out = np.zeros((robot.nq, robot.nq))
    for j in range(robot.nq):
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        out[:, j] = (getattr(ftqp.jointwise(robot, qp), key) - getattr(ftqp.jointwise(robot, qm), key)) / (2 * h)
    return out


def _without_massless_inertia(xml: str) -> str:
    """The same model with the massless bodies' inertia removed (mass properties otherwise equal)."""
    for old in (
        'fullinertia="0.3 0.2 0.25 0.01 -0.02 0.015"',
        'diaginertia="0.25 0.1 0.2"',
        'diaginertia="0.2 0.1 0.3"',
    ):
        assert old in xml
        xml = xml.replace(old, 'diaginertia="0 0 0"')
    return xml


def test_massless_inertial_bodies_in_mii_against_mujoco_and_fd():
    robot = robot_from_xml(MASSLESS_XML)
    bare = robot_from_xml(_without_massless_inertia(MASSLESS_XML))
    m = robot.model
    massless = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, m.nbody) if m.body_mass[b] == 0]
    assert massless == ["rotor", "tip_rotor", "side"]
    rng = np.random.default_rng(60)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, robot.nq)
        q[2] = rng.uniform(-0.4, 0.4)  # the slide
        jw = ftqp.jointwise(robot, q)
        mdiag, bias = _mujoco_mdiag_bias(m, q)
        np.testing.assert_allclose(jw.mii, mdiag - m.dof_armature, rtol=1e-12, atol=1e-12)
        # the massless bodies change M_ii of the joints that move them (all but j4), by a visible amount
        jb = ftqp.jointwise(bare, q)
        assert np.all(jw.mii[[0, 1, 4]] - jb.mii[[0, 1, 4]] > 0.05)
        # ... and not the gravity torque or its Jacobian
        np.testing.assert_allclose(jw.g, bias, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(jw.g, jb.g, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jw.dg, jb.dg, rtol=0, atol=1e-12)
        # Jacobians against central differences (dmii carries the massless inertia through J_j)
        for key in ("g", "mii", "a"):
            fd = _fd(robot, q, key)
            d = getattr(jw, "d" + key)
            err = np.max(np.abs(fd - d)) / max(1.0, np.max(np.abs(d)))
            assert err < 1e-6, (key, err)
        assert np.max(np.abs(jw.dmii - jb.dmii)) > 1e-3  # the fix reaches the Jacobian too


def test_random_trees_have_massless_inertial_bodies():
    """The random tree generator used by the measure tests makes massless-but-inertial bodies."""
    from tests.helpers.robots_random import random_tree_robot

    found = 0
    for seed in range(10):
        robot = random_tree_robot(np.random.default_rng([2, seed]), n=8).robot
        m = robot.model
        found += int(np.sum((m.body_mass[1:] == 0) & np.any(m.body_inertia[1:] > 0, axis=1)))
    assert found >= 3


# --------------------------------------------------------------------------------------------
# 3. ftqp failure at an unstable equilibrium
# --------------------------------------------------------------------------------------------


def test_failure_at_unstable_equilibrium_is_flagged_and_swings_through_the_prediction():
    robot = ftqp.load_robot(PLANAR)
    np.testing.assert_allclose(robot.gravity, [0.0, -9.81, 0.0])
    upright = [np.pi / 2, 0.0, 0.0]  # the arm points straight up, against gravity −y
    jw = ftqp.jointwise(robot, upright)
    assert np.all(np.abs(jw.g) < 1e-12) and np.allclose(np.abs(jw.swing), np.pi)
    for i in range(3):
        res = simulate_failure(robot, upright, i)
        assert res.unstable_equilibrium
        assert res.settled
        assert abs(res.displacement) == pytest.approx(np.pi, abs=1e-3)
        assert res.displacement == pytest.approx(jw.swing[i], abs=1e-3)  # the predicted direction too
        assert res.ee_displacement == pytest.approx(2.0 * (3 - i), abs=1e-3)  # the links beyond i flip over
    # hanging straight down is a stable equilibrium: nothing moves, nothing flagged
    res = simulate_failure(robot, [-np.pi / 2, 0.0, 0.0], 0)
    assert not res.unstable_equilibrium and res.displacement == pytest.approx(0.0, abs=1e-9)
    # near upright but off by 1e-3 rad: an ordinary (slow) swing, not flagged
    res = simulate_failure(robot, [np.pi / 2 - 1e-3, 0.0, 0.0], 0)
    assert not res.unstable_equilibrium and res.settled
    assert res.displacement == pytest.approx(ftqp.jointwise(robot, [np.pi / 2 - 1e-3, 0, 0]).swing[0], abs=1e-3)


def test_cli_failure_says_unstable_equilibrium(capsys):
    assert main(["failure", str(PLANAR), "--q", f"{np.pi / 2!r},0,0", "--joint", "q3"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "q3 is at an unstable equilibrium" in out and "any disturbance swings it through the predicted" in out
    assert "largest end-effector displacement after a failure: 2 m" in out


# --------------------------------------------------------------------------------------------
# 4. peak inverse-dynamics torques come from the motion, not from a velocity jump
# --------------------------------------------------------------------------------------------


def _config_with_dt(tmp_path, name: str, dt: float) -> Path:
    raw = yaml.safe_load((ROOT / "configs" / f"{name}.yaml").read_text())
    raw["dt"] = dt
    for key in ("robot", "task"):
        raw[key] = str((ROOT / "configs" / raw[key]).resolve())
    path = tmp_path / f"{name}_dt{dt}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _peaks(tmp_path, name: str, dt: float) -> dict:
    s = run(_config_with_dt(tmp_path, name, dt), tmp_path / f"{name}_{dt}", progress=False, plots=False)
    return s


@pytest.mark.parametrize("name", ["fig10_T6.5", "fig6"])
def test_peak_torques_do_not_depend_on_dt(tmp_path, name):
    """fig10_T6.5: trapezoidal profile (no velocity jump); fig6: constant speed, which stops dead
    at t = T (before the fix its joint-2 peak doubled when dt was halved: 48.5 -> 104.6 N m)."""
    a, b = _peaks(tmp_path, name, 0.01), _peaks(tmp_path, name, 0.005)
    big = max(a["peak_abs_torque"].values())
    for joint, pa in a["peak_abs_torque"].items():
        pb = b["peak_abs_torque"][joint]
        if max(pa, pb) > 1e-3 * big:  # joints with (numerically) no torque have no meaningful ratio
            assert abs(pb - pa) <= 0.05 * pa, (joint, pa, pb)
    if name == "fig6":
        # the dead stop at t = T is an impulse: left out and said so
        assert a["torque_impulse_t"] == [10.0] and b["torque_impulse_t"] == [10.0]
        rows = np.genfromtxt(tmp_path / "fig6_0.01" / "trajectory.csv", delimiter=",", names=True)
        assert np.isnan(rows["tau_q2"][-1]) and np.all(np.isfinite(rows["tau_q2"][:-1]))
    else:
        assert a["torque_impulse_t"] == []


def test_velocity_jumps_of_paths():
    from ftqp.trajectory.paths import Path3, TimeLaw

    line = [[0, 0, 0], [1, 0, 0]]
    assert Path3(line, law=TimeLaw(4.0)).velocity_jumps() == [0.0, 4.0]
    assert Path3(line, law=TimeLaw(4.0, "trapezoid", 0.25, 0.25)).velocity_jumps() == []
    # a corner at half the length: reached at t = 2 at constant speed; collinear points are no corner
    corner = Path3([[0, 0, 0], [1, 0, 0], [1, 1, 0]], law=TimeLaw(4.0, "trapezoid", 0.25, 0.25))
    assert corner.velocity_jumps() == [pytest.approx(2.0, abs=1e-12)]
    assert Path3([[0, 0, 0], [1, 0, 0], [3, 0, 0]], law=TimeLaw(4.0, "trapezoid")).velocity_jumps() == []


def test_accelerations_are_not_differenced_across_a_jump():
    from ftqp.experiment.torques import joint_accelerations, velocity_jump_rows

    dt = 0.01
    t = np.arange(6) * dt
    qd = np.array([[1.0], [1.0 + dt], [1.0 + 2 * dt], [0.0], [0.0], [0.0]])  # accelerating at 1, then a stop
    cuts = velocity_jump_rows(t, np.zeros((6, 1)), jumps=[0.03])
    assert cuts == [3]
    qacc = joint_accelerations(qd, dt, cuts)
    np.testing.assert_allclose(qacc[:, 0], [1, 1, 1, 0, 0, 0], atol=1e-9)
    assert np.abs(np.gradient(qd[:, 0], dt)).max() > 40  # what differencing across it gives
    # a joint arriving at its limit (upper 0.5): the landing step and the first on it start pieces
    q = np.array([[0.2], [0.3], [0.4], [0.5], [0.5], [0.5]])
    assert velocity_jump_rows(t, q, (), np.array([-1.0]), np.array([0.5])) == [2, 3]
    qacc = joint_accelerations(np.array([[10.0], [10.0], [10.0], [0.0], [0.0], [0.0]]), dt, [2, 3])
    assert np.isnan(qacc[2, 0]) and np.all(qacc[[0, 1, 3, 4, 5], 0] == 0.0)


# --------------------------------------------------------------------------------------------
# 5. ftqp figure: refuses incomplete runs, writes to results/figures/ by default
# --------------------------------------------------------------------------------------------


def _fake_runs(results: Path, summaries: dict[str, dict | None]) -> None:
    from ftqp.viz.figures import FIG10_12

    for stem, _ in FIG10_12:
        d = results / stem
        d.mkdir(parents=True)
        t = np.linspace(0, 1, 11)
        rows = ["t,x,y,z,tau_s2"] + [f"{a},-0.678,{0.6 - 0.6 * a},0.65,{np.sin(3 * a)}" for a in t]
        (d / "trajectory.csv").write_text("\n".join(rows) + "\n")
        summary = summaries.get(stem, {"completed": True, "horizon": 6.5, "task": {"duration": 6.5}})
        if summary is not None:
            (d / "summary.json").write_text(json.dumps(summary))


@pytest.mark.parametrize(
    ("summary", "why"),
    [
        ({"completed": False, "reason": "interrupted (KeyboardInterrupt)", "horizon": 6.5}, "did not complete"),
        (None, "no summary.json"),
        ({"completed": True, "horizon": 0.2, "task": {"duration": 6.5}}, "shortened to 0.2 s of the 6.5 s path"),
    ],
)
def test_figure10_refuses_incomplete_runs(tmp_path, summary, why):
    from ftqp.errors import InputError
    from ftqp.viz.figures import figure10_12

    results = tmp_path / "results"
    _fake_runs(results, {"fig10_T6.5": summary})

    def no_run(*args, **kw):
        raise AssertionError("every run folder exists: nothing should run")

    out = tmp_path / "fig.png"
    with pytest.raises(InputError) as err:
        figure10_12(ROOT / "configs", results, out, run=no_run)
    msg = str(err.value)
    assert str(results / "fig10_T6.5") in msg and why in msg
    assert f"ftqp run {ROOT / 'configs' / 'fig10_T6.5.yaml'} --out {results / 'fig10_T6.5'}" in msg
    assert not out.exists()


def test_cli_figure_defaults_to_results_figures(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fake_runs(tmp_path / "results", {"fig9_min": {"completed": False, "reason": "RunFailed: x"}})
    assert main(["figure", "fig10", "--configs", str(ROOT / "configs")]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "results/fig9_min holds a run that did not complete (RunFailed: x)" in err
    assert f"complete it with: ftqp run {ROOT / 'configs' / 'fig9_min.yaml'}" in err
    (tmp_path / "results" / "fig9_min" / "summary.json").write_text('{"completed": true}')
    assert main(["figure", "fig10", "--configs", str(ROOT / "configs")]) == 0
    assert (tmp_path / "results" / "figures" / "fig10_12.png").stat().st_size > 10_000
    assert not (tmp_path / "docs").exists()
    assert main(["figure", "fig4", "--robot", str(PLANAR)]) == 0
    assert (tmp_path / "results" / "figures" / "fig4.png").stat().st_size > 10_000
    assert "wrote results/figures/fig4.png" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["figure", "--help"])
    helptext = " ".join(capsys.readouterr().out.split())
    assert "results/figures/fig4.png" in helptext and "results/figures/fig10_12.png" in helptext
