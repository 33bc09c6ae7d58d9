"""The held phase of a failure run in one compiled call (:func:`ftqp.sim.hold.held_periods`,
:func:`ftqp.sim.hold.wb_held_periods`), and the end-effector positions of the records (:func:`positions`).

:func:`hold_to_end` takes over a :class:`ftqp.experiment.loop.run.Run` once a ``hold`` has
stopped its controller: one failure under way on the mujoco plant, detected, its first
acceleration known, a row already observed at the hold, and the controller one of the arm
controllers (:class:`ftqp.control.controllers.Controller`: its observation is one chain of
compiled calls; :func:`ftqp.sim.hold.held_periods`) or the whole-body controller
(:class:`ftqp.control.wholebody.WholeBodyController`, :func:`ftqp.sim.hold.wb_held_periods`)
with its compiled plan covering every task, no ``com_support`` limit and no failed joint, on a
fixed base (nq = nv: the velocity level's physics runs are fixed-base anyway). It then runs the
remaining control periods to the run's end with the Python loop's numbers, bit for bit (the
kernels' docstrings say how); anything else (a whole-body controller with a soft task outside
the plan, e.g. a wrapped mink task, or with ``com_support`` limits; several failures; the torque
plant) goes on in :meth:`Run.step`.

For the whole-body controller the kernel builds no QP (no step is taken after a hold): the rows'
``task_error`` (Python's ``math.hypot`` of the largest position and rotation errors, as the
controller's own) and the failure's largest task error are taken after the call, and the last two
held rows are observed again in Python, so the controller is left as the Python loop leaves it.

**Periodic stop** (``Run(..., periodic_stop=True)``): a free swing (``free_swinging``, ``hold``) of
a hinge with no damping on the failed joint (``damping`` 0 and the model's own ``dof_damping``), no
friction loss and no fluid forces is conservative, hence periodic; the failure then ends after one
full period of the swing (see :mod:`ftqp.sim.hold`: its peak is the full window's to the control
steps' sampling, at most |Δ²g|/8 at the peak row below it) instead of at ``settle_timeout``, its metrics
saying so (``end_reason: periodic``, ``swing_period``; a periodic swing has no settled state, so
``settle_time``, ``settled_ee_displacement`` and ``settled_angle`` are None). Off by default:
the metrics of a full window are today's. Only the compiled loop stops early: runs it does not
take keep their full window (``end_reason: timeout``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ftqp.control.controllers import Controller
from ftqp.control.wholebody import WholeBodyController
from ftqp.experiment.loop.failures import SETTLE_TOL, SETTLE_WINDOW, wrap_angle
from ftqp.mjc import address, struct_address
from ftqp.sim import hold
from ftqp.sim.plants import MujocoPlant, steps_per_period

#: set False to run every step in Python and every row's position again at each ``positions``
#: (the loop before issue 16: the benchmark's "before"; tests compare the two)
ENABLED = True


def _entry_points(site: bool) -> tuple[int, ...] | None:
    names = ("mj_step1", "mj_step2", "mj_kinematics", "mj_comPos", "mj_jacSite" if site else "mj_jacBody")
    addrs = tuple(address(n) for n in names)
    return addrs if all(addrs) else None


#: which compiled held loop takes a run (:func:`_eligible`): held_periods, wb_held_periods
ARM, WHOLEBODY = "arm", "wholebody"


def _eligible(run) -> str | None:
    """Which compiled held loop takes `run` now: :data:`ARM` (:func:`ftqp.sim.hold.held_periods`),
    :data:`WHOLEBODY` (:func:`ftqp.sim.hold.wb_held_periods`) or None (the Python loop)."""
    if not ENABLED or run.held_at is None or run.torque or len(run.live) != 1 or not run._flat:
        return None
    f = run.live[0]
    ctrl, plant = run.ctrl, run.plant
    if f.state != "detected" or f.first_acc is None or not isinstance(plant, MujocoPlant):
        return None
    # the hold's references go into the controller at the first row at or after the hold
    # (hold_to_end observes there first when that row is still to come)
    if not (run.rec.rows > 0 and plant.time >= run.held_at - 1e-9):
        return None
    kind = type(ctrl)
    if isinstance(ctrl, Controller):
        if kind.observe is not Controller.observe or kind._kinematics is not Controller._kinematics:
            return None
        if not ctrl._ws.fused or getattr(ctrl, "limits", ()):
            return None
        return ARM if all(t.source is None for t in run.setup.tasks) else None
    if isinstance(ctrl, WholeBodyController):
        return WHOLEBODY if _wholebody_eligible(run, ctrl, kind) else None
    return None


def _wholebody_eligible(run, ctrl, kind) -> bool:
    """The whole-body controller's observation is one compiled build (:mod:`ftqp.control.assembly`)
    whose errors are all the record needs: its plan compiled every task (no soft task in Python),
    no ``com_support`` limit (the record's com_margin is Python's), no failed joint (no bound to
    fix after the build), a fixed base (``run._flat``, checked by the caller), the record's tasks
    its tasks."""
    wb = WholeBodyController
    if kind.observe is not wb.observe or kind.build is not wb.build or kind._errors is not wb._errors:
        return False
    plan = ctrl._plan
    if plan is None or ctrl.q0 is None or plan.ctrl is not ctrl or plan.python_soft or ctrl.limits:
        return False
    if len(ctrl._fdof) or ctrl.wb.free_dof >= 0:
        return False
    tasks = run.setup.tasks
    return len(tasks) == len(ctrl.tasks) and all(t.source is not None for t in tasks)


def periodic_allowed(run, f) -> bool:
    """The failed joint swings conservatively (see the module docstring)."""
    e, m = f.event, run.plant.model
    if e.mode != "free_swinging" or e.response != "hold":
        return False
    opt = m.opt
    return bool(
        int(m.jnt_type[m.dof_jntid[f.dof]]) == int(mujoco.mjtJoint.mjJNT_HINGE)  # a slide may fall for ever
        and m.dof_damping[f.dof] == 0.0
        and m.dof_frictionloss[f.dof] == 0.0
        and opt.viscosity == 0.0
        and opt.density == 0.0
        and not np.any(opt.wind)
    )


def _constants(run):
    """What the held phase's call needs that stays the same for a run and its arm controller: the
    int slots of the C entry points, structs, sizes and Jacobian buffers, the frames' kinds and
    ids (made once per run and controller: every branch of a sweep shares them); None when the
    entry points or structs cannot be reached."""
    ctrl, plant = run.ctrl, run.plant
    cached = run._hold_constants
    if cached is not None and cached[0] is ctrl:
        return cached[1]
    site = ctrl.task.obj == mujoco.mjtObj.mjOBJ_SITE
    fns = _entry_points(site)
    structs = (plant.model, plant.data, ctrl.robot.model, ctrl.robot.data, run._model, run._data)
    addrs = tuple(struct_address(s) for s in structs)
    out = None
    if fns is not None and all(addrs) and ctrl._jac.flags.c_contiguous:
        iv = np.zeros(hold.N_INT, dtype=np.int64)
        (iv[hold.I_STEP1], iv[hold.I_STEP2], iv[hold.I_KIN], iv[hold.I_COMPOS], iv[hold.I_JAC]) = fns
        (iv[hold.I_M], iv[hold.I_D], iv[hold.I_RM], iv[hold.I_RD], iv[hold.I_EM], iv[hold.I_ED]) = addrs
        iv[hold.I_NSUB] = steps_per_period(run.dt, plant.timestep)
        iv[hold.I_WANT] = 1 if ctrl.want else 0
        iv[hold.I_FRAME] = int(ctrl._frame_id)
        iv[hold.I_NTASK] = len(run.setup.tasks)
        iv[hold.I_JACP] = ctrl._jacp.ctypes.data
        iv[hold.I_JACR] = ctrl._jacr.ctypes.data
        iv[hold.I_SAMEKIN] = 1 if run._model is ctrl.robot.model else 0
        out = (iv, *_frame_arrays(run))
    run._hold_constants = (ctrl, out)
    return out


def _frame_arrays(run) -> tuple[np.ndarray, np.ndarray]:
    """The run's end-effector frames as the kernels read them: 1 for a site, 0 for a body; ids."""
    frames = run._frames
    f_site = np.array([1 if s else 0 for s, _ in frames], dtype=np.int64)
    f_id = np.array([i for _, i in frames], dtype=np.int64)
    return f_site, f_id


