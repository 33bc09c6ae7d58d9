name: fig11_max
description: >-
  Figs. 11 and 12: K-1207i on the path of Fig. 9 (pose (48) to (49), trapezoidal profile, T = 13 s),
  tracking the full pose while maximising the joint-two gravity torque squared under the joint
  limits, W_g with a single 1 at (2, 2). The start is a local maximum of the joint-two torque
  over the self-motion at (48), see `initial` below.
paper: >-
  "The arm tracking a local maximum - under joint-limit constraints - of the joint-two
  gravitational torque squared is shown in Fig. 11, and the resulting measured torque for a 13 s
  trajectory time is shown in Fig. 12 ... This torque magnitude is much higher than for the
  trajectories of Fig. 10, showing the benefit of the technique for a real system." Our torques
  are MuJoCo inverse dynamics on an approximate mass model, not measurements.
robot: robots/k1207i.yaml
task: ../tasks/k1207i_line_T13.yaml
dt: 0.01
# q(0): the paper's start configuration is not stated. The self-motion at (48) (17 branches traced
# through 50 seeded IK solutions) has 17 interior local maxima of |g2|, from 127 N m down. The five
# largest (127, 105, 98, 80, 72 N m) all lie near joint limits: ascending from them pins two joints
# on their limits and the pose becomes untrackable (180-720 steps with s < 1). This is the largest
# from which the whole path is tracked (0 infeasible steps): |g2| = 71.2 N m at (48), rad.
initial: {q: [-0.4612401319, 0.6919189211, 2.4316509170, -1.3464302810, -1.0000913179, 1.2087856072, -1.8978379047]}
measure: {kind: torque, weights: {focus: [s2]}}
# gain 1e-4 (f = g2^2 up to 4.3e4 N^2 m^2): a slow ascent that keeps the joint rates below 0.3 rad/s.
# rate_cap: none - the paper's figure is uncapped (absent or null would cap at the model's velocity limits).
controller: {type: qp, cost: gradient, gain: 1.0e-4, solver: daqp, rate_cap: none, feedback_gain: 10.0, objective: maximize}
plots: {torque_joint: s2}
