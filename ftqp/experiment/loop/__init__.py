"""The loop floor: :class:`~ftqp.experiment.loop.run.Run`, one loop for every plant and every
controller, with failures as events on it (:mod:`~ftqp.experiment.loop.failures`)."""

from ftqp.experiment.loop.failures import FAILURE_METRICS, METRICS, SETTLE_TOL, SETTLE_WINDOW, wrap_angle
from ftqp.experiment.loop.run import Run, loop

__all__ = ["FAILURE_METRICS", "METRICS", "SETTLE_TOL", "SETTLE_WINDOW", "Run", "loop", "wrap_angle"]
