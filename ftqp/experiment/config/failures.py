"""``failures:`` of a run config: joints that fail while the robot works (what happens then is
:mod:`ftqp.experiment.loop.failures`)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator

from ftqp.errors import InputError
from ftqp.schema import Strict, finite_validator

#: failure modes and responses
MODES = ("free_swinging", "locked")
RESPONSES = ("hold", "brake_then_continue", "continue")


class FailureSpec(Strict):
    """One joint failure of a run."""

    #: the joint that fails (a hinge or slide joint name)
    joint: str
    #: time of the failure (the onset, rounded to the plant's timestep)
    at: float = Field(ge=0.0, description="s")
    #: ``free_swinging`` (the joint loses its servo and swings, with ``damping``) or ``locked`` (it stops)
    mode: Literal["free_swinging", "locked"] = "free_swinging"
    damping: float = Field(default=0.0, ge=0.0, description="N m s/rad on the failed joint after the failure")
    detect_delay: float = Field(default=0.0, ge=0.0, description="s before the controller knows")
    #: from the detection (``at + detect_delay``) on: ``hold`` (every other joint held where it is),
    #: ``brake_then_continue`` (the failed joint braked, the controller goes on without it) or
    #: ``continue`` (the controller goes on while it swings); :mod:`ftqp.experiment.loop.failures`
    response: Literal["hold", "brake_then_continue", "continue"] = "hold"

    _finite = finite_validator("at", "damping", "detect_delay", message="must be a finite number")

    @field_validator("damping")
    @classmethod
    def _damping(cls, v: float, info) -> float:
        return check_damping(info.data.get("mode"), v)


#: why a locked failure takes no damping (shared with the campaign schema and sweeps)
LOCKED_DAMPING = (
    "damping is the viscous friction left on a free_swinging joint; a locked joint does not move, so damping "
    "would be ignored: allowed with mode locked: damping 0 (or leave it out), or mode free_swinging"
)


def check_damping(mode: str | None, damping: float) -> float:
    """`damping`, or a ValueError when it is given (> 0) to a ``locked`` failure, where it means nothing."""
    if mode == "locked" and damping > 0:
        raise ValueError(f"got {damping:g} with mode locked; {LOCKED_DAMPING}")
    return damping


def parse_fail(text: str) -> tuple[str, float]:
    """``JOINT@TIME`` (the CLI's ``--fail q2@4.25``) -> (joint, time); an InputError otherwise."""
    joint, sep, at = str(text).rpartition("@")
    try:
        t = float(at)
    except ValueError:
        t = float("nan")
    if not sep or not joint or not (math.isfinite(t) and t >= 0.0):
        raise InputError(f"--fail takes JOINT@TIME (a joint name, a time >= 0 s), e.g. q2@4.25; got {text!r}")
    return joint, t


__all__ = ["LOCKED_DAMPING", "MODES", "RESPONSES", "FailureSpec", "check_damping", "parse_fail"]
