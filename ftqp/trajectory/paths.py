"""Task files (YAML): which frame follows which end-effector path, on which axes.

.. code-block:: yaml

    frame: ee                   # site or body name (a DH robot's end effector is `ee`)
    track: [x, y]               # any of x, y, z, rx, ry, rz; or `position`, `pose`
    path:
      type: line                # line | waypoints
      start: [2.0, -1.9, 0.0]   # a position, or {pos: [...], rot: [[...], [...], [...]]}
      end: [-2.0, -1.9, 0.0]    # (waypoints: a list `points`)
      duration: 10.0            # s
      profile: constant         # constant | trapezoid (with accel: 0.2, decel: 0.2 of the duration)

A path is traversed by arc length of its position (piecewise linear through the points) with a
time law σ(t) ∈ [0, 1]: constant speed, or a trapezoidal speed profile (the paper's §VI-C: the
first 20 % of the time accelerating, the last 20 % decelerating). Orientation is interpolated
by slerp on each segment (held where the two ends are equal); the angular velocity is the world
frame ω = σ̇ · log(R_{k+1} R_kᵀ) / (segment fraction), consistent with
:func:`ftqp.model.kinematics.rotation_error`. Time is clamped to [0, duration]; the velocity is exactly
zero outside that interval (σ̇ is taken on [0, T): zero from t = T on).
"""

from __future__ import annotations

import itertools
import math
from bisect import bisect_right
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from ftqp.errors import ConfigError
from ftqp.model.kinematics import AXES, parse_axes, rotation_error
from ftqp.schema import Strict, config_error, finite_validator, read_yaml

PATH_TYPES = ("line", "waypoints")
PROFILES = ("constant", "trapezoid")


def check_rotation(R, what: str = "rot", tol: float = 1e-6) -> np.ndarray:
    """R as a 3×3 array, or a ``ValueError`` unless it is orthonormal with determinant +1."""
    arr = np.asarray(R, dtype=float)
    if arr.shape != (3, 3):
        raise ValueError(f"{what} must be a 3×3 matrix (three rows of three numbers), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} has non-finite entries")
    dev = float(np.max(np.abs(arr.T @ arr - np.eye(3))))
    if dev > tol:
        raise ValueError(f"{what} is not orthonormal (max |RᵀR − 1| = {dev:.3g} > {tol:g})")
    det = float(np.linalg.det(arr))
    if det < 0:
        raise ValueError(f"{what} has determinant {det:.6g}: a reflection, not a rotation (det must be +1)")
    return arr


class Pose(Strict):
    """A path point: position (m) and, optionally, orientation (rotation matrix, world frame)."""

    #: m, world position [x, y, z]
    pos: list[float] = Field(min_length=3, max_length=3)
    #: a 3x3 rotation matrix (rows), or None: position only
    rot: list[list[float]] | None = None

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, v: Any) -> Any:
        # a bare list of three numbers is a position
        if isinstance(v, list | tuple):
            return {"pos": list(v)}
        return v

    _pos = finite_validator("pos")

    @field_validator("rot")
    @classmethod
    def _rot(cls, v: list[list[float]] | None) -> list[list[float]] | None:
        if v is not None:
            check_rotation(v)
        return v


