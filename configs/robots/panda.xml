<!--
  Franka Emika Panda arm (7 revolute joints) with a rigid Franka Hand, for ftqp.

  SOURCES (every number below comes from one of these):
  * Kinematics (body positions / orientations = link frames), joint axes, joint limits, and the
    mass, centre of mass and full inertia tensor of link0 ... link7 and of the hand and fingers:
    google-deepmind/mujoco_menagerie, franka_emika_panda/panda.xml
    (commit 1b428b08bb26ca6024e7b21e8ff21a59f847eb87). Menagerie's README states that its inertials
    were matched to franka_ros franka_description/robots/inertial.yaml; the link1..link7 values are
    the identified parameters of Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, "Dynamic
    Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters Using
    Penalty-Based Optimization", IEEE RA-L 4(4), 2019 (Tables VIII-IX).
  * Cross-check: Gepetto/example-robot-data, robots/panda_description/urdf/panda.urdf
    (commit d69354166587d4387d895b6ed7bc6412768ac5e8, generated from franka_ros panda.urdf.xacro)
    has the SAME masses, COMs, inertias, joint origins and limits. Checked with Pinocchio 4.1
    (buildModelFromXML of that URDF text, finger joints locked at 0): per-link mass/COM/inertia
    differ by < 4e-15, and over 20 random configurations the gravity torques (MuJoCo qfrc_bias
    and ftqp jointwise g) differ by < 7e-14 N m, the mass matrices by < 6e-15, the TCP pose by
    < 2e-15.
  * TCP offset 0.1034 m along the hand z axis: panda_hand_tcp_joint of that same URDF
    (franka_description's hand TCP).

  WHAT WAS CHANGED w.r.t. menagerie panda.xml:
  * No meshes, materials, lights, actuators, tendon, equality, contact excludes or keyframe.
    Every geom is a thin visual capsule along the link (mass 0, contype/conaffinity 0, group 2);
    inertiafromgeom="false" and an explicit <inertial> on every body with mass, so geoms add
    nothing; balanceinertia="false" so MuJoCo uses the published tensors unchanged.
  * Joint armature (menagerie 0.1) and damping (menagerie 1) are dropped: they are simulation
    tuning, not published data; ftqp's measures exclude armature anyway (paper convention).
  * The two finger slide joints are removed: the fingers are rigid bodies fixed in the closed
    position (finger joint = 0, i.e. menagerie's body positions), keeping their masses
    (0.015 kg each). The hand (0.73 kg) is rigid on the flange, as in menagerie.
  * The intermediate massless body link8 (flange, 0.107 m along link7 z) is folded into the hand
    body's pos; a site "flange" marks it.
  * The hand's -45 deg z rotation is written as euler="0 0 -pi/4" (URDF panda_hand_joint rpy)
    instead of menagerie's 7-digit quaternion 0.9238795 0 0 -0.3826834 (same rotation to 4e-8).
  * Added site "ee" = the Franka Hand TCP: 0.1034 m along the hand z axis from the flange,
    i.e. 0.2104 m along link7's z axis from the joint-7 frame origin, oriented like the hand
    (rotated -45 deg about z relative to link7). ftqp picks "ee" as the default frame.
  * Gravity written explicitly: 0 0 -9.81 (world -z; link0 = world frame, base on the floor).

  Joint limits (rad, franka_description / menagerie): joint1,3,5,7 [-2.8973, 2.8973];
  joint2 [-1.7628, 1.7628]; joint4 [-3.0718, -0.0698]; joint6 [-0.0175, 3.7525].
  Joint velocity limits (rad/s; <custom> numerics velocity_limit:<joint> at the end, read by
  ftqp.robot as the default rate caps of a run): 2.175 for joints 1-4, 2.61 for joints 5-7, Franka
  Emika's published limits (Franka Control Interface documentation, "Robot and interface
  specifications", q-dot max 2.1750 / 2.6100 rad/s); the same values are the <limit velocity> of
  example-robot-data's panda.urdf (commit above).
  Note: link1's Ixx = 0.70337, Iyy = 0.70661 kg m^2 are large for a 4.97 kg link (they are the
  values franka_ros and menagerie ship). They are kept as published. They cannot matter here
  (nor be identified): link1 only ever rotates about its own z axis (joint 1, fixed base), so
  only its Izz enters M_11, and inertias never enter gravity torques.
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false" balanceinertia="false"/>

  <option gravity="0 0 -9.81"/>

  <default>
    <default class="panda">
      <joint axis="0 0 1" range="-2.8973 2.8973"/>
      <geom type="capsule" size="0.03" mass="0" contype="0" conaffinity="0" group="2"
          rgba="0.9 0.9 0.9 1"/>
      <site size="0.005" rgba="1 0 0 1" group="4"/>
    </default>
  </default>

  <worldbody>
    <!-- link0 (base) is fixed to the world: its mass never enters the joint measures. -->
    <body name="link0" childclass="panda">
      <inertial mass="0.629769" pos="-0.041018 -0.00014 0.049974"
          fullinertia="0.00315 0.00388 0.004285 8.2904e-7 0.00015 8.2299e-6"/>
      <geom fromto="0 0 0 0 0 0.333" size="0.06"/>
      <body name="link1" pos="0 0 0.333">
        <inertial mass="4.970684" pos="0.003875 0.002081 -0.04762"
            fullinertia="0.70337 0.70661 0.0091170 -0.00013900 0.0067720 0.019169"/>
        <joint name="joint1"/>
        <geom fromto="0 0 -0.1 0 0 0" size="0.06"/>
        <body name="link2" quat="1 -1 0 0">
          <inertial mass="0.646926" pos="-0.003141 -0.02872 0.003495"
              fullinertia="0.0079620 2.8110e-2 2.5995e-2 -3.925e-3 1.0254e-2 7.04e-4"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom fromto="0 0 0 0 -0.316 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
            <inertial mass="3.228604" pos="2.7518e-2 3.9252e-2 -6.6502e-2"
                fullinertia="3.7242e-2 3.6155e-2 1.083e-2 -4.761e-3 -1.1396e-2 -1.2805e-2"/>
            <joint name="joint3"/>
            <geom fromto="0 0 0 0.0825 0 0" size="0.05"/>
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
              <inertial mass="3.587895" pos="-5.317e-2 1.04419e-1 2.7454e-2"
                  fullinertia="2.5853e-2 1.9552e-2 2.8323e-2 7.796e-3 -1.332e-3 8.641e-3"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom fromto="0 0 0 -0.0825 0 0" size="0.05"/>
              <geom fromto="-0.0825 0 0 -0.0825 0.384 0" size="0.05"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <inertial mass="1.225946" pos="-1.1953e-2 4.1065e-2 -3.8437e-2"
                    fullinertia="3.5549e-2 2.9474e-2 8.627e-3 -2.117e-3 -4.037e-3 2.29e-4"/>
                <joint name="joint5"/>
                <geom fromto="0 0 0 0 0 -0.1" size="0.045"/>
                <body name="link6" quat="1 1 0 0">
                  <inertial mass="1.666555" pos="6.0149e-2 -1.4117e-2 -1.0517e-2"
                      fullinertia="1.964e-3 4.354e-3 5.433e-3 1.09e-4 -1.158e-3 3.41e-4"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom fromto="0 0 0 0.088 0 0" size="0.04"/>
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                    <inertial mass="7.35522e-01" pos="1.0517e-2 -4.252e-3 6.1597e-2"
                        fullinertia="1.2516e-2 1.0027e-2 4.815e-3 -4.28e-4 -1.196e-3 -7.41e-4"/>
                    <joint name="joint7"/>
                    <geom fromto="0 0 0 0 0 0.107" size="0.04"/>
                    <!-- flange (menagerie/franka "link8"): 0.107 m along link7 z -->
                    <site name="flange" pos="0 0 0.107"/>
                    <!-- Franka Hand, rigid on the flange, rotated -45 deg about z (menagerie) -->
                    <body name="hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                      <inertial mass="0.73" pos="-0.01 0 0.03" diaginertia="0.001 0.0025 0.0017"/>
                      <geom fromto="0 -0.08 0.03 0 0.08 0.03" size="0.025"/>
                      <!-- fingers: menagerie bodies with their slide joints removed (closed) -->
                      <body name="left_finger" pos="0 0 0.0584">
                        <inertial mass="0.015" pos="0 0 0" diaginertia="2.375e-6 2.375e-6 7.5e-7"/>
                        <geom fromto="0 0.005 0 0 0.005 0.045" size="0.008"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1">
                        <inertial mass="0.015" pos="0 0 0" diaginertia="2.375e-6 2.375e-6 7.5e-7"/>
                        <geom fromto="0 0.005 0 0 0.005 0.045" size="0.008"/>
                      </body>
                      <!-- TCP: franka_description panda_hand_tcp, 0.1034 m along hand z -->
                      <site name="ee" pos="0 0 0.1034"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- joint velocity limits, rad/s (Franka Emika, see the header) -->
  <custom>
    <numeric name="velocity_limit:joint1" data="2.175"/>
    <numeric name="velocity_limit:joint2" data="2.175"/>
    <numeric name="velocity_limit:joint3" data="2.175"/>
    <numeric name="velocity_limit:joint4" data="2.175"/>
    <numeric name="velocity_limit:joint5" data="2.61"/>
    <numeric name="velocity_limit:joint6" data="2.61"/>
    <numeric name="velocity_limit:joint7" data="2.61"/>
  </custom>
</mujoco>
