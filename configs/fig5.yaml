name: fig5
description: >-
  Fig. 5: planar three-link arm follows a horizontal line from right to left while minimising
  the torque-based susceptibility to a free-swinging failure of any joint, W_g of eq (46).
paper: >-
  "The worst-case criterion function over the path is 38% of the global maximum." Solutions
  over the right half of the path are better than over the left half (a local, not global,
  minimum is tracked). Path not stated in the paper; ours: y = -1.9, x from 2 to -2 in 10 s at
  constant speed (tasks/horizontal_line.yaml).
robot: robots/planar3.yaml
task: ../tasks/horizontal_line.yaml
dt: 0.01
initial: {search: best}
measure: {kind: torque, weights: normalized}
# gain 1: the torque criterion is O(10) (global max 72.2 with W of (46)); gain 0.3 gives a worst
# value of 43%, gain 3 gives 38% with 9 rad/s joint-rate peaks.
# rate_cap: none - the paper's figure is uncapped (absent or null would cap at the model's velocity limits).
controller: {type: qp, cost: gradient, gain: 1.0, solver: daqp, rate_cap: none, feedback_gain: 10.0, objective: minimize}
