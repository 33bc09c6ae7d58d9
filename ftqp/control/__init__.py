"""The control step: tasks, limits, the step QP, infeasible-step scaling and the controllers."""
