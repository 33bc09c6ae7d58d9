"""configs/robots/dual_arm.xml, the fixed-torso dual-arm robot of the bimanual examples (issue 7, section 5).

* structure: 14 limited hinges (left arm, then right arm, 7 each in the humanoid's order), no
  free joint (nq = nv = 14), the torso welded to the world, the two hands the only leaves;
* the arms are the humanoid's, joint for joint: same body offsets, masses, inertias, axes,
  ranges, armature, damping, motor ranges and ``velocity_limit:JOINT`` numerics;
* the ``ready`` keyframe holds the hands in front of the chest, and every point of a 12 x 10 x 15 cm
  box in front of the chest is reached by each hand (position IK within the joint ranges):
  a shared workspace for two-handed tasks;
* ftqp loads it as it is (fixed base, hinges only) and its gravity torques at ``ready`` are within
  the motor ranges; a PD hold with gravity feedforward keeps both hands within 1 mm for 1 s.
"""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

import ftqp
from tests.conftest import ROOT
from tests.model.test_humanoid_model import ARM, EFFORT, VELOCITY, reach

PATH = ROOT / "configs" / "robots" / "dual_arm.xml"
HUMANOID = ROOT / "configs" / "robots" / "humanoid.xml"
HINGES = [f"left_{j}_joint" for j in ARM] + [f"right_{j}_joint" for j in ARM]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(PATH))


def _ready(m: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("ready").id)
    mujoco.mj_forward(m, d)
    return d


def test_structure(model):
    m = model
    assert [m.joint(j).name for j in range(m.njnt)] == HINGES
    assert all(m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and m.jnt_limited[j] for j in range(m.njnt))
    assert (m.nq, m.nv) == (14, 14)
    primitives = {
        int(t) for t in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE)
    }
    assert m.nmesh == 0 and {int(t) for t in m.geom_type} <= primitives  # meshless
    torso = m.body("torso_link").id
    assert m.body_parentid[torso] == 0 and m.body_jntnum[torso] == 0
    children = {b: [c for c in range(1, m.nbody) if m.body_parentid[c] == b] for b in range(m.nbody)}
    leaves = {m.body(b).name for b in range(1, m.nbody) if not children[b]}
    assert leaves == {"left_wrist_roll_link", "right_wrist_roll_link"}
    assert m.body(m.site_bodyid[m.site("left_hand").id]).name == "left_wrist_roll_link"
    assert m.body(m.site_bodyid[m.site("right_hand").id]).name == "right_wrist_roll_link"


def test_arms_are_the_humanoids(model):
    m, h = model, mujoco.MjModel.from_xml_path(str(HUMANOID))
    for side in ("left", "right"):
        for j in ARM:
            a, b = m.joint(f"{side}_{j}_joint"), h.joint(f"{side}_{j}_joint")
            for field in ("range", "axis", "armature", "damping"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=f"{a.name} {field}")
            ba, bb = m.body(a.bodyid[0]), h.body(b.bodyid[0])
            assert ba.name == bb.name
            for field in ("pos", "quat", "mass", "inertia", "ipos", "iquat"):
                np.testing.assert_array_equal(getattr(ba, field), getattr(bb, field), err_msg=f"{ba.name} {field}")
        np.testing.assert_array_equal(m.site(f"{side}_hand").pos, h.site(f"{side}_hand").pos)
        # shoulders where the humanoid's are at its stand keyframe
        dh = mujoco.MjData(h)
        mujoco.mj_resetDataKeyframe(h, dh, h.key("stand").id)
        mujoco.mj_forward(h, dh)
        d = _ready(m)
        body = f"{side}_shoulder_pitch_link"
        np.testing.assert_allclose(d.body(body).xpos, dh.body(body).xpos, atol=1e-3)


def test_motors_and_velocity_limits(model):
    m = model
    assert m.nu == len(HINGES)
    for a in range(m.nu):
        joint = m.joint(m.actuator_trnid[a, 0]).name
        assert joint == HINGES[a]
        np.testing.assert_array_equal(m.actuator_gear[a], [1, 0, 0, 0, 0, 0])
        kind = joint.removeprefix("left_").removeprefix("right_").removesuffix("_joint")
        np.testing.assert_array_equal(m.actuator_ctrlrange[a], [-EFFORT[kind], EFFORT[kind]])
    limits = {m.numeric(i).name: float(m.numeric(i).data[0]) for i in range(m.nnumeric)}
    assert limits == {
        f"velocity_limit:{j}": VELOCITY[j.removeprefix("left_").removeprefix("right_").removesuffix("_joint")]
        for j in HINGES
    }


def test_ready_hands_in_front(model):
    m = model
    d = _ready(m)
    q = m.key("ready").qpos
    lo, hi = m.jnt_range.T
    assert np.all((lo < q) & (q < hi))
    chest = d.site("torso").xpos
    for side, sign in (("left", 1), ("right", -1)):
        hand = d.site(f"{side}_hand").xpos
        assert hand[0] > chest[0] + 0.2 and sign * hand[1] > 0.02
        assert abs(hand[2] - chest[2]) < 0.15


def test_shared_workspace_in_front(model):
    m = model
    box = itertools.product(np.linspace(0.20, 0.32, 3), np.linspace(-0.05, 0.05, 3), np.linspace(0.85, 1.0, 3))
    worst = {}
    for target in box:
        for side in ("left", "right"):
            d = _ready(m)
            err = reach(m, d, f"{side}_hand", [f"{side}_{j}_joint" for j in ARM], target)
            worst[side] = max(worst.get(side, 0.0), err)
    assert max(worst.values()) < 1e-6, worst
    # and not everything is reachable: a point 0.6 m in front of the chest is out of reach
    d = _ready(m)
    assert reach(m, d, "right_hand", [f"right_{j}_joint" for j in ARM], [0.6, 0.0, 0.95]) > 0.1


def test_loads_in_ftqp_and_holds_under_gravity(model):
    m = model
    robot = ftqp.load_robot(PATH, ee_frame="right_hand")
    assert robot.model.nv == 14
    d = _ready(m)
    g = d.qfrc_bias.copy()
    effort = m.actuator_ctrlrange[:, 1]
    assert np.all(np.abs(g) < effort)
    kp = np.where(effort > 10, 100.0, 20.0)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    sim = mujoco.MjModel.from_xml_path(str(PATH))
    sim.dof_damping[:] += 2 * np.sqrt(kp * np.diag(M))  # the D part, integrated implicitly
    ds = _ready(sim)
    q0 = sim.key("ready").qpos.copy()
    hands0 = [ds.site(s).xpos.copy() for s in ("left_hand", "right_hand")]
    for _ in range(round(1.0 / sim.opt.timestep)):
        ds.ctrl[:] = np.clip(ds.qfrc_bias + kp * (q0 - ds.qpos), -effort, effort)
        mujoco.mj_step(sim, ds)
    for s, p0 in zip(("left_hand", "right_hand"), hands0):
        assert np.linalg.norm(ds.site(s).xpos - p0) < 1e-3, s
