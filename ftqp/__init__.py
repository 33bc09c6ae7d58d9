"""ftqp: fault-tolerant control of kinematically redundant arms (English & Maciejewski 1998) by QP."""

# First, before anything below imports numba: its cache goes to a per-user folder, not the package.
import ftqp._numba_cache  # noqa: F401  (sets NUMBA_CACHE_DIR on import)

# isort: split
from ftqp.errors import ConfigError, FtqpError, InputError, InvalidFrame, RobotError, WeightsError
from ftqp.measures.jointwise import Jointwise, JointwiseBatch, jointwise, jointwise_batch
from ftqp.model.robot import Robot, load_robot

__version__ = "0.1.0"


def __getattr__(name: str):
    # run-level entry points import matplotlib and the solvers: load them on first use
    if name == "run":
        from ftqp.experiment.run import run

        return run
    if name == "controller_from_config":
        from ftqp.experiment.build import controller_from_config

        return controller_from_config
    raise AttributeError(f"module 'ftqp' has no attribute {name!r}")


__all__ = [
    "ConfigError",
    "FtqpError",
    "InputError",
    "InvalidFrame",
    "Jointwise",
    "JointwiseBatch",
    "Robot",
    "RobotError",
    "WeightsError",
    "__version__",
    "controller_from_config",
    "jointwise",
    "jointwise_batch",
    "load_robot",
    "run",
]
