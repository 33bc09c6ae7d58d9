<!--
  A meshless humanoid for ftqp's whole-body examples: floating base (free joint at the pelvis),
  two 6-dof legs, a 2-dof waist, two 7-dof arms, a head (a geom of the torso: no joint, so the
  tree's only leaves are the two feet and the two hands). 28 hinges: nq = 7 + 28 = 35,
  nv = 6 + 28 = 34. Written for this project; proportions, masses and actuator data are those of
  a Unitree G1 (about 1.3 m, 35 kg), simplified as listed below.

  SOURCES (every number below comes from one of these):
  [G1]  Unitree G1 29-dof rev 1.0 URDF, unitreerobotics/unitree_ros robots/g1_description, as
        shipped in example-robot-data 6.0.0 (robots/g1_description/urdf/g1_29dof_rev_1_0.urdf and
        g1_29dof_with_hand_rev_1_0.urdf, BSD-3-Clause): link masses, joint offsets, joint ranges,
        <limit effort> (motor ctrlrange) and <limit velocity> (velocity_limit:* below).
  [MJX] google-deepmind/mujoco_menagerie unitree_g1/g1_mjx.xml (commit cfd91c56): joint armature
        (kg m^2: 0.01017752 hip yaw/pitch and waist yaw, 0.025101925 hip roll and knee,
        0.00721945 ankle and waist pitch, 0.003609725 shoulder, elbow and G1 wrist roll, 0.00425
        G1 wrist pitch/yaw); foot contact box (x -0.05..0.13, y +-0.03, sole 0.037 below the
        ankle-roll axis) and the foot site at the sole centre.
  [MEN] mujoco_menagerie unitree_g1/g1.xml (commit 95659f93): joint damping 0.5 N m s/rad.

  LENGTHS (m, rounded from [G1], measured in the G1 pelvis frame at q = 0):
    hip centre (0, +-0.118, -0.133) from the pelvis origin; thigh 0.306 (hip to knee; G1's
    0.078 m backward knee offset and its 0.1749 rad hip-roll tilt cancel, the knee lies straight
    below the hip); shin 0.300 (knee to ankle pitch); ankle pitch to ankle roll 0.0176; sole
    0.037 below the ankle roll axis. Straight legs put the pelvis origin 0.794 m above the sole
    (menagerie's G1 stands its pelvis at 0.793 m).
    Waist yaw at the pelvis origin, waist pitch 0.044 above it (G1 waist roll+pitch); shoulder
    centre (0, +-0.1405, 0.245) from the waist pitch axis (G1's shoulder roll axis); upper arm
    0.184 (shoulder to elbow); forearm 0.100 (elbow to wrist yaw), wrist yaw to wrist pitch
    0.038, wrist pitch to wrist roll 0.046 (G1's wrist offsets); palm point 0.070 beyond the
    wrist roll axis (straight arm: shoulder to palm point 0.438). Head centre 0.406 above the
    waist pitch axis (G1 head link centre of mass). At q = 0 the hip roll, knee, ankle and
    shoulder roll axes lie within 2 mm of G1's (tests/model/test_humanoid_model.py, when
    example-robot-data is installed).

  MASSES (kg, [G1] link masses, lumped by position in the chain; total 34.39 kg, the G1 with
  its two Dex3-1 hands rigid):
    pelvis 3.813; per leg: first hip link 1.350, second hip link 1.520, thigh 1.702, shin 1.932,
    ankle pitch link 0.074, foot 0.608; waist yaw link 0.214; torso 7.902 (G1 waist roll link
    0.086 + torso 6.780 + head 1.036); per arm: shoulder pitch link 0.718, shoulder roll link
    0.643, upper arm 0.734, forearm 0.600, wrist yaw link 0.08544, wrist pitch link 0.48405,
    hand 0.781122 (G1 wrist yaw link 0.084576 + Dex3-1 hand 0.696546, fingers fixed).
  INERTIA: inertiafromgeom="true": each body's centre of mass and inertia are those of its geoms
    (uniform solids) carrying the masses above; geoms with mass 0 (neck) add nothing. At q = 0
    the link centres of mass lie within 2 cm of G1's for the torso, shin, foot and shoulder links,
    5.5 and 7.6 cm for the second hip link and the thigh (G1 carries those masses lower, near its
    hip-yaw and knee motors), 4 cm for the upper arm; the largest principal moments of pelvis,
    thigh, shin and torso are within 1.6x of G1's (menagerie g1_mjx.xml).

  WHAT WAS SIMPLIFIED w.r.t. [G1]:
  * Chain order as in Talos/HRP legs and the task brief: hip yaw, roll, pitch (G1: pitch, roll,
    yaw); wrist yaw (about the forearm), pitch, roll (G1: roll, pitch, yaw). Each joint keeps the
    G1 range, effort, velocity limit and armature of the G1 joint with the SAME axis: our
    wrist_yaw (forearm axis) is G1's wrist_roll, our wrist_roll is G1's wrist_yaw.
  * The three hip axes intersect at the hip centre and the three shoulder axes at the shoulder
    centre; no link tilts (G1: 0.1749 rad hip-roll pitch, 0.279 rad shoulder-pitch roll).
  * Waist: yaw and pitch only (G1's waist roll dropped; its link mass is in the torso).
  * Zero configuration: legs straight, arms hanging straight down (G1's zero has the forearms
    pointing forward), so the elbow range is G1's shifted by -pi/2: [-2.618, 0.5236]
    (negative = flexion, as Talos' arm_4).
  * Conventions: x forward, y left, z up. Every pitch joint turns about +y (hip/shoulder pitch
    negative = leg/arm forward, knee positive = flexion, ankle pitch positive = toes down), roll
    about +x (left hip/shoulder roll positive = outward), yaw about +z.

  CONTACT: only the two foot boxes collide (contype 1, conaffinity 0: with a floor of the usual
  conaffinity 1, never with each other); every other geom is visual (contype = conaffinity = 0).
  No floor in this file: add one for simulation (tests/model/test_humanoid_model.py does with MjSpec).

  SITES: left_foot / right_foot at the sole centre (axes as the foot: z is the sole normal, up
  when the foot is flat); left_foot_c0..c3 / right_foot_c0..c3 the sole corners, counter-clockwise
  seen from above: c0 heel right (-0.05, -0.03), c1 toe right (0.13, -0.03), c2 toe left
  (0.13, 0.03), c3 heel left (-0.05, 0.03) in the foot frame; left_hand / right_hand the palm
  point; pelvis (its origin); torso (chest centre).

  KEYFRAME "stand": feet flat on z = 0 (hip pitch -0.3, knee 0.6, ankle pitch -0.3; pelvis
  height 0.76653 m, solved so the soles are at z = 0 to 1e-17), arms forward (shoulder pitch
  -0.4, shoulder roll +-0.1, elbow -1.2: forearms about horizontal, palm points 0.325 m in front
  of the shoulders and 0.16 m below them). Centre of mass 4 cm in front of the ankles, 8.9 cm
  inside the nearest edge of the support polygon of the 8 sole corners. Top of the head 1.29 m.

  ACTUATORS: one <motor> per hinge (gear 1, ctrlrange = +-[G1] effort, N m); none on the free
  joint. VELOCITY LIMITS: <custom><numeric name="velocity_limit:JOINT" data="rad/s"/>, the [G1]
  URDF's <limit velocity>: 20 rad/s knee and hip roll, 30 ankle and waist pitch, 32 hip yaw/pitch
  and waist yaw, 37 shoulder, elbow and wrist yaw, 22 wrist pitch/roll. (For comparison, the
  90 kg Talos' URDF gives 2.7 to 7 rad/s.)
-->
<mujoco model="humanoid">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>

  <option gravity="0 0 -9.81" timestep="0.002"/>

  <default>
    <default class="humanoid">
      <joint type="hinge" limited="true" damping="0.5"/>
      <geom contype="0" conaffinity="0" mass="0" group="2" rgba="0.75 0.75 0.78 1"/>
      <site size="0.012" group="4" rgba="1 0.2 0.2 1"/>
      <!-- joint classes: axis, armature [MJX] by G1 motor type; ranges on the joints -->
      <default class="hip_yaw">
        <joint axis="0 0 1" range="-2.7576 2.7576" armature="0.01017752"/>
      </default>
      <default class="hip_roll">
        <joint axis="1 0 0" armature="0.025101925"/>
      </default>
      <default class="hip_pitch">
        <joint axis="0 1 0" range="-2.5307 2.8798" armature="0.01017752"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-0.087267 2.8798" armature="0.025101925"/>
      </default>
      <default class="ankle_pitch">
        <joint axis="0 1 0" range="-0.87267 0.5236" armature="0.00721945"/>
      </default>
      <default class="ankle_roll">
        <joint axis="1 0 0" range="-0.2618 0.2618" armature="0.00721945"/>
      </default>
      <default class="waist_yaw">
        <joint axis="0 0 1" range="-2.618 2.618" armature="0.01017752"/>
      </default>
      <default class="waist_pitch">
        <joint axis="0 1 0" range="-0.52 0.52" armature="0.00721945"/>
      </default>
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
      <default class="foot">
        <geom type="box" contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001"
            rgba="0.25 0.25 0.28 1"/>
      </default>
      <default class="dark">
        <geom rgba="0.25 0.25 0.28 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- for ftqp render --camera front_right: the right arm's side (the default view frames the whole run) -->
    <camera name="front_right" pos="1.7 -1.7 1.25" mode="targetbody" target="pelvis"/>
    <body name="pelvis" pos="0 0 0.78" childclass="humanoid">
      <freejoint name="floating_base"/>
      <geom class="dark" type="box" pos="0 0 -0.076" size="0.055 0.085 0.05" mass="3.813"/>
      <site name="pelvis" pos="0 0 0"/>

      <!-- ============ left leg ============ -->
      <body name="left_hip_yaw_link" pos="0 0.118 -0.133">
        <joint name="left_hip_yaw_joint" class="hip_yaw"/>
        <geom class="dark" type="sphere" size="0.05" mass="1.35"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll_joint" class="hip_roll" range="-0.5236 2.9671"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.1" size="0.055" mass="1.52"/>
          <body name="left_hip_pitch_link">
            <joint name="left_hip_pitch_joint" class="hip_pitch"/>
            <geom type="capsule" fromto="0 0 -0.1 0 0 -0.306" size="0.047" mass="1.702"/>
            <body name="left_knee_link" pos="0 0 -0.306">
              <joint name="left_knee_joint" class="knee"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.27" size="0.042" mass="1.932"/>
              <body name="left_ankle_pitch_link" pos="0 0 -0.3">
                <joint name="left_ankle_pitch_joint" class="ankle_pitch"/>
                <geom class="dark" type="sphere" size="0.03" mass="0.074"/>
                <body name="left_ankle_roll_link" pos="0 0 -0.0176">
                  <joint name="left_ankle_roll_joint" class="ankle_roll"/>
                  <geom name="left_foot_box" class="foot" pos="0.04 0 -0.022" size="0.09 0.03 0.015" mass="0.608"/>
                  <site name="left_foot" pos="0.04 0 -0.037"/>
                  <site name="left_foot_c0" pos="-0.05 -0.03 -0.037" size="0.006"/>
                  <site name="left_foot_c1" pos="0.13 -0.03 -0.037" size="0.006"/>
                  <site name="left_foot_c2" pos="0.13 0.03 -0.037" size="0.006"/>
                  <site name="left_foot_c3" pos="-0.05 0.03 -0.037" size="0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ============ right leg (mirror of the left: y -> -y, roll range mirrored) ============ -->
      <body name="right_hip_yaw_link" pos="0 -0.118 -0.133">
        <joint name="right_hip_yaw_joint" class="hip_yaw"/>
        <geom class="dark" type="sphere" size="0.05" mass="1.35"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll_joint" class="hip_roll" range="-2.9671 0.5236"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.1" size="0.055" mass="1.52"/>
          <body name="right_hip_pitch_link">
            <joint name="right_hip_pitch_joint" class="hip_pitch"/>
            <geom type="capsule" fromto="0 0 -0.1 0 0 -0.306" size="0.047" mass="1.702"/>
            <body name="right_knee_link" pos="0 0 -0.306">
              <joint name="right_knee_joint" class="knee"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.27" size="0.042" mass="1.932"/>
              <body name="right_ankle_pitch_link" pos="0 0 -0.3">
                <joint name="right_ankle_pitch_joint" class="ankle_pitch"/>
                <geom class="dark" type="sphere" size="0.03" mass="0.074"/>
                <body name="right_ankle_roll_link" pos="0 0 -0.0176">
                  <joint name="right_ankle_roll_joint" class="ankle_roll"/>
                  <geom name="right_foot_box" class="foot" pos="0.04 0 -0.022" size="0.09 0.03 0.015" mass="0.608"/>
                  <site name="right_foot" pos="0.04 0 -0.037"/>
                  <site name="right_foot_c0" pos="-0.05 -0.03 -0.037" size="0.006"/>
                  <site name="right_foot_c1" pos="0.13 -0.03 -0.037" size="0.006"/>
                  <site name="right_foot_c2" pos="0.13 0.03 -0.037" size="0.006"/>
                  <site name="right_foot_c3" pos="-0.05 0.03 -0.037" size="0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- ============ waist, torso, head ============ -->
      <body name="waist_yaw_link">
        <joint name="waist_yaw_joint" class="waist_yaw"/>
        <geom class="dark" type="capsule" fromto="0 0 0 0 0 0.044" size="0.045" mass="0.214"/>
        <body name="torso_link" pos="0 0 0.044">
          <joint name="waist_pitch_joint" class="waist_pitch"/>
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
      </body>
    </body>
  </worldbody>

  <!-- one motor per hinge, gear 1, ctrlrange = +-[G1] <limit effort> (N m) -->
  <actuator>
    <motor name="left_hip_yaw" joint="left_hip_yaw_joint" gear="1" ctrlrange="-88 88"/>
    <motor name="left_hip_roll" joint="left_hip_roll_joint" gear="1" ctrlrange="-139 139"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch_joint" gear="1" ctrlrange="-88 88"/>
    <motor name="left_knee" joint="left_knee_joint" gear="1" ctrlrange="-139 139"/>
    <motor name="left_ankle_pitch" joint="left_ankle_pitch_joint" gear="1" ctrlrange="-35 35"/>
    <motor name="left_ankle_roll" joint="left_ankle_roll_joint" gear="1" ctrlrange="-35 35"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw_joint" gear="1" ctrlrange="-88 88"/>
    <motor name="right_hip_roll" joint="right_hip_roll_joint" gear="1" ctrlrange="-139 139"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch_joint" gear="1" ctrlrange="-88 88"/>
    <motor name="right_knee" joint="right_knee_joint" gear="1" ctrlrange="-139 139"/>
    <motor name="right_ankle_pitch" joint="right_ankle_pitch_joint" gear="1" ctrlrange="-35 35"/>
    <motor name="right_ankle_roll" joint="right_ankle_roll_joint" gear="1" ctrlrange="-35 35"/>
    <motor name="waist_yaw" joint="waist_yaw_joint" gear="1" ctrlrange="-88 88"/>
    <motor name="waist_pitch" joint="waist_pitch_joint" gear="1" ctrlrange="-35 35"/>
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

  <!-- per-joint velocity limits (rad/s), [G1] <limit velocity> of the joint with the same axis -->
  <custom>
    <numeric name="velocity_limit:left_hip_yaw_joint" data="32"/>
    <numeric name="velocity_limit:left_hip_roll_joint" data="20"/>
    <numeric name="velocity_limit:left_hip_pitch_joint" data="32"/>
    <numeric name="velocity_limit:left_knee_joint" data="20"/>
    <numeric name="velocity_limit:left_ankle_pitch_joint" data="30"/>
    <numeric name="velocity_limit:left_ankle_roll_joint" data="30"/>
    <numeric name="velocity_limit:right_hip_yaw_joint" data="32"/>
    <numeric name="velocity_limit:right_hip_roll_joint" data="20"/>
    <numeric name="velocity_limit:right_hip_pitch_joint" data="32"/>
    <numeric name="velocity_limit:right_knee_joint" data="20"/>
    <numeric name="velocity_limit:right_ankle_pitch_joint" data="30"/>
    <numeric name="velocity_limit:right_ankle_roll_joint" data="30"/>
    <numeric name="velocity_limit:waist_yaw_joint" data="32"/>
    <numeric name="velocity_limit:waist_pitch_joint" data="30"/>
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
    <key name="stand" qpos="0 0 0.7665339124101171 1 0 0 0
        0 0 -0.3 0.6 -0.3 0
        0 0 -0.3 0.6 -0.3 0
        0 0
        -0.4 0.1 0 -1.2 0 0 0
        -0.4 -0.1 0 -1.2 0 0 0"/>
  </keyframe>
</mujoco>
