"""``robot:`` and ``initial:`` of a run config: which model, loaded how, and where it starts."""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from ftqp.schema import Strict


class RobotSpec(Strict):
    """``robot: {path: ..., compiler: {...}, base: fixed}``: a robot file with load options (see
    :func:`ftqp.model.robot.load_robot`); the plain string form ``robot: path`` means ``{path: path}``."""

    #: the robot file (DH YAML, MJCF .xml or URDF .urdf; relative to the config) or a shipped name
    path: str
    #: URDF only: MuJoCo <compiler> options, e.g. {balanceinertia: true, boundmass: 1e-4}
    compiler: dict[str, Any] | None = None
    #: fixed: weld the root to the world (needed for a URDF that describes a floating-base robot)
    base: Literal["fixed", "floating"] | None = None

    @field_validator("compiler")
    @classmethod
    def _compiler(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        from ftqp.model.urdf import urdf_compiler

        urdf_compiler(v)  # a CompilerOptionError (a ValueError) names the option and what is allowed
        return v


class InitialSpec(Strict):
    """Start configuration: given (``q``), a keyframe of the model, or searched over the
    self-motion at the start pose (``search``: the paper's single-task setting only)."""

    #: nq numbers (MuJoCo's qpos layout), or a mapping by coordinate name (``Robot.qpos_names``:
    #: joint names, ``floating_base_x`` … ``_qz``) whose missing entries keep the model's reference
    #: configuration (qpos0: hinges at 0, the floating base where the root stands in the file);
    #: the named form suits a URDF, which has no keyframe (configs/talos_reach.yaml)
    q: list[float] | dict[str, float] | None = None
    #: ``best`` or ``worst``: the configuration of least (most) criterion on the self-motion at the start pose
    search: Literal["best", "worst"] | None = None
    #: a keyframe of the MJCF model: ``initial: {keyframe: stand}``
    keyframe: str | None = None
    #: seeded IK starts at the start pose; with one degree of redundancy the self-motion is then
    #: traced through every distinct solution (each branch once), else the solutions are used
    samples: int = Field(default=50, ge=1)
    #: rad (m): searched candidates must lie at least this far inside every joint limit (a
    #: maximum of f on a self-motion cut by a limit sits on the limit, where tracking it pins
    #: the joint)
    margin: float = Field(default=0.0, ge=0.0)

    @model_validator(mode="after")
    def _one(self) -> InitialSpec:
        if sum(x is not None for x in (self.q, self.search, self.keyframe)) != 1:
            raise ValueError("give exactly one of `q: [...]`, `search: best | worst` or `keyframe: NAME`")
        values = self.q.values() if isinstance(self.q, dict) else self.q
        if self.q is not None and not all(math.isfinite(v) for v in values):
            raise ValueError("q must be finite numbers")
        if isinstance(self.q, dict) and not self.q:
            raise ValueError("q by name needs at least one coordinate (NAME: value)")
        if not math.isfinite(self.margin):
            raise ValueError("margin must be a finite number >= 0 (rad or m)")
        return self


__all__ = ["InitialSpec", "RobotSpec"]
