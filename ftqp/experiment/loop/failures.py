"""Joints that fail during a run: the state of one failure under way and what it measures.

**A failure** (:class:`~ftqp.experiment.build.plant.FailureEvent`) has two instants on the
physics clock, each rounded to the plant's timestep: the *onset* ``at``
(:meth:`ftqp.sim.plants.Plant.fail`: the joint loses its servo, ``free_swinging`` with viscous
``damping``, or stops, ``locked``) and the *detection* ``at + detect_delay``, when the response
starts: ``hold`` (every other joint locked where it is: :meth:`~ftqp.sim.plants.Plant.hold_others`;
the controller stops), ``brake_then_continue`` (the failed joint braked into a locked one:
:meth:`~ftqp.sim.plants.Plant.brake`; the controller goes on without it) or ``continue`` (the
controller goes on while it swings, its measured rate a passive disturbance). The controller
learns of the failure at its first step at or after the detection (``controller.fail_joint``).

After the onset the run goes on until the failed joint has settled — |q̇_i| < :data:`SETTLE_TOL`
(1e-3 rad/s) at every control step for :data:`SETTLE_WINDOW` (0.5 s) — or ``settle_timeout`` s
have passed, and at least to the end of the horizon; after a ``hold`` the task errors are measured
against the tasks' references at the hold (the robot is meant to stop on its path), otherwise
against the moving references (held at their end after the end).

**Metrics** (one dict per failure, ``summary.json`` → ``failures``; :data:`FAILURE_METRICS`):
``peak_ee_displacement`` (m, the largest distance of an end-effector frame — the frames of the
hard frame tasks that are not contacts — from where it was at the onset, sampled at the control
steps), ``settled_ee_displacement`` (at the end of the failure's window), ``settle_time`` (s from
the onset to the start of the quiet window, or None), ``first_acceleration`` (``qacc_i`` of the
first physics step after the onset: with ``hold``, zero damping and an arm at rest this is
a_i (22)), ``predicted_acceleration`` (a_i of :func:`ftqp.jointwise` at the onset configuration,
with the inertia the plant simulates: the failed joint keeps its motor rotor, so M_ii +
``dof_armature``), ``settled_angle`` (q_i at the end minus q_i at the onset, wrapped to (−π, π],
the convention of θ̂ (38–39)), ``predicted_swing`` (θ̂_i), ``task_completed`` (the hard tasks
stayed within ``tolerance`` to the end: never for a ``hold`` of a moving robot) and
``max_task_error_after`` (the largest task error from the onset on); ``end_time`` (plant time of
the failure's last measured row) and ``end_reason``: ``settled`` (the quiet window: the settled
fields are the state at its end), ``timeout`` (``settle_timeout`` passed: the settled fields are the
state at the timeout, whatever the phase of a swing that never settles), ``fell`` (a torque run's
robot fell: the window ends with it) or ``periodic`` (the run
was made with ``periodic_stop`` and the swing was conservative, hence periodic: it ended after one
full period, ``swing_period`` s, with the peak known; it has no settled state, so ``settle_time``,
``settled_ee_displacement`` and ``settled_angle`` are None; :mod:`ftqp.experiment.loop.settle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ftqp.measures.jointwise import jointwise

#: |q̇| below which a failed joint is still (rad/s or m/s)
SETTLE_TOL = 1e-3
#: how long it must stay so (s)
SETTLE_WINDOW = 0.5
#: what a failure run measures: summary.json, sweep.csv and the campaign store
FAILURE_METRICS = (
    "peak_ee_displacement",
    "settled_ee_displacement",
    "settle_time",
    "first_acceleration",
    "predicted_acceleration",
    "settled_angle",
    "predicted_swing",
    "task_completed",
    "max_task_error_after",
)
#: the columns of sweep.csv: the failure itself, then its metrics
METRICS = ("joint", "at", "mode", "response", *FAILURE_METRICS)


def wrap_angle(x: float) -> float:
    """x wrapped to (−π, π]."""
    y = math.remainder(float(x), 2.0 * math.pi)
    return math.pi if y == -math.pi else y


def displacement(x, x_on) -> np.ndarray | float:
    """The largest distance of an end-effector frame from where it was at the onset (m), per row
    of `x` (3 numbers per frame; 0 when the run has no frame)."""
    x = np.asarray(x, dtype=float)
    if x.shape[-1] == 0:
        return np.zeros(x.shape[:-1]) if x.ndim > 1 else 0.0
    d = np.linalg.norm((x - x_on).reshape(*x.shape[:-1], -1, 3), axis=-1)
    return d.max(axis=-1)


@dataclass
class Live:
    """A failure under way: its instants and what has been measured so far."""

    event: object  #: ftqp.experiment.build.plant.FailureEvent
    index: int  #: joint index (hinge/slide joints)
    dof: int  #: its qvel address
    qpos: int  #: its qpos address
    t_on: float  #: onset, plant time
    t_detect: float
    state: str = "pending"  #: pending -> failed -> detected
    known: bool = False  #: the controller has been told
    q_on: np.ndarray | None = None
    x_on: np.ndarray | None = None
    first_acc: float | None = None
    a_pred: float | None = None
    swing_pred: float | None = None
    quiet_since: float | None = None
    settle_time: float | None = None
    t_end: float | None = None
    peak: float = 0.0
    end_disp: float | None = None
    end_angle: float | None = None
    max_err: float = 0.0
    max_pos: float = 0.0
    max_rot: float = 0.0
    row_on: int | None = None  #: the first records row after the onset (torque runs' metrics)
    row_detect: int | None = None  #: ... after the detection
    end_reason: str | None = None  #: settled, timeout, fell or periodic (see the module docstring)
    swing_period: float | None = None  #: s, the measured period of a periodic stop

    def predict(self, robot, q) -> None:
        """a_i (22) and θ̂_i (38–39) at the onset configuration `q`."""
        jw = jointwise(robot, q)
        # a_i with the inertia the plant gives the failed joint: its motor rotor stays attached
        # (dof_armature is kept), so M_ii + armature_i when the robot was loaded without it
        rotor = 0.0 if getattr(robot, "armature", False) else float(robot.model.dof_armature[self.dof])
        mii = float(jw.mii[self.index])
        self.a_pred = float(jw.a[self.index]) * (mii / (mii + rotor) if rotor > 0 and mii > 0 else 1.0)
        self.swing_pred = float(jw.swing[self.index])

    def measure(self, t: float, q, qd, x, info, settle_timeout: float) -> None:
        """One control step after the onset: the peak, the errors, the quiet window, the end."""
        d = float(displacement(x, self.x_on))
        self.peak = max(self.peak, d)
        self.max_err = max(self.max_err, info.task_error)
        self.max_pos = max(self.max_pos, info.position_error)
        self.max_rot = max(self.max_rot, info.rotation_error)
        if abs(qd[self.dof]) < SETTLE_TOL:
            if self.quiet_since is None:
                self.quiet_since = t
        else:
            self.quiet_since = None
        settled = self.quiet_since is not None and t - self.quiet_since >= SETTLE_WINDOW - 1e-9
        timed_out = t - self.t_on >= settle_timeout - 1e-9
        if settled or timed_out:
            self.settle_time = max(0.0, self.quiet_since - self.t_on) if settled else None
            self.end_reason = "settled" if settled else "timeout"
            self.t_end = t
            self.end_disp = d
            self.end_angle = wrap_angle(q[self.qpos] - self.q_on[self.qpos])

    def end(self, t: float, q, x) -> None:
        """The window ends now, unsettled (the robot fell: nothing after it is a result)."""
        self.t_end = t
        self.end_reason = "fell"
        self.end_disp = float(displacement(x, self.x_on))
        self.end_angle = wrap_angle(q[self.qpos] - self.q_on[self.qpos])

    def metrics(self, tol: float, horizon: float, finished: bool) -> dict:
        """The dict of :data:`METRICS` (and the failure's own fields)."""
        e = self.event
        if self.state == "pending":
            return {**dict.fromkeys(METRICS), "joint": e.joint, "at": e.at, "mode": e.mode, "response": e.response}
        completed = (
            self.max_pos <= tol
            and self.max_rot <= tol
            and (e.response != "hold" or self.t_on >= horizon - 1e-9)
            and finished
        )
        return {
            "joint": e.joint,
            "at": self.t_on,
            "mode": e.mode,
            "response": e.response,
            "damping": e.damping,
            "detect_delay": e.detect_delay,
            "peak_ee_displacement": self.peak,
            "settled_ee_displacement": self.end_disp,
            "settle_time": self.settle_time,
            "first_acceleration": self.first_acc,
            "predicted_acceleration": self.a_pred,
            "settled_angle": self.end_angle,
            "predicted_swing": self.swing_pred,
            "task_completed": bool(completed),
            "max_task_error_after": self.max_err,
            "max_position_error_after": self.max_pos,
            "max_rotation_error_after": self.max_rot,
            "end_time": self.t_end,
            "end_reason": self.end_reason,
            "swing_period": self.swing_period,
        }


__all__ = ["FAILURE_METRICS", "METRICS", "SETTLE_TOL", "SETTLE_WINDOW", "Live", "displacement", "wrap_angle"]
