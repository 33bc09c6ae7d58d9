"""``contact``: a frame held fixed where it is at the start, in 6D (``pose``) or 3D (``position``).

Always hard and never scaled (issue 7 §4). J is the frame's Jacobian, v = K e (drift
correction only: no feed-forward). The default gain is K = 1/dt (dead-beat: each step closes the
drift the last first-order step left, so the drift stays at the second-order residual of one step,
O(dt²), instead of growing to residual/(K dt)).

**Acceleration level** (issue 14 §1, :mod:`ftqp.control.acceleration.contacts`): the contact is
also a set of points that carry 3D forces in a linearised friction pyramid (``mu``, ``faces``
≥ 4) with normal force ≥ ``f_min`` (N). The points: ``points`` ([[x, y, z], …] in the contact's
frame), or ``sites`` (names, their positions taken in the frame), or, when neither is given, the
four corners of the lowest face (along the frame's −z) of a collision box of the frame's body; a
``position`` contact with none of these is the single point at the frame's origin. ``mu`` None:
the sliding friction of that collision geom (MuJoCo's default 1 without one). ``kd`` is the drift
gain K_c (1/s) of J_c v̇ + J̇_c v = −K_c J_c v (None: the controller's ``contact_gain``).
"""

from __future__ import annotations

import numpy as np

from ftqp.control.tasks.frame import FrameTask
from ftqp.errors import ConfigError, InputError


class ContactTask(FrameTask):
    """The ``contact`` task (the module text): `frame` held where it starts, always hard."""

    type = "contact"
    is_contact = True

    def __init__(
        self,
        name,
        frame: str,
        track="pose",
        target=None,
        hard: bool = True,
        weight=None,
        gain=None,
        *,
        points=None,
        sites=None,
        mu: float | None = None,
        f_min: float = 1.0,
        faces: int = 4,
        kd: float | None = None,
    ):
        if not hard or weight is not None:
            raise InputError(f"task '{name}': a contact is always hard (no weight)")
        if track not in ("pose", "position"):
            raise InputError(f"task '{name}': a contact holds the frame in 6D (pose) or 3D (position), got {track!r}")
        super().__init__(name, frame, track, path=None, target=target, hard=True, gain=gain, kd=kd)
        if points is not None and sites is not None:
            raise ConfigError("give either points or sites, not both", field=f"{name}.points")
        if points is not None:
            arr = np.asarray(points, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1 or not np.all(np.isfinite(arr)):
                raise ConfigError(
                    f"contact '{name}' has no usable points: give at least one finite [x, y, z] (m, in the "
                    f"frame '{frame}'), got {np.asarray(points).tolist()}",
                    field=f"{name}.points",
                )
            points = arr
        if sites is not None:
            sites = [sites] if isinstance(sites, str) else list(sites)
            if not sites:
                raise ConfigError(f"contact '{name}': sites names no site (an empty list)", field=f"{name}.sites")
        if mu is not None and not (np.isfinite(mu) and mu > 0):
            raise ConfigError(f"contact '{name}': the friction coefficient must be > 0, got {mu}", field=f"{name}.mu")
        if not (np.isfinite(f_min) and f_min >= 0):
            raise ConfigError(
                f"contact '{name}': the least normal force must be >= 0 N, got {f_min}", field=f"{name}.f_min"
            )
        if int(faces) != faces or faces < 4:
            raise ConfigError(
                f"contact '{name}': a friction pyramid needs at least 4 faces, got {faces}", field=f"{name}.faces"
            )
        self.points = points
        self.sites = sites
        self.mu = None if mu is None else float(mu)
        self.f_min = float(f_min)
        self.faces = int(faces)

    def bind(self, wb, default_gain, dt=None):
        super().bind(wb, default_gain if dt is None else 1.0 / dt, dt)
        if self.gain is not None:
            self.K = float(self.gain)


__all__ = ["ContactTask"]
