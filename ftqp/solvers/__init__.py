"""QP solver backends, one module each, behind one guarded registry (:mod:`ftqp.solvers.registry`)."""

from ftqp.solvers.base import Backend, SolverFailed
from ftqp.solvers.registry import (
    PREFERENCE,
    SolverNotFound,
    available_solvers,
    backend_class,
    chosen_solvers,
    default_solver,
    make_backend,
)

__all__ = [
    "PREFERENCE",
    "Backend",
    "SolverFailed",
    "SolverNotFound",
    "available_solvers",
    "backend_class",
    "chosen_solvers",
    "default_solver",
    "make_backend",
]
