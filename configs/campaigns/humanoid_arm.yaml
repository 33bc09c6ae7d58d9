name: humanoid_arm
description: >-
  Humanoid arm failures in physics (issue 15 §3): the meshless humanoid's right-arm joints each
  failing free-swinging (2 N m s/rad of damping, known at once, response continue) at 20 times
  along humanoid_reach_physics's 2.5 s (the 2 s reach and its 0.5 s hold), at the acceleration
  level on the torque plant; the QP with the fault term against minimum norm, each failure's
  window 1 s. 7 joints x 20 times x 2 controllers = 280 runs. The store's fell, min_com_margin_after,
  max_slip_after and peak_torque_fraction_after columns say what each failure cost a robot on its feet.
configs: [humanoid_reach_physics]
vary:
  controller.type: [qp, minimum_norm]
  settle_timeout: [1.0]
failures:
  joints: [right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint,
           right_wrist_yaw_joint, right_wrist_pitch_joint, right_wrist_roll_joint]
  times: {from: 0.1, to: 2.38, count: 20}
  responses: [continue]
  mode: free_swinging
  damping: 2.0
plant: {type: mujoco, actuation: torque, timestep: 0.001}