def _wb_constants(run):
    """As :func:`_constants` for the whole-body controller (its compiled plan, the run's frames):
    the int slots (the physics' C entry points and structs, the run's own ``mj_kinematics``), the
    frames, and the maps from the plan's error rows to the record (``emap``, ``tmap``: see
    :func:`ftqp.sim.hold.wb_held_periods`); None when they cannot be reached."""
    ctrl, plant = run.ctrl, run.plant
    plan = ctrl._plan
    cached = run._hold_constants
    if cached is not None and cached[0] is ctrl and cached[1] is not None and cached[1][0] is plan:
        return cached[1][1]
    fns = _entry_points(False)
    structs = (plant.model, plant.data, run._model, run._data)
    addrs = tuple(struct_address(s) for s in structs)
    out = None
    if fns is not None and all(addrs) and plan.err.flags.c_contiguous:
        iv = np.zeros(hold.N_INT, dtype=np.int64)
        iv[hold.I_STEP1], iv[hold.I_STEP2], iv[hold.I_KIN] = fns[:3]
        iv[hold.I_M], iv[hold.I_D], iv[hold.I_EM], iv[hold.I_ED] = addrs
        iv[hold.I_NSUB] = steps_per_period(run.dt, plant.timestep)
        iv[hold.I_NTASK] = len(run.setup.tasks)
        iv[hold.I_SAMEKIN] = 1 if run._model is ctrl.wb.model else 0
        # per compiled task (CompiledStep._err_rows): its record columns and whether it is hard frame-like
        emap = np.zeros((len(plan.tasks_list), 3), dtype=np.int64)
        for _t, i, code, hard_frame, _ in plan._err_rows:
            emap[i, hold.E_POS] = 2 if code == 2 else 0
            emap[i, hold.E_ROT] = 1 if code == 0 else 0
            emap[i, hold.E_HARD] = 1 if hard_frame else 0
        index = {id(t): i for i, t in enumerate(plan.tasks_list)}
        tmap = np.array([index[id(t)] for t in ctrl.tasks], dtype=np.int64)
        out = (iv, *_frame_arrays(run), emap, tmap)
    run._hold_constants = (ctrl, (plan, out))
    return out


