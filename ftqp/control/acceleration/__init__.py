"""The acceleration-level whole-body QP (issue 14 §1): v̇, contact forces and torques per step.

One module per job: :mod:`.params` (settings), :mod:`.dynamics` (M, h, J̇v terms), :mod:`.contacts`
(contact points, friction pyramids), :mod:`.actuation` (actuated dofs, torque limits, τ → ctrl),
:mod:`.bounds` (joint and base limits on v̇), :mod:`.fault` (the fault measure as a cost),
:mod:`.priorities` (scaling and stuck steps), :mod:`.controller` (the QP and the step). The
formulation is ``docs/math.md`` § "Acceleration level".
"""

from ftqp.control.acceleration.actuation import Actuation
from ftqp.control.acceleration.controller import AccelerationController, AccelerationStepInfo
from ftqp.control.acceleration.params import AccelerationParams

__all__ = ["AccelerationController", "AccelerationParams", "AccelerationStepInfo", "Actuation"]
