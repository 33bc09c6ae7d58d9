"""``plant:`` of a run config: what the controller's commands act on."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ftqp.schema import Strict, finite_validator


class ServoSpec(Strict):
    """Servo gains of the mujoco plant (:class:`ftqp.sim.plants.MujocoPlant`): None (the default:
    50 Hz, damping ratio 1, scaled by each joint's inertia), a number or one per joint."""

    kp: float | list[float] | None = Field(default=None, description="N m/rad (N/m for slides)")
    kd: float | list[float] | None = Field(default=None, description="N m s/rad (N s/m)")


class PlantSpec(Strict):
    """What the controller's rates act on: ``kinematic`` (q ← q + dt·q̇, the default) or
    ``mujoco`` (the robot's model stepped at ``timestep``, PD servo plus bias compensation)."""

    type: Literal["kinematic", "mujoco"] = "kinematic"
    timestep: float = Field(default=0.001, gt=0.0, description="s, physics step of the mujoco plant")
    servo: ServoSpec = Field(default_factory=ServoSpec)
    #: the model's joint limits in the physics (off by default: θ̂ (38–39) and the paper's
    #: measures know no limits, and the controller keeps the servoed joints inside them)
    joint_limits: bool = False

    _finite = finite_validator("timestep", message="must be a finite number")


__all__ = ["PlantSpec", "ServoSpec"]
