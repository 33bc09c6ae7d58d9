<!--
  A fixed-torso dual-arm robot for ftqp's bimanual examples: the upper body of
  configs/robots/humanoid.xml (same torso, head and two 7-dof arms, joint for joint) welded on a
  pedestal, torso frame 0.81 m above the floor (where the humanoid's is at its stand keyframe).
  14 hinges, nq = nv = 14, no free joint. Written for this project.

  SOURCES: as configs/robots/humanoid.xml: Unitree G1 29-dof rev 1.0 URDF (example-robot-data
  6.0.0, g1_29dof_rev_1_0.urdf / g1_29dof_with_hand_rev_1_0.urdf) for arm lengths, link masses,
  joint ranges, motor efforts (ctrlrange) and <limit velocity> (velocity_limit:* below);
  mujoco_menagerie unitree_g1/g1_mjx.xml (commit cfd91c56) for armature; menagerie g1.xml
  (commit 95659f93) for damping 0.5. See humanoid.xml for the simplifications (intersecting
  shoulder axes, chain order shoulder pitch/roll/yaw, elbow, wrist yaw/pitch/roll, straight-arm
  zero, elbow range shifted by -pi/2) and the mass table; inertias from the geoms
  (inertiafromgeom="true", geoms of mass 0 add nothing).

  Conventions: x forward, y left, z up; pitch about +y (shoulder pitch negative = arm forward,
  elbow negative = flexion), roll about +x (left shoulder roll positive = outward), yaw about +z.
  The torso, head and pedestal do not move (the torso body has no joint): their masses never
  enter the joint measures.

  SITES: left_hand / right_hand the palm points (0.07 beyond the wrist roll axis), torso.
  KEYFRAME "ready": shoulder pitch -0.4, shoulder roll +-0.1, shoulder yaw -+0.3 (inward),
  elbow -1.2: forearms about horizontal and turned inward, hands in front of the chest.
  The shared workspace (points both palm points reach) includes the box x 0.20..0.32 m,
  y -0.05..0.05 m, z 0.85..1.00 m (world frame, the chest spans z 0.83..1.09): checked by
  position IK within the joint ranges in tests/model/test_dual_arm_model.py. Reach of a straight arm,
  shoulder centre to palm point: 0.438 m.

  ACTUATORS: one <motor> per hinge, gear 1, ctrlrange = +-G1 effort (N m).
  VELOCITY LIMITS (rad/s): <custom><numeric name="velocity_limit:JOINT"/>, the G1 URDF's
  <limit velocity>: 37 shoulder, elbow and wrist yaw, 22 wrist pitch and roll.
-->
<mujoco model="dual_arm">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>

  <option gravity="0 0 -9.81" timestep="0.002"/>

  <default>
    <default class="dual_arm">
      <joint type="hinge" limited="true" damping="0.5"/>
      <geom contype="0" conaffinity="0" mass="0" group="2" rgba="0.75 0.75 0.78 1"/>
      <site size="0.012" group="4" rgba="1 0.2 0.2 1"/>
      <!-- joint classes: axis, armature (menagerie g1_mjx.xml) by G1 motor type; ranges on the joints -->
      <default class="shoulder_pitch">
        <joint axis="0 1 0" range="-3.0892 2.6704" armature="0.003609725"/>
      </default>
      <default class="shoulder_roll">
        <joint axis="1 0 0" armature="0.003609725"/>
      </default>
      <default class="shoulder_yaw">
        <joint axis="0 0 1" range="-2.618 2.618" armature="0.003609725"/>
      </default>
      <default class="elbow">
        <joint axis="0 1 0" range="-2.618 0.5236" armature="0.003609725"/>
      </default>
      <default class="wrist_yaw">
        <joint axis="0 0 1" range="-1.972222 1.972222" armature="0.003609725"/>
      </default>
      <default class="wrist_pitch">
        <joint axis="0 1 0" range="-1.614430 1.614430" armature="0.00425"/>
      </default>
      <default class="wrist_roll">
        <joint axis="1 0 0" range="-1.614430 1.614430" armature="0.00425"/>
      </default>
      <default class="dark">
        <geom rgba="0.25 0.25 0.28 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- pedestal (visual, fixed to the world) -->
    <geom class="dual_arm" type="box" pos="0 0 0.02" size="0.2 0.2 0.02" rgba="0.25 0.25 0.28 1"/>
    <geom class="dual_arm" type="capsule" fromto="0 0 0.04 0 0 0.76" size="0.05" rgba="0.25 0.25 0.28 1"/>
    <!-- the humanoid's torso, welded: no joint -->
    <body name="torso_link" pos="0 0 0.81" childclass="dual_arm">
      <geom type="box" pos="0 0 0.15" size="0.07 0.1 0.13" mass="6.866"/>
      <geom class="dark" type="capsule" fromto="0 0 0.28 0 0 0.34" size="0.03"/>
      <geom name="head" type="sphere" pos="0 0 0.406" size="0.07" mass="1.036"/>
      <geom class="dark" type="box" pos="0.05 0 0.415" size="0.025 0.05 0.018"/>
      <site name="torso" pos="0 0 0.15"/>

      <!-- ============ left arm ============ -->
      <body name="left_shoulder_pitch_link" pos="0 0.1405 0.245">
        <joint name="left_shoulder_pitch_joint" class="shoulder_pitch"/>
        <geom class="dark" type="sphere" size="0.042" mass="0.718"/>
        <body name="left_shoulder_roll_link">
          <joint name="left_shoulder_roll_joint" class="shoulder_roll" range="-1.5882 2.2515"/>
          <geom type="capsule" fromto="0 0 -0.02 0 0 -0.09" size="0.036" mass="0.643"/>
          <body name="left_shoulder_yaw_link">
            <joint name="left_shoulder_yaw_joint" class="shoulder_yaw"/>
            <geom type="capsule" fromto="0 0 -0.1 0 0 -0.17" size="0.034" mass="0.734"/>
            <body name="left_elbow_link" pos="0 0 -0.184">
              <joint name="left_elbow_joint" class="elbow"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.09" size="0.03" mass="0.6"/>
              <body name="left_wrist_yaw_link" pos="0 0 -0.1">
                <joint name="left_wrist_yaw_joint" class="wrist_yaw"/>
                <geom class="dark" type="capsule" fromto="0 0 0 0 0 -0.03" size="0.026" mass="0.08544"/>
                <body name="left_wrist_pitch_link" pos="0 0 -0.038">
                  <joint name="left_wrist_pitch_joint" class="wrist_pitch"/>
                  <geom type="capsule" fromto="0 0 0 0 0 -0.04" size="0.027" mass="0.48405"/>
                  <body name="left_wrist_roll_link" pos="0 0 -0.046">
                    <joint name="left_wrist_roll_joint" class="wrist_roll"/>
                    <geom class="dark" type="box" pos="0 0 -0.07" size="0.04 0.016 0.055" mass="0.781122"/>
                    <site name="left_hand" pos="0 0 -0.07"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ============ right arm (mirror of the left) ============ -->
      <body name="right_shoulder_pitch_link" pos="0 -0.1405 0.245">
        <joint name="right_shoulder_pitch_joint" class="shoulder_pitch"/>
        <geom class="dark" type="sphere" size="0.042" mass="0.718"/>
        <body name="right_shoulder_roll_link">
          <joint name="right_shoulder_roll_joint" class="shoulder_roll" range="-2.2515 1.5882"/>
          <geom type="capsule" fromto="0 0 -0.02 0 0 -0.09" size="0.036" mass="0.643"/>
          <body name="right_shoulder_yaw_link">
            <joint name="right_shoulder_yaw_joint" class="shoulder_yaw"/>
            <geom type="capsule" fromto="0 0 -0.1 0 0 -0.17" size="0.034" mass="0.734"/>
            <body name="right_elbow_link" pos="0 0 -0.184">
              <joint name="right_elbow_joint" class="elbow"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.09" size="0.03" mass="0.6"/>
              <body name="right_wrist_yaw_link" pos="0 0 -0.1">
                <joint name="right_wrist_yaw_joint" class="wrist_yaw"/>
                <geom class="dark" type="capsule" fromto="0 0 0 0 0 -0.03" size="0.026" mass="0.08544"/>
                <body name="right_wrist_pitch_link" pos="0 0 -0.038">
                  <joint name="right_wrist_pitch_joint" class="wrist_pitch"/>
                  <geom type="capsule" fromto="0 0 0 0 0 -0.04" size="0.027" mass="0.48405"/>
                  <body name="right_wrist_roll_link" pos="0 0 -0.046">
                    <joint name="right_wrist_roll_joint" class="wrist_roll"/>
                    <geom class="dark" type="box" pos="0 0 -0.07" size="0.04 0.016 0.055" mass="0.781122"/>
                    <site name="right_hand" pos="0 0 -0.07"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- one motor per hinge, gear 1, ctrlrange = +-G1 <limit effort> (N m) -->
  <actuator>
    <motor name="left_shoulder_pitch" joint="left_shoulder_pitch_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="left_shoulder_roll" joint="left_shoulder_roll_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="left_shoulder_yaw" joint="left_shoulder_yaw_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="left_elbow" joint="left_elbow_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="left_wrist_yaw" joint="left_wrist_yaw_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="left_wrist_pitch" joint="left_wrist_pitch_joint" gear="1" ctrlrange="-5 5"/>
    <motor name="left_wrist_roll" joint="left_wrist_roll_joint" gear="1" ctrlrange="-5 5"/>
    <motor name="right_shoulder_pitch" joint="right_shoulder_pitch_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="right_shoulder_roll" joint="right_shoulder_roll_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="right_shoulder_yaw" joint="right_shoulder_yaw_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="right_elbow" joint="right_elbow_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="right_wrist_yaw" joint="right_wrist_yaw_joint" gear="1" ctrlrange="-25 25"/>
    <motor name="right_wrist_pitch" joint="right_wrist_pitch_joint" gear="1" ctrlrange="-5 5"/>
    <motor name="right_wrist_roll" joint="right_wrist_roll_joint" gear="1" ctrlrange="-5 5"/>
  </actuator>

  <!-- per-joint velocity limits (rad/s), G1 <limit velocity> of the joint with the same axis -->
  <custom>
    <numeric name="velocity_limit:left_shoulder_pitch_joint" data="37"/>
    <numeric name="velocity_limit:left_shoulder_roll_joint" data="37"/>
    <numeric name="velocity_limit:left_shoulder_yaw_joint" data="37"/>
    <numeric name="velocity_limit:left_elbow_joint" data="37"/>
    <numeric name="velocity_limit:left_wrist_yaw_joint" data="37"/>
    <numeric name="velocity_limit:left_wrist_pitch_joint" data="22"/>
    <numeric name="velocity_limit:left_wrist_roll_joint" data="22"/>
    <numeric name="velocity_limit:right_shoulder_pitch_joint" data="37"/>
    <numeric name="velocity_limit:right_shoulder_roll_joint" data="37"/>
    <numeric name="velocity_limit:right_shoulder_yaw_joint" data="37"/>
    <numeric name="velocity_limit:right_elbow_joint" data="37"/>
    <numeric name="velocity_limit:right_wrist_yaw_joint" data="37"/>
    <numeric name="velocity_limit:right_wrist_pitch_joint" data="22"/>
    <numeric name="velocity_limit:right_wrist_roll_joint" data="22"/>
  </custom>

  <keyframe>
    <key name="ready" qpos="-0.4 0.1 -0.3 -1.2 0 0 0
        -0.4 -0.1 0.3 -1.2 0 0 0"/>
  </keyframe>
</mujoco>
