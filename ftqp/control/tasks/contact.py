"""``contact``: a frame held fixed where it is at the start, in 6D (``pose``) or 3D (``position``).

Always hard and never scaled (issue 7 §4). J is the frame's Jacobian, v = K e (drift
correction only: no feed-forward). The default gain is K = 1/dt (dead-beat: each step closes the
drift the last first-order step left, so the drift stays at the second-order residual of one step,
O(dt²), instead of growing to residual/(K dt)).
"""

from __future__ import annotations

from ftqp.control.tasks.frame import FrameTask
from ftqp.errors import InputError


class ContactTask(FrameTask):
    type = "contact"
    is_contact = True

    def __init__(self, name, frame: str, track="pose", target=None, hard: bool = True, weight=None, gain=None):
        if not hard or weight is not None:
            raise InputError(f"task '{name}': a contact is always hard (no weight)")
        if track not in ("pose", "position"):
            raise InputError(f"task '{name}': a contact holds the frame in 6D (pose) or 3D (position), got {track!r}")
        super().__init__(name, frame, track, path=None, target=target, hard=True, gain=gain)

    def bind(self, wb, default_gain, dt=None):
        super().bind(wb, default_gain if dt is None else 1.0 / dt, dt)
        if self.gain is not None:
            self.K = float(self.gain)


__all__ = ["ContactTask"]
