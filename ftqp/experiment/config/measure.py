"""``measure:`` of a run config: the criterion f = Σ scale·kᵀWk (paper eq. 2) as one term or a list."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from ftqp.schema import Strict, finite_validator


class MeasureSpec(Strict):
    """One term scale·kᵀWk of the criterion; ``weights`` as :func:`ftqp.measures.weights.weights_matrix`
    (``normalized`` (46), ``identity``, a diagonal or a matrix)."""

    #: the fault measure k: ``torque`` (g, eqs 8, 12), ``acceleration`` (a, eq 22) or ``swing`` (θ̂, eqs 38,
    #: 39)
    kind: Literal["torque", "acceleration", "swing"]
    #: W: ``normalized`` (eq 46), ``identity``, a diagonal (list) or a matrix (lists); ``{focus: [joints]}``
    #: (eq 47)
    weights: Any = "normalized"
    #: factor of this term in the criterion
    scale: float = Field(default=1.0, ge=0.0)
    #: hinge/slide joints measured (default: all of them)
    joints: list[str] | None = None

    _scale = finite_validator("scale", message="scale must be a finite number >= 0")


__all__ = ["MeasureSpec"]
