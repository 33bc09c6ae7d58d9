"""The guarded registry of QP backends: which are installed, the default, and one by name.

One module per backend (``daqp``, ``proxqp``, ``osqp``, ``quadprog``, ``piqp``, ``clarabel``); any other
solver qpsolvers knows goes through :mod:`ftqp.solvers.qpsolvers_fallback`. A backend's module is
imported only when it is made, so a missing solver costs nothing until asked for, and then raises
:class:`SolverNotFound` naming the installed ones. The control step's bounds are finite whenever a
rate cap or joint limits are set.
"""

from __future__ import annotations

import importlib
import importlib.util

from ftqp.errors import FtqpError
from ftqp.solvers.base import Backend


class SolverNotFound(FtqpError, ValueError):
    """The named QP solver is not installed; the message lists the installed ones."""


def _has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


#: solver name -> (the package it needs, the ftqp module and class that drive it)
_DIRECT: dict[str, tuple[str, str, str]] = {
    "daqp": ("daqp", "ftqp.solvers.daqp", "DaqpBackend"),
    "proxqp": ("proxsuite", "ftqp.solvers.proxqp", "ProxqpBackend"),
    "osqp": ("osqp", "ftqp.solvers.osqp", "OsqpBackend"),
    "quadprog": ("quadprog", "ftqp.solvers.quadprog", "QuadprogBackend"),
    "piqp": ("piqp", "ftqp.solvers.piqp", "PiqpBackend"),
    "clarabel": ("clarabel", "ftqp.solvers.clarabel", "ClarabelBackend"),
}


def backend_class(name: str) -> type[Backend]:
    """The class of a directly driven backend (``KeyError`` for names qpsolvers drives)."""
    _, module, cls = _DIRECT[name]
    return getattr(importlib.import_module(module), cls)


#: preference order for the default: fastest measured first (see README, ``ftqp bench step``)
PREFERENCE = ("daqp", "quadprog", "piqp", "proxqp", "osqp", "clarabel")


def available_solvers() -> list[str]:
    """Installed QP solvers, by name."""
    import qpsolvers

    names = set(qpsolvers.available_solvers)
    names |= {k for k, (mod, _, _) in _DIRECT.items() if _has(mod)}
    ordered = [s for s in PREFERENCE if s in names]
    return ordered + sorted(names - set(ordered))


def chosen_solvers(names=None) -> list[str]:
    """`names` as a list (default: every installed solver); an :class:`~ftqp.errors.InputError`
    listing the installed ones when some are not installed."""
    from ftqp.errors import InputError

    installed = available_solvers()
    names = list(installed if names is None else names)
    missing = [s for s in names if s not in installed]
    if missing:
        raise InputError(f"solvers not installed: {', '.join(missing)}; installed: {', '.join(installed)}")
    return names


def default_solver() -> str:
    """The solver a config without ``solver:`` uses: the first installed of the preferred order
    (daqp first); :class:`SolverNotFound` when none is."""
    solvers = available_solvers()
    if not solvers:
        raise SolverNotFound(
            "no QP solver is installed; pip install daqp (or: pip install 'qpsolvers[open_source_solvers]')"
        )
    return solvers[0]


def make_backend(name: str, n: int, m: int) -> Backend:
    """A backend for an n-variable, m-equality QP; raises :class:`SolverNotFound` if missing."""
    installed = available_solvers()
    if name not in installed:
        raise SolverNotFound(
            f"QP solver '{name}' is not installed; installed: {', '.join(installed) or 'none'} "
            f"(pip install 'qpsolvers[{name}]' to add it)"
        )
    if name in _DIRECT:
        return backend_class(name)(n, m)
    from ftqp.solvers.qpsolvers_fallback import QpsolversBackend

    return QpsolversBackend(name, n, m)
