"""The three measure kinds of English & Maciejewski (1998): one table that every part reads.

A kind names one jointwise measure k (a vector over the measured joints) and its Jacobian Dk:

| kind | k | paper | units | attribute (k, Dk) | slot in a measures block | want bit |
| --- | --- | --- | --- | --- | --- | --- |
| ``torque`` | g_i, the gravity torque a failed joint must hold | (11) | N·m (N for slides) | ``g``, ``dg`` | 0 | 1 |
| ``acceleration`` | a_i, the joint's acceleration right after the failure | (24) | rad/s² (m/s²) | ``a``, ``da`` | 2 | 3 |
| ``swing`` | θ̂_i, the swing angle to where the free joint settles | (38, 39) | rad | ``swing``, ``dswing`` | 3 | 4 |

The slot is the kind's index among the four vectors (g, mii, a, swing) of a measures block (the
compiled kernels' layout); the want bit asks the kernels for what the kind needs (acceleration
needs the torque too: 3 = 1 | 2).
"""

from __future__ import annotations

from typing import NamedTuple

WANT_TORQUE = 1
WANT_ACCELERATION = 3
WANT_SWING = 4
WANT_ALL = 7


class MeasureKind(NamedTuple):
    """One of the three fault measures: where its values and Jacobian live in a result, its slot
    and want bit in the kernels, its units and the paper's equation (:data:`MEASURE_KINDS`)."""

    name: str
    value: str  #: attribute of the measure (Jointwise.g ...)
    jacobian: str  #: attribute of its Jacobian (Jointwise.dg ...)
    slot: int  #: index among the block's vectors (g, mii, a, swing)
    want: int  #: the kernels' want bits for this kind
    units: str
    equation: str  #: where the paper defines it


MEASURE_KINDS: dict[str, MeasureKind] = {
    "torque": MeasureKind("torque", "g", "dg", 0, WANT_TORQUE, "N·m", "(11)"),
    "acceleration": MeasureKind("acceleration", "a", "da", 2, WANT_ACCELERATION, "rad/s²", "(24)"),
    "swing": MeasureKind("swing", "swing", "dswing", 3, WANT_SWING, "rad", "(38, 39)"),
}

#: the kind names, in the table's order
KINDS = tuple(MEASURE_KINDS)


def measure_kind(name: str, error: type[Exception] = ValueError, **error_kwargs) -> MeasureKind:
    """The table row of `name`, or `error` (an ftqp error class) naming the allowed kinds."""
    try:
        return MEASURE_KINDS[name]
    except (KeyError, TypeError):
        raise error(f"unknown measure kind '{name}'; allowed: {', '.join(KINDS)}", **error_kwargs) from None
