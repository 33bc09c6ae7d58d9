name: talos_reach
description: >-
  Whole-body reach on PAL Robotics' Talos from example-robot-data (needs the robots extra: pip
  install 'ftqp[robots]'; talos_reduced.urdf, floating base, nq = 39, nv = 38): both soles held in
  6D contact, the right hand (wrist_right_ft_tool_link) follows a 0.167 m line forward, outward
  and up in 2 s, the CoM ground projection stays 2 cm inside the soles' support polygon, a soft
  task keeps the base upright (roll, pitch), a soft posture task keeps the rest of the body near
  the half-sitting start, and the torque-based fault measure of the right arm
  (arm_right_1..7_joint, normalised weights on that subset) is minimised as a cost term. Compare
  with controller.type: minimum_norm (the same QP without the fault term).
# fusestatic: false keeps the links on fixed joints (left_sole_link, right_sole_link,
# wrist_right_ft_tool_link) as bodies, to hold and follow; the URDF's inertias load as they are.
robot:
  path: example-robot-data:talos_reduced
  base: floating
  compiler: {fusestatic: false}
dt: 0.005
# Half-sitting (example-robot-data's srdf/talos.srdf, group_state half_sitting) with the ankle
# rolls leg_*_6_joint at 0 instead of -0.001708 rad, so that both soles are flat (level to 1e-16),
# and the base at z = 1.01927218 m instead of 1.01927 m, so that they stand on z = 0 (to 1e-9 m).
# Coordinates not named keep the model's reference (qpos0: 0, the base quaternion identity).
initial:
  q:
    floating_base_z: 1.01927218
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
  - {type: contact, name: left_foot, frame: left_sole_link}
  - {type: contact, name: right_foot, frame: right_sole_link}
  - type: frame
    name: right_hand
    hard: true
    frame: wrist_right_ft_tool_link
    track: position
    path:
      type: line
      start: [0.09907985, -0.42682719, 0.80829578]
      end: [0.21907985, -0.48682719, 0.90829578]
      duration: 2.0
  # keeps the base level (roll and pitch about world axes): without it the fault term leans the
  # whole body, turning gravity away from the arm (20° on the humanoid, 10° on Talos, after 2 s)
  - {type: frame, name: upright, frame: base_link, track: [rx, ry], weight: 10.0}
  - {type: posture, name: posture, weight: 0.01}
limits:
  # the corners of each sole in its own frame: the collision box of leg_*_6_link in
  # talos_reduced_box.urdf, 0.21 m x 0.13 m, centred under the ankle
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
  type: qp
  cost: gradient
  gain: 1.0
  solver: daqp
  feedback_gain: 10.0
  base_velocity_limit: {linear: 1.0, angular: 2.0}
tolerance: 0.01
