"""The compiled hold loop: the control periods of a run after a ``hold`` response, in one call.

After a hold every joint but the failed one is locked (:meth:`ftqp.sim.plants.MujocoPlant.hold_others`),
the controller no longer steps (it only observes its task errors against the references at the
hold) and the failed joint swings. :func:`held_periods` (an arm controller) and
:func:`wb_held_periods` (the whole-body controller on a fixed base) run the control periods of
that phase with no Python between physics steps, doing per period exactly what the Python loop
(:meth:`ftqp.experiment.loop.run.Run.step`) does, in the same order and with the same C functions
and compiled kernels, so every number is the same bit for bit:

1. the row of the period: the controller's observation at the measured q and the record's
   columns. An arm controller: the measures ``compute_into`` or ``mj_kinematics``,
   ``mj_comPos``, the frame Jacobian, ``kernels.assemble`` (the body of
   :meth:`ftqp.control.controllers.Controller._kinematics`). The whole-body controller: what the
   record takes of its compiled build, its tasks' errors and the fault measure
   (:func:`ftqp.control.assembly_kernels.observe`, the build's own code without the QP), the
   largest errors over its hard frame-like tasks and the per-task error columns;
2. while the failure is under way: the end-effector frames at q (``mj_kinematics`` on the run's
   own ``MjData``; when the run's model is the controller's, its ``site_xpos`` / ``xpos`` after
   step 1's ``mj_kinematics`` at the same q, the same numbers without a second call), the displacement from the onset, the peak, the largest errors, the quiet
   window (:meth:`ftqp.experiment.loop.failures.Live.measure`) and, when asked, the periodic stop;
3. the plant's control period: the servo reference put back on q_ref, ``nsub`` physics steps of
   ``mj_step1`` → :func:`ftqp.measures.kernels.servo_into` → ``mj_step2``, the locked joints pinned.
   After a ``hold`` no joint is servoed (on = K_p,on = 0, and the period sets K_d q̇_ref = h q̇_ref
   = 0), so servo_into writes τ = 0·bias + 0·(r − q) + 0 = +0 and r ← r + 0: with ``qfrc_applied``
   already +0 (``I_NOSERVO``, checked by the caller) the call is left out, the same numbers.

**Periodic stop** (``I_PERIODIC`` = 1; :mod:`ftqp.experiment.loop.settle` decides when it may be
on): a free swing with every other joint held, no damping, no friction and no constraint force on
the failed joint is a conservative one-dof pendulum, periodic. The loop then ends the failure at
the third sign change of q̇_i sampled at the control steps (a libration: from the first turning
point back to it, through the other one; the period is the time between the two) or once
|q_i − q_i(onset)| ≥ 2π (a rotation: the joint went once round). Every angle the swing reaches has
then been reached, so the peak is known to the sampling of the control steps: the stopped run's
rows are the full window's first rows, so its peak P is one of the full window's samples, and
P ≤ P_full ≤ P + |g_{k−1} − 2g_k + g_{k+1}|/8 at its peak row k (g the sampled displacement; the
crest's parabola, derived in docs/guide/campaigns.md). Turning points are counted from the
kernel's first row on (its q̇_i the first sample). A constraint force on the failed joint at any physics step (a joint limit, a contact)
turns the stop off for the rest of the run.

All state is in two arrays, ``iv`` (int64) and ``fv`` (float64), slots ``I_*`` and ``F_*``; the
record columns are passed as arrays and written from row ``iv[I_ROW]``. The call returns
:data:`DONE` (the run's end: the horizon reached and the failure ended), :data:`FULL` (the record
is full: reserve rows and call again) or :data:`BAD_Q` (a non-finite q: the Python loop reports it).
"""

from __future__ import annotations

import math

import numba as nb

from ftqp.control import assembly_kernels as ak
from ftqp.measures import kernels
from ftqp.measures.general_kernels import compute_into, set_qpos
from ftqp.mjc import call2, call_jac

