name: humanoid_reach_physics
description: >-
  humanoid_reach in physics: the meshless humanoid stands on the floor of the torque plant (MuJoCo,
  1 ms, the acceleration-level QP at the physics rate: accelerations, contact forces, torques),
  both soles in 6D contact (the four corners of each foot box, μ from the box, normal force >= 1 N),
  and the right hand follows humanoid_reach's 0.21 m line (2 s, trapezoid: from rest and back to
  rest, hard, kp 100), then holds it 0.5 s. The base is kept upright (soft), the CoM height held
  (soft) and its ground projection 2 cm inside the sole corners' polygon, a light posture task,
  and the torque-based fault measure of the right arm (7 joints, normalised weights) is the QP's
  fault term. Compare with controller.type: minimum_norm (the same QP without it).
robot: {path: robots/humanoid.xml, base: floating}
horizon: 2.5
initial: {keyframe: stand}
tasks:
  - {type: contact, name: left_foot, frame: left_foot}
  - {type: contact, name: right_foot, frame: right_foot}
  - type: frame
    name: right_hand
    hard: true
    frame: right_hand
    track: position
    kp: 100.0
    path:
      type: line
      start: [0.32500764, -0.1680579, 0.89474555]
      end: [0.47500764, -0.2680579, 0.99474555]
      duration: 2.0
      profile: trapezoid
  - {type: frame, name: upright, frame: pelvis, track: [rx, ry], weight: 10.0}
  - {type: com, name: com_height, axes: [z], weight: 1.0}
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
controller: {level: acceleration, type: qp, gain: 1.0, solver: daqp}
plant: {type: mujoco, actuation: torque, timestep: 0.001}
tolerance: 0.01
