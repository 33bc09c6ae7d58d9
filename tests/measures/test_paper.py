"""Numbers stated in (or following directly from) English & Maciejewski 1998, and the degenerate
cases of the swing angle (39).

§VI-A arm (``configs/robots/planar3.yaml``: unit lengths and masses, centres of mass at the link
centres, gravity −y): fully extended horizontally (q = 0) the gravity torques are
g = (9g/2, 4g/2, g/2), g = 9.81.

(39) θ̂_i = atan2(u1, u2) is undefined when u1 = u2 = 0, i.e. when ĝ ∥ z_i (no gravity torque
about the axis) or s_i ∥ z_i (the subtree's centre of mass on the axis): ftqp returns angle 0
with a zero gradient row there (``math.md`` §2).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import ftqp
from ftqp.model.robot import robot_from_xml
from tests.conftest import ROBOTS
from tests.helpers.robots_random import random_q

G = 9.81
PLANAR3 = ROBOTS / "planar3.yaml"


@pytest.fixture(scope="module")
def planar3():
    return ftqp.load_robot(PLANAR3)


def test_planar3_extended_gravity_torques(planar3):
    jw = ftqp.jointwise(planar3, np.zeros(3))
    expected = np.array([9 * G / 2, 4 * G / 2, G / 2])
    err = np.max(np.abs(jw.g - expected) / expected)
    print(f"\n[test_paper] planar3 q=0: g = {jw.g.tolist()}, max relative error {err:.2e}")
    assert err <= 1e-12


def test_planar3_extended_left_is_opposite(planar3):
    """Extended to the left (q1 = π) the torques change sign."""
    jw = ftqp.jointwise(planar3, np.array([np.pi, 0.0, 0.0]))
    expected = -np.array([9 * G / 2, 4 * G / 2, G / 2])
    np.testing.assert_allclose(jw.g, expected, rtol=1e-12, atol=1e-12 * G)


def test_planar3_extended_inertia_and_swing(planar3):
    """At q = 0 (slender unit rods: m L²/12 about the centre): M_11 = Σ (r² + 1/12) = 9,
    M_22 = 8/3, M_33 = 1/3; each joint, failing, falls to hanging straight down: swing −π/2.
    The accelerations follow (22): a = −g / M_ii."""
    jw = ftqp.jointwise(planar3, np.zeros(3))
    np.testing.assert_allclose(jw.mii, [9.0, 8.0 / 3.0, 1.0 / 3.0], rtol=1e-8)  # inertia file has 1e-9 and 16 digits
    np.testing.assert_allclose(jw.swing, -np.pi / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jw.a, -jw.g / jw.mii, rtol=1e-15)


def test_planar3_hanging_is_equilibrium(planar3):
    """Hanging straight down (q1 = −π/2): no torque, no swing, and the swing gradient of a
    stable equilibrium is −1 on the diagonal (the equilibrium moves with the arm's other joints
    only through ∂/∂q_j, j ≠ i)."""
    q = np.array([-np.pi / 2, 0.0, 0.0])
    jw = ftqp.jointwise(planar3, q)
    np.testing.assert_allclose(jw.g, 0.0, atol=1e-12 * G)
    np.testing.assert_allclose(jw.swing, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.diag(jw.dswing), -1.0, rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# degenerate cases of (39)
# ---------------------------------------------------------------------------------------------


def test_axes_parallel_to_gravity(tmp_path):
    """planar3 with gravity along −z, perpendicular to the plane: every axis is parallel to
    gravity at every q, so there is no gravity torque, no swing and a zero swing gradient."""
    params = yaml.safe_load(PLANAR3.read_text())
    params["gravity"] = [0.0, 0.0, -G]
    path = tmp_path / "planar3_vertical.yaml"
    path.write_text(yaml.safe_dump(params))
    robot = ftqp.load_robot(path)
    rng = np.random.default_rng(30)
    for q in [np.zeros(3)] + [random_q(robot, rng) for _ in range(5)]:
        jw = ftqp.jointwise(robot, q)
        np.testing.assert_allclose(jw.g, 0.0, atol=1e-12 * G)
        np.testing.assert_array_equal(jw.swing, 0.0)
        np.testing.assert_array_equal(jw.dswing, 0.0)
        np.testing.assert_allclose(jw.a, 0.0, atol=1e-12 * G)


# A two-link arm: j1 about world y (horizontal) carries a link whose tip holds j2, a hinge about
# the link's own x axis; link 2's centre of mass lies on j2's axis, so j2's subtree centre of
# mass is on its axis at every q (s_2 ∥ z_2), whatever the gravity.
_COM_ON_AXIS = """
<mujoco model="com_on_axis">
  <compiler angle="radian" balanceinertia="false" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1" pos="0 0 0.5">
      <joint name="j1" type="hinge" axis="0 1 0"/>
      <inertial pos="0.5 0 0" mass="1" fullinertia="0.001 0.0833 0.0833 0 0 0"/>
      <body name="link2" pos="1 0 0">
        <joint name="j2" type="hinge" axis="1 0 0" pos="0 0 0"/>
        <inertial pos="0.4 0 0" mass="2" fullinertia="0.02 0.05 0.06 0 0.001 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_subtree_com_on_axis():
    robot = robot_from_xml(_COM_ON_AXIS, name="com_on_axis")
    rng = np.random.default_rng(31)
    for q in [np.zeros(2), np.array([0.7, -1.2])] + [random_q(robot, rng) for _ in range(5)]:
        jw = ftqp.jointwise(robot, q)
        assert abs(jw.g[1]) <= 1e-12 * abs(jw.g[0])
        assert jw.swing[1] == 0.0
        np.testing.assert_array_equal(jw.dswing[1], 0.0)
        # joint 1 is not degenerate (except hanging straight down/up): a real swing angle
        if abs(np.cos(q[0])) > 1e-3:
            assert jw.swing[0] != 0.0
