"""``controller:`` of a run config: the control step (``math.md`` §5) and its solver."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator

from ftqp.schema import Strict, finite_validator


def installed_solvers() -> list[str]:
    """QP solvers ftqp can use here (ftqp's own registry)."""
    from ftqp.solvers import available_solvers

    return list(available_solvers())


class BaseVelocitySpec(Strict):
    """``base_velocity_limit: {linear: m/s, angular: rad/s}`` in the base frame (a box on u)."""

    #: m/s, bound on each linear component of the base velocity (base frame)
    linear: float = Field(gt=0.0)
    #: rad/s, bound on each angular component
    angular: float = Field(gt=0.0)

    @field_validator("linear", "angular")
    @classmethod
    def _finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError("must be a finite number > 0 (leave base_velocity_limit out for no limit)")
        return v


#: fields of the acceleration level only (:class:`ftqp.control.acceleration.AccelerationParams`)
ACCELERATION_ONLY = (
    "kp", "kd", "contact_gain", "reg_acceleration", "reg_force", "fault_kp", "fault_kd", "lock_time",
    "relax_weight", "contact_relax_weight", "limit_omega", "limit_margin", "com_limit_omega", "fault_after_failure",
)  # fmt: skip
#: fields of the velocity level only (given at the acceleration level they are refused)
VELOCITY_ONLY = ("cost", "feedback_gain", "rate_cap")


class ControllerSpec(Strict):
    """The control step: ``qp`` (the fault measure as the cost, ``math.md`` §5), ``minimum_norm``
    (the same QP without it) or ``gradient_projection`` (the paper's baseline: one hard frame task,
    no inequality limits).

    ``level``: ``velocity`` (the default: a QP in joint rates) or ``acceleration`` (a QP in
    accelerations and contact forces, torques recovered: :mod:`ftqp.control.acceleration`, on the
    torque plant). The fields in :data:`ACCELERATION_ONLY` belong to the acceleration level (None:
    :class:`~ftqp.control.acceleration.AccelerationParams`' default), those in
    :data:`VELOCITY_ONLY` to the velocity level; either given at the other level is refused
    (:func:`ftqp.experiment.config.run.check_level`)."""

    #: ``qp`` (fault measure as the cost), ``minimum_norm`` (the same QP without it) or
    #: ``gradient_projection`` (the paper's baseline)
    type: Literal["qp", "gradient_projection", "minimum_norm"] = "qp"
    #: velocity level: the fault term, ``gradient`` (H = 1, c = k∇f), ``gauss_newton`` (H = k dt²DkᵀWDk + λ1)
    #: or ``none``
    cost: Literal["gradient", "gauss_newton", "none"] = "gradient"
    #: ``velocity`` (a QP in joint rates) or ``acceleration`` (accelerations, contact forces and torques, on
    #: the torque plant)
    level: Literal["velocity", "acceleration"] = "velocity"
    #: k, the weight of the fault term
    gain: float = Field(default=1.0, ge=0.0)
    solver: str | None = Field(default=None, description="QP solver (type qp); default: ftqp's choice")
    rate_cap: float | Literal["none"] | None = Field(
        default=None,
        description="rad/s (m/s), every joint; null: the model's velocity limits; none: no caps",
    )
    feedback_gain: float = Field(default=10.0, ge=0.0, description="1/s")
    #: ``maximize`` flips the fault term's sign (the paper's Figs 11–12)
    objective: Literal["minimize", "maximize"] = "minimize"
    #: floating-base robots: {linear: m/s, angular: rad/s}, base frame
    base_velocity_limit: BaseVelocitySpec | None = None
    #: acceleration level: default task gains K_p (1/s²) and K_d (1/s; None: 2√K_p)
    kp: float | None = Field(default=None, ge=0.0)
    #: acceleration level: default task gain K_d (1/s; None: 2√K_p)
    kd: float | None = Field(default=None, ge=0.0)
    #: acceleration level: contact drift gain K_c (1/s)
    contact_gain: float | None = Field(default=None, ge=0.0)
    #: acceleration level: regularisation weights of ‖v̇‖² and ‖λ‖² (> 0)
    reg_acceleration: float | None = Field(default=None, gt=0.0)
    #: acceleration level: regularisation weight of ‖λ‖² (1/N², > 0)
    reg_force: float | None = Field(default=None, gt=0.0)
    #: acceleration level: gains of the fault term's PD reference (1/s², 1/s)
    fault_kp: float | None = Field(default=None, ge=0.0)
    #: acceleration level: K_d of the fault term's PD reference (1/s; None: 2√fault_kp)
    fault_kd: float | None = Field(default=None, ge=0.0)
    #: acceleration level: time constant of a locked joint's hold (s; None: dt)
    lock_time: float | None = Field(default=None, gt=0.0)
    #: acceleration level: weight of the hard non-contact tasks when even s = 0 is infeasible
    relax_weight: float | None = Field(default=None, ge=0.0)
    #: acceleration level: weight of the contacts' and braked joints' rows at the last stage, when even
    #: the contacts and limits admit no step
    contact_relax_weight: float | None = Field(default=None, ge=0.0)
    #: acceleration level: keep the fault term after a failure is known (default false: from the
    #: detection on, the QP is minimum norm; see AccelerationParams.fault_after_failure)
    fault_after_failure: bool | None = None
    #: acceleration level: ω (1/s) of the critically damped approach to a joint limit
    limit_omega: float | None = Field(default=None, ge=0.0, description="1/s")
    #: acceleration level: δ inside each joint limit the approach aims at (default 1e-3: MuJoCo's
    #: soft contacts move stance-leg joints ~1e-5 from the QP's step, so a joint resting exactly at
    #: its limit would pass it in the physics)
    limit_margin: float | None = Field(default=None, ge=0.0, description="rad (m for a slide joint)")
    #: acceleration level: ω (1/s) of the approach to the CoM support's edge
    com_limit_omega: float | None = Field(default=None, ge=0.0, description="1/s")

    _finite = finite_validator("gain", "feedback_gain", *ACCELERATION_ONLY, message="must be a finite number >= 0")

    @field_validator("rate_cap")
    @classmethod
    def _rate_cap(cls, v: float | str | None) -> float | str | None:
        if isinstance(v, float) and not (math.isfinite(v) and v > 0):
            raise ValueError(
                f"rate_cap must be a number > 0 (rad/s), null (the model's velocity limits) or none (no caps), got {v}"
            )
        return v

    @field_validator("solver")
    @classmethod
    def _solver(cls, v: str | None) -> str | None:
        if v is None:
            return v
        installed = installed_solvers()
        if v not in installed:
            raise ValueError(f"solver '{v}' is not installed or unknown; allowed (installed): {', '.join(installed)}")
        return v


__all__ = ["ACCELERATION_ONLY", "VELOCITY_ONLY", "BaseVelocitySpec", "ControllerSpec", "installed_solvers"]