class PathSpec(Strict):
    """``line`` from ``start`` to ``end``, or ``waypoints`` through ``points``, in ``duration`` s."""

    #: ``line`` (from ``start`` to ``end``) or ``waypoints`` (through ``points``, at least two)
    type: Literal["line", "waypoints"]
    start: Pose | None = None
    end: Pose | None = None
    points: list[Pose] | None = None
    duration: float = Field(gt=0.0, description="s, > 0")
    #: time law along the path: ``constant`` speed or ``trapezoid`` (accelerate, cruise, decelerate)
    profile: Literal["constant", "trapezoid"] = "constant"
    accel: float | None = Field(default=None, gt=0.0, lt=1.0, description="fraction of the duration")
    decel: float | None = Field(default=None, gt=0.0, lt=1.0, description="fraction of the duration")

    _duration = finite_validator("duration", message="duration must be a finite number of seconds")

    @model_validator(mode="after")
    def _shape(self) -> PathSpec:
        if self.type == "line":
            if self.points is not None:
                raise ValueError("`points` belongs to type waypoints; a line takes `start` and `end`")
            if self.start is None or self.end is None:
                raise ValueError("a line needs both `start` and `end`")
        else:
            if self.start is not None or self.end is not None:
                raise ValueError("`start`/`end` belong to type line; waypoints take a list `points`")
            if self.points is None or len(self.points) < 2:
                raise ValueError("waypoints need a list `points` of at least two points")
        if self.profile == "constant":
            if self.accel is not None or self.decel is not None:
                raise ValueError("`accel`/`decel` apply to profile trapezoid only")
        else:
            a = 0.2 if self.accel is None else self.accel
            d = 0.2 if self.decel is None else self.decel
            if a + d > 1.0:
                raise ValueError(f"accel + decel must not exceed 1 (fractions of the duration), got {a} + {d}")
        rots = [p.rot is not None for p in self.poses()]
        if any(rots) and not all(rots):
            raise ValueError("give `rot` for every point of the path or for none")
        return self

    def poses(self) -> list[Pose]:
        return [self.start, self.end] if self.type == "line" else list(self.points or [])


def check_track(v: str | list[str]) -> str | list[str]:
    """`v` if it names tracked axes (:func:`~ftqp.model.kinematics.parse_axes`), else a ValueError
    with parse_axes' message (for a ``track`` field validator)."""
    try:
        parse_axes(v)
    except ConfigError as exc:
        # parse_axes names the field itself: keep only its message
        raise ValueError(str(exc).split(": ", 1)[-1]) from None
    return v


class TaskSpec(Strict):
    """Schema of a task file; unknown keys are errors."""

    #: a short name of the task (free text)
    name: str | None = None
    #: free text: what the task is
    description: str | None = None
    frame: str | None = Field(default=None, description="site or body; default: the robot's end effector")
    #: tracked axes: ``position`` (x, y, z), ``pose`` (and rx, ry, rz), or a list of ``x, y, z, rx, ry, rz``
    track: str | list[str] = "position"
    path: PathSpec

    @field_validator("track")
    @classmethod
    def _track(cls, v: str | list[str]) -> str | list[str]:
        return check_track(v)

    def axes(self) -> list[str]:
        return [AXES[i] for i in parse_axes(self.track)]


# -- time laws ------------------------------------------------------------------------------------