_OPTS = dict(cache=True, fastmath=False, nogil=True)

# int slots
(
    I_STEP1,  #: mj_step1's address
    I_STEP2,
    I_KIN,  #: mj_kinematics
    I_COMPOS,  #: mj_comPos
    I_JAC,  #: mj_jacSite or mj_jacBody (the controller's frame)
    I_M,  #: the plant's mjModel, mjData
    I_D,
    I_RM,  #: the controller's robot's mjModel, mjData
    I_RD,
    I_EM,  #: the run's own mjModel, mjData (end-effector frames)
    I_ED,
    I_NSUB,  #: physics steps per control period
    I_WANT,  #: the controller computes measures (compute_into) or only kinematics
    I_FRAME,  #: the controller's frame id
    I_K,  #: in/out: the control step
    I_STEPS,  #: the horizon's control steps
    I_DOF,  #: the failed joint's dof (= qpos address: nq = nv)
    I_ROW,  #: in/out: the record's rows
    I_CAP,  #: the record's capacity
    I_QUIET,  #: in/out: 1 while a quiet window is open (F_QUIET_SINCE its start)
    I_ENDED,  #: in/out: 1 once the failure has ended
    I_END_ROW,  #: out: the row it ended at
    I_SETTLED,  #: out: 1 settled, 2 timed out, 3 periodic stop
    I_PERIODIC,  #: in/out: 1 while the periodic stop is on
    I_TURNS,  #: in/out: sign changes of q̇_i seen
    I_NTASK,  #: tasks in the record's err columns
    I_JACP,  #: the addresses of the controller's Jacobian rows (3 × n each)
    I_JACR,
    I_SAMEKIN,  #: 1: the run's frames are in the controller's model: read them from its kinematics
    I_NOSERVO,  #: 1: no joint servoed and qfrc_applied +0: the servo's torque is +0 at every step
) = range(30)
N_INT = 30
# float slots
(
    F_DT,
    F_TON,  #: the onset (plant time)
    F_TIMEOUT,  #: settle_timeout − 1e-9
    F_WINDOW,  #: SETTLE_WINDOW − 1e-9
    F_TOL,  #: SETTLE_TOL
    F_QUIET_SINCE,
    F_PEAK,
    F_MAXERR,
    F_MAXPOS,
    F_MAXROT,
    F_END_DISP,
    F_LAST_V,  #: the last nonzero q̇_i sampled
    F_T_TURN1,  #: the first sign change
    F_PERIOD,  #: out: the swing's period (periodic stop)
    F_Q_ON,  #: q_i at the onset
) = range(15)
N_FLOAT = 15

DONE, FULL, BAD_Q = 0, 1, 2
#: False: ``MujocoPlant._steps`` steps in Python (the loop before issue 16; the benchmark's "before")
ENABLED = True
TWO_PI = 2.0 * math.pi
#: I_SETTLED values
SETTLED, TIMED_OUT, PERIODIC = 1, 2, 3


@nb.njit(**_OPTS)
def _displacement(x, x_on, nf):
    """max over frames of ‖x_f − x_on,f‖, summed in numpy's order ((a0 + a1) + a2: bit for bit
    ``ftqp.experiment.loop.failures.displacement``)."""
    best = 0.0
    for f in range(nf):
        e0 = x[3 * f] - x_on[3 * f]
        e1 = x[3 * f + 1] - x_on[3 * f + 1]
        e2 = x[3 * f + 2] - x_on[3 * f + 2]
        d = math.sqrt((e0 * e0 + e1 * e1) + e2 * e2)
        if f == 0 or d > best:
            best = d
    return best


@nb.njit(**_OPTS)
def frame_positions(iv, run_qpos, q, site_xpos, xpos, f_site, f_id, x):
    """The run's end-effector frames at q into x (3 per frame): ``Run._ee``."""
    for j in range(q.shape[0]):
        run_qpos[j] = q[j]
    call2(iv[I_KIN], iv[I_EM], iv[I_ED])
    for f in range(f_id.shape[0]):
        src = site_xpos if f_site[f] else xpos
        for c in range(3):
            x[3 * f + c] = src[f_id[f], c]


