"""``plant:`` of a run config: what the controller's commands act on."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator

from ftqp.schema import Strict, finite_validator


class ServoSpec(Strict):
    """Servo gains of the mujoco plant (:class:`ftqp.sim.plants.MujocoPlant`): None (the default:
    50 Hz, damping ratio 1, scaled by each joint's inertia), a number or one per joint."""

    kp: float | list[float] | None = Field(default=None, description="N m/rad (N/m for slides)")
    kd: float | list[float] | None = Field(default=None, description="N m s/rad (N s/m)")

    @field_validator("kp", "kd")
    @classmethod
    def _gains(cls, v, info):
        values = [v] if isinstance(v, float | int) else v
        if v is not None and not all(math.isfinite(x) and x >= 0 for x in values):
            raise ValueError(
                f"{info.field_name} must be a finite number >= 0 or a list of them (one per joint), got {v}; "
                "leave it out for ftqp's gains (50 Hz, damping ratio 1)"
            )
        return v


class ContactSpec(Strict):
    """MuJoCo contact parameters of the torque plant (:class:`ftqp.sim.torque_plant.ContactSettings`):
    every field left out keeps ftqp's default (stiff: ``solref`` [0.004, 1], ``solimp``
    [0.95, 0.99, 0.001], pyramidal cone, ``condim`` 3); ``model`` for a field keeps the model's own."""

    #: friction cone of the plant's contacts: ``pyramidal``, ``elliptic`` or the model's
    cone: Literal["pyramidal", "elliptic", "model"] = "pyramidal"
    #: contact dimensionality (1, 3, 4, 6) or the model's
    condim: Literal[1, 3, 4, 6, "model"] = 3
    #: MuJoCo solref [timeconst, dampratio], or the model's
    solref: list[float] | Literal["model"] = Field(default_factory=lambda: [0.004, 1.0])
    #: MuJoCo solimp [dmin, dmax, width, (midpoint, power)], or the model's
    solimp: list[float] | Literal["model"] = Field(default_factory=lambda: [0.95, 0.99, 0.001])

    @field_validator("solref")
    @classmethod
    def _solref(cls, v):
        if v != "model" and (len(v) != 2 or not all(abs(x) < float("inf") for x in v)):
            raise ValueError(f"solref needs 2 finite numbers [timeconst, dampratio] (or model), got {v}")
        return v

    @field_validator("solimp")
    @classmethod
    def _solimp(cls, v):
        if v != "model" and (len(v) not in (3, 5) or not all(abs(x) < float("inf") for x in v)):
            raise ValueError(f"solimp needs 3 or 5 finite numbers [dmin, dmax, width, ...] (or model), got {v}")
        return v

    def settings(self):
        """The :class:`~ftqp.sim.torque_plant.ContactSettings` of this section."""
        from ftqp.sim.torque_plant import ContactSettings

        keep = lambda v: None if v == "model" else v  # noqa: E731
        return ContactSettings(
            cone=keep(self.cone),
            condim=keep(self.condim),
            solref=None if self.solref == "model" else tuple(self.solref),
            solimp=None if self.solimp == "model" else tuple(self.solimp),
        )


#: fields of the servo actuation only, and of the torque actuation only
SERVO_ONLY = ("servo", "joint_limits")
TORQUE_ONLY = ("contact", "fall_height")


class PlantSpec(Strict):
    """What the controller's commands act on: ``kinematic`` (q ← q + dt·q̇, the default of the
    velocity level) or ``mujoco`` (the robot's model stepped at ``timestep``).

    ``actuation`` (mujoco): ``servo`` (a PD servo plus bias compensation follows the velocity
    level's rates: :class:`ftqp.sim.plants.MujocoPlant`) or ``torque`` (the acceleration level's τ
    applied as joint torques, on a floor, with ``contact`` parameters:
    :class:`ftqp.sim.torque_plant.TorquePlant`); None: ``servo`` at ``controller.level: velocity``,
    ``torque`` at ``acceleration`` (whose plant type defaults to ``mujoco``). ``servo`` and
    ``joint_limits`` belong to the servo, ``contact`` and ``fall_height`` to the torque actuation."""

    #: ``kinematic`` (q ← q + dt·q̇) or ``mujoco`` (the model stepped in physics)
    type: Literal["kinematic", "mujoco"] = "kinematic"
    #: mujoco: ``servo`` (PD servo plus bias compensation) or ``torque`` (the acceleration level's τ); None:
    #: by controller.level
    actuation: Literal["servo", "torque"] | None = None
    timestep: float = Field(default=0.001, gt=0.0, description="s, physics step of the mujoco plant")
    servo: ServoSpec = Field(default_factory=ServoSpec)
    #: the model's joint limits in the physics (off by default: θ̂ (38–39) and the paper's
    #: measures know no limits, and the controller keeps the servoed joints inside them)
    joint_limits: bool = False
    contact: ContactSpec = Field(default_factory=ContactSpec)
    #: m: the torque plant's robot has fallen when its base drops more than this below its start
    fall_height: float = Field(default=0.25, gt=0.0)

    _finite = finite_validator("timestep", "fall_height", message="must be a finite number")

    @property
    def torque(self) -> bool:
        return self.type == "mujoco" and self.actuation == "torque"


__all__ = ["SERVO_ONLY", "TORQUE_ONLY", "ContactSpec", "PlantSpec", "ServoSpec"]
