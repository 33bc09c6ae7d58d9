"""``plots:`` of a run config: which pictures a run draws."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ftqp.schema import Strict


class PlotsSpec(Strict):
    """Which pictures a run draws (PNG, next to trajectory.csv). ``against``, ``plane``,
    ``snapshots`` and ``torque_joint`` draw the paper's arm plots: they apply to runs in the paper's
    single-task setting (:mod:`ftqp.experiment.build.arm`) and are refused elsewhere."""

    #: draw the PNG plots (and report.html); false: CSV and JSON only
    enabled: bool = True
    #: abscissa of the criterion and joint-rate plots: end-effector x, y or z, distance along the
    #: path (m) or time; ``auto``: x when the path runs along world x (Figs 5–8), else distance
    against: Literal["auto", "x", "y", "z", "distance", "t"] = "auto"
    #: projection of the arm snapshots; ``auto``: gravity vertical, the path's main direction across
    plane: Literal["auto", "xy", "xz", "yz"] = "auto"
    #: number of arm snapshots drawn along the run
    snapshots: int = Field(default=6, ge=0, le=60)
    #: a joint name: also plot its inverse-dynamics torque against distance along the path (Figs 10, 12)
    torque_joint: str | None = None


__all__ = ["PlotsSpec"]