@nb.njit(**_OPTS)
def positions_into(iv, run_qpos, rec_q, site_xpos, xpos, f_site, f_id, rec_x, start, stop):
    """Rows start … stop − 1 of the record's x from its q (``Run.positions``)."""
    for k in range(start, stop):
        frame_positions(iv, run_qpos, rec_q[k], site_xpos, xpos, f_site, f_id, rec_x[k])


@nb.njit(**_OPTS)
def servo_steps(fns, servo, k):
    """`k` physics steps of the servoed plant: ``mj_step1`` → :func:`ftqp.measures.kernels.servo_into`
    → ``mj_step2`` (``MujocoPlant._steps``); `fns`: the addresses of mj_step1, mj_step2, the
    plant's mjModel and mjData."""
    for _ in range(k):
        call2(fns[0], fns[2], fns[3])
        kernels.servo_into(servo)
        call2(fns[1], fns[2], fns[3])


@nb.njit(**_OPTS)
def _measure(iv, fv, row, t, te, pe, re, qpos, qvel, run_qpos, site_xpos, xpos, f_site, f_id, x_on, r_x):
    """Step 2 of a held period while the failure is under way (``Live.measure``): the frames at q
    into ``r_x[row]``, the peak, the largest errors (`te` = −inf: left to the caller), the quiet
    window, the timeout and the periodic stop."""
    if iv[I_ENDED] != 0:
        return
    nf = f_id.shape[0]
    dof = iv[I_DOF]
    x = r_x[row]
    if iv[I_SAMEKIN]:  # the controller's mj_kinematics at this q (step 1): the same numbers
        for fr in range(nf):
            src = site_xpos if f_site[fr] else xpos
            for c in range(3):
                x[3 * fr + c] = src[f_id[fr], c]
    else:
        frame_positions(iv, run_qpos, qpos, site_xpos, xpos, f_site, f_id, x)
    d = _displacement(x, x_on, nf) if nf else 0.0
    if d > fv[F_PEAK]:
        fv[F_PEAK] = d
    if te > fv[F_MAXERR]:
        fv[F_MAXERR] = te
    if pe > fv[F_MAXPOS]:
        fv[F_MAXPOS] = pe
    if re > fv[F_MAXROT]:
        fv[F_MAXROT] = re
    v = qvel[dof]
    if abs(v) < fv[F_TOL]:
        if iv[I_QUIET] == 0:
            iv[I_QUIET] = 1
            fv[F_QUIET_SINCE] = t
    else:
        iv[I_QUIET] = 0
    settled = iv[I_QUIET] == 1 and t - fv[F_QUIET_SINCE] >= fv[F_WINDOW]
    timed_out = t - fv[F_TON] >= fv[F_TIMEOUT]
    periodic = False
    if iv[I_PERIODIC] and not (settled or timed_out):
        last = fv[F_LAST_V]
        if v != 0.0:
            if last != 0.0 and (v > 0.0) != (last > 0.0):
                iv[I_TURNS] += 1
                if iv[I_TURNS] == 1:
                    fv[F_T_TURN1] = t
                elif iv[I_TURNS] == 3:
                    fv[F_PERIOD] = t - fv[F_T_TURN1]
                    periodic = True
            fv[F_LAST_V] = v
        if iv[I_TURNS] == 0 and abs(qpos[dof] - fv[F_Q_ON]) >= TWO_PI:
            fv[F_PERIOD] = t - fv[F_TON]
            periodic = True
    if settled or timed_out or periodic:
        iv[I_ENDED] = 1
        iv[I_END_ROW] = row
        iv[I_SETTLED] = SETTLED if settled else (TIMED_OUT if timed_out else PERIODIC)
        fv[F_END_DISP] = d