class TimeLaw:
    """Progress σ(t) ∈ [0, 1] along the path and its rate σ̇ (1/s); t clamped to [0, T].

    σ̇ is the profile's on [0, T) and exactly 0 for t < 0 and t ≥ T (so an explicit Euler step
    from t = T − dt ends on the last point and the arm then holds still).
    """

    def __init__(self, duration: float, profile: str = "constant", accel: float = 0.2, decel: float = 0.2):
        if not (duration > 0 and math.isfinite(duration)):
            raise ValueError(f"duration must be > 0 s, got {duration}")
        if profile not in PROFILES:
            raise ValueError(f"unknown profile '{profile}'; allowed: {', '.join(PROFILES)}")
        self.T = float(duration)
        self.profile = profile
        if profile == "constant":
            self.ta = self.td = 0.0
        else:
            if not (0 < accel and 0 < decel and accel + decel <= 1):
                raise ValueError(f"trapezoid needs accel, decel > 0 with accel + decel <= 1, got {accel}, {decel}")
            self.ta, self.td = accel * self.T, decel * self.T
        # cruise rate: area under the trapezoid is 1
        self.v = 1.0 / (self.T - 0.5 * self.ta - 0.5 * self.td)

    def rate_jumps(self) -> list[float]:
        """Times in [0, T] at which σ̇ is discontinuous: the constant profile starts from rest at
        full rate (t = 0) and stops dead at t = T; the trapezoid's σ̇ is continuous."""
        return [0.0, self.T] if self.profile == "constant" else []

    def acceleration(self, t: float) -> float:
        """σ̈ (1/s²): v/ta while accelerating, −v/td while decelerating, 0 elsewhere (the
        constant profile's start and stop are impulses: :meth:`rate_jumps`, not values)."""
        T, ta, td, v = self.T, self.ta, self.td, self.v
        if t < 0.0 or t >= T:
            return 0.0
        if t < ta:
            return v / ta
        if t > T - td:
            return -v / td
        return 0.0

    def time_at(self, sigma: float) -> float:
        """The first t with σ(t) = sigma (σ is continuous and non-decreasing; bisection)."""
        lo, hi = 0.0, self.T
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if self(mid)[0] < sigma:
                lo = mid
            else:
                hi = mid
        return hi

    def __call__(self, t: float) -> tuple[float, float]:
        T, ta, td, v = self.T, self.ta, self.td, self.v
        if t < 0.0:
            return 0.0, 0.0
        if t >= T:
            return 1.0, 0.0
        if t < ta:
            return 0.5 * v * t * t / ta, v * t / ta
        if t > T - td:
            r = T - t
            return 1.0 - 0.5 * v * r * r / td, v * r / td
        return v * (t - 0.5 * ta), v


# -- paths ----------------------------------------------------------------------------------------


