"""The one loop of every run: a controller drives a plant for a control period at a time, the
records take a row per period, and failures are events on the plant's clock
(:mod:`ftqp.experiment.loop.failures`).

The loop (a control period dt; a physics plant steps at its own timestep inside it)::

    plant.reset(q0); q_ref = q0                      # a physics run starts at rest at q0
    for t_k = k·dt:
        q̇_k = controller.step(plant.q, t_k, qd=plant.qd)
        plant.advance(q_ref, q̇_k, dt);  q_ref ← q_ref + dt·q̇_k

At the acceleration level (``setup.torque``) the torque plant (:class:`ftqp.sim.torque_plant.TorquePlant`)
calls the controller itself, inside its physics step (``mj_step1`` → ``controller.step(q, v, t)``
→ ``mj_step2``: the controller sees the state of the step it drives); the loop is the same, only
the push into the plant differs (:meth:`Run._push`)::

    for t_k = k·dt:
        plant.advance(timed(controller), dt)         # τ_k = controller.step(q_k, v_k, t_k) at its first step,
                                                     # held for the period (zero-order hold)
        row k: t_k, q_k, v_k, τ_k, the QP's contact forces at t_k

The kinematic plant (:class:`ftqp.sim.plants.KinematicPlant`) executes the command exactly
(q ← q + dt·q̇, ``mj_integratePos`` when nq ≠ nv); the mujoco plant servos the robot's model to
it. Row k of the records (:class:`ftqp.experiment.records.Records`) holds t_k, the measured q_k,
and q̇_k: the commanded rate on the kinematic plant, the measured rate at t_k on a physics plant.
A control period is split at the failures' instants, so a failure can happen at any physics step.

:meth:`Run.snapshot` / :meth:`Run.restore` / :meth:`Run.fork` let a sweep branch a failure from
any time of one run (:mod:`ftqp.experiment.sweep`).
"""

from __future__ import annotations

import copy
import time

import mujoco
import numpy as np

from ftqp.control.acceleration.assembly import all_finite
from ftqp.control.controllers import Controller
from ftqp.control.limits.com_support import ComSupport
from ftqp.errors import InputError, RunFailed
from ftqp.experiment.loop import nominal, settle, torque_row
from ftqp.experiment.loop.failures import Live, displacement
from ftqp.experiment.records import Records
from ftqp.sim.plants import MujocoPlant
from ftqp.sim.torque_plant import TorquePlant


class _Timed:
    """The controller as the torque plant calls it: its step timed, its τ checked."""

    __slots__ = ("run",)

    def __init__(self, run):
        self.run = run

    def step(self, q, v, t):
        r = self.run
        t0 = time.perf_counter_ns()
        tau = np.asarray(r.ctrl.step(q, v, t), dtype=float)
        r._us = (time.perf_counter_ns() - t0) * 1e-3
        if tau.shape != (r.plant.nv,) or not all_finite(tau):
            raise RunFailed(f"the controller returned invalid torques at t = {t:.6g} s: {tau.tolist()}")
        return tau


