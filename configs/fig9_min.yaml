name: fig9_min
description: >-
  Figs. 9 and 10 (T = 13 s): K-1207i from hand pose (48) to (49) (0.6 m along -y, orientation
  held, trapezoidal profile 20%/20%), tracking the full pose while minimising the joint-two
  gravity torque squared, W_g with a single 1 at (2, 2).
paper: >-
  "The minimization procedure here has a clear physical interpretation: it aligns the second
  joint with the gravitational field. With this, the model has no joint-two gravitational torque
  regardless of the configuration of the outboard links over the entire trajectory." Fig. 10:
  the measured joint-two torque for T = 13, 6.5 and 3.25 s; with joint two aligned with gravity
  the dynamic torques dominate (larger for T = 3.25 s than for 13 s), yet the total joint-two
  torque stays far below what it could be (compare Fig. 12). Our torques are MuJoCo inverse
  dynamics of the executed motion on an approximate mass model (configs/robots/k1207i.yaml), not
  measurements.
robot: robots/k1207i.yaml
task: ../tasks/k1207i_line_T13.yaml
dt: 0.01
# q(0): the configuration at (48) with joint 1 at -90 deg, i.e. joint 2's axis vertical (the
# mechanism the paper describes for Fig. 9; joint-two gravity torque identically zero there), the
# other six joints solved by Newton on the pose (error 6e-16). `search: best` would instead pick the
# sampled self-motion point of least |g2| (1e-7 N m^2 at q1 = -9 deg: zero by a different, planar
# balance of the outboard links, not by alignment). rad:
initial: {q: [-1.5707963268, 1.9365352117, 2.3783842962, 1.6177348764, -1.6156500652, 0.8086410239, -0.3008265798]}
measure: {kind: torque, weights: {focus: [s2]}}
# gain 0.1 (f = g2^2 in N^2 m^2): keeps joint 2 vertical along the path (gain 1e-3 lets |g2| drift to
# 3.9 N m).
# rate_cap: none - the paper's figure is uncapped (absent or null would cap at the model's velocity limits).
controller: {type: qp, cost: gradient, gain: 0.1, solver: daqp, rate_cap: none, feedback_gain: 10.0, objective: minimize}
plots: {torque_joint: s2}
