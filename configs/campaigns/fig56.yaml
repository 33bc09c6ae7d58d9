name: fig56
description: >-
  Figs. 5 and 6 as failure experiments: the planar three-link arm on the horizontal line of Figs. 5
  (torque measure) and 6 (joint-two swing measure), each joint failing free-swinging at 40 times
  along the 10 s path, the other joints held (hold), in MuJoCo; the fault-tolerant QP against
  minimum norm. 2 configs x 2 controllers x 3 joints x 40 times = 480 runs. The times are those of
  ftqp failure-sweep --times 40: t_k = (k + 1/2) T / 40.
configs: [fig5, fig6]
vary:
  controller.type: [qp, minimum_norm]
failures:
  joints: [q1, q2, q3]
  times: {from: 0.125, to: 9.875, count: 40}
  responses: [hold]
  mode: free_swinging
  damping: 0.0
plant: {type: mujoco}
