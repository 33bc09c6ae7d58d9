name: fig56_10k
description: >-
  fig56 at ten thousand runs: the planar three-link arm on the paths of Figs. 5 and 6, each joint
  failing free-swinging at 976 times 10 ms apart along the 10 s path (0.125 ... 9.875 s), the other
  joints held, undamped, in MuJoCo; the fault-tolerant QP against minimum norm. 2 configs x 2
  controllers x 3 joints x 976 times = 11,712 runs. The swing of an undamped joint held still is
  periodic: periodic_stop ends each run after one full period, its peak known (end_reason
  periodic; the settled fields empty).
configs: [fig5, fig6]
vary:
  controller.type: [qp, minimum_norm]
failures:
  joints: [q1, q2, q3]
  times: {from: 0.125, to: 9.875, count: 976}
  responses: [hold]
  mode: free_swinging
  damping: 0.0
  periodic_stop: true
plant: {type: mujoco}