def _hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class Path3:
    """A piecewise-linear end-effector path with a time law; :meth:`sample` gives the desired
    (position, velocity, rotation or None, angular velocity or None) at time t.

    Segments are parametrised by position arc length; a path whose positions all coincide is
    parametrised by rotation angle instead (a pure reorientation).

    On segment k, at fraction u ∈ [0, 1] with rate u̇ = ℓ̇ / L_k::

        p(u) = p_k + u (p_{k+1} − p_k),           ṗ = u̇ (p_{k+1} − p_k)
        R(u) = exp(u θ_k [â_k]×) R_k,              ω = u̇ θ_k â_k   (world frame)

    with θ_k â_k = :func:`ftqp.model.kinematics.rotation_error` (R_{k+1}, R_k), the rotation vector of
    R_{k+1} R_kᵀ. Rodrigues' formula makes R(u) = R_k + sin(uθ) [â]× R_k + (1 − cos(uθ)) [â]×² R_k,
    so every output of a sample is one fixed per-segment matrix (precomputed) times the
    coefficients (1, u, u̇, sin uθ, 1 − cos uθ): a sample costs one small matrix-vector product.
    """

    def __init__(self, points, rotations=None, law: TimeLaw | None = None, *, duration: float | None = None):
        P = np.array(points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2:
            raise ValueError(f"points must be at least two rows of three coordinates, got shape {P.shape}")
        self.points = P
        self.law = law if law is not None else TimeLaw(duration if duration is not None else 1.0)
        self.duration = self.law.T
        self.rotations = (
            None if rotations is None else [check_rotation(R, f"rotation {i}") for i, R in enumerate(rotations)]
        )
        if self.rotations is not None and len(self.rotations) != len(P):
            raise ValueError("give one rotation per point")
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        self.seg_rot = (
            None
            if self.rotations is None
            else np.array([rotation_error(b, a) for a, b in zip(self.rotations[:-1], self.rotations[1:])])
        )
        angles = np.zeros(len(seg)) if self.seg_rot is None else np.linalg.norm(self.seg_rot, axis=1)
        if seg.sum() > 0:
            bad = np.flatnonzero((seg <= 1e-12 * seg.sum()) & (angles > 1e-12))
            if bad.size:
                raise ValueError(
                    f"segment {int(bad[0])} turns the orientation without moving: pure rotations within a "
                    "moving path are not supported (split the task)"
                )
            lengths = seg
        else:
            lengths = angles  # pure reorientation (or a hold when everything coincides)
        self.lengths = lengths
        self.cum = np.concatenate([[0.0], np.cumsum(lengths)])
        self.total = float(self.cum[-1])
        #: geometric length of the position path (m)
        self.length = float(seg.sum())
        self._precompute()

    def _precompute(self) -> None:
        """Per-segment constants of :meth:`sample` (plain Python floats and lists where indexed)."""
        P, nseg = self.points, len(self.lengths)
        self._nseg = nseg
        self._cum = [float(c) for c in self.cum]
        self._len = [float(L) for L in self.lengths]
        # first segment of nonzero length at or after k (the last one if none): ℓ at a joint of
        # segments belongs to the segment that starts there, zero-length segments are skipped
        skip = list(range(nseg))
        for k in range(nseg - 2, -1, -1):
            if self._len[k] == 0.0:
                skip[k] = skip[k + 1]
        self._skip = skip
        self._a = [P[k].copy() for k in range(nseg)]
        self._d = [P[k + 1] - P[k] for k in range(nseg)]
        self._theta = [0.0] * nseg
        self._C: list[np.ndarray] | None = None
        if self.rotations is None:
            return
        self._C = []
        for k in range(nseg):
            w = self.seg_rot[k]
            th = float(np.linalg.norm(w))
            Rk = self.rotations[k]
            K = _hat(w / th) if th > 0.0 else np.zeros((3, 3))
            C = np.zeros((18, 5))  # columns: 1, u, u̇, sin uθ, 1 − cos uθ
            C[0:3, 0], C[0:3, 1] = self._a[k], self._d[k]
            C[3:6, 2] = self._d[k]
            C[6:15, 0] = Rk.reshape(9)
            C[6:15, 3] = (K @ Rk).reshape(9)
            C[6:15, 4] = (K @ K @ Rk).reshape(9)
            C[15:18, 2] = w
            self._theta[k] = th
            self._C.append(C)

    def _locate(self, ell: float) -> tuple[int, float]:
        """(segment index, fraction in [0, 1]) of arc parameter ell."""
        cum = self._cum
        k = bisect_right(cum, ell) - 1 if self._nseg > 1 else 0
        k = self._skip[0 if k < 0 else (k if k < self._nseg else self._nseg - 1)]
        L = self._len[k]
        u = 0.0 if L == 0.0 else (ell - cum[k]) / L
        return k, (0.0 if u < 0.0 else (u if u < 1.0 else 1.0))

    def sample(self, t: float):
        """Desired (pos (3,), vel (3,), rot (3×3) or None, omega (3,) or None) at time t (s).

        Fresh arrays on every call (the caller may keep or modify them).
        """
        sigma, sigma_dot = self.law(float(t))
        total = self.total
        if total == 0.0 or (sigma_dot == 0.0 and (sigma <= 0.0 or sigma >= 1.0)):
            return self._end(total == 0.0 or sigma <= 0.0)
        k, u = self._locate(sigma * total)
        L = self._len[k]
        rate = sigma_dot * total / L if L > 0.0 else 0.0  # u̇
        if self._C is None:
            d = self._d[k]
            return self._a[k] + u * d, d * rate, None, None
        ut = u * self._theta[k]
        out = self._C[k] @ np.array((1.0, u, rate, math.sin(ut), 1.0 - math.cos(ut)))
        return out[0:3], out[3:6], out[6:15].reshape(3, 3), out[15:18]

    def acceleration(self, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Desired (linear (3,), angular (3,) or None) acceleration at time t: within a segment
        p̈ = σ̈ · total · d_k / L_k and ω̇ = σ̈ · total · θ_k â_k / L_k (the axis of a segment is fixed);
        the impulses at :meth:`velocity_jumps` are not values and are left out."""
        sdd = self.law.acceleration(float(t))
        total = self.total
        lin = np.zeros(3)
        ang = None if self.rotations is None else np.zeros(3)
        if total == 0.0 or sdd == 0.0:
            return lin, ang
        sigma, _ = self.law(float(t))
        k, _u = self._locate(sigma * total)
        L = self._len[k]
        if L <= 0.0:
            return lin, ang
        r = sdd * total / L
        lin[:] = r * self._d[k]
        if ang is not None:
            ang[:] = r * self.seg_rot[k]
        return lin, ang

    def velocity_jumps(self) -> list[float]:
        """Times in [0, T] at which the desired velocity (linear or angular) jumps: where the time
        law's rate does (:meth:`TimeLaw.rate_jumps`: start and stop of a constant profile) and at
        interior points where consecutive segments change direction while moving. There the
        reference acceleration is an impulse (a Dirac delta), not a finite value."""
        if self.total == 0.0:
            return []
        jumps = set(self.law.rate_jumps())
        moving = [k for k in range(self._nseg) if self._len[k] > 0.0]
        for a, b in itertools.pairwise(moving):
            # velocity per unit σ̇ on each side: ṗ = σ̇ · total · d_k / L_k (and ω likewise)
            va = self._d[a] / self._len[a]
            vb = self._d[b] / self._len[b]
            if self.seg_rot is not None:
                va = np.concatenate([va, self.seg_rot[a] / self._len[a]])
                vb = np.concatenate([vb, self.seg_rot[b] / self._len[b]])
            if np.linalg.norm(va - vb) > 1e-9 * max(np.linalg.norm(va), np.linalg.norm(vb)):
                jumps.add(self.law.time_at(self._cum[b] / self.total))
        return sorted(jumps)

    def _end(self, first: bool):
        """The path's first or last point, at rest."""
        i = 0 if first else -1
        rot = None if self.rotations is None else self.rotations[i].copy()
        return self.points[i].copy(), np.zeros(3), rot, (None if rot is None else np.zeros(3))

    def distance(self, t) -> np.ndarray | float:
        """Distance (m) travelled along the position path at time(s) t."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.array([self.length * self.law(float(x))[0] for x in ts])
        return out if np.ndim(t) else float(out[0])


def path_from_spec(spec: PathSpec) -> Path3:
    poses = spec.poses()
    law = TimeLaw(
        spec.duration,
        spec.profile,
        0.2 if spec.accel is None else spec.accel,
        0.2 if spec.decel is None else spec.decel,
    )
    rots = None if poses[0].rot is None else [np.array(p.rot, dtype=float) for p in poses]
    return Path3([p.pos for p in poses], rots, law)


# -- loading (reading and error messages: ftqp.schema) --------------------------------------------------------------------


def parse_task(raw: Any, file: Path | str | None = None, prefix: str = "") -> TaskSpec:
    """Validate a task mapping; errors name `file` and the field (under `prefix` if inline)."""
    if not isinstance(raw, dict):
        raise ConfigError("a task must be a mapping with keys frame, track, path", file=file, field=prefix or None)
    try:
        spec = TaskSpec.model_validate(raw)
    except ValidationError as exc:
        raise config_error(exc, file, TaskSpec, prefix) from None
    if np.any(parse_axes(spec.track) >= 3) and spec.path.poses()[0].rot is None:
        raise ConfigError(
            f"track {spec.track} includes orientation axes (rx, ry, rz): give every path point as "
            "{pos: [...], rot: [[...], [...], [...]]}",
            file=file,
            field=f"{prefix}.track" if prefix else "track",
        )
    return spec


def load_task(path: str | Path) -> TaskSpec:
    """Read and validate a task YAML file."""
    path = Path(path)
    if not path.exists():
        raise ConfigError("task file does not exist", file=path)
    return parse_task(read_yaml(path, "task"), path)


__all__ = [
    "PATH_TYPES",
    "PROFILES",
    "Path3",
    "PathSpec",
    "Pose",
    "TaskSpec",
    "TimeLaw",
    "check_rotation",
    "config_error",
    "load_task",
    "parse_task",
    "path_from_spec",
]
