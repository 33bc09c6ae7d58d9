"""``failures:`` of a run config: joints that fail while the robot works (what happens then is
:mod:`ftqp.experiment.loop.failures`)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from ftqp.errors import InputError
from ftqp.schema import Strict, finite_validator

#: failure modes and responses
MODES = ("free_swinging", "locked")
RESPONSES = ("hold", "brake_then_continue", "continue")


class FailureSpec(Strict):
    """One joint failure of a run."""

    #: the joint that fails (a hinge or slide joint name)
    joint: str
    #: s: time of the failure
    at: float = Field(ge=0.0, description="s")
    #: ``free_swinging`` (the joint's torque is gone) or ``locked`` (its brake holds it)
    mode: Literal["free_swinging", "locked"] = "free_swinging"
    damping: float = Field(default=0.0, ge=0.0, description="N m s/rad on the failed joint after the failure")
    detect_delay: float = Field(default=0.0, ge=0.0, description="s before the controller knows")
    #: what the controller does once it knows: ``hold`` every other joint, ``brake_then_continue`` or
    #: ``continue`` the task with the others
    response: Literal["hold", "brake_then_continue", "continue"] = "hold"

    _finite = finite_validator("at", "damping", "detect_delay", message="must be a finite number")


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


__all__ = ["MODES", "RESPONSES", "FailureSpec", "parse_fail"]
