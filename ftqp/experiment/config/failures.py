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