def hold_to_end(run) -> bool:
    """Run `run` to its end in the compiled hold loop if it can (see the module docstring);
    False when it cannot (nothing was done)."""
    kind = _eligible(run)
    if kind is None:
        return False
    f, plant, ctrl = run.live[0], run.plant, run.ctrl
    const = _constants(run) if kind == ARM else _wb_constants(run)
    if const is None:
        return False
    iv0, f_site, f_id = const[:3]
    rec = run.rec
    if kind == WHOLEBODY or rec.t[rec.rows - 1] < run.held_at - 1e-9:
        # the row at the hold is this period's: observe there (the whole-body controller: its path
        # references at the hold into the plan's buffers, the same q as the kernel's first period)
        ctrl.observe(plant.q, run.held_at, plant.qd)
    iv = iv0.copy()
    fv = np.zeros(hold.N_FLOAT)
    iv[hold.I_K], iv[hold.I_STEPS], iv[hold.I_DOF] = run.k, run.steps, f.dof
    ended = f.t_end is not None
    iv[hold.I_ENDED] = 1 if ended else 0
    iv[hold.I_QUIET] = 0 if f.quiet_since is None else 1
    fv[hold.F_QUIET_SINCE] = 0.0 if f.quiet_since is None else f.quiet_since
    iv[hold.I_PERIODIC] = 1 if (run.periodic_stop and not ended and periodic_allowed(run, f)) else 0
    fv[hold.F_DT], fv[hold.F_TON] = run.dt, f.t_on
    fv[hold.F_TIMEOUT], fv[hold.F_WINDOW], fv[hold.F_TOL] = run.settle_timeout - 1e-9, SETTLE_WINDOW - 1e-9, SETTLE_TOL
    fv[hold.F_PEAK], fv[hold.F_MAXERR], fv[hold.F_MAXPOS], fv[hold.F_MAXROT] = f.peak, f.max_err, f.max_pos, f.max_rot
    fv[hold.F_Q_ON] = f.q_on[f.qpos]
    fv[hold.F_LAST_V] = 0.0
    if iv[hold.I_PERIODIC]:  # the kernel counts turning points from its first row on
        fv[hold.F_LAST_V] = float(plant.data.qvel[f.dof])
    qfrc = plant.data.qfrc_applied
    off = not (plant._on.any() or plant._kp_on.any() or qfrc.any() or np.signbit(qfrc).any())
    iv[hold.I_NOSERVO] = 1 if off else 0
    locked = np.flatnonzero(plant._locked).astype(np.int64)
    x_on = np.ascontiguousarray(f.x_on if f.x_on is not None else np.zeros(0), dtype=float)
    d = plant.data
    if kind == ARM:
        rd = ctrl.robot.data if iv[hold.I_SAMEKIN] else run._data  # where the frames are read (I_SAMEKIN)
    else:
        rd = ctrl.wb.data if iv[hold.I_SAMEKIN] else run._data
        plan = ctrl._plan
        emap, tmap = const[3:]
        # a CoM task's rotation_error is never written (its record's and the step's): read once
        rotc = np.array([float(t.rotation_error) for t in plan.tasks_list], dtype=float)
        rotc[emap[:, hold.E_POS] == 2] = 0.0
    end = max(run.steps, int(np.ceil((f.t_on + run.settle_timeout) / run.dt)) + 2)
    rec.reserve(end + 1)
    row0 = rec.rows
    while True:
        iv[hold.I_ROW], iv[hold.I_CAP] = rec.rows, rec.capacity
        if kind == ARM:
            status = hold.held_periods(
                iv, fv, plant._servo.array, ctrl._ws.ptr, ctrl._ws.dims, ctrl._jw.block, ctrl._q, ctrl._rec,
                ctrl._out_task, ctrl._out_pos, ctrl._out_rot, ctrl._out_f,
                d.qpos, d.qvel, d.qfrc_constraint, locked, plant._lock_q, plant._r, run.q_ref, plant._hqd,
                plant._kdqd_on, rd.qpos, rd.site_xpos, rd.xpos, f_site, f_id, x_on,
                rec.t, rec.q, rec.qd, rec.x, rec.task_error, rec.position_error, rec.rotation_error, rec.f, rec.s,
                rec.infeasible, rec.stuck, rec.step_us, rec.err,
            )  # fmt: skip
        else:
            status = hold.wb_held_periods(
                iv, fv, plant._servo.array, plan.ctx, plan.tasks, plan.gms, plan.terms, plan.err,
                emap, rotc, tmap,
                d.qpos, d.qvel, d.qfrc_constraint, locked, plant._lock_q, plant._r, run.q_ref, plant._hqd,
                plant._kdqd_on, rd.qpos, rd.site_xpos, rd.xpos, f_site, f_id, x_on,
                rec.t, rec.q, rec.qd, rec.x, rec.position_error, rec.rotation_error, rec.f, rec.s,
                rec.infeasible, rec.stuck, rec.step_us, rec.err,
            )  # fmt: skip
        rec.rows, run.k = int(iv[hold.I_ROW]), int(iv[hold.I_K])
        if status == hold.FULL:
            rec.reserve(2 * rec.capacity)
            continue
        break
    info = ctrl.info
    if kind == ARM:
        info.task_error, info.position_error = float(ctrl._out_task[0]), float(ctrl._out_pos[0])
        info.rotation_error, info.f = float(ctrl._out_rot[0]), float(ctrl._out_f[0])
    else:
        _wb_finish(run, f, plan, info, row0, None if ended else (int(iv[hold.I_END_ROW]) if iv[hold.I_ENDED] else -1))
        fv[hold.F_MAXERR] = f.max_err
    info.s, info.infeasible = 1.0, False
    run.q_ref = run.q_ref + 0.0
    f.peak, f.max_err, f.max_pos, f.max_rot = (
        float(fv[i]) for i in (hold.F_PEAK, hold.F_MAXERR, hold.F_MAXPOS, hold.F_MAXROT)
    )
    f.quiet_since = float(fv[hold.F_QUIET_SINCE]) if iv[hold.I_QUIET] else None
    if not ended and f.row_on is not None and run._frames:
        # every row from the onset to the failure's end was measured (its x: the run's frames at its
        # q, the numbers positions() computes): positions() computes the rows before the onset here
        # and does not compute these again
        stop = int(iv[hold.I_END_ROW]) + 1 if iv[hold.I_ENDED] else rec.rows
        if run._x_rows < f.row_on and _positions_into(run, run._x_rows, f.row_on):
            run._x_rows = f.row_on
        if run._x_rows >= f.row_on:
            run._x_rows = max(run._x_rows, stop)
    if not ended and iv[hold.I_ENDED]:
        row, how = int(iv[hold.I_END_ROW]), int(iv[hold.I_SETTLED])
        f.t_end = float(rec.t[row])
        f.end_reason = {hold.SETTLED: "settled", hold.TIMED_OUT: "timeout", hold.PERIODIC: "periodic"}[how]
        if how == hold.SETTLED:
            f.settle_time = max(0.0, f.quiet_since - f.t_on)
        if how == hold.PERIODIC:
            f.swing_period = float(fv[hold.F_PERIOD])
        else:
            f.end_disp = float(fv[hold.F_END_DISP])
            f.end_angle = wrap_angle(rec.q[row, f.qpos] - f.q_on[f.qpos])
    if status == hold.BAD_Q:  # the Python loop's check reports it at the next step
        return False
    return True


