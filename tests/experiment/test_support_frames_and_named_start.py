"""Two inputs a URDF model needs (it has no sites and no keyframes), on the shipped humanoid:
``com_support`` points given in a site's or body's frame (``frames:``), and ``initial: {q: {NAME:
value}}`` by coordinate name; each equals the form it stands for, and each wrong input is a
ConfigError naming its field."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from ftqp.errors import ConfigError
from ftqp.experiment.build import build
from ftqp.experiment.config import load_config, parse_config
from ftqp.schema import read_yaml
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"
#: the humanoid's sole corners c0..c3 in the foot site's frame (site left_foot at (0.04, 0,
#: -0.037) of left_ankle_roll_link, unrotated; corners at x = -0.05 / 0.13, y = ±0.03)
CORNERS = [[-0.09, -0.03, 0.0], [0.09, -0.03, 0.0], [0.09, 0.03, 0.0], [-0.09, 0.03, 0.0]]


def _humanoid() -> dict:
    raw = read_yaml(CONFIGS / "humanoid_reach.yaml", "run config")
    raw["robot"]["path"] = str(CONFIGS / "robots" / "humanoid.xml")
    return raw


def _build(raw):
    return build(parse_config(raw, CONFIGS / "x.yaml", CONFIGS))


def _error(raw, parse_only: bool = False) -> ConfigError:
    with pytest.raises(ConfigError) as ei:
        cfg = parse_config(raw, CONFIGS / "x.yaml", CONFIGS)
        if not parse_only:
            build(cfg)
    return ei.value


def test_support_points_in_site_and_body_frames_equal_the_corner_sites():
    ref = _build(_humanoid())
    by_site = _humanoid()
    by_site["limits"][0] = {
        "type": "com_support",
        "frames": {"left_foot": CORNERS, "right_foot": CORNERS},
        "margin": 0.02,
    }
    by_body = _humanoid()
    body = [[x + 0.04, y, z - 0.037] for x, y, z in CORNERS]  # the same points in the body's frame
    by_body["limits"][0] = {
        "type": "com_support",
        "frames": {"left_ankle_roll_link": body, "right_ankle_roll_link": body},
        "margin": 0.02,
    }
    q = ref.q0.copy()
    for raw in (by_site, by_body):
        s = _build(raw)
        lim, rl = s.controller.limits[0], ref.controller.limits[0]
        np.testing.assert_allclose(lim.hull, rl.hull, atol=1e-12)
        qp, qr = s.controller.build(q, 0.3), ref.controller.build(q, 0.3)
        np.testing.assert_allclose(qp.G, qr.G, atol=1e-12)
        np.testing.assert_allclose(qp.h, qr.h, atol=1e-12)
        assert lim.inside_margin() == pytest.approx(rl.inside_margin(), abs=1e-12)


def test_frame_points_follow_a_rotated_frame():
    """p_world = x_frame + R_frame p: a point 0.1 m along the body's x axis, with the body turned."""
    import mujoco

    from ftqp.control.limits import ComSupport
    from ftqp.control.state import WholeBodyModel

    wb = WholeBodyModel(mujoco.MjModel.from_xml_path(str(CONFIGS / "robots" / "humanoid.xml")))
    q = wb.keyframe("stand")
    q[3:7] = [np.cos(0.25), 0.0, 0.0, np.sin(0.25)]  # base turned 0.5 rad about z
    lim = ComSupport(frames={"pelvis": [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]}, margin=0.0)
    lim.bind(wb, 0.01)
    wb.kinematics(q)
    pts = lim.frame_points()
    b = wb.model.body("pelvis").id
    x, R = wb.data.xpos[b], wb.data.xmat[b].reshape(3, 3)
    np.testing.assert_allclose(pts, x + 0.1 * R.T, atol=1e-12)  # rows: x + R e_i 0.1
    np.testing.assert_allclose(R[:2, 0], [np.cos(0.5), np.sin(0.5)], atol=1e-12)


