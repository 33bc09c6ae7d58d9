name: humanoid_stand
description: >-
  The meshless humanoid (floating base, nq = 35, nv = 34) stands 10 s in MuJoCo with the
  acceleration-level whole-body QP (accelerations, contact forces, torques recovered) on the
  torque plant: both soles in 6D contact (the four corners of each foot's collision box, μ from
  the box, normal force >= 1 N), the CoM held where it starts (soft), a posture task (soft). The
  controller runs at the physics rate (dt = plant.timestep = 1 ms). Nothing else moves: the base
  drift, the soles' slip and lift-off, the contact forces and the torques show how still it stands.
robot: {path: robots/humanoid.xml, base: floating}
horizon: 10.0
initial: {keyframe: stand}
tasks:
  - {type: contact, name: left_foot, frame: left_foot}
  - {type: contact, name: right_foot, frame: right_foot}
  - {type: com, name: com, axes: [x, y, z], weight: 10.0}
  - {type: posture, name: posture, weight: 1.0}
# the fault measure of the right arm (the legs carry the load through their contacts: their measures
# do not apply); standing still, it only weights the arm's posture
measure:
  kind: torque
  weights: normalized
  joints: [right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint,
           right_wrist_yaw_joint, right_wrist_pitch_joint, right_wrist_roll_joint]
# minimum_norm: standing still, the fault term would move the arm towards its minimum of f and
# the base with it (4 mm in 0.2 s with type: qp); humanoid_reach_physics has the fault term
controller: {level: acceleration, type: minimum_norm, solver: daqp}
plant: {type: mujoco, actuation: torque, timestep: 0.001}
tolerance: 0.01