def _wb_finish(run, f, plan, info, row0: int, end_row: int | None) -> None:
    """After :func:`ftqp.sim.hold.wb_held_periods`: the rows' ``task_error`` (``math.hypot`` of
    their largest errors, as ``CompiledStep.errors``), the failure's largest task error over its
    measured rows (``Live.measure``'s ``max``; `end_row`: None when it had ended before, −1 when it
    has not ended), and the controller's state after its last observation: the kernel builds no
    QP, so its last two rows are observed again (the full build at their q: the QP, the tasks'
    J, v and errors, daqp's buffers and the previous H, :attr:`info`, as the Python loop leaves
    them)."""
    rec = run.rec
    rows = rec.rows
    hyp = math.hypot
    te = [hyp(p, r) for p, r in zip(rec.position_error[row0:rows].tolist(), rec.rotation_error[row0:rows].tolist())]
    rec.task_error[row0:rows] = te
    if end_row is not None:  # max over a list: Live.measure's max(max_err, te) row by row, in C
        f.max_err = max([f.max_err, *te[: (rows if end_row < 0 else end_row + 1) - row0]])
    ctrl = run.ctrl
    for r in range(max(row0, rows - 2), rows):  # the kernel's last rows (none: observe's state is current)
        ctrl.observe(rec.q[r], run.held_at, rec.qd[r])
    info.stuck = False