@nb.njit(**_OPTS)
def _period(iv, servo, qpos, qvel, qfrc_con, locked, lock_q, sref, q_ref, hqd, kdqd):
    """Step 3 of a held period (``Run._advance`` → ``MujocoPlant.advance`` with q̇ = 0): the
    servo's reference put back on q_ref, ``nsub`` physics steps, the locked joints pinned; the
    control step counted. True at the run's end (the horizon reached and the failure ended)."""
    n = qpos.shape[0]
    dof = iv[I_DOF]
    for j in range(n):
        sref[j] = q_ref[j] + 0.0
        hqd[j] = 0.0
        kdqd[j] = 0.0
    noservo = iv[I_NOSERVO]
    for _ in range(iv[I_NSUB]):
        call2(iv[I_STEP1], iv[I_M], iv[I_D])
        if not noservo:
            kernels.servo_into(servo)
        call2(iv[I_STEP2], iv[I_M], iv[I_D])
        if iv[I_PERIODIC] and qfrc_con[dof] != 0.0:
            iv[I_PERIODIC] = 0
    for j in locked:
        qpos[j] = lock_q[j]
        qvel[j] = 0.0
    k = iv[I_K] + 1
    iv[I_K] = k
    return k >= iv[I_STEPS] and iv[I_ENDED] != 0


@nb.njit(**_OPTS)
def held_periods(
    iv, fv, servo, ws_ptr, ws_dims, block, ctrl_q, step,
    out_task, out_pos, out_rot, out_f,
    qpos, qvel, qfrc_con, locked, lock_q, sref, q_ref, hqd, kdqd,
    run_qpos, site_xpos, xpos, f_site, f_id, x_on,
    r_t, r_q, r_qd, r_x, r_task, r_pos, r_rot, r_f, r_s, r_inf, r_stuck, r_us, r_err,
):  # fmt: skip
    """The held phase's control periods of an arm controller until the run's end (see the module
    docstring)."""
    n = qpos.shape[0]
    dt = fv[F_DT]
    jp, jr = iv[I_JACP], iv[I_JACR]
    while True:
        row = iv[I_ROW]
        if row >= iv[I_CAP]:
            return FULL
        t = iv[I_K] * dt
        # 1. the controller observes q (Controller._kinematics at the hold's references)
        if iv[I_WANT]:
            if compute_into(ws_ptr, ws_dims, qpos, block) != 0:
                return BAD_Q
        else:
            if set_qpos(ws_ptr, ws_dims, qpos) != 0:
                return BAD_Q
            call2(iv[I_KIN], iv[I_RM], iv[I_RD])
        for j in range(n):
            ctrl_q[j] = qpos[j]
        call2(iv[I_COMPOS], iv[I_RM], iv[I_RD])
        call_jac(iv[I_JAC], iv[I_RM], iv[I_RD], jp, jr, iv[I_FRAME])
        kernels.assemble(step)
        te, pe, re = out_task[0], out_pos[0], out_rot[0]
        # the row (Run._record)
        r_t[row] = t
        for j in range(n):
            r_q[row, j] = qpos[j]
            r_qd[row, j] = qvel[j]
        r_task[row], r_pos[row], r_rot[row], r_f[row] = te, pe, re, out_f[0]
        r_s[row], r_inf[row], r_stuck[row], r_us[row] = 1.0, False, False, 0.0
        for j in range(iv[I_NTASK]):
            r_err[row, j, 0] = pe
            r_err[row, j, 1] = re
        # 2. the failure under way (Live.measure)
        _measure(iv, fv, row, t, te, pe, re, qpos, qvel, run_qpos, site_xpos, xpos, f_site, f_id, x_on, r_x)
        iv[I_ROW] = row + 1
        # 3. the control period
        if _period(iv, servo, qpos, qvel, qfrc_con, locked, lock_q, sref, q_ref, hqd, kdqd):
            return DONE


