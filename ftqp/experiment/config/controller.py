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

    linear: float = Field(gt=0.0)
    angular: float = Field(gt=0.0)

    @field_validator("linear", "angular")
    @classmethod
    def _finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError("must be a finite number > 0 (leave base_velocity_limit out for no limit)")
        return v


class ControllerSpec(Strict):
    """The control step: ``qp`` (the fault measure as the cost, ``math.md`` §5), ``minimum_norm``
    (the same QP without it) or ``gradient_projection`` (the paper's baseline: one hard frame task,
    no inequality limits)."""

    type: Literal["qp", "gradient_projection", "minimum_norm"] = "qp"
    cost: Literal["gradient", "gauss_newton", "none"] = "gradient"
    gain: float = Field(default=1.0, ge=0.0)
    solver: str | None = Field(default=None, description="QP solver (type qp); default: ftqp's choice")
    rate_cap: float | Literal["none"] | None = Field(
        default=None,
        description="rad/s (m/s), every joint; null: the model's velocity limits; none: no caps",
    )
    feedback_gain: float = Field(default=10.0, ge=0.0, description="1/s")
    objective: Literal["minimize", "maximize"] = "minimize"
    #: floating-base robots: {linear: m/s, angular: rad/s}, base frame
    base_velocity_limit: BaseVelocitySpec | None = None

    _finite = finite_validator("gain", "feedback_gain", message="must be a finite number >= 0")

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


__all__ = ["BaseVelocitySpec", "ControllerSpec", "installed_solvers"]
