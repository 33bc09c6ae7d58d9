"""Which tasks and dofs a failed joint touches (issue 15; the controller's ``fail_joint`` and ``hold``).

Both questions are about the kinematic tree: a frame is *outboard* of a joint when its body is in
the subtree of the joint's child body; a dof is on a contact's *chain* when its body is the
contact's body or one of its ancestors (the joints between the floating base and the sole).
"""

from __future__ import annotations

import numpy as np


def in_subtree(model, b: int, root: int) -> bool:
    """Body `b` is `root` or below it in `model`'s tree."""
    while b > 0:
        if b == root:
            return True
        b = int(model.body_parentid[b])
    return False


def outboard_tasks(model, tasks, body: int) -> list:
    """The frame and relative-frame tasks of `tasks` with a frame in the subtree of `body` (the
    failed joint's child body). Kept hard after a free-swinging failure, the QP reaches for such a
    frame through the passive joint's dynamics — it swings the rest of the arm and the whole body
    to whip the free link into place — and throws the robot over (measured on the meshless
    humanoid: issue 15's closing note); the controller demotes them to weighted terms."""
    out = []
    for t in tasks:
        points = [getattr(t, k) for k in ("point", "a", "b") if getattr(t, k, None) is not None]
        if t.type in ("frame", "relative_frame") and any(in_subtree(model, fp.body, body) for fp in points):
            out.append(t)
    return out


def hold_dofs(model, points, free_dof: int, actuated: np.ndarray) -> list[int]:
    """The dofs a hold brakes: the floating base's six (when the robot stands on contacts, the
    :class:`~ftqp.control.acceleration.contacts.ContactPoints` `points`) and every dof of
    `actuated` (a mask) off the contacts' chains; the stance legs' joints are then fixed by the
    contact rows, so every dof but the failed ones has its acceleration set."""
    bodies = [int(cp.body) for cp in points]
    chain = {d for d in range(int(model.nv)) if any(in_subtree(model, b, int(model.dof_bodyid[d])) for b in bodies)}
    base = list(range(free_dof, free_dof + 6)) if (free_dof >= 0 and bodies) else []
    return base + [int(d) for d in np.flatnonzero(actuated) if int(d) not in chain]


__all__ = ["hold_dofs", "in_subtree", "outboard_tasks"]