class Run:
    """A run of `setup` on its plant with its failure events (or `events`); :meth:`step` takes
    one control period, :meth:`finish` runs to the end (the horizon, then until every failure has
    ended). ``settle_timeout`` defaults to the config's; ``periodic_stop``: a conservative free
    swing after a hold ends after one period (:mod:`ftqp.experiment.loop.settle`)."""

    def __init__(self, setup, events=None, *, settle_timeout: float | None = None, periodic_stop: bool = False):
        cfg = setup.config
        self.setup, self.plant = setup, setup.plant
        self.ctrl = setup.controller
        self.dt = float(cfg.dt)
        self.h = float(getattr(self.plant, "timestep", self.dt))
        self.T, self.steps = float(setup.horizon), int(setup.steps)
        self.settle_timeout = float(cfg.settle_timeout if settle_timeout is None else settle_timeout)
        self.tol = float(cfg.tolerance)
        self.periodic_stop = bool(periodic_stop)
        self._x_rows = 0  # rows of rec.x computed from their q (positions)
        self.physics = isinstance(self.plant, (MujocoPlant, TorquePlant))
        #: the acceleration level on the torque plant: the plant calls the controller (_Timed)
        self.torque = isinstance(self.plant, TorquePlant)
        self._timed = _Timed(self)
        self._us: float | None = None
        wb = setup.wb
        self.names = list(wb.joint_names)
        self._joint_dof = np.asarray(wb.joint_dof, dtype=int)
        self._joint_qpos = np.asarray(wb.joint_qpos, dtype=int)
        self._model = wb.model
        self._data = mujoco.MjData(self._model)
        self._frames = list(setup.frames)
        self._flat = wb.nq == wb.nv
        self.plant.reset(setup.q0)
        self.q_ref = np.array(setup.q0, dtype=float)
        self.k = 0
        points = getattr(self.ctrl, "points", []) if self.torque else []
        self.rec = Records(
            self.steps, wb.nq, wb.nv, 3 * len(self._frames), [t.name for t in setup.tasks], len(setup.limits),
            ntau=wb.nv if self.torque else 0, npoints=sum(cp.k for cp in points), ncontacts=len(points),
        )  # fmt: skip
        #: torque runs: the plant time the robot fell at (None: it did not), and why
        self.fell_at: float | None = None
        self.fell_why: str | None = None
        self._base0 = float(self.plant.q[wb.free_qpos + 2]) if self.torque and wb.free_qpos >= 0 else None
        self._fall_height = float(cfg.plant.fall_height)
        self._contact_bodies = {int(cp.body) for cp in points}
        self._contact_body_names = [mujoco.mj_id2name(self._model, mujoco.mjtObj.mjOBJ_BODY, cp.body) for cp in points]
        self.held_at: float | None = None  # plant time of a hold: the controller stops
        self.live: list[Live] = []
        self.failure: BaseException | None = None  # what stopped the run early, if anything
        self._hold_constants: tuple | None = None  # (controller, settle._constants of it)
        self._nominal: tuple | None = None  # the compiled nominal period's record (nominal.fast_path)
        self._torque_row: tuple | None = None  # the compiled torque row's record (torque_row.record)
        self._contact_layout: tuple | None = None  # (frame − geom offset, stride) of MuJoCo's contacts
        self._shared: tuple | None = None  # (controller, its kept state): shared with a branch (fork)
        for e in setup.events if events is None else events:
            self.add(e)

    # -- failures ---------------------------------------------------------------------------------
    def _round(self, t: float) -> float:
        return round(t / self.h) * self.h

    def add(self, e) -> None:
        """Schedule failure `e` (its onset must not be in the past)."""
        if e.joint not in self.names:
            raise InputError(f"unknown joint '{e.joint}'; joints: {', '.join(self.names)}")
        t_on = self._round(e.at)
        if t_on < self.plant.time - 1e-12:
            raise InputError(
                f"failure of {e.joint} at {e.at:.12g} s is in the past (the plant is at {self.plant.time:.12g} s)"
            )
        i = self.names.index(e.joint)
        self.live.append(
            Live(e, i, int(self._joint_dof[i]), int(self._joint_qpos[i]), t_on, self._round(e.at + e.detect_delay))
        )

    def _ee(self, q) -> np.ndarray:
        """The end-effector frames' positions at q, stacked (3 per frame)."""
        d = self._data
        d.qpos[:] = q
        mujoco.mj_kinematics(self._model, d)
        if not self._frames:
            return np.zeros(0)
        return np.concatenate([(d.site_xpos if site else d.xpos)[i] for site, i in self._frames])

    def _onset(self, f: Live) -> None:
        e = f.event
        self.plant.fail(e.joint, e.mode, e.damping)
        f.state = "failed"
        f.q_on = self.plant.q
        f.x_on = self._ee(f.q_on)
        f.row_on = self.rec.rows
        if self._flat or self.torque:  # the paper's a_i and θ̂_i (a floating base: with the base held too)
            f.predict(self.setup.robot, f.q_on)

    def _detect(self, f: Live) -> None:
        e = f.event
        f.row_detect = self.rec.rows
        if self.torque:  # the controller responds itself (_tell); the plant brakes a brake_then_continue
            if e.response == "brake_then_continue" and e.mode == "free_swinging":
                self.plant.brake(e.joint)
            if e.response == "hold" and self.held_at is None:
                self.held_at = self.plant.time
            f.state = "detected"
            return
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

    def _push(self, qd, done: float, seg: float) -> None:
        """The plant advances `seg` s from `done` s into the period: the servo/kinematic plant
        with the command q̇ (its reference q_ref ⊕ done·q̇), the torque plant calling the
        controller itself (``qd`` None)."""
        if self.torque:
            self.plant.advance(self._timed, seg)
        else:
            self.plant.advance(self._ref(qd, done), qd, seg)

    def _advance(self, qd: np.ndarray | None) -> None:
        """One control period from the current time, split at the failures' instants."""
        if not self.live:  # nothing splits the period
            if self.torque:  # the plant calls the controller
                self.plant.advance(self._timed, self.dt)
                return
            self.plant.advance(self.q_ref, qd, self.dt)
            if self.physics:  # the servo's reference (the kinematic plant executes q̇ itself)
                self.q_ref = self._ref(qd, self.dt)
            return
        t0 = self.plant.time
        t_end = t0 + self.dt
        done = 0.0
        while True:
            t = t0 + done
            self._events_at(t)
            if self.physics and any(f.first_acc is None and f.state != "pending" for f in self.live):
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
            self._push(qd, done, seg)
            if self.physics:
                for f in self.live:
                    if f.first_acc is None and f.state != "pending":
                        f.first_acc = float(self.plant.qacc[f.dof])
            done += seg
            if done >= self.dt - 1e-12:
                break
        if not self.torque:
            self.q_ref = self._ref(qd, self.dt)

    def _ref(self, qd: np.ndarray, s: float) -> np.ndarray:
        """The servo reference s seconds into the period: q_ref ⊕ s·q̇ (``mj_integratePos`` when nq ≠ nv)."""
        if self._flat:
            return self.q_ref + s * qd
        return self.setup.wb.integrate(self.q_ref, qd, s) if s else self.q_ref

    def _tell(self) -> None:
        for f in self.live:
            if f.state != "detected" or f.known:
                continue
            e = f.event
            if self.torque or e.response != "hold":
                self._own()
            if self.torque:  # the acceleration level: told of every failure, and holds itself
                mode = "locked" if e.response == "brake_then_continue" else e.mode
                self.ctrl.fail_joint(e.joint, mode, e.damping if mode == "free_swinging" else None)
                if e.response == "hold":
                    self.ctrl.hold()
                f.known = True
            elif e.response != "hold":
                self.ctrl.fail_joint(e.joint, "locked" if e.response == "brake_then_continue" else e.mode)
                f.known = True

    # -- stepping ---------------------------------------------------------------------------------
    def step(self) -> None:
        """One control period: a row of the records, then the plant advances (the torque plant:
        the plant advances calling the controller, then the row)."""
        if self.torque:
            return self._step_torque()
        t = self.k * self.dt
        live = self.live
        if live:
            self._events_at(self.plant.time)
        elif self._step_nominal(t):
            return
        q, qd_meas = self.plant.q, self.plant.qd
        ctrl = self.ctrl
        us = 0.0
        if self.held_at is None:
            if live:
                self._tell()  # may give the branch its own controller (fork, _own)
                ctrl = self.ctrl
            t0 = time.perf_counter_ns()
            qd = np.asarray(ctrl.step(q, t, qd=qd_meas), dtype=float)
            us = (time.perf_counter_ns() - t0) * 1e-3
            if qd.shape != qd_meas.shape or not np.all(np.isfinite(qd)):
                raise RunFailed(f"the controller returned invalid joint rates at t = {t:.6g} s: {qd.tolist()}")
        else:  # after a hold: the errors against the tasks' references at the hold; no step
            ctrl.observe(q, self.held_at, qd_meas)
            qd = np.zeros(self.plant.nv)
            ctrl.info.s, ctrl.info.infeasible = 1.0, False
        info = ctrl.info
        watched = [f for f in live if f.state != "pending" and f.t_end is None] if live else ()
        x = self._ee(q) if watched else None  # the other rows' positions: after the loop (positions)
        self._record(t, q, qd_meas if self.physics else qd, x, info, us)
        for f in watched:
            f.measure(t, q, qd_meas, x, info, self.settle_timeout)
        self._advance(qd)
        self.k += 1

    def _step_nominal(self, t: float) -> bool:
        """:meth:`step` before any failure with the row and the plant's period in one compiled call
        (:mod:`ftqp.experiment.loop.nominal`: the same numbers); False when it cannot (nothing done)."""
        fast = nominal.fast_path(self)
        if fast is None:
            return False
        plant, ctrl, rec = self.plant, self.ctrl, self.rec
        k = rec.rows
        if k >= rec.capacity:
            rec.reserve(k + 1)
            fast = nominal.fast_path(self)
        if nominal.compiled(fast):  # the step too (ftqp.control.compiled_step), then the period
            table, fns, servo, step, clock = fast
            rc = nominal.step_period(step.array, ctrl._rec, table, fns, servo, k, t, self.q_ref, clock)
            if rc != 1:
                ctrl.took_compiled_step()
                if rc == 2:  # q_ref not finite: the Python loop's row and report
                    self._record(t, plant.q, plant.qd, None, ctrl.info, 0.0)
                    self._advance(step.qd.copy())
                rec.rows = k + 1
                self.k += 1
                return True
        q, qd_meas = plant.q, plant.qd
        t0 = time.perf_counter_ns()
        qd = np.asarray(ctrl.step(q, t, qd=qd_meas), dtype=float)
        us = (time.perf_counter_ns() - t0) * 1e-3
        if qd.shape != qd_meas.shape:
            raise RunFailed(f"the controller returned invalid joint rates at t = {t:.6g} s: {qd.tolist()}")
        info = ctrl.info
        table, fns, servo = fast[:3]
        # an arm controller's StepInfo has no ``stuck``: False, as _record's getattr gives
        if nominal.period(
            table, fns, servo, k, t, info.task_error, info.position_error, info.rotation_error, info.f,
            float(info.s), bool(info.infeasible), False, us, qd, self.q_ref,
        ):  # fmt: skip
            if not np.all(np.isfinite(qd)):
                raise RunFailed(f"the controller returned invalid joint rates at t = {t:.6g} s: {qd.tolist()}")
            self._record(t, q, qd_meas, None, info, us)
            self._advance(qd)  # a non-finite reference: the plant reports it
        rec.rows = k + 1
        self.k += 1
        return True

    def _step_torque(self) -> None:
        """One control period of the torque plant: it advances, calling the controller at the
        period's first physics step (the state q_k, v_k at t_k); row k holds that state, the
        controller's τ and the QP's contact forces (in one compiled call after the period,
        :mod:`ftqp.experiment.loop.torque_row`; the same numbers as :meth:`_torque_row_python`)."""
        t = self.k * self.dt
        live = self.live
        if live:
            self._events_at(self.plant.time)
            self._tell()
        fast = torque_row.record(self) if torque_row.ENABLED else None
        if fast is None:
            return self._step_torque_python(t)
        rec, plant = self.rec, self.plant
        k = rec.rows
        if k >= rec.capacity:
            rec.reserve(k + 1)
            fast = torque_row.record(self)
        d = plant.data
        watched = [f for f in live if f.state != "pending" and f.t_end is None] if live else ()
        if watched:
            q, v = plant.q, plant.qd
            x = self._ee(q)
            rec.x[k] = x
        rec.q[k] = d.qpos  # the state at t_k (the period does not start before the controller's step)
        rec.qd[k] = d.qvel
        self._us = None
        self._advance(None)
        if self._us is None:
            raise RunFailed(f"the torque plant did not call the controller in the period at t = {t:.6g} s")
        ctrl = self.ctrl
        info = ctrl.info
        table, errs, scalars, flags = fast
        scalars[:] = (t, info.task_error, info.position_error, info.rotation_error, info.f, info.s, self._us)
        flags[0], flags[1] = info.infeasible, bool(getattr(info, "stuck", False))
        objs = getattr(ctrl, "tasks", None)
        for j, task in enumerate(self.setup.tasks):  # as _record
            if task.source is None:
                errs[2 * j], errs[2 * j + 1] = info.position_error, info.rotation_error
            elif task.error_kind == "frame":
                errs[2 * j], errs[2 * j + 1] = objs[j].position_error, objs[j].rotation_error
            else:
                errs[2 * j], errs[2 * j + 1] = objs[j].joint_error, 0.0
        margin = torque_row.margin
        for i, lim in enumerate(getattr(ctrl, "limits", ())):  # lim.inside_margin(), the same numbers
            if type(lim) is ComSupport:
                rec.com_margin[k, i] = margin(lim.offsets, lim.margin, lim.normals @ lim.com_xy())
            else:
                rec.com_margin[k, i] = lim.inside_margin()
        ncon = int(d.ncon)
        geom, frame, stride = 0, 0, 0
        if ncon:  # contact 0's geom and frame fields, the contacts sizeof(mjContact) apart
            g = d.contact.geom
            geom, layout = g.ctypes.data, self._contact_layout
            if layout is None:
                layout = self._contact_layout = (d.contact.frame.ctypes.data - geom, g.strides[0])
            frame, stride = geom + layout[0], layout[1]
        code = torque_row.row(
            table, k, scalars, flags, info.tau, info.forces, ncon, geom, frame, stride, self.fell_at is None
        )
        rec.rows = k + 1
        for f in watched:
            f.measure(t, q, v, x, info, self.settle_timeout)
        if code:
            self._fell(code)
        self.k += 1

    def _fell(self, code: int) -> None:
        """The fall :func:`.torque_row.row` found (its code: 1 the base dropped, 2 + a body's id)."""
        p = self.plant
        if code == 1:
            self.fell_at, self.fell_why = p.time, f"the base dropped more than fall_height = {self._fall_height:g} m"
            return
        body = code - 2
        name = mujoco.mj_id2name(p.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body {body}"
        self.fell_at, self.fell_why = p.time, f"body '{name}' (not a contact's) touched the floor"

    def _step_torque_python(self, t: float) -> None:
        """:meth:`_step_torque` in Python (MuJoCo's ``mj_contactForce`` not reachable, or
        :data:`.torque_row.ENABLED` False); the failures' events are done."""
        q, v = self.plant.q, self.plant.qd
        self._us = None
        watched = [f for f in self.live if f.state != "pending" and f.t_end is None]
        x = self._ee(q) if watched else None
        self._advance(None)
        if self._us is None:
            raise RunFailed(f"the torque plant did not call the controller in the period at t = {t:.6g} s")
        info = self.ctrl.info
        self._record(t, q, v, x, info, self._us)
        self._torque_row_python(self.rec.rows - 1, info)
        for f in watched:
            f.measure(t, q, v, x, info, self.settle_timeout)
        if self.fell_at is None:
            self._check_fall()
        self.k += 1

    def _torque_row_python(self, k: int, info) -> None:
        """Row k's torque columns (τ, the QP's normal forces and friction ratios, the floor's
        forces on the contact bodies) in Python."""
        rec = self.rec
        rec.tau[k] = info.tau
        off = 0
        for cp in self.ctrl.points:  # n·f and ‖f_t‖/f_n per point, with the normal of this step
            f = info.forces[off : off + cp.k].ravel()
            rec.normal_force[k, off : off + cp.k] = cp.normal_forces(f)
            rec.friction_ratio[k, off : off + cp.k] = cp.tangential_ratio(f)
            off += cp.k
        measured = self.plant.contact_forces()
        for i, name in enumerate(self._contact_body_names):
            rec.contact_force[k, 3 * i : 3 * i + 3] = measured.get(name, 0.0)

    def _check_fall(self) -> None:
        """Fallen: the base more than ``plant.fall_height`` below its start, or a body other
        than a contact's touching the floor (at the end of the period)."""
        p = self.plant
        d = p.data
        if self._base0 is not None and self._base0 - float(d.qpos[self.setup.wb.free_qpos + 2]) > self._fall_height:
            self.fell_at, self.fell_why = p.time, f"the base dropped more than fall_height = {self._fall_height:g} m"
            return
        if p.floor < 0:
            return
        m = p.model
        for i in range(d.ncon):
            g1, g2 = int(d.contact[i].geom[0]), int(d.contact[i].geom[1])
            if p.floor not in (g1, g2):
                continue
            body = int(m.geom_bodyid[g2 if g1 == p.floor else g1])
            if body not in self._contact_bodies:
                name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body) or f"body {body}"
                self.fell_at, self.fell_why = p.time, f"body '{name}' (not a contact's) touched the floor"
                return

    def _record(self, t: float, q, qd, x, info, us: float) -> None:
        rec = self.rec
        k = rec.rows
        rec.reserve(k + 1)
        rec.t[k], rec.q[k], rec.qd[k] = t, q, qd
        if x is not None:
            rec.x[k] = x
        rec.task_error[k], rec.position_error[k], rec.rotation_error[k] = (
            info.task_error, info.position_error, info.rotation_error,
        )  # fmt: skip
        rec.f[k], rec.s[k], rec.infeasible[k] = info.f, info.s, info.infeasible
        rec.stuck[k] = bool(getattr(info, "stuck", False))
        rec.step_us[k] = us
        err = rec.err[k]
        ctrl = self.ctrl  # this run's controller (a branch's copy after fork), its tasks and limits
        objs = getattr(ctrl, "tasks", None)
        for j, task in enumerate(self.setup.tasks):
            if task.source is None:  # the arm controllers: the step's errors are its one task's
                err[j] = (info.position_error, info.rotation_error)
            elif task.error_kind == "frame":
                err[j] = (objs[j].position_error, objs[j].rotation_error)
            else:
                err[j] = (objs[j].joint_error, 0.0)
        for i, lim in enumerate(getattr(ctrl, "limits", ())):
            rec.com_margin[k, i] = lim.inside_margin()
        rec.rows = k + 1

    def done(self) -> bool:
        if self.fell_at is not None:  # a fall is final: the failures' windows end with it
            for f in self.live:
                if f.state != "pending" and f.t_end is None:
                    f.end(self.k * self.dt, self.plant.q, self._ee(self.plant.q))
            return True
        if self.k < self.steps:
            return False
        return all(f.t_end is not None for f in self.live)

    def finish(self, progress=None) -> Run:
        """Run on to the end: the horizon, then until every failure has ended; then
        :meth:`positions`."""
        try:
            while not self.done():
                if self.held_at is not None and settle.hold_to_end(self):  # compiled: to the end
                    continue
                self.step()
                if progress is not None:
                    progress(self)
        finally:
            self.positions()
        return self

    def positions(self) -> None:
        """The end-effector positions of every recorded row (``rec.x``), from its q: computed
        after the steps, not between them (only a failure under way needs them as it goes)."""
        if self._frames:
            settle.positions(self, min(self._x_rows, self.rec.rows))
        self._x_rows = self.rec.rows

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
            "rows": self.rec.rows,
            "ctrl": self.ctrl,
            "held_at": self.held_at,
            "live": copy.deepcopy(self.live),
            "fell": (self.fell_at, self.fell_why),
        }

    def restore(self, snap: dict) -> None:
        self.plant.restore(snap["plant"])
        self.q_ref = snap["q_ref"].copy()
        self.k = snap["k"]
        self.rec.rows = snap["rows"]
        self._x_rows = min(self._x_rows, snap["rows"])
        self.ctrl = snap["ctrl"]
        if self._shared is not None:
            if self._shared[0] is self.ctrl:
                self.ctrl.unshare(self._shared[1])
            self._shared = None
        self.held_at = snap["held_at"]
        self.live = copy.deepcopy(snap["live"])
        self.fell_at, self.fell_why = snap["fell"]

    def fork(self) -> None:
        """Give this run its own controller (so a failure told to it stays in this branch); see
        :class:`ftqp.control.controllers.Controller` on copies. An arm controller with no solver
        state is shared instead (:meth:`~ftqp.control.controllers.Controller.share`: the branch
        steps it as it would its copy, and :meth:`restore` puts its carried state back), and copied
        only when the branch tells it of a failure (:meth:`_own`); a ``hold`` branch never does."""
        ctrl = self.ctrl
        # shared once at a time: a fork inside a branch (not restored yet) copies
        state = ctrl.share() if isinstance(ctrl, Controller) and self._shared is None else None
        if state is None:
            self.ctrl = copy.deepcopy(ctrl)
        else:
            self._shared = (ctrl, state)

    def _own(self) -> None:
        """The branch's own copy of a shared controller, before it changes more than its steps do."""
        if self._shared is not None and self.ctrl is self._shared[0]:
            self.ctrl = copy.deepcopy(self.ctrl)

    # -- results ---------------------------------------------------------------------------------
    def metrics(self) -> list[dict]:
        """One dict per failure (:data:`ftqp.experiment.loop.failures.METRICS`)."""
        return [f.metrics(self.tol, self.T, self.k >= self.steps) for f in self.live]


def loop(run: Run, progress: bool = False) -> Run:
    """Run `run` to its end with a progress display (:func:`ftqp.files.progress.progress`:
    a bar on a terminal, else a line about every 10 %: the horizon's steps, then the settling of
    the failures). An exception (an interrupt too) ends the loop, kept as ``run.failure`` with
    the rows computed so far."""
    from ftqp.files.progress import progress as progress_bar

    cfg = run.setup.config
    try:
        with progress_bar(progress) as bar:
            job = bar.add_task(cfg.name or cfg.stem, total=run.steps)
            every = max(1, run.steps // 200)

            def show(r: Run) -> None:
                if r.k % every == 0:
                    bar.update(job, completed=min(r.k, r.steps))

            run.finish(show)
            bar.update(job, completed=run.steps)
    except BaseException as exc:
        run.failure = exc
    return run


__all__ = ["Run", "displacement", "loop"]
