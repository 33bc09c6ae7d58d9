"""``limits:`` of a run config: inequality rows of the QP (``com_support``)."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Discriminator, Field, Tag, field_validator, model_validator

from ftqp.schema import Strict

LIMIT_TYPE_NAMES = ("com_support",)

#: a point in a frame's coordinates, m
FramePoint = Annotated[list[float], Field(min_length=3, max_length=3)]


class ComSupportItem(Strict):
    """The support polygon of ``com_support``, exactly one of: ``sites`` (site names: their
    world positions), ``points`` (world [x, y] pairs) or ``frames`` (``{FRAME: [[x, y, z], ...]}``:
    points in the coordinates of a site or body, e.g. the corners of a sole on a URDF model, which
    has no sites); sites and frame points are placed at the start (the contacts then hold them)."""

    #: ``com_support``: the CoM's ground projection inside the support polygon
    type: Literal["com_support"]
    #: site names: their world positions at the start make the polygon
    sites: list[str] | None = None
    #: world [x, y] pairs, m
    points: list[list[float]] | None = None
    #: ``{FRAME: [[x, y, z], ...]}``: points in a site's or body's coordinates, m
    frames: dict[str, list[FramePoint]] | None = None
    #: m: the polygon shrunk by this much
    margin: float = Field(default=0.0, ge=0.0, description="m")
    #: the body whose subtree's CoM is kept inside (None: the whole robot)
    body: str | None = None

    @model_validator(mode="after")
    def _one(self):
        if sum(x is not None for x in (self.sites, self.points, self.frames)) != 1:
            raise ValueError(
                "give exactly one of sites (site names), points ([[x, y], ...], world) or frames "
                "({FRAME: [[x, y, z], ...]}, points in a site's or body's frame)"
            )
        if not math.isfinite(self.margin):
            raise ValueError("margin must be a finite number >= 0 (m)")
        if self.points is not None:
            bad = [k for k, p in enumerate(self.points) if len(p) != 2 or not all(math.isfinite(v) for v in p)]
            if bad:
                raise ValueError(
                    f"points.{bad[0]}: each point is [x, y], two finite numbers (m, world), got {self.points[bad[0]]}"
                )
        if self.frames is not None:
            if not self.frames:
                raise ValueError("frames needs at least one FRAME: [[x, y, z], ...]")
            for name, pts in self.frames.items():
                if not pts:
                    raise ValueError(f"frames.{name}: give at least one point [x, y, z]")
                if not all(math.isfinite(v) for p in pts for v in p):
                    raise ValueError(f"frames.{name}: the points must be finite numbers (m)")
        return self


class UnknownLimitItem(Strict):
    # only the type is wrong (or missing): the item's other keys are not reported as unknown
    model_config = ConfigDict(extra="ignore")
    type: Any = Field(default=None, validate_default=True)

    @field_validator("type")
    @classmethod
    def _bad(cls, v):
        if v is None:
            raise ValueError(f"a limit item needs a type; allowed: {', '.join(LIMIT_TYPE_NAMES)}")
        raise ValueError(f"unknown limit type {v!r}; allowed: {', '.join(LIMIT_TYPE_NAMES)}")


def _limit_tag(v: Any) -> str:
    t = v.get("type") if isinstance(v, dict) else getattr(v, "type", None)
    return "ComSupportItem" if t == "com_support" else "UnknownLimitItem"


# tagged by model name, so that an error's field reads limits.<i>.<key>
LimitItem = Annotated[
    Annotated[ComSupportItem, Tag("ComSupportItem")] | Annotated[UnknownLimitItem, Tag("UnknownLimitItem")],
    Discriminator(_limit_tag),
]

__all__ = ["LIMIT_TYPE_NAMES", "ComSupportItem", "LimitItem"]
