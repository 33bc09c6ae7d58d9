name: dual_arm_carry
description: >-
  Bimanual carry on the fixed-torso dual arm (14 hinges): both palm points, 0.197 m apart, are
  hard tasks that move together 0.10 m to the left and 0.08 m up in 4 s (a carried box), with a
  trapezoidal profile, while the torque-based fault measure of both arms (all 14 joints,
  normalised weights on a seeded sample) is minimised as a cost term. Compare with controller.type: minimum_norm.
robot: robots/dual_arm.xml
dt: 0.01
initial: {keyframe: ready}
tasks:
  - type: frame
    name: left_hand
    hard: true
    frame: left_hand
    track: position
    path:
      type: line
      start: [0.31798862826814644, 0.09844657492505919, 0.8836610209028531]
      end: [0.31798862826814644, 0.19844657492505919, 0.9636610209028531]
      duration: 4.0
      profile: trapezoid
  - type: frame
    name: right_hand
    hard: true
    frame: right_hand
    track: position
    path:
      type: line
      start: [0.31798862826814644, -0.09844657492505919, 0.8836610209028531]
      end: [0.31798862826814644, 0.00155342507494081, 0.9636610209028531]
      duration: 4.0
      profile: trapezoid
measure:
  kind: torque
  weights: normalized  # on the listed joints: diag(1/max|g_i|^2), maxima over a seeded sample
  joints: [left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint, left_elbow_joint,
           left_wrist_yaw_joint, left_wrist_pitch_joint, left_wrist_roll_joint,
           right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint,
           right_wrist_yaw_joint, right_wrist_pitch_joint, right_wrist_roll_joint]
controller: {type: qp, cost: gradient, gain: 5.0, solver: daqp, feedback_gain: 10.0}
tolerance: 0.01
