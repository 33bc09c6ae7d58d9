name: humanoid_reach
description: >-
  Whole-body reach on the meshless humanoid (floating base, nq = 35, nv = 34): both feet held in
  6D contact, the right hand follows a 0.21 m line forward, outward and up in 2 s, the CoM ground
  projection stays 2 cm inside the feet's support polygon, a soft task keeps the base upright
  (roll, pitch), a soft posture task keeps the rest of the body near the stand keyframe, and the
  torque-based fault measure of the right arm (7 joints, normalised weights on that subset) is
  minimised as a cost term. Compare with controller.type: minimum_norm (the same QP without the
  fault term).
robot: {path: robots/humanoid.xml, base: floating}
dt: 0.005
initial: {keyframe: stand}
tasks:
  - {type: contact, name: left_foot, frame: left_foot}
  - {type: contact, name: right_foot, frame: right_foot}
  - type: frame
    name: right_hand
    hard: true
    frame: right_hand
    track: position
    path:
      type: line
      start: [0.32500764, -0.1680579, 0.89474555]
      end: [0.47500764, -0.2680579, 0.99474555]
      duration: 2.0
  # keeps the base level (roll and pitch about world axes): without it the fault term leans the
  # whole body, turning gravity away from the arm (20° on the humanoid, 10° on Talos, after 2 s)
  - {type: frame, name: upright, frame: pelvis, track: [rx, ry], weight: 10.0}
  - {type: posture, name: posture, weight: 0.01}
limits:
  - type: com_support
    sites: [left_foot_c0, left_foot_c1, left_foot_c2, left_foot_c3,
            right_foot_c0, right_foot_c1, right_foot_c2, right_foot_c3]
    margin: 0.02
measure:
  kind: torque
  weights: normalized
  joints: [right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint,
           right_wrist_yaw_joint, right_wrist_pitch_joint, right_wrist_roll_joint]
controller:
  type: qp
  cost: gradient
  gain: 1.0
  solver: daqp
  feedback_gain: 10.0
  base_velocity_limit: {linear: 1.0, angular: 2.0}
tolerance: 0.01
