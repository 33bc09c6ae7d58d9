name: fig6_minimum_norm
description: >-
  The Fig. 6 path and measure under minimum norm (the pseudoinverse step, no fault term): the baseline the fault-
  tolerant QP is compared with (README: failures in physics). Same robot, path, start and gains as fig6.
paper: >-
  "The cost-function was zero over most of the trajectory ... the worst-case criterion function
  value is 2.1% of its global maximum." The joint-rate norm shows spikes at two points along the
  path (algorithmic singularities) for the 10 s constant-velocity trajectory. Path not stated in
  the paper; ours: y = -1.9, x from 2 to -2 in 10 s (tasks/horizontal_line.yaml).
robot: robots/planar3.yaml
task: ../tasks/horizontal_line.yaml
dt: 0.01
initial: {search: best}
measure: {kind: swing, weights: {focus: [q2]}}
# gain 30: the swing criterion is O(0.1) (global max pi^2); at gain 1 the null-space descent is too
# slow to follow the minimum (worst 9.2%, mean 4.3%); from gain 10 on the worst value is the 1.8% of
# the start pose, the least on its self-motion.
# rate_cap: none - the paper's figure is uncapped (absent or null would cap at the model's velocity limits).
controller: {type: minimum_norm, cost: gradient, gain: 30.0, solver: daqp, rate_cap: none, feedback_gain: 10.0, objective: minimize}
