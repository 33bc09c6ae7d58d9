"""The acceleration-level whole-body QP (issue 14 §1): v̇, contact forces and torques per step.

One module per job: :mod:`.params` (settings), :mod:`.dynamics` (M, h, J̇v terms), :mod:`.contacts`
(contact points, friction pyramids), :mod:`.actuation` (actuated dofs, torque limits, τ → ctrl),
:mod:`.bounds` (joint and base limits on v̇), :mod:`.fault` (the fault measure as a cost),
:mod:`.priorities` (scaling and stuck steps), :mod:`.controller` (the QP and the step). The
formulation is ``docs/math.md`` § "Acceleration level".

Wiring (what a run does; :class:`ftqp.sim.torque_plant.TorquePlant` is the plant)::

    robot = ftqp.load_robot("configs/robots/humanoid.xml")
    tasks = [ContactTask("left_foot", "left_foot"), ContactTask("right_foot", "right_foot"),
             ComTask("com", axes=("x", "y", "z"), weight=10.0), PostureTask("posture", weight=1.0)]
    ctl = AccelerationController(robot, tasks, measures, AccelerationParams(dt=0.001), limits)
    ctl.reset(q0)                                   # targets that default to the start
    plant = TorquePlant(robot, contacts=ctl.points, timestep=0.001)   # floor, sole geometry, stiff contacts
    plant.reset(q0)
    plant.advance(ctl, duration, callback)          # per physics step: mj_step1 → ctl.step → mj_step2
    # ctl.info after each step: s, f, relaxed, stuck, errors, vdot, forces (P × 3), tau, dynamics_residual
    plant.fail("right_elbow_joint", "free_swinging", damping=0.0)      # the onset: τ_i = 0 in the plant
    ctl.fail_joint("right_elbow_joint", "free_swinging", damping=0.0)  # after the detection delay
"""

from ftqp.control.acceleration.actuation import Actuation
from ftqp.control.acceleration.controller import AccelerationController, AccelerationStepInfo
from ftqp.control.acceleration.params import AccelerationParams

__all__ = ["AccelerationController", "AccelerationParams", "AccelerationStepInfo", "Actuation"]