def positions(run, start: int) -> None:
    """``rec.x`` of rows start … rows − 1 from their q, in one compiled call (``Run._ee`` per row)."""
    rec = run.rec
    if not ENABLED:  # the loop before issue 16: every row, in Python
        start = 0
    if not (ENABLED and _positions_into(run, start, rec.rows)):
        for k in range(start, rec.rows):
            rec.x[k] = run._ee(rec.q[k])


def _positions_into(run, start: int, stop: int) -> bool:
    """``rec.x`` of rows start … stop − 1 from their q in one compiled call; False when MuJoCo's
    entry point or structs cannot be reached (nothing done)."""
    fn, m, d = address("mj_kinematics"), struct_address(run._model), struct_address(run._data)
    if not (fn and m and d):
        return False
    iv = np.zeros(hold.N_INT, dtype=np.int64)
    iv[hold.I_KIN], iv[hold.I_EM], iv[hold.I_ED] = fn, m, d
    f_site, f_id = _frame_arrays(run)
    rd, rec = run._data, run.rec
    hold.positions_into(iv, rd.qpos, rec.q, rd.site_xpos, rd.xpos, f_site, f_id, rec.x, start, stop)
    return True


__all__ = ["ARM", "ENABLED", "WHOLEBODY", "hold_to_end", "periodic_allowed", "positions"]
