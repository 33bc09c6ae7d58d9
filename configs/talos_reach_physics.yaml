name: talos_reach_physics
description: >-
  talos_reach in physics (needs the robots extra): PAL Robotics' Talos (example-robot-data's
  talos_reduced.urdf, floating base, nv = 38) stands on the torque plant's floor (MuJoCo, 1 ms, the
  acceleration-level QP at the physics rate), both soles in 6D contact at the four corners of the
  0.21 m x 0.13 m sole (the URDF has no collision geometry: the plant adds a sole box from these
  points), and the right hand follows talos_reach's 0.167 m line (2 s, trapezoid, hard, kp 400),
  then holds it 0.5 s; the base is kept upright and the CoM height held (soft), its ground
  projection 2 cm inside the soles, a light posture, and the torque measure of the right arm
  (7 joints, normalised weights) is the QP's fault term. Compare with controller.type:
  minimum_norm (the same QP without it).
robot:
  path: example-robot-data:talos_reduced
  base: floating
  compiler: {fusestatic: false}
horizon: 2.5
# talos_reach's half-sitting start, the base 0.1 mm lower: MuJoCo's contacts are soft, a sole
# starting exactly on the floor has no contact at the first step while the QP's torques assume
# one (the legs then jump: 0.5 rad/s in 1 ms); 0.1 mm in, the soles carry the robot from t = 0.
# The grippers start 5 mrad open: half-sitting puts them on their closed stop (0), where the soft
# contacts' first steps jolt the light finger links 1e-6 rad past it before the QP's approach
# (limit_margin) pulls them in, and a pass of the stop in the physics is a degraded verdict
initial:
  q:
    floating_base_z: 1.01917218
    gripper_left_joint: -0.005
    gripper_right_joint: -0.005
    torso_2_joint: 0.006761
    arm_left_1_joint: 0.25847
    arm_left_2_joint: 0.173046
    arm_left_3_joint: -0.0002
    arm_left_4_joint: -0.525366
    arm_left_7_joint: 0.1
    arm_right_1_joint: -0.25847
    arm_right_2_joint: -0.173046
    arm_right_3_joint: 0.0002
    arm_right_4_joint: -0.525366
    arm_right_7_joint: 0.1
    leg_left_3_joint: -0.411354
    leg_left_4_joint: 0.859395
    leg_left_5_joint: -0.448041
    leg_right_3_joint: -0.411354
    leg_right_4_joint: 0.859395
    leg_right_5_joint: -0.448041
tasks:
  - {type: contact, name: left_foot, frame: left_sole_link, points: [[0.105, 0.065, 0.0], [0.105, -0.065, 0.0], [-0.105, -0.065, 0.0], [-0.105, 0.065, 0.0]]}
  - {type: contact, name: right_foot, frame: right_sole_link, points: [[0.105, 0.065, 0.0], [0.105, -0.065, 0.0], [-0.105, -0.065, 0.0], [-0.105, 0.065, 0.0]]}
  - type: frame
    name: right_hand
    hard: true
    frame: wrist_right_ft_tool_link
    track: position
    kp: 400.0
    path:
      type: line
      start: [0.09907985, -0.42682719, 0.80829578]
      end: [0.21907985, -0.48682719, 0.90829578]
      duration: 2.0
      profile: trapezoid
  - {type: frame, name: upright, frame: base_link, track: [rx, ry], weight: 10.0}
  - {type: com, name: com_height, axes: [z], weight: 1.0}
  - {type: posture, name: posture, weight: 0.01}
limits:
  - type: com_support
    frames:
      left_sole_link: [[0.105, 0.065, 0.0], [0.105, -0.065, 0.0], [-0.105, -0.065, 0.0], [-0.105, 0.065, 0.0]]
      right_sole_link: [[0.105, 0.065, 0.0], [0.105, -0.065, 0.0], [-0.105, -0.065, 0.0], [-0.105, 0.065, 0.0]]
    margin: 0.02
measure:
  kind: torque
  weights: normalized
  joints: [arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint,
           arm_right_5_joint, arm_right_6_joint, arm_right_7_joint]
controller:
  level: acceleration
  type: qp
  gain: 1.0
  solver: daqp
  base_velocity_limit: {linear: 1.0, angular: 2.0}
plant: {type: mujoco, actuation: torque, timestep: 0.001}
tolerance: 0.01
