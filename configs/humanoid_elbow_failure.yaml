name: humanoid_elbow_failure
description: >-
  humanoid_reach_physics with its right elbow failing free-swinging at 0.5 s into the reach
  (2 N m s/rad of damping, known at once): the controller takes the elbow out of its dynamics
  (τ = 0), follows the right hand as a weighted term from then on (its chain lost the joint) and
  drops the fault term; the run ends 1.5 s after the failure. Compare with controller.type:
  minimum_norm (python -m ftqp.bench.humanoid_failures runs the study around it).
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
settle_timeout: 1.5
failures:
  - {joint: right_elbow_joint, at: 0.5, mode: free_swinging, damping: 2.0, response: continue}