#: ``emap`` columns of :func:`wb_held_periods`, one row per compiled task (the plan's order)
E_POS, E_ROT, E_HARD = 0, 1, 2


@nb.njit(**_OPTS)
def wb_held_periods(
    iv, fv, servo, ctx, tasks, gms, terms, werr, emap, rotc, tmap,
    qpos, qvel, qfrc_con, locked, lock_q, sref, q_ref, hqd, kdqd,
    run_qpos, site_xpos, xpos, f_site, f_id, x_on,
    r_t, r_q, r_qd, r_x, r_pos, r_rot, r_f, r_s, r_inf, r_stuck, r_us, r_err,
):  # fmt: skip
    """The held phase's control periods of the whole-body controller
    (:class:`ftqp.control.wholebody.WholeBodyController`, fixed base) until the run's end: per
    period what the record takes of its observation at q (``WholeBodyController.observe``: of the
    compiled build, the task errors and the fault measure f,
    :func:`ftqp.control.assembly_kernels.observe` on its record arrays ``ctx`` … ``terms`` with the
    references at the hold already in its buffers; then ``CompiledStep.errors``' largest errors),
    the row, steps 2 and 3 of the module docstring. The step's QP is not built (no step is taken):
    the caller builds it at the last rows' q afterwards, leaving the controller as the Python loop
    does.

    ``werr`` is the build's (ntask, 3) error array (position, rotation, joint error per compiled
    task); per compiled task i, ``emap[i]`` = (the column of its record position error: 0 or 2,
    1 if its rotation error is ``werr[i, 1]`` else ``rotc[i]`` (a CoM task's rotation_error, a
    joint task's 0), 1 if it is a hard frame-like task: one of the step's largest errors); ``tmap[j]``
    the compiled task of the record's task j. The row's ``task_error`` (``math.hypot`` of the
    largest errors: Python's own, not libm's) and the failure's largest task error are left to the
    caller (:func:`ftqp.experiment.loop.settle.hold_to_end`)."""
    n = qpos.shape[0]
    dt = fv[F_DT]
    nt = emap.shape[0]
    while True:
        row = iv[I_ROW]
        if row >= iv[I_CAP]:
            return FULL
        t = iv[I_K] * dt
        # 1. the controller observes q (WholeBodyController.observe at the hold's references)
        if ak.observe(ctx, tasks, gms, terms, qpos) != 0:
            return BAD_Q
        pe = re = 0.0
        for i in range(nt):
            if emap[i, E_HARD]:
                p = werr[i, 0]
                r = werr[i, 1] if emap[i, E_ROT] else rotc[i]
                if p > pe:
                    pe = p
                if r > re:
                    re = r
        # the row (Run._record)
        r_t[row] = t
        for j in range(n):
            r_q[row, j] = qpos[j]
            r_qd[row, j] = qvel[j]
        r_pos[row], r_rot[row], r_f[row] = pe, re, ctx[0].f
        r_s[row], r_inf[row], r_stuck[row], r_us[row] = 1.0, False, False, 0.0
        for j in range(tmap.shape[0]):
            i = tmap[j]
            r_err[row, j, 0] = werr[i, emap[i, E_POS]]
            r_err[row, j, 1] = werr[i, 1] if emap[i, E_ROT] else rotc[i]
        # 2. the failure under way (Live.measure; its task error after the call)
        _measure(iv, fv, row, t, -math.inf, pe, re, qpos, qvel, run_qpos, site_xpos, xpos, f_site, f_id, x_on, r_x)
        iv[I_ROW] = row + 1
        # 3. the control period
        if _period(iv, servo, qpos, qvel, qfrc_con, locked, lock_q, sref, q_ref, hqd, kdqd):
            return DONE


__all__ = ["BAD_Q", "DONE", "FULL", "held_periods", "positions_into", "servo_steps", "wb_held_periods"]
