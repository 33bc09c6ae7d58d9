"""One root exception, :class:`FtqpError`, with subclasses that say what went wrong and where."""

from __future__ import annotations

from pathlib import Path


class FtqpError(Exception):
    """Root of every error ftqp raises on purpose."""


class ConfigError(FtqpError, ValueError):
    """A YAML file (robot, task or run) is malformed or has a bad value.

    The message names the file, the field (a dotted path such as ``joints.2.link.mass``)
    and what is allowed.
    """

    def __init__(self, message: str, *, file: str | Path | None = None, field: str | None = None):
        self.file = str(file) if file is not None else None
        self.field = field
        #: the message without its file and field (to re-raise it elsewhere)
        self.message = message
        where = []
        if self.file:
            where.append(self.file)
        if field:
            where.append(f"field '{field}'")
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class RobotError(FtqpError, ValueError):
    """A robot model cannot be used (unsupported joint, bad inertia, missing frame, ...)."""


class InvalidFrame(RobotError):
    """A frame name is not a site or body of the robot; the message lists the valid names."""


class InputError(FtqpError, ValueError):
    """An argument has the wrong shape, a non-finite entry or an out-of-range value."""


class WeightsError(InputError):
    """A weighting matrix is not square of size n, not symmetric or not positive semidefinite."""


class RunFailed(FtqpError, RuntimeError):
    """A run could not continue (e.g. the controller returned non-finite joint rates)."""


class OutputBusy(InputError):
    """Another ftqp process is writing into the same output folder.

    The message names the folder, the other process (id, host, start time) and its lock file.
    """