def test_support_frames_errors_name_the_field():
    def with_limit(**item):
        raw = _humanoid()
        raw["limits"][0] = {"type": "com_support", "margin": 0.02, **item}
        return raw

    e = _error(with_limit(frames={"left_fot": CORNERS, "right_foot": CORNERS}))
    assert e.field == "limits.0.frames.left_fot" and "close: left_foot" in str(e)
    e = _error(with_limit(frames={"left_foot": [[0.1, 0.0]]}), parse_only=True)
    assert e.field.startswith("limits.0.frames.left_foot")
    e = _error(with_limit(frames={"left_foot": []}), parse_only=True)
    assert e.field.startswith("limits.0") and "at least one point" in str(e)
    e = _error(with_limit(frames={"left_foot": CORNERS}, sites=["left_foot_c0"]), parse_only=True)
    assert e.field.startswith("limits.0") and "exactly one of sites" in str(e)
    e = _error(with_limit(frames={"left_foot": [[float("nan"), 0.0, 0.0]]}), parse_only=True)
    assert e.field.startswith("limits.0")
    e = _error(with_limit(sites=["left_foot_c0", "left_foot_c9", "right_foot_c0"]))
    assert e.field == "limits.0.sites" and "left_foot_c9" in str(e)
    # the field path has no union tag in it (it read limits.0.com_support.margin)
    e = _error(with_limit(sites=["left_foot_c0"], margin=-0.01), parse_only=True)
    assert e.field == "limits.0.margin"
    e = _error(with_limit(type="zmp_support", sites=["left_foot_c0"]), parse_only=True)
    assert e.field == "limits.0.type" and "allowed: com_support" in str(e)


def test_initial_q_by_name_equals_the_list_and_keeps_qpos0_elsewhere():
    ref = _build(_humanoid())
    names = ref.wb.qpos_names
    full = _humanoid()
    full["initial"] = {"q": dict(zip(names, ref.q0.tolist(), strict=True))}
    assert np.array_equal(_build(full).q0, ref.q0)
    as_list = _humanoid()
    as_list["initial"] = {"q": ref.q0.tolist()}
    assert np.array_equal(_build(as_list).q0, ref.q0)
    partial = _humanoid()
    partial["initial"] = {"q": {"floating_base_z": 0.8, "right_elbow_joint": 0.5}}
    # the hand is then off its line's start (a hard task's start is checked): it holds its start pose
    (hand,) = [t for t in partial["tasks"] if t["name"] == "right_hand"]
    hand.pop("path")
    partial["horizon"] = 1.0
    q = _build(partial).q0
    expect = ref.wb.neutral()
    expect[names.index("floating_base_z")] = 0.8
    expect[names.index("right_elbow_joint")] = 0.5
    assert np.array_equal(q, expect)


def test_initial_q_by_name_on_an_arm_config():
    searched = build(load_config(CONFIGS / "fig5.yaml"))
    given = searched.q0.tolist()  # on the path's start, as a given q must be
    raw = read_yaml(CONFIGS / "fig5.yaml", "run config")
    a, b = copy.deepcopy(raw), copy.deepcopy(raw)
    a["initial"] = {"q": given}
    b["initial"] = {"q": dict(zip(searched.robot.joint_names, given, strict=True))}
    qa = build(parse_config(a, CONFIGS / "fig5.yaml", CONFIGS)).q0
    qb = build(parse_config(b, CONFIGS / "fig5.yaml", CONFIGS)).q0
    assert np.array_equal(qa, qb) and qb.tolist() == given
    c = copy.deepcopy(raw)
    c["initial"] = {"q": {"q4": 0.0}}
    e = _error_at(c, CONFIGS / "fig5.yaml")
    assert e.field == "initial.q.q4" and "allowed: q1, q2, q3" in str(e)


def _error_at(raw, file) -> ConfigError:
    with pytest.raises(ConfigError) as ei:
        build(parse_config(raw, file, CONFIGS))
    return ei.value


def test_initial_q_by_name_errors_name_the_field():
    def start(q):
        raw = _humanoid()
        raw["initial"] = {"q": q}
        return raw

    e = _error(start({"right_elbow": 0.3}))
    assert e.field == "initial.q.right_elbow" and "close: right_elbow_joint" in str(e)
    e = _error(start({"floating_base_qw": 0.5}))  # quaternion (0.5, 0, 0, 0): not unit
    assert e.field == "initial.q" and "unit quaternion" in str(e)
    e = _error(start({"right_elbow_joint": float("inf")}), parse_only=True)
    assert e.field.startswith("initial") and "finite" in str(e)
    e = _error(start({}), parse_only=True)
    assert e.field.startswith("initial") and "at least one coordinate" in str(e)
    e = _error(start({"right_elbow_joint": 9.0}))  # beyond the joint's range
    assert e.field == "initial.q" and "right_elbow_joint" in str(e)
