"""Runs with a plant in the loop, and joints that fail while the arm works (issue 8).

The loop (a control period dt, the plant stepping at its own timestep inside it)::

    plant.reset(q0); q_ref = q0                      # a physics run starts at rest at q0
    for t_k = k·dt:
        q̇_k = controller.step(plant.q, t_k, qd=plant.qd)
        plant.advance(q_ref, q̇_k, dt);  q_ref ← q_ref + dt·q̇_k

With the kinematic plant and no failures this is today's loop (:func:`ftqp.experiment.runner.run`
keeps its own loop for that case, bit for bit). ``tasks:`` (whole-body) runs on fixed-base robots
use this loop too (:mod:`ftqp.experiment.wholebody_physics`: :class:`FailureRun` with its end
effector, hold and record steps for a whole-body controller). Row k of the record holds t_k, the measured q_k,
and q̇_k: the commanded rate with the kinematic plant (what it executes exactly), the measured rate
at t_k with the mujoco plant.

**A failure** (``failures:`` of the config, :class:`ftqp.experiment.config.FailureSpec`) has two
instants on the physics clock, each rounded to the plant's timestep: the *onset* ``at``
(:meth:`ftqp.sim.plants.Plant.fail`: the joint loses its servo, ``free_swinging`` with viscous
``damping``, or stops, ``locked``) and the *detection* ``at + detect_delay``, when the response
starts: ``hold`` (every other joint locked where it is: :meth:`~ftqp.sim.plants.Plant.hold_others`;
the controller stops), ``brake_then_continue`` (the failed joint braked into a locked one:
:meth:`~ftqp.sim.plants.Plant.brake`; the controller goes on without it) or ``continue`` (the
controller goes on while it swings, its measured rate a passive disturbance). The controller
learns of the failure at its first step at or after the detection
(:meth:`ftqp.control.controllers.Controller.fail_joint`). A control period is split at these
instants, so a failure can happen at any physics step.

After the onset the run goes on until the failed joint has settled — |q̇_i| < :data:`SETTLE_TOL`
(1e-3 rad/s) at every control step for :data:`SETTLE_WINDOW` (0.5 s) — or ``settle_timeout`` s
have passed, and at least to the end of the horizon; after a ``hold`` the task error is measured
against the path's pose at the hold (the arm is meant to stop on its path), otherwise against the
moving path (held at its end pose after the end).

**Metrics** (one dict per failure, ``summary.json`` → ``failures``; :data:`METRICS`):
``peak_ee_displacement`` (m, largest distance of the end effector (the task frame) from where it
was at the onset, sampled at the control steps), ``settled_ee_displacement`` (at the end of the
failure's window), ``settle_time`` (s from the onset to the start of the quiet window, or None),
``first_acceleration`` (``qacc_i`` of the first physics step after the onset: with ``hold``,
zero damping and an arm at rest this is a_i (22)), ``predicted_acceleration`` (a_i of
:func:`ftqp.jointwise` at the onset configuration, with the inertia the plant simulates: the
failed joint keeps its motor rotor, so M_ii + ``dof_armature``; the paper's a_i when the model
has no armature), ``settled_angle`` (q_i at the end minus q_i
at the onset, wrapped to (−π, π], the convention of θ̂ (38–39)), ``predicted_swing`` (θ̂_i),
``task_completed`` (the arm stayed within ``tolerance`` of its path to the end: never for a
``hold`` of a moving arm) and ``max_task_error_after`` (the largest task error from the onset on).

**Joint limits** are off in the physics by default (``plant.joint_limits: false``): the
prediction θ̂ and the paper's measures know no limits, the servoed joints are kept inside them
by the controller's bounds, and MuJoCo's soft limit constraint is not a model of a real hard
stop; ``joint_limits: true`` lets a failed joint hit its stops.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ftqp.errors import ConfigError, InputError
from ftqp.measures.jointwise import jointwise
from ftqp.sim.plants import KinematicPlant, MujocoPlant, Plant

#: |q̇| below which a failed joint is still (rad/s or m/s)
SETTLE_TOL = 1e-3
#: how long it must stay so (s)
SETTLE_WINDOW = 0.5
#: what a failure run measures (issue 8, section 3): summary.json, sweep.csv and the campaign store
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


@dataclass(frozen=True)
class FailureEvent:
    """One failure to happen: as :class:`ftqp.experiment.config.FailureSpec`, validated."""

    joint: str
    at: float
    mode: str = "free_swinging"
    damping: float = 0.0
    detect_delay: float = 0.0
    response: str = "hold"


def events_from_config(cfg) -> list[FailureEvent]:
    return [
        FailureEvent(f.joint, float(f.at), f.mode, float(f.damping), float(f.detect_delay), f.response)
        for f in cfg.failures
    ]


def check_failures(cfg, robot, events=None, *, once: bool = True, horizon: float | None = None) -> list[FailureEvent]:
    """The failures of `cfg` (or `events`) checked against `robot`: a ConfigError naming the
    field and what is allowed (an unknown joint lists the joints). `once`: a joint may fail only
    once in the run (a sweep's failures are alternatives, each in its own branch). `horizon`
    (s, when given): a failure must happen within it (``at`` ≤ horizon)."""
    events = events_from_config(cfg) if events is None else list(events)
    seen = set()
    for i, e in enumerate(events):
        fld = f"failures.{i}"
        if e.joint not in robot.joint_names:
            raise ConfigError(
                f"unknown joint '{e.joint}'; allowed: the joints of {robot.name}: {', '.join(robot.joint_names)}",
                file=cfg.source,
                field=f"{fld}.joint",
            )
        if once and e.joint in seen:
            raise ConfigError(f"joint '{e.joint}' fails twice; a joint can fail once", file=cfg.source, field=fld)
        seen.add(e.joint)
        if e.mode not in ("free_swinging", "locked"):
            raise ConfigError(f"got {e.mode!r}; allowed: free_swinging, locked", file=cfg.source, field=f"{fld}.mode")
        if e.response not in ("hold", "brake_then_continue", "continue"):
            raise ConfigError(
                f"got {e.response!r}; allowed: hold, brake_then_continue, continue",
                file=cfg.source,
                field=f"{fld}.response",
            )
        if cfg.plant.type == "kinematic" and e.mode == "free_swinging":
            raise ConfigError(
                f"a free_swinging failure of joint '{e.joint}' needs physics: the kinematic plant has no mass; "
                "allowed: mode locked, or plant: {type: mujoco} (--plant mujoco)",
                file=cfg.source,
                field=f"{fld}.mode",
            )
        for name, v in (("at", e.at), ("damping", e.damping), ("detect_delay", e.detect_delay)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"got {v!r}; allowed: a finite number >= 0", file=cfg.source, field=f"{fld}.{name}")
        if horizon is not None and e.at > horizon + 1e-9:
            raise ConfigError(
                f"a failure at {e.at:g} s is past the run's horizon of {horizon:g} s; allowed: 0 <= at <= {horizon:g}",
                file=cfg.source,
                field=f"{fld}.at",
            )
    return events


def make_plant(cfg, robot) -> Plant:
    """The plant of a run config (``plant:``)."""
    p = cfg.plant
    if p.type == "kinematic":
        return KinematicPlant(robot)
    try:
        return MujocoPlant(robot, timestep=p.timestep, kp=p.servo.kp, kd=p.servo.kd, joint_limits=p.joint_limits)
    except InputError as exc:
        raise ConfigError(str(exc), file=cfg.source, field="plant") from None


@dataclass
class _Live:
    """A failure under way: its instants and what has been measured so far."""

    event: FailureEvent
    index: int  # joint index (q and q̇)
    t_on: float  # onset, plant time
    t_detect: float
    state: str = "pending"  # pending -> failed -> detected (-> done)
    known: bool = False  # the controller has been told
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
    rows_after: int = 0


@dataclass
class _Rows:
    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    x: list = field(default_factory=list)
    task_error: list = field(default_factory=list)
    position_error: list = field(default_factory=list)
    rotation_error: list = field(default_factory=list)
    f: list = field(default_factory=list)
    s: list = field(default_factory=list)
    infeasible: list = field(default_factory=list)
    step_us: list = field(default_factory=list)

    def copy(self) -> _Rows:
        return type(self)(**{k: list(v) for k, v in self.__dict__.items()})

    def records(self, n: int):
        from ftqp.experiment.records import Records

        rec = Records(len(self.t), n)
        for k, v in self.__dict__.items():
            if len(v):
                getattr(rec, k)[:] = np.asarray(v)
        rec.rows = len(self.t)
        return rec


class FailureRun:
    """A run of `setup` on `plant` with `events` (see the module docstring). :meth:`run_to` steps
    it; :meth:`branch` copies it (plant snapshot, controller copy, rows) to try a failure from
    here; :meth:`finish` runs it to its end. ``horizon`` is T (s), ``steps`` the rows up to T."""

    def __init__(self, setup, plant: Plant, events=(), *, horizon: float, steps: int, settle_timeout: float = 30.0):
        self.setup, self.plant = setup, plant
        self.ctrl = setup.controller
        self.dt = float(setup.config.dt)
        self.h = float(getattr(plant, "timestep", self.dt))
        self.T, self.steps = float(horizon), int(steps)
        self.settle_timeout = float(settle_timeout)
        self.tol = float(setup.config.tolerance)
        self.physics = isinstance(plant, MujocoPlant)
        self.names = list(setup.robot.joint_names)
        plant.reset(setup.q0)
        self.q_ref = np.array(setup.q0, dtype=float)
        self.k = 0
        self.rows = _Rows()
        self.held_at: float | None = None  # plant time of a hold: the controller stops
        self.live: list[_Live] = []
        for e in events:
            self.add(e)

    # -- failures ---------------------------------------------------------------------------------
    def _round(self, t: float) -> float:
        return round(t / self.h) * self.h

    def add(self, e: FailureEvent) -> None:
        """Schedule failure `e` (its onset must not be in the past)."""
        if e.joint not in self.names:
            raise InputError(f"unknown joint '{e.joint}'; joints: {', '.join(self.names)}")
        t_on = self._round(e.at)
        if t_on < self.plant.time - 1e-12:
            raise InputError(f"failure of {e.joint} at {e.at} s is in the past (the plant is at {self.plant.time} s)")
        self.live.append(_Live(e, self.names.index(e.joint), t_on, self._round(e.at + e.detect_delay)))

    def _ee(self, q) -> np.ndarray:
        task = self.setup.task
        task.update(np.asarray(q, dtype=float))
        return task.position()

    def _onset(self, f: _Live) -> None:
        e = f.event
        self.plant.fail(e.joint, e.mode, e.damping)
        f.state = "failed"
        f.q_on = self.plant.q
        f.x_on = self._ee(f.q_on)
        robot = self.setup.robot
        jw = jointwise(robot, f.q_on)
        # a_i (22) with the inertia the plant gives the failed joint: its motor rotor stays attached
        # (dof_armature is kept), so M_ii + armature_i when the robot was loaded without it
        rotor = 0.0 if getattr(robot, "armature", False) else float(robot.model.dof_armature[robot.joint_dof[f.index]])
        mii = float(jw.mii[f.index])
        f.a_pred = float(jw.a[f.index]) * (mii / (mii + rotor) if rotor > 0 and mii > 0 else 1.0)
        f.swing_pred = float(jw.swing[f.index])

    def _detect(self, f: _Live) -> None:
        e = f.event
        if e.response == "hold":
            if self.held_at is None:
                self.plant.hold_others(e.joint)
                self.held_at = self.plant.time
        elif e.response == "brake_then_continue" and e.mode == "free_swinging":
            self.plant.brake(e.joint)
        f.state = "detected"

    def _events_at(self, t: float) -> None:
        for f in self.live:
            if f.state == "pending" and f.t_on <= t + 1e-12:
                self._onset(f)
        for f in self.live:
            if f.state == "failed" and f.t_detect <= t + 1e-12:
                self._detect(f)

    def _advance(self, qd: np.ndarray) -> None:
        """One control period from the current time, split at the failures' instants."""
        t0 = self.plant.time
        t_end = t0 + self.dt
        done = 0.0
        while True:
            t = t0 + done
            self._events_at(t)
            if any(f.first_acc is None and f.state != "pending" for f in self.live) and self.physics:
                seg = self.h
            else:
                nxt = [
                    g
                    for f in self.live
                    for g in ((f.t_on,) if f.state == "pending" else (f.t_detect,) if f.state == "failed" else ())
                    if t + 1e-12 < g < t_end - 1e-12
                ]
                seg = (min(nxt) - t) if nxt else self.dt - done  # exactly dt when nothing splits the period
            if self.physics:
                seg = min(max(self.h, round(seg / self.h) * self.h), self.dt - done)
            if seg <= 1e-12:
                break
            self.plant.advance(self.q_ref + done * qd, qd, seg)
            if self.physics:
                for f in self.live:
                    if f.first_acc is None and f.state != "pending":
                        f.first_acc = float(self.plant.qacc[f.index])
            done += seg
            if done >= self.dt - 1e-12:
                break
        self.q_ref = self.q_ref + self.dt * qd

    # -- stepping ---------------------------------------------------------------------------------
    def _tell(self, t: float) -> None:
        for f in self.live:
            if f.state == "detected" and not f.known and f.event.response != "hold":
                mode = "locked" if f.event.response == "brake_then_continue" else f.event.mode
                self.ctrl.fail_joint(f.event.joint, mode)
                f.known = True

    def step(self) -> None:
        """One control period: a row of the record, then the plant advances."""
        import time

        t = self.k * self.dt
        self._events_at(self.plant.time)
        q, qd_meas = self.plant.q, self.plant.qd
        ctrl = self.ctrl
        us = 0.0
        if self.held_at is None:
            self._tell(t)
            t0 = time.perf_counter_ns()
            qd = np.asarray(ctrl.step(q, t, qd=qd_meas), dtype=float)
            us = (time.perf_counter_ns() - t0) * 1e-3
            if qd.shape != q.shape or not np.all(np.isfinite(qd)):
                from ftqp.errors import RunFailed

                raise RunFailed(f"the controller returned invalid joint rates at t = {t:.6g} s: {qd.tolist()}")
        else:
            self._held(q, qd_meas)  # the errors against the task's pose at the hold; no step
            qd = np.zeros(self.plant.nv)
            ctrl.info.s, ctrl.info.infeasible = 1.0, False
        info = ctrl.info
        x = self._ee(q)
        self._record(t, q, qd_meas if self.physics else qd, x, info, us)
        self._measure(t, q, qd_meas, x, info)
        self._advance(qd)
        self.k += 1

    def _held(self, q, qd) -> None:
        """After a hold: the controller's task errors at q against the path's pose at the hold
        (the arm is meant to stop on its path); the controller does not step."""
        self.ctrl._kinematics(q, self.held_at)

    def _record(self, t: float, q, qd, x, info, us: float) -> None:
        """Row k of the record (:class:`_Rows`)."""
        r = self.rows
        r.t.append(t)
        r.q.append(q)
        r.qd.append(qd)
        r.x.append(x)
        r.task_error.append(info.task_error)
        r.position_error.append(info.position_error)
        r.rotation_error.append(info.rotation_error)
        r.f.append(info.f)
        r.s.append(info.s)
        r.infeasible.append(info.infeasible)
        r.step_us.append(us)

    @staticmethod
    def displacement(x, x_on) -> np.ndarray | float:
        """How far the end effector is from where it was at the onset (m): ‖x − x_on‖, over the
        last axis (one value per row of a stack of x)."""
        return np.linalg.norm(np.asarray(x) - x_on, axis=-1)

    def _measure(self, t: float, q, qd, x, info) -> None:
        for f in self.live:
            if f.state == "pending" or f.t_end is not None:
                continue
            f.rows_after += 1
            d = float(self.displacement(x, f.x_on))
            f.peak = max(f.peak, d)
            f.max_err = max(f.max_err, info.task_error)
            f.max_pos = max(f.max_pos, info.position_error)
            f.max_rot = max(f.max_rot, info.rotation_error)
            i = f.index
            if abs(qd[i]) < SETTLE_TOL:
                if f.quiet_since is None:
                    f.quiet_since = t
            else:
                f.quiet_since = None
            settled = f.quiet_since is not None and t - f.quiet_since >= SETTLE_WINDOW - 1e-9
            timed_out = t - f.t_on >= self.settle_timeout - 1e-9
            if settled or timed_out:
                f.settle_time = max(0.0, f.quiet_since - f.t_on) if settled else None
                f.t_end = t
                f.end_disp = d
                f.end_angle = wrap_angle(q[i] - f.q_on[i])

    def done(self) -> bool:
        if self.k < self.steps:
            return False
        return all(f.t_end is not None for f in self.live)

    def finish(self, progress=None) -> FailureRun:
        """Run on to the end: the horizon, then until every failure has ended."""
        while not self.done():
            self.step()
            if progress is not None:
                progress(self)
        return self

    def run_to(self, t: float) -> None:
        """Step until the plant time reaches `t` (rounded down to a control step)."""
        while (self.k + 1) * self.dt <= t + 1e-9:
            self.step()

    # -- branching ------------------------------------------------------------------------------
    def snapshot(self) -> dict:
        return {
            "plant": self.plant.snapshot(),
            "q_ref": self.q_ref.copy(),
            "k": self.k,
            "rows": self.rows.copy(),
            "ctrl": self.ctrl,
            "held_at": self.held_at,
            "live": copy.deepcopy(self.live),
        }

    def restore(self, snap: dict) -> None:
        self.plant.restore(snap["plant"])
        self.q_ref = snap["q_ref"].copy()
        self.k = snap["k"]
        self.rows = snap["rows"].copy()
        self.ctrl = snap["ctrl"]
        self.held_at = snap["held_at"]
        self.live = copy.deepcopy(snap["live"])

    def fork(self) -> None:
        """Give this run its own copy of the controller (so a failure told to it stays in this
        branch); see :class:`ftqp.control.controllers.Controller` on copies."""
        self.ctrl = copy.deepcopy(self.ctrl)

    # -- results ---------------------------------------------------------------------------------
    def metrics(self) -> list[dict]:
        """One dict per failure (:data:`METRICS`)."""
        out = []
        for f in self.live:
            e = f.event
            if f.state == "pending":
                out.append(
                    {**dict.fromkeys(METRICS), "joint": e.joint, "at": e.at, "mode": e.mode, "response": e.response}
                )
                continue
            completed = (
                f.max_pos <= self.tol
                and f.max_rot <= self.tol
                and (e.response != "hold" or f.t_on >= self.T - 1e-9)
                and self.k >= self.steps
            )
            out.append(
                {
                    "joint": e.joint,
                    "at": f.t_on,
                    "mode": e.mode,
                    "response": e.response,
                    "damping": e.damping,
                    "detect_delay": e.detect_delay,
                    "peak_ee_displacement": f.peak,
                    "settled_ee_displacement": f.end_disp,
                    "settle_time": f.settle_time,
                    "first_acceleration": f.first_acc,
                    "predicted_acceleration": f.a_pred,
                    "settled_angle": f.end_angle,
                    "predicted_swing": f.swing_pred,
                    "task_completed": bool(completed),
                    "max_task_error_after": f.max_err,
                    "max_position_error_after": f.max_pos,
                    "max_rotation_error_after": f.max_rot,
                    "end_time": f.t_end,
                }
            )
        return out

    def records(self):
        return self.rows.records(self.setup.robot.nq)


def light_verdict(run: FailureRun) -> tuple[str, list[str]]:
    """The verdict of a (branch) run from its rows, without writing files: the task error
    against the tolerance, joint limits and scaled steps (:func:`ftqp.experiment.verdict.verdict`)."""
    from ftqp.experiment.runner import _limit_violation, _tracking
    from ftqp.experiment.verdict import verdict

    rec = run.records()
    s = run.setup
    summary = {
        "completed": True,
        "steps": rec.rows,
        "tolerance": s.config.tolerance,
        "start_check": s.start_check,
        "max_limit_violation": _limit_violation(s.robot, rec.view("q")),
        "infeasible_steps": int(rec.view("infeasible").sum()),
        "min_task_velocity_scale": float(rec.view("s").min()),
        **_tracking(s, rec),
    }
    return verdict(summary)


__all__ = [
    "METRICS",
    "SETTLE_TOL",
    "SETTLE_WINDOW",
    "FailureEvent",
    "FailureRun",
    "check_failures",
    "events_from_config",
    "light_verdict",
    "make_plant",
    "wrap_angle",
]


# -- the run loop's side (ftqp.experiment.runner.run) ------------------------------------------------
def in_loop(cfg) -> bool:
    """Whether a run config needs the plant loop (a mujoco plant or failures)."""
    return cfg.plant.type != "kinematic" or bool(cfg.failures)


def plant_run(setup, horizon: float, steps: int, events=None) -> FailureRun:
    """The :class:`FailureRun` of a built config (its plant, its failures checked against the robot)."""
    cfg = setup.config
    events = check_failures(cfg, setup.robot, events, horizon=horizon)
    plant = make_plant(cfg, setup.robot)
    return FailureRun(setup, plant, events, horizon=horizon, steps=steps, settle_timeout=cfg.settle_timeout)


def loop(run: FailureRun, progress: bool) -> None:
    """Run `run` to its end with the run loop's progress display (the horizon's steps; after
    them, the settling of the failures)."""
    from ftqp.experiment.progress import progress as _progress

    with _progress(progress) as bar:
        job = bar.add_task(run.setup.config.name or run.setup.config.stem, total=run.steps)
        every = max(1, run.steps // 200)

        def show(r: FailureRun) -> None:
            if r.k % every == 0:
                bar.update(job, completed=min(r.k, r.steps))

        run.finish(show)
        bar.update(job, completed=run.steps)


def summary_part(run: FailureRun) -> dict:
    """What a plant run adds to ``summary.json``: ``plant`` and ``failures``."""
    p = run.plant
    plant = {"type": "mujoco" if run.physics else "kinematic"}
    if run.physics:
        plant.update(
            timestep=p.timestep,
            kp=p.kp.tolist(),
            kd=p.kd.tolist(),
            joint_limits=bool(p._args["joint_limits"]),
        )
    return {"plant": plant, "failures": run.metrics(), "settle_timeout": run.settle_timeout}


def write_failure_plots(run: FailureRun, out_dir) -> dict:
    """For each failure: its joint's angle change against θ̂ and the end effector's displacement
    from where it was at the onset, over time. Returns {name: path}."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    rec = run.records()
    t, q, x = rec.view("t"), rec.view("q"), rec.view("x")
    files = {}
    for f in run.live:
        if f.state == "pending":
            continue
        after = t >= f.t_on - 1e-12
        ta = t[after] - f.t_on
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        ang = q[after, f.index] - f.q_on[f.index]
        ax1.plot(ta, ang, label=f"{f.event.joint}: q − q(onset)")
        ax1.axhline(f.swing_pred, color="C3", ls="--", label=f"predicted swing θ̂ = {f.swing_pred:.3g} rad")
        ax1.set_ylabel("angle change (rad)")
        ax1.legend(loc="best", fontsize=8)
        ax1.set_title(f"{f.event.joint} fails ({f.event.mode}, {f.event.response}) at t = {f.t_on:.3g} s")
        ax2.plot(ta, run.displacement(x[after], f.x_on))
        ax2.set_xlabel("time after the failure (s)")
        ax2.set_ylabel("end-effector displacement (m)")
        fig.tight_layout()
        name = f"failure_{f.event.joint}.png"
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        files[f"failure_{f.event.joint}"] = str(out_dir / name)
    return files


def parse_fail(text: str) -> tuple[str, float]:
    """``JOINT@TIME`` (the CLI's ``--fail q2@4.25``) -> (joint, time); an InputError otherwise."""
    joint, sep, at = str(text).rpartition("@")
    try:
        t = float(at)
    except ValueError:
        t = float("nan")
    if not sep or not joint or not (math.isfinite(t) and t >= 0.0):
        raise InputError(f"--fail takes JOINT@TIME (a joint name, a time >= 0 s), e.g. q2@4.25; got {text!r}")
    return joint, t


def apply_overrides(cfg, plant: str | None = None, fail=None, **spec) -> None:
    """Command-line overrides of a loaded config, checked as the config is: ``plant`` (kinematic |
    mujoco), ``fail`` (a list of ``JOINT@TIME``) with ``spec`` (mode, damping, detect_delay,
    response: the same for each; None keeps the default)."""
    from ftqp.experiment.config import FailureSpec, check_plant

    if plant is not None:
        if plant not in ("kinematic", "mujoco"):
            raise InputError(f"--plant {plant!r}: allowed: kinematic, mujoco")
        cfg.plant.type = plant
    if fail:
        given = {k: v for k, v in spec.items() if v is not None}
        try:
            cfg.failures = [FailureSpec(joint=j, at=t, **given) for j, t in map(parse_fail, fail)]
        except ValueError as exc:  # pydantic: a bad mode / response / number
            raise InputError(f"--fail options: {exc}") from None
    check_plant(cfg)
