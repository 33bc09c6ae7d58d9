"""configs/robots/humanoid.xml, the meshless humanoid of the whole-body examples (issue 7, section 5).

Checked with MuJoCo directly (``ftqp.load_robot`` refuses free joints today):

* structure: one free joint at the pelvis, 28 limited hinges in the documented order
  (nq = 7 + 28, nv = 6 + 28), a kinematic tree whose only leaves are the two feet and the two
  hands, 6 hinges per leg, 2 waist hinges, 7 per arm;
* data: link masses, motor torque ranges and ``velocity_limit:JOINT`` custom numerics equal the
  Unitree G1 rev 1.0 values the file cites; inertias within 2x of G1's for the heavy links;
* the ``stand`` keyframe: soles and their corner sites on z = 0 (< 1e-6 m) and flat (< 1e-6),
  the centre of mass inside the support polygon of the 8 corner sites with >= 2 cm margin, the
  hands in front of the body, and a 30 cm line in front of the right shoulder reachable by the
  right arm alone (position IK within the joint ranges);
* physics: on a floor plane (added with MjSpec), a PD hold of the keyframe through the motors
  (contact-consistent gravity feedforward, proportional part on the motors, derivative part as
  joint damping, which MuJoCo integrates implicitly) keeps the robot standing for 1 s: pelvis
  height change < 5 cm (in fact < 1 mm), tilt < 1 deg, all 8 sole corners in contact; with the
  motors off the same robot collapses (the check can fail);
* provenance, when example-robot-data is installed: joint ranges, efforts and velocity limits
  equal those of G1's URDF joint with the same axis, body masses the G1 link masses lumped by
  chain position, and at q = 0 the hip, knee, ankle and shoulder axes lie within 2 mm of G1's.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import metadata

import mujoco
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from tests.conftest import ROOT

PATH = ROOT / "configs" / "robots" / "humanoid.xml"

LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
WAIST = ("waist_yaw", "waist_pitch")
ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_yaw", "wrist_pitch", "wrist_roll")
HINGES = (
    [f"left_{j}_joint" for j in LEG]
    + [f"right_{j}_joint" for j in LEG]
    + [f"{j}_joint" for j in WAIST]
    + [f"left_{j}_joint" for j in ARM]
    + [f"right_{j}_joint" for j in ARM]
)

# Unitree G1 29-dof rev 1.0 URDF (example-robot-data 6.0.0): <limit effort> (N m) and
# <limit velocity> (rad/s) of the G1 joint with the same axis (our wrist_yaw = G1 wrist_roll).
EFFORT = {
    "hip_yaw": 88, "hip_roll": 139, "hip_pitch": 88, "knee": 139, "ankle_pitch": 35, "ankle_roll": 35,
    "waist_yaw": 88, "waist_pitch": 35,
    "shoulder_pitch": 25, "shoulder_roll": 25, "shoulder_yaw": 25, "elbow": 25,
    "wrist_yaw": 25, "wrist_pitch": 5, "wrist_roll": 5,
}  # fmt: skip
VELOCITY = {
    "hip_yaw": 32, "hip_roll": 20, "hip_pitch": 32, "knee": 20, "ankle_pitch": 30, "ankle_roll": 30,
    "waist_yaw": 32, "waist_pitch": 30,
    "shoulder_pitch": 37, "shoulder_roll": 37, "shoulder_yaw": 37, "elbow": 37,
    "wrist_yaw": 37, "wrist_pitch": 22, "wrist_roll": 22,
}  # fmt: skip
# G1 link masses (kg) lumped by position in the chain (see the file header).
LEG_MASS = {
    "hip_yaw_link": 1.35, "hip_roll_link": 1.52, "hip_pitch_link": 1.702, "knee_link": 1.932,
    "ankle_pitch_link": 0.074, "ankle_roll_link": 0.608,
}  # fmt: skip
ARM_MASS = {
    "shoulder_pitch_link": 0.718, "shoulder_roll_link": 0.643, "shoulder_yaw_link": 0.734, "elbow_link": 0.6,
    "wrist_yaw_link": 0.08544, "wrist_pitch_link": 0.48405, "wrist_roll_link": 0.084576 + 0.696546,
}  # fmt: skip
MASSES = {
    "pelvis": 3.813,
    "waist_yaw_link": 0.214,
    "torso_link": 0.086 + 6.78 + 1.036,
    **{f"{side}_{k}": v for side in ("left", "right") for k, v in {**LEG_MASS, **ARM_MASS}.items()},
}
# Largest principal moment (kg m^2) of G1 links (menagerie g1_mjx.xml diaginertia): realistic
# inertias means within a factor 2 of these.
G1_MAX_INERTIA = {
    "pelvis": 0.010549,
    "left_hip_pitch_link": 0.00776166,
    "left_knee_link": 0.0113804,
    "torso_link": 0.121847,
}
LEAVES = {"left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_roll_link", "right_wrist_roll_link"}
CORNERS = [f"{side}_foot_c{i}" for side in ("left", "right") for i in range(4)]


def _joint_type(name: str) -> str:
    """'left_hip_yaw_joint' -> 'hip_yaw'."""
    return name.removeprefix("left_").removeprefix("right_").removesuffix("_joint")


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(PATH))


def _stand(m: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    return d


def _with_floor() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(PATH))
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
    return spec.compile()


def reach(m: mujoco.MjModel, d: mujoco.MjData, site: str, joints: list[str], target, iters: int = 200) -> float:
    """Move ``joints`` (within their ranges) until ``site`` is at ``target``; return the distance left.

    Damped least squares on the site's position Jacobian, steps of at most 0.2 rad, the other
    joints held; d is left at the final configuration (kinematics and cdof up to date).
    """
    ids = [m.joint(j).id for j in joints]
    dofs, qadr = m.jnt_dofadr[ids], m.jnt_qposadr[ids]
    lo, hi = m.jnt_range[ids].T
    sid = m.site(site).id
    target = np.asarray(target, dtype=float)
    jp = np.zeros((3, m.nv))
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)  # cdof, used by mj_jacSite
    for _ in range(iters):
        err = target - d.site_xpos[sid]
        if np.linalg.norm(err) < 1e-9:
            break
        mujoco.mj_jacSite(m, d, jp, None, sid)
        J = jp[:, dofs]
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(3), err)
        d.qpos[qadr] = np.clip(d.qpos[qadr] + dq * min(1.0, 0.2 / np.abs(dq).max()), lo, hi)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
    return float(np.linalg.norm(target - d.site_xpos[sid]))


def test_joints_and_sizes(model):
    m = model
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert m.body(m.jnt_bodyid[0]).name == "pelvis" and m.body_parentid[m.jnt_bodyid[0]] == 0
    # the floating base is neither limited nor damped nor given armature against the world
    assert not m.jnt_limited[0] and not m.dof_damping[:6].any() and not m.dof_armature[:6].any()
    hinges = [m.joint(j).name for j in range(1, m.njnt)]
    assert hinges == HINGES
    assert all(m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE for j in range(1, m.njnt))
    assert (m.nq, m.nv) == (7 + len(HINGES), 6 + len(HINGES)) == (35, 34)
    primitives = {
        int(t) for t in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE)
    }
    assert m.nmesh == 0 and {int(t) for t in m.geom_type} <= primitives  # meshless
    for j in range(1, m.njnt):
        lo, hi = m.jnt_range[j]
        assert m.jnt_limited[j] and lo < 0 < hi, m.joint(j).name
        dof = m.jnt_dofadr[j]
        assert m.dof_armature[dof] > 0 and m.dof_damping[dof] > 0, m.joint(j).name
    # mirrored legs and arms: same ranges, roll ranges mirrored
    for j in LEG + ARM:
        left, right = m.joint(f"left_{j}_joint").range, m.joint(f"right_{j}_joint").range
        expected = -left[::-1] if j in ("hip_roll", "shoulder_roll") else left
        np.testing.assert_array_equal(right, expected)


def test_tree_has_four_limb_leaves(model):
    m = model
    children = {b: [c for c in range(1, m.nbody) if m.body_parentid[c] == b] for b in range(m.nbody)}
    leaves = {m.body(b).name for b in range(1, m.nbody) if not children[b]}
    assert leaves == LEAVES
    # every body below the pelvis carries exactly one hinge: a URDF-like chain of revolute joints
    assert all(m.body_jntnum[b] == 1 for b in range(2, m.nbody))
    for leaf in LEAVES:
        chain, b = [], m.body(leaf).id
        while b != m.body("pelvis").id:
            chain.append(m.joint(m.body_jntadr[b]).name)
            b = m.body_parentid[b]
        side = leaf.split("_")[0]
        expected = [f"{side}_{j}_joint" for j in LEG] if "ankle" in leaf else [f"{side}_{j}_joint" for j in ARM]
        if "wrist" in leaf:
            expected = ["waist_yaw_joint", "waist_pitch_joint", *expected]
        assert chain[::-1] == expected
    for site in ("left_foot", "right_foot", "left_hand", "right_hand", "pelvis", "torso", *CORNERS):
        assert m.site(site).id >= 0
    assert m.body(m.site_bodyid[m.site("left_hand").id]).name == "left_wrist_roll_link"
    assert m.body(m.site_bodyid[m.site("right_foot").id]).name == "right_ankle_roll_link"


def test_masses_and_inertias(model):
    m = model
    masses = {m.body(b).name: float(m.body_mass[b]) for b in range(1, m.nbody)}
    assert masses.keys() == MASSES.keys()
    for name, mass in MASSES.items():
        assert masses[name] == pytest.approx(mass, rel=1e-12), name
    total = float(m.body_mass.sum())
    assert total == pytest.approx(
        34.3922, abs=1e-4
    )  # the G1 with its two Dex3-1 hands (URDF: 34.3942 with 2 g of dummy links)
    for name, g1 in G1_MAX_INERTIA.items():
        ours = float(m.body(name).inertia.max())
        assert g1 / 2 <= ours <= 2 * g1, (name, ours, g1)
    for b in range(1, m.nbody):
        a, b_, c = np.sort(m.body_inertia[b])
        assert a > 0 and a + b_ >= c, m.body(b).name


def test_motors_on_every_hinge(model):
    m = model
    assert m.nu == len(HINGES)
    driven = []
    for a in range(m.nu):
        assert m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        joint = m.joint(m.actuator_trnid[a, 0]).name
        driven.append(joint)
        np.testing.assert_array_equal(m.actuator_gear[a], [1, 0, 0, 0, 0, 0])
        assert m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED and m.actuator_biastype[a] == 0
        assert m.actuator_ctrllimited[a]
        effort = EFFORT[_joint_type(joint)]
        np.testing.assert_array_equal(m.actuator_ctrlrange[a], [-effort, effort])
    assert driven == HINGES  # one each, none on the free joint


def test_velocity_limits_as_custom_numerics(model):
    m = model
    limits = {}
    for i in range(m.nnumeric):
        name = m.numeric(i).name
        assert name.startswith("velocity_limit:"), name
        assert m.numeric_size[i] == 1, name
        limits[name.removeprefix("velocity_limit:")] = float(m.numeric(i).data[0])
    assert sorted(limits) == sorted(HINGES)
    for joint, v in limits.items():
        assert v == VELOCITY[_joint_type(joint)], joint


def test_stand_feet_flat_on_the_ground(model):
    m = model
    d = _stand(m)
    q = m.key("stand").qpos
    for j in range(1, m.njnt):
        lo, hi = m.jnt_range[j]
        assert lo < q[m.jnt_qposadr[j]] < hi, m.joint(j).name
    for site in ("left_foot", "right_foot", *CORNERS):
        assert abs(d.site(site).xpos[2]) < 1e-6, site
    for site in ("left_foot", "right_foot"):
        z_axis = d.site(site).xmat.reshape(3, 3)[:, 2]
        np.testing.assert_allclose(z_axis, [0, 0, 1], atol=1e-6, err_msg=site)
    for side in ("left", "right"):
        assert 0.3 <= q[m.jnt_qposadr[m.joint(f"{side}_knee_joint").id]] <= 1.0  # knees slightly bent
    assert d.ncon == 0  # no self-contact (only the feet collide, and not with each other)


def test_stand_com_inside_support_polygon(model):
    m = model
    d = _stand(m)
    corners = np.array([d.site(s).xpos[:2] for s in CORNERS])
    hull = ConvexHull(corners)
    com = d.subtree_com[m.body("pelvis").id][:2]
    # hull.equations rows (n, c) with n·x + c <= 0 inside, n unit: the margin is -(n·x + c)
    margins = -(hull.equations[:, :2] @ com + hull.equations[:, 2])
    assert margins.min() >= 0.02, margins
    np.testing.assert_allclose(d.subtree_com[1], d.subtree_com[0], atol=1e-12)  # pelvis subtree = whole robot


def test_stand_hands_in_front_and_a_line_reachable(model):
    m = model
    d = _stand(m)
    torso = d.site("torso").xpos
    for side, sign in (("left", 1), ("right", -1)):
        hand = d.site(f"{side}_hand").xpos
        assert hand[0] > torso[0] + 0.2  # in front of the chest
        assert sign * hand[1] > 0.05  # on its own side
        assert d.site("pelvis").xpos[2] < hand[2] < d.body(f"{side}_shoulder_pitch_link").xpos[2]
    # the right hand alone (7 arm joints, everything else still) reaches a 30 cm horizontal line
    start = d.site("right_hand").xpos.copy()
    joints = [f"right_{j}_joint" for j in ARM]
    errors = [reach(m, d, "right_hand", joints, start + np.array([0.0, dy, 0.0])) for dy in np.linspace(0.15, -0.15, 7)]
    assert max(errors) < 1e-6, errors


def _hold(m: mujoco.MjModel, seconds: float, motors_on: bool) -> tuple[float, float, int]:
    """Simulate the stand keyframe on the floor; return (pelvis height change, tilt rad, contacts)."""
    d = _stand(m)
    q0 = m.key("stand").qpos.copy()
    joints = m.actuator_trnid[:, 0]
    qadr, vadr = m.jnt_qposadr[joints], m.jnt_dofadr[joints]
    effort = m.actuator_ctrlrange[:, 1]
    # contact-consistent gravity feedforward: sole wrenches f with the base rows in balance
    jacs = []
    for site in ("left_foot", "right_foot"):
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, m.site(site).id)
        jacs += [jp, jr]
    J = np.vstack(jacs)
    f = np.linalg.lstsq(J[:, :6].T, d.qfrc_bias[:6], rcond=None)[0]
    tau = (d.qfrc_bias - J.T @ f)[vadr]
    kp = np.select([effort > 50, effort > 30, effort > 10], [400.0, 300.0, 100.0], 20.0)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    m.dof_damping[vadr] += 2 * np.sqrt(kp * np.diag(M)[vadr])  # the D part, integrated implicitly
    z0 = d.qpos[2]
    for _ in range(round(seconds / m.opt.timestep)):
        u = tau + kp * (q0[qadr] - d.qpos[qadr]) if motors_on else 0.0
        d.ctrl[:] = np.clip(u, -effort, effort)
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))
    tilt = float(np.arccos(np.clip(d.xmat[m.body("pelvis").id][8], -1, 1)))
    return float(d.qpos[2] - z0), tilt, int(d.ncon)


def test_stand_holds_on_a_floor_with_pd():
    dz, tilt, ncon = _hold(_with_floor(), 1.0, motors_on=True)
    assert abs(dz) < 0.05 and abs(dz) < 0.002, dz
    assert tilt < np.radians(1), tilt
    assert ncon == 8  # box-plane: four sole corners per foot


def test_stand_collapses_without_motors():
    dz, _, _ = _hold(_with_floor(), 1.0, motors_on=False)
    assert dz < -0.05, dz


# our joint -> the G1 joint with the same axis (our wrist_yaw turns about the forearm: G1's wrist_roll)
G1_JOINT = {"wrist_yaw": "wrist_roll", "wrist_roll": "wrist_yaw"}
# our body -> the G1 links lumped into it (by position in the chain; descendants on fixed or hand
# joints, e.g. the head and the Dex3-1 fingers, follow their nearest listed ancestor)
G1_BODY = {"hip_yaw_link": "hip_pitch_link", "hip_pitch_link": "hip_yaw_link", "torso_link": "waist_roll_link",
           "wrist_yaw_link": "wrist_roll_link", "wrist_roll_link": "wrist_yaw_link"}  # fmt: skip


def _g1_urdf() -> ET.Element:
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (ftqp[robots])")
    hits = [f for f in dist.files or [] if f.name == "g1_29dof_with_hand_rev_1_0.urdf"]
    if not hits:
        pytest.skip("this example-robot-data has no g1_29dof_with_hand_rev_1_0.urdf")
    return ET.parse(dist.locate_file(hits[0])).getroot()


def test_matches_g1_urdf(model):
    m = model
    urdf = _g1_urdf()
    joints = {j.get("name"): j for j in urdf.findall("joint")}
    for name in HINGES:
        side = name.split("_")[0] + "_" if name.startswith(("left_", "right_")) else ""
        kind = _joint_type(name)
        g1 = joints[f"{side}{G1_JOINT.get(kind, kind)}_joint"]
        limit = g1.find("limit")
        assert float(limit.get("effort")) == EFFORT[kind] == m.actuator(name.removesuffix("_joint")).ctrlrange[1]
        assert float(limit.get("velocity")) == VELOCITY[kind], name
        lo, hi = float(limit.get("lower")), float(limit.get("upper"))
        if kind == "elbow":  # G1's elbow zero has the forearm forward, ours hangs straight: shift -pi/2
            lo, hi = lo - np.pi / 2, hi - np.pi / 2
        np.testing.assert_allclose(m.joint(name).range, [lo, hi], atol=1e-4, err_msg=name)

    # masses: every G1 link (but the 1 g placeholders) lumped into one of our bodies
    parent = {j.find("child").get("link"): j.find("parent").get("link") for j in urdf.findall("joint")}
    ours_of = {}
    for b in range(1, m.nbody):
        name = m.body(b).name
        side = name.split("_")[0] + "_" if name.startswith(("left_", "right_")) else ""
        kind = name.removeprefix(side)
        ours_of[side + G1_BODY.get(kind, kind)] = name
    lumped = dict.fromkeys(MASSES, 0.0)
    for link in urdf.findall("link"):
        inertial = link.find("inertial")
        mass = float(inertial.find("mass").get("value")) if inertial is not None else 0.0
        if mass <= 0.001:
            continue
        name = link.get("name")
        while name not in ours_of:
            name = parent[name]
        lumped[ours_of[name]] += mass
    for name, mass in lumped.items():
        assert m.body(name).mass[0] == pytest.approx(mass, abs=1e-5), name

    # geometry at q = 0 (pelvis at the origin): the axes we kept where G1 has them
    for link in urdf.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    g = mujoco.MjModel.from_xml_string(ET.tostring(urdf, encoding="unicode"))
    gd, d = mujoco.MjData(g), mujoco.MjData(m)
    d.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
    mujoco.mj_forward(g, gd)
    mujoco.mj_forward(m, d)
    for side in ("left", "right"):
        for joint in ("hip_roll", "knee", "ankle_pitch", "ankle_roll", "shoulder_roll"):
            ours, theirs = d.joint(f"{side}_{joint}_joint").xanchor, gd.joint(f"{side}_{joint}_joint").xanchor
            assert np.linalg.norm(ours - theirs) < 2e-3, (side, joint, ours, theirs)
        upper = [np.linalg.norm(x.joint(f"{side}_elbow_joint").xanchor - x.joint(f"{side}_shoulder_roll_joint").xanchor)
                 for x in (d, gd)]  # fmt: skip
        assert upper[0] == pytest.approx(upper[1], abs=1e-3)
