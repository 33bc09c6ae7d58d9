"""The torque plant with the acceleration-level controller, in MuJoCo physics (issue 14 §§2, 4; 15 §4).

Tolerances against MuJoCo: its contacts are soft (a force needs a penetration, the constraint
solver's impedance solimp d < 1 leaves the contact acceleration a fraction (1 − d) of the way to its
reference), so with the stiff settings (solref 0.004, solimp 0.95–0.99) the measured v̇ and the feet's
forces match the rigid-contact QP to a tolerance: |qacc − v̇_QP| ≤ 2e-3 (m/s², rad/s²) and each foot's
summed force within 1e-3 of the robot's weight, after 0.1 s of settling into the contact (measured:
4e-4 and 1e-5 relative). Nothing here asserts a time.
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import mujoco
import numpy as np
import pytest

import ftqp
from ftqp.control.acceleration import AccelerationController, AccelerationParams
from ftqp.control.tasks import ComTask, ContactTask, FrameTask, PostureTask
from ftqp.sim.torque_plant import TorquePlant
from ftqp.trajectory.paths import Path3, TimeLaw

HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())
HUMANOID = Path(__file__).resolve().parents[2] / "configs" / "robots" / "humanoid.xml"
DT = 0.001


@pytest.fixture(scope="module")
def humanoid():
    return ftqp.load_robot(HUMANOID)


def _standing(robot, extra=(), dt=DT, **kw):
    tasks = [
        ContactTask("left_foot", "left_foot"),
        ContactTask("right_foot", "right_foot"),
        ComTask("com", axes=("x", "y", "z"), weight=10.0),
        PostureTask("posture", weight=1.0),
        *extra,
    ]
    ctl = AccelerationController(robot, tasks, params=AccelerationParams(dt=dt, **kw))
    q = robot.keyframe("stand")
    ctl.reset(q)
    return ctl, q


def _corners(plant):
    m = plant.model
    ids = [
        mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s}_foot_c{i}") for s in ("left", "right") for i in range(4)
    ]
    return plant.data.site_xpos[ids].copy()


def test_humanoid_stands_and_physics_matches_the_qp(humanoid):
    ctl, q = _standing(humanoid)
    plant = TorquePlant(humanoid, contacts=ctl.points, timestep=DT)
    assert plant.added == ["floor: a plane at z = 0"]
    assert plant.actuation.mode == "motors"
    plant.reset(q)
    base0, corners0 = plant.q[:3], _corners(plant)
    weight = humanoid.model.body_subtreemass[0] * 9.81
    worst = {"acc": 0.0, "force": 0.0, "fmin": np.inf}

    def check(p):
        if p.time < 0.1:
            return
        worst["acc"] = max(worst["acc"], float(np.max(np.abs(p.data.qacc - ctl.info.vdot))))
        forces = p.contact_forces()
        for name, sl in (("left_ankle_roll_link", slice(0, 4)), ("right_ankle_roll_link", slice(4, 8))):
            qp_sum = ctl.info.forces[sl].sum(axis=0)
            worst["force"] = max(worst["force"], float(np.max(np.abs(forces[name] - qp_sum))) / weight)
        normal = np.concatenate(
            [cp.normal_forces(ctl.info.forces[4 * i : 4 * i + 4].ravel()) for i, cp in enumerate(ctl.points)]
        )
        worst["fmin"] = min(worst["fmin"], float(normal.min()))

    plant.advance(ctl, 1.0, check)
    assert worst["acc"] <= 2e-3, worst
    assert worst["force"] <= 1e-3, worst
    assert worst["fmin"] >= 1.0 - 1e-6  # every corner pressed with at least f_min (n·f): no lift-off
    drift = np.linalg.norm(plant.q[:3] - base0)
    slip = np.max(np.linalg.norm((_corners(plant) - corners0)[:, :2], axis=1))
    lift = np.max(_corners(plant)[:, 2] - corners0[:, 2])
    assert drift <= 1e-3 and slip <= 1e-4 and lift <= 1e-4, (drift, slip, lift)
    assert ctl.stuck_steps == 0 and ctl.infeasible_steps == 0
    assert np.all(np.abs(plant.tau) <= plant.actuation.upper + 1e-12)


def test_zero_order_hold_calls_the_controller_every_period(humanoid):
    ctl, q = _standing(humanoid, dt=0.002, timestep=0.001)
    plant = TorquePlant(humanoid, contacts=ctl.points, timestep=0.001, control_dt=0.002)
    plant.reset(q)
    calls = []

    class Counting:
        def step(self, qq, vv, t):
            calls.append(t)
            return ctl.step(qq, vv, t)

    plant.advance(Counting(), 0.3)
    assert len(calls) == 150 and np.allclose(np.diff(calls), 0.002)
    assert abs(plant.q[2] - q[2]) <= 1e-3


@pytest.mark.parametrize("with_hand", [False, True])
def test_free_swinging_elbow_zero_torque_and_dynamics_rows_hold(humanoid, with_hand):
    """Detected at once (delay 0): τ_elbow = 0 in the QP and in the plant at every step after, the
    dynamics rows hold (to 1e-9 relative to 1 + max|h|: DAQP's equality accuracy is relative; a
    scaled step whose stage 2 fails returns stage 1's solution, ~1e-7 N m absolute). Standing only (the README's case that stays up): the pelvis within 5 mm.
    With a hard hand task: the task (outboard of the elbow) is demoted to a weighted term, never
    stuck, never an exception."""
    extra = [FrameTask("hand", "right_hand", track="position", hard=True, kp=50.0)] if with_hand else []
    ctl, q = _standing(humanoid, extra=extra)
    plant = TorquePlant(humanoid, contacts=ctl.points, timestep=DT)
    plant.reset(q)
    plant.advance(ctl, 0.1)
    plant.fail("right_elbow_joint", "free_swinging", damping=0.0)
    ctl.fail_joint("right_elbow_joint", "free_swinging", damping=0.0)
    m = humanoid.model
    dof = int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "right_elbow_joint")])
    qadr = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "right_elbow_joint")])
    seen = {"tau": 0.0, "plant": 0.0, "res": 0.0, "n": 0, "z": 0.0}

    def check(p):
        seen["tau"] = max(seen["tau"], abs(ctl.info.tau[dof]))
        seen["plant"] = max(seen["plant"], abs(p.data.qfrc_actuator[dof]))
        seen["res"] = max(seen["res"], ctl.info.dynamics_residual / ctl.info.dynamics_scale)
        seen["z"] = max(seen["z"], abs(p.q[2] - q[2]))
        seen["n"] += 1

    plant.advance(ctl, 0.4, check)
    assert seen["n"] == 400
    assert seen["tau"] <= 1e-12 and seen["plant"] <= 1e-12
    assert seen["res"] <= 1e-9
    assert ctl.stuck_steps == 0
    if with_hand:
        # the hand is outboard of the free elbow: followed as a weighted term from the failure on
        assert ctl.demoted == {"hand": "right_elbow_joint"} and ctl.stuck_steps == 0
        assert abs(plant.q[qadr] - q[qadr]) > 0.5  # the forearm swung
    else:
        assert seen["z"] <= 5e-3, seen
        assert ctl.infeasible_steps == 0


def test_fixed_base_arm_tracks_a_path_in_physics():
    panda = ftqp.load_robot("panda")
    wb_q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])  # inside the joint ranges (qpos0 is not)
    d = mujoco.MjData(panda.model)
    d.qpos[:] = wb_q
    mujoco.mj_kinematics(panda.model, d)
    sid = mujoco.mj_name2id(panda.model, mujoco.mjtObj.mjOBJ_SITE, panda.ee_frame)
    start = d.site_xpos[sid].copy()
    path = Path3([start, start + np.array([0.1, -0.05, 0.05])], law=TimeLaw(1.0, "trapezoid"))
    tasks = [
        FrameTask("ee", panda.ee_frame, track="position", path=path, hard=True, kp=400.0),
        PostureTask("posture", weight=1e-3),
    ]
    ctl = AccelerationController(panda, tasks, params=AccelerationParams(dt=0.002))
    ctl.reset(wb_q)
    plant = TorquePlant(panda, timestep=0.002)
    plant.reset(wb_q)
    errs = []
    plant.advance(ctl, 1.2, lambda p: errs.append(ctl.info.position_error))
    assert len(errs) == 600
    assert max(errs) <= 1e-3, max(errs)
    assert ctl.stuck_steps == 0


@pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")
def test_urdf_robot_gets_contact_geometry_and_floor_and_stands():
    from ftqp.bench.wbc_problem import TALOS_Q

    talos = ftqp.load_robot("example-robot-data:talos_reduced", base="floating", compiler={"fusestatic": False})
    sole = [[0.105, 0.065, 0.0], [0.105, -0.065, 0.0], [-0.105, -0.065, 0.0], [-0.105, 0.065, 0.0]]
    tasks = [
        ContactTask("left_foot", "left_sole_link", points=sole, mu=0.7),
        ContactTask("right_foot", "right_sole_link", points=sole, mu=0.7),
        ComTask("com", axes=("x", "y", "z"), weight=10.0),
        PostureTask("posture", weight=1.0),
    ]
    ctl = AccelerationController(talos, tasks, params=AccelerationParams(dt=DT))
    q0 = talos.neutral()
    for k, val in TALOS_Q.items():
        q0[talos.qpos_names.index(k)] = val
    ctl.reset(q0)
    plant = TorquePlant(talos, contacts=ctl.points, timestep=DT)
    assert plant.added[0].startswith("floor")
    assert any("left_foot: a 0.210 × 0.130 m sole box on body 'left_sole_link'" in a for a in plant.added)
    m = plant.model
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "left_foot_sole")
    q = talos.neutral()
    d = plant.data
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    # the box's bottom face is the points' plane: its lowest corner lies on the sole frame's z = 0 plane
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "left_sole_link")
    R = d.xmat[b].reshape(3, 3)
    corner_z = (R.T @ (d.geom_xpos[g] - d.xpos[b]))[2] - m.geom_size[g, 2]
    assert abs(corner_z) <= 1e-12
    assert plant.actuation.mode == "applied" and plant.actuation.torque_limited
    # it stands on the added soles: 0.5 s, the base within 0.5 mm, each sole's force MuJoCo's
    plant.reset(q0)
    plant.advance(ctl, 0.5)
    assert np.linalg.norm(plant.q[:3] - q0[:3]) <= 5e-4
    forces = plant.contact_forces()
    weight = talos.model.body_subtreemass[0] * 9.81
    for name, sl in (("left_sole_link", slice(0, 4)), ("right_sole_link", slice(4, 8))):
        assert np.max(np.abs(forces[name] - ctl.info.forces[sl].sum(axis=0))) <= 1e-3 * weight
    assert ctl.stuck_steps == 0 and ctl.infeasible_steps == 0


def test_snapshot_restore_and_locked_joint(humanoid):
    ctl, q = _standing(humanoid)
    plant = TorquePlant(humanoid, contacts=ctl.points, timestep=DT)
    plant.reset(q)
    plant.advance(ctl, 0.05)
    snap = plant.snapshot()
    import copy

    twin = copy.deepcopy(ctl)
    plant.advance(ctl, 0.05)
    first = plant.q
    plant.restore(snap)
    plant.advance(twin, 0.05)
    assert np.allclose(plant.q, first, rtol=0, atol=1e-9)
    # a locked elbow: the brake stops it at once and holds it, the controller holds v̇_i = −v_i/dt
    m = humanoid.model
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "left_elbow_joint")
    dof, qadr = int(m.jnt_dofadr[j]), int(m.jnt_qposadr[j])
    plant.fail("left_elbow_joint", "locked")
    twin.fail_joint("left_elbow_joint", "locked")
    held = plant.q[qadr]
    plant.advance(twin, 0.1)
    assert plant.qd[dof] == 0.0 and plant.q[qadr] == held
    assert abs(plant.q[2] - q[2]) <= 1e-3 and twin.stuck_steps == 0
    # brake_then_continue: a free-swinging wrist braked later stays where the brake caught it
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "left_wrist_pitch_joint")
    wdof, wq = int(m.jnt_dofadr[j]), int(m.jnt_qposadr[j])
    plant.fail("left_wrist_pitch_joint", "free_swinging")
    twin.fail_joint("left_wrist_pitch_joint", "free_swinging", damping=0.0)
    plant.advance(twin, 0.05)
    plant.brake("left_wrist_pitch_joint")
    caught = plant.q[wq]
    plant.advance(twin, 0.05)
    assert plant.qd[wdof] == 0.0 and plant.q[wq] == caught and plant.q[qadr] == held
