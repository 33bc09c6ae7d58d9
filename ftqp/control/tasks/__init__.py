"""Whole-body tasks (issue 7 §3): one module per type, and the registry :data:`TASK_TYPES`.

A new task type is one module with a :class:`~ftqp.control.tasks.base.Task` subclass and one line
here (and, for YAML, one schema class in :mod:`ftqp.experiment.config.tasks`).
"""

from __future__ import annotations

from ftqp.control.tasks.base import Task
from ftqp.control.tasks.com import ComTask
from ftqp.control.tasks.contact import ContactTask
from ftqp.control.tasks.frame import FrameTask
from ftqp.control.tasks.joint import JointTask
from ftqp.control.tasks.posture import PostureTask
from ftqp.control.tasks.relative_frame import RelativeFrameTask

#: task type name -> class
TASK_TYPES: dict[str, type[Task]] = {
    "frame": FrameTask,
    "relative_frame": RelativeFrameTask,
    "com": ComTask,
    "posture": PostureTask,
    "joint": JointTask,
    "contact": ContactTask,
}


def make_task(type: str, **fields) -> Task:
    """A task of a registered type from its fields (``name``, ``hard`` or ``weight``, its own)."""
    from ftqp.errors import InputError

    if type not in TASK_TYPES:
        raise InputError(f"unknown task type '{type}'; allowed: {', '.join(TASK_TYPES)}")
    return TASK_TYPES[type](**fields)


__all__ = [
    "TASK_TYPES",
    "ComTask",
    "ContactTask",
    "FrameTask",
    "JointTask",
    "PostureTask",
    "RelativeFrameTask",
    "Task",
    "make_task",
]
