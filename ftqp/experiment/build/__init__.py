"""The build floor of a run: one :class:`~ftqp.experiment.build.setup.Setup` from a parsed config
(robot, controller, plant, failure events, q(0)); the paper's single-task setting in
:mod:`~ftqp.experiment.build.arm`. It imports the parse floor and the library, nothing above."""

from ftqp.experiment.build.plant import FailureEvent, check_failures, make_plant
from ftqp.experiment.build.setup import Setup, TaskInfo, build, controller_from_config

__all__ = ["FailureEvent", "Setup", "TaskInfo", "build", "check_failures", "controller_from_config", "make_plant"]
