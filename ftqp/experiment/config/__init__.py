"""The parse floor of a run: the run config's schema, one module per section (``robot``, ``tasks``,
``limits``, ``measure``, ``controller``, ``plant``, ``failures``, ``outputs``) and the whole
(:mod:`~ftqp.experiment.config.run`). It imports nothing of the floors above it."""

from ftqp.experiment.config.controller import BaseVelocitySpec, ControllerSpec, installed_solvers
from ftqp.experiment.config.failures import RESPONSES, FailureSpec, parse_fail
from ftqp.experiment.config.limits import ComSupportItem, LimitItem
from ftqp.experiment.config.measure import MeasureSpec
from ftqp.experiment.config.outputs import PlotsSpec
from ftqp.experiment.config.plant import ContactSpec, PlantSpec, ServoSpec
from ftqp.experiment.config.robot import InitialSpec, RobotSpec
from ftqp.experiment.config.run import (
    MAX_STEPS,
    RunConfig,
    apply_overrides,
    check_level,
    check_plant,
    load_config,
    parse_config,
    step_count,
)
from ftqp.experiment.config.tasks import TASK_NAME, TASK_TYPE_NAMES, TaskItem, task_item

__all__ = [
    "MAX_STEPS",
    "RESPONSES",
    "TASK_NAME",
    "TASK_TYPE_NAMES",
    "BaseVelocitySpec",
    "ComSupportItem",
    "ContactSpec",
    "ControllerSpec",
    "FailureSpec",
    "InitialSpec",
    "LimitItem",
    "MeasureSpec",
    "PlantSpec",
    "PlotsSpec",
    "RobotSpec",
    "RunConfig",
    "ServoSpec",
    "TaskItem",
    "apply_overrides",
    "check_level",
    "check_plant",
    "installed_solvers",
    "load_config",
    "parse_config",
    "parse_fail",
    "step_count",
    "task_item",
]
