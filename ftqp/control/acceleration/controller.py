"""The acceleration-level whole-body controller (issue 14 §1): one QP in (v̇, λ) per step, τ recovered.

Variables x = (v̇ ∈ ℝ^nv, λ ∈ ℝ^3P): the accelerations in MuJoCo's qvel coordinates and a world-frame
3D force at each of the P contact points (:mod:`ftqp.control.acceleration.contacts`). The torques
are **eliminated**: with S selecting the actuated dofs A (:mod:`ftqp.control.acceleration.actuation`)
and U the others (the floating base, unactuated joints, joints failed free-swinging), the equation
of motion M v̇ + h = Sᵀτ + J_λᵀλ splits into

    M_U v̇ − J_λ,Uᵀ λ = −h_U                      (equalities: the base's rows, τ_U = 0)
    τ_A = M_A v̇ + h_A − J_λ,Aᵀ λ                 (τ recovered from the solution)

so the QP has nv + 3P variables instead of nv + 3P + na (TSID makes the same choice), τ_U = 0 is
exact by construction (a free-swinging joint's τ_i is 0, not a bound the solver meets to 1e-9),
and the torque limits become rows τ_min ≤ M_A v̇ + h_A − J_λ,Aᵀλ ≤ τ_max. The QP::

    minimise   ½ w_a ‖v̇‖² + ½ w_f ‖λ‖² + Σ_soft ½ w ‖J v̇ − a_ref‖² + fault term
    subject to M_U v̇ − J_λ,Uᵀ λ = −h_U                              dynamics (never scaled)
               J_c v̇ = −J̇_c v − K_c J_c v                            contacts (never scaled)
               v̇_i = −v_i / t_lock                                    locked joints (never scaled)
               J v̇ = s b_s + b_f                                      hard tasks (s = 1 unless infeasible)
               friction pyramids, n·f ≥ f_min                          (per contact point)
               τ_min ≤ τ_A ≤ τ_max                                     torque limits
               joint position/velocity limits, base velocity limit   (:mod:`.bounds`)
               CoM support (``com_support`` limits, second order)

with a_ref = ẍ_ref + K_d (ẋ_ref − J v) + K_p e per task, b_s + b_f = a_ref − J̇v (b_f = −K_d J v − J̇v,
the braking part; :mod:`.priorities`) (``kp``, ``kd``: the task's, else
:class:`~ftqp.control.acceleration.params.AccelerationParams`' ``kp`` and 2√kp). The
regularisation weights are ``reg_acceleration`` and ``reg_force``. Priorities:
:mod:`ftqp.control.acceleration.priorities` (s < 1 scaled, never an exception). Unlike the
velocity level, s = 0 (J v̇ = 0: the task frame does not accelerate) need not be feasible: with a
free-swinging elbow holding the hand still can need more torque than the shoulder has. Then the
s = 0 rows (the hard frames braking) enter as one weighted term ½ w_relax ‖J v̇ − b_f‖²
(``relax_weight``) under the never-scaled rows (and, if that is infeasible too, without the joint
position/velocity bounds) (:attr:`AccelerationStepInfo.relaxed`, s = 0 reported). When even that
is infeasible (a swinging failed link can ask more of the stance than the torques and the CoM
support allow), the last stage keeps as constraints only what physics guarantees a solution
for: the floating-base dynamics rows, the friction pyramids and the torque limits (any τ within
its limits and any λ in the pyramids give a v̇: the forward dynamics); the contacts' and locked
joints' rows become a weighted term ½ w_c ‖·‖² (``contact_relax_weight``, large: the robot keeps
its feet as well as it can), the hard tasks' braking rows stay weighted, the CoM support, joint
and base-velocity bounds leave, every variable gets the regularisation :data:`~ftqp.control.acceleration.priorities.LAST_STAGE_REG`
(:attr:`AccelerationStepInfo.contacts_relaxed`). Only when a
solver fails even there is the step **stuck**: the bias torque h_A clipped to the limits is
returned, v̇ = 0, λ = 0 recorded.

``hold()`` is the torque level's ``hold`` response (issue 15): the floating base (on its
contacts) and every actuated joint off the contacts' chains that has not failed are braked to
rest, v̇_j = −v_j / t_lock (rows beside the locked joints', never scaled, torque limits kept),
the stance legs' joints then fixed by the contact rows, the non-contact hard tasks out of the
QP: the robot stays up and still, and a free-swinging joint swings with the others held — from
rest, its first acceleration is the paper's a_i (22) of the whole-body model.

**Speed.** The build runs as one compiled call (:mod:`ftqp.control.acceleration.plan`: the
rigid-body terms through MuJoCo's C functions, the tasks of
:data:`~ftqp.control.acceleration.frames.FAST`, the contact points, the QP blocks, the fault
term, the base velocity and CoM support rows and the bounds; any other task keeps its Python
update), the solve from the last step's active set
(:mod:`ftqp.solvers.active_set`), and the acceptance check with τ's recovery as one more call
(:mod:`ftqp.control.acceleration.recovery`); the info's v̇, forces and τ are kept buffers,
rewritten each step (the returned τ is a copy).

``step(q, v, t)`` returns τ as an **nv-vector of generalised forces** (joint torques on the
actuated dofs, exactly 0 elsewhere); the plant maps it to the model's motors
(:meth:`Actuation.to_ctrl`) or to ``qfrc_applied`` (:class:`ftqp.sim.torque_plant.TorquePlant`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ftqp.control.acceleration import assembly as ak
from ftqp.control.acceleration.actuation import Actuation
from ftqp.control.acceleration.bounds import BaseVelocityBound, JointBounds, com_support_rows, horizon
from ftqp.control.acceleration.contacts import ContactPoints
from ftqp.control.acceleration.dynamics import RigidBodyTerms
from ftqp.control.acceleration.failed import hold_dofs, outboard_tasks
from ftqp.control.acceleration.fault import FaultTerm
from ftqp.control.acceleration.frames import FAST as FAST_FRAMES
from ftqp.control.acceleration.frames import FrameUpdater
from ftqp.control.acceleration.params import AccelerationParams
from ftqp.control.acceleration.plan import StepPlan
from ftqp.control.acceleration.priorities import Scaler, acceptable, contacts_relaxed, relaxed
from ftqp.control.acceleration.recovery import finish_into
from ftqp.control.qp import WholeBodyQP
from ftqp.control.state import WholeBodyModel
from ftqp.errors import ConfigError, InputError
from ftqp.solvers.active_set import make_step_backend
from ftqp.solvers.inequality import make_inequality_backend
from ftqp.solvers.registry import default_solver

log = logging.getLogger("ftqp.acceleration")


@dataclass
class AccelerationStepInfo:
    """What the last :meth:`AccelerationController.step` did: the scale s of the hard tasks, which
    stage solved it (scaled, relaxed, contacts relaxed, stuck), f, the errors, and the solution
    (v̇, the contact forces, τ) with its dynamics residual. ``vdot``, ``forces`` and ``tau`` are the
    controller's buffers, rewritten by the next step (copy them to keep them)."""

    s: float = 1.0  #: fraction of the non-contact hard tasks' commanded acceleration achieved
    f: float = 0.0  #: the fault measure at q
    infeasible: bool = False  #: the step was scaled (s < 1)
    #: even s = 0 was infeasible: the hard non-contact tasks entered as weighted terms (s = 0 reported)
    relaxed: bool = False
    #: even that was infeasible: the contacts and locked joints were followed as weighted terms
    #: under the dynamics, friction pyramids and torque limits (the module text's last stage)
    contacts_relaxed: bool = False
    stuck: bool = False  #: a solver failed even at the last stage (see the module text)
    solver: str = ""
    position_error: float = 0.0  #: largest over the hard frame-like non-contact tasks (m)
    rotation_error: float = 0.0  #: (rad)
    task_error: float = 0.0
    errors: dict = field(default_factory=dict)  #: per task name: its errors at q
    vdot: np.ndarray = field(default_factory=lambda: np.zeros(0))  #: the QP's v̇ (nv, qvel coordinates)
    forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  #: per contact point, world (N)
    tau: np.ndarray = field(default_factory=lambda: np.zeros(0))  #: the returned τ (nv)
    #: max |M v̇ + h − τ − J_λᵀλ| over every dof at the returned (v̇, λ, τ) (N m)
    dynamics_residual: float = 0.0
    #: 1 + max |h| (N m): the scale of the residual (the solver's equality accuracy is relative)
    dynamics_scale: float = 1.0


class AccelerationController:
    """See the module text. ``tasks``: unbound :class:`~ftqp.control.tasks.base.Task` objects
    (contacts among them); ``measures``: :class:`~ftqp.control.wholebody.WholeBodyMeasure` terms;
    ``limits``: :class:`~ftqp.control.limits.ComSupport` objects."""

    def __init__(self, robot, tasks, measures=(), params: AccelerationParams | None = None, limits=()):
        from ftqp.measures.general import check_contacts

        self.params = p = params or AccelerationParams()
        self.wb = wb = robot if isinstance(robot, WholeBodyModel) else WholeBodyModel(robot)
        self.robot = robot
        self.tasks = list(tasks)
        names = [t.name for t in self.tasks]
        if len(set(names)) != len(names):
            raise InputError(f"task names must be unique: {names}")
        for t in self.tasks:
            t.bind(wb, 1.0, p.dt)
        self.contacts = [t for t in self.tasks if t.is_contact]
        self.others = [t for t in self.tasks if t.hard and not t.is_contact]
        self.soft = [t for t in self.tasks if not t.hard]
        for t in self.contacts:
            if not hasattr(t, "f_min"):
                raise ConfigError(f"contact '{t.name}' is not a ContactTask", field=f"{t.name}.type")
        self.points = [ContactPoints(t, wb) for t in self.contacts]
        self.P = sum(cp.k for cp in self.points)
        #: per contact point: (contact name, index in the contact)
        self.force_labels = [(cp.name, i) for cp in self.points for i in range(cp.k)]
        self.gains = {}
        for t in self.tasks:
            if t.is_contact:
                self.gains[t.name] = (0.0, p.contact_gain if t.kd is None else t.kd)
            else:
                kp = p.kp if t.kp is None else t.kp
                kd = (
                    t.kd if t.kd is not None else (p.kd if (p.kd is not None and t.kp is None) else 2.0 * math.sqrt(kp))
                )
                self.gains[t.name] = (kp, kd)
        self.actuation = Actuation(wb.model)
        #: every actuated dof has finite torque limits (False: the QP has no torque rows on some;
        #: the pipeline warns and degrades the verdict, as for missing rate caps)
        self.torque_limited = self.actuation.torque_limited
        if not self.torque_limited:
            act = self.actuation
            missing = [
                wb.dof_names[d]
                for d in np.flatnonzero(act.actuated & ~(np.isfinite(act.lower) & np.isfinite(act.upper)))
            ]
            log.warning(
                "%s: no torque limits on %d actuated joint(s) (%s): the acceleration-level QP bounds no torque there "
                "(give <motor ctrlrange>, forcerange or actuatorfrcrange, or URDF <limit effort>)",
                wb.name, len(missing), ", ".join(missing[:6]) + (", ..." if len(missing) > 6 else ""),
            )  # fmt: skip
        self.terms = RigidBodyTerms(wb, (p.timestep or p.dt) if p.implicit_damping else None)
        self.joint_bounds = JointBounds(
            wb, p.dt, p.timestep, p.joint_limits, p.velocity_limits, p.limit_omega, p.limit_margin
        )
        self.base_bound = (
            None if p.base_velocity_limit is None else BaseVelocityBound(wb, *p.base_velocity_limit, p.dt, p.timestep)
        )
        self.T, self.c2 = horizon(p.dt, p.timestep)
        self.limits = list(limits)
        for lim in self.limits:
            lim.bind(wb, p.dt)
        kd_f = p.fault_kd if p.fault_kd is not None else 2.0 * math.sqrt(p.fault_kp)
        self._report = [FaultTerm(wb, term, p.fault_kp, kd_f) for term in measures]
        for ft in self._report:
            check_contacts(wb.model, ft.term.joints, [t.frame for t in self.contacts])
        self.faults = [] if p.type == "minimum_norm" else self._report
        self.solver_name = p.solver or default_solver()
        self.backend = make_step_backend(self.solver_name)
        self._stage1 = make_inequality_backend(self.solver_name)
        self._fallback = make_inequality_backend(self.solver_name)
        self._scaler = Scaler()
        self._tol = 1e-6
        self.info = AccelerationStepInfo(solver=self.solver_name)
        self.infeasible_steps = 0
        self.stuck_steps = 0
        self.relaxed_steps = 0
        self.contacts_relaxed_steps = 0
        self.solver_failures = 0
        #: joints that have failed (:meth:`fail_joint`): name -> mode
        self.failed_joints: dict[str, str] = {}
        self._passive = np.zeros(wb.nv, dtype=bool)  # free-swinging failed dofs
        self._locked: list[int] = []
        #: :meth:`hold`: every actuated joint that has not failed is braked by its motor
        self.holding = False
        self._held: list[int] = []
        #: hard tasks followed as weighted terms after a free-swinging failure outboard (:meth:`_demote`)
        self.demoted: dict[str, str] = {}
        self._soft_weight = {t.name: t.weight for t in self.soft}
        #: active rows per task (a failed joint's posture/joint rows leave)
        self._rows = {t.name: np.arange(t.rows) for t in self.tasks}
        self.q0: np.ndarray | None = None
        self.qp: WholeBodyQP | None = None

    # -- layout ------------------------------------------------------------------------------------

    def _layout(self) -> None:
        wb, act = self.wb, self.actuation
        nv = wb.nv
        actuated = act.actuated & ~self._passive
        self.A_dofs = np.flatnonzero(actuated)
        self.U_dofs = np.flatnonzero(~actuated)
        locked = np.zeros(nv, dtype=bool)
        locked[self._locked] = True
        lim = actuated & ~locked
        self.hi_dofs = np.flatnonzero(lim & np.isfinite(act.upper))
        self.lo_dofs = np.flatnonzero(lim & np.isfinite(act.lower))
        self._held = hold_dofs(self.wb.model, self.points, self.wb.free_dof, lim) if self.holding else []
        #: the braked dofs' rows v̇_j = −v_j / t_lock: the failed locked joints', then a hold's
        self._brake_dofs = np.asarray(self._locked + self._held, dtype=np.int64)
        self.n = nv + 3 * self.P
        self.mc = len(self.U_dofs) + sum(t.rows for t in self.contacts) + len(self._brake_dofs)
        self._active = [] if self.holding else self.others
        self.m = self.mc + sum(len(self._rows[t.name]) for t in self._active)
        self.p_cone = sum(cp.k * cp.rows_per_point for cp in self.points)
        self.p = (
            self.p_cone
            + len(self.hi_dofs)
            + len(self.lo_dofs)
            + (6 if self.base_bound is not None else 0)
            + 2 * sum(lim.rows for lim in self.limits)
        )
        self.qp = WholeBodyQP.empty(self.n, self.m, self.p)
        self._bfix = np.zeros(self.m - self.mc)  # the braking part of the scaled rows (priorities)
        self._frames = FrameUpdater()
        self._Jl = np.zeros((3 * self.P, nv))
        self._jcom = np.zeros((3, nv))
        # what build() walks each step: per contact its rows of J_λ and first force column, per
        # task its active rows (int64)
        offs = np.cumsum([0] + [cp.k for cp in self.points])
        self._jl_rows = [slice(3 * offs[i], 3 * offs[i + 1]) for i in range(len(self.points))]
        self._cone_cols = [nv + 3 * int(offs[i]) for i in range(len(self.points))]
        #: per task: (its active rows as kept in _rows, the same as int64 for the kernels)
        self._rows64 = {
            t.name: (self._rows[t.name], np.ascontiguousarray(self._rows[t.name], dtype=np.int64)) for t in self.tasks
        }
        # _finish's buffers: v̇, λ (and its per-point view), τ, and the dofs whose τ is clipped
        self._vdot = np.zeros(nv)
        self._lam = np.zeros(3 * self.P)
        self._forces = self._lam.reshape(self.P, 3)
        self._tau = np.zeros(nv)
        self._clip = actuated & ~locked
        self.A_dofs = np.ascontiguousarray(self.A_dofs, dtype=np.int64)
        self.hi_dofs = np.ascontiguousarray(self.hi_dofs, dtype=np.int64)
        self.lo_dofs = np.ascontiguousarray(self.lo_dofs, dtype=np.int64)
        self.U_dofs = np.ascontiguousarray(self.U_dofs, dtype=np.int64)
        self._any_passive = bool(self._passive.any())
        self._plan, self._planned = None, False  # the compiled build (_plan_for), made on first use

    def _plan_for(self):
        """The compiled build of this layout (:class:`.plan.StepPlan`, made on first use), or None
        (the Python build)."""
        if not self._planned:
            self._planned = True
            self._plan = StepPlan.make(self)
        plan = self._plan
        if plan is not None and not plan.valid(self):
            self._plan = plan = StepPlan.make(self)
        return plan

    # copies and pickles: every part (tasks, contact points, rigid-body terms, fault terms, solver
    # backends) rebinds its views on the copy's own MjData itself; the plan (addresses of this
    # process's arrays) is dropped and the copy makes its own
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_plan"], state["_planned"] = None, False
        return state

    # -- state -------------------------------------------------------------------------------------

    def _check(self, q, v=None):
        wb = self.wb
        q = np.asarray(q, dtype=float)
        if q.shape != (wb.nq,) or not ak.all_finite(q):
            raise InputError(f"q must be {wb.nq} finite numbers (MuJoCo's qpos layout), got shape {q.shape}")
        v = np.zeros(wb.nv) if v is None else np.asarray(v, dtype=float)
        if v.shape != (wb.nv,) or not ak.all_finite(v):
            raise InputError(f"v must be {wb.nv} finite numbers (MuJoCo's qvel layout), got shape {v.shape}")
        return q, v

    def reset(self, q0, v0=None) -> None:
        """Targets that default to the start (contacts, fixed frames, posture, the CoM) taken at q0."""
        q0, v0 = self._check(q0, v0)
        self.wb.kinematics(q0)
        for t in self.tasks:
            t.reset(q0)
        for lim in self.limits:
            lim.reset(q0)
        self.q0 = q0.copy()
        self._layout()

    # -- the QP --------------------------------------------------------------------------------------

    def _reference(self, t, v: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """a_ref − J̇v on the active rows of task t."""
        kp, kd = self.gains[t.name]
        J = t.J[rows]
        return t.ffa[rows] + kd * (t.ff[rows] - J @ v) + kp * t.e[rows] - t.jdv[rows]

    def _rows_of(self, task) -> np.ndarray:
        """The task's active rows as int64 (made at :meth:`_layout`; remade if _rows changed since)."""
        src, rows = self._rows64.get(task.name, (None, None))
        if src is not self._rows[task.name]:
            src = self._rows[task.name]
            rows = np.ascontiguousarray(src, dtype=np.int64)
            self._rows64[task.name] = (src, rows)
        return rows

    def build(self, q, v, t: float) -> WholeBodyQP:
        """The step QP at (q, v, t) (also for tests to inspect); see the module text. The blocks are
        written in place by the compiled kernels of :mod:`.assembly` from the buffers the tasks,
        contact points and rigid-body terms hold: in one compiled call over the record laid out
        for this layout (:class:`.plan.StepPlan`), or, without it, kernel by kernel from Python
        (the same numbers)."""
        q, v = self._check(q, v)
        return self._build(q, v, t)

    def _build(self, q, v, t: float) -> WholeBodyQP:
        """:meth:`build` on a checked (q, v)."""
        if self.q0 is None:
            self.reset(q, v)
        p, qp, terms = self.params, self.qp, self.terms
        nv = self.wb.nv
        plan = self._plan_for()
        if plan is not None:
            r_tau = plan.run(q, v, t)
            if plan.full:  # the fault term, the rows after the torque limits and the bounds: compiled too
                self.info.f = float(plan.fault_f[0])
                return qp
            self._faults_into(q, v)
            return self._rest(q, v, r_tau)
        terms.compute(q, v)
        M, h = terms.M, terms.h
        fast = self._frames
        for task in self.tasks:
            if type(task) in FAST_FRAMES:
                fast.update(task, q, t)
            else:
                task.update(q, t)
            fast.drift(task, terms)
        Jl = self._Jl
        for cp, rows in zip(self.points, self._jl_rows):
            cp.update()
            Jl[rows] = cp.jac
        # cost
        H, c = qp.H, qp.c
        H[:] = 0.0
        c[:] = 0.0
        H.flat[: nv * (self.n + 1) : self.n + 1] = p.reg_acceleration
        H.flat[nv * (self.n + 1) :: self.n + 1] = p.reg_force
        gains, sw = self.gains, self._soft_weight
        for task in self.soft:
            rows = self._rows_of(task)
            if len(rows):
                kp, kd = gains[task.name]
                ak.soft_into(H, c, task.J, rows, task.ffa, task.ff, task.e, task.jdv, kp, kd, sw[task.name], v)
        self._faults_into(q, v)
        # equalities (the dynamics rows first) and the torque-limit rows
        A, b = qp.A, qp.b
        G, hh = qp.G, qp.h
        A[:] = 0.0
        G[:] = 0.0
        act = self.actuation
        r_tau = ak.dynamics_into(
            A, b, G, hh, self.p_cone, M, h, Jl, self.U_dofs, self.hi_dofs, self.lo_dofs, act.upper, act.lower
        )
        r0 = len(self.U_dofs)
        for task in self.contacts:
            r0 = ak.contact_into(A, b, r0, task.J, task.jdv, gains[task.name][1], v)
        tl = p.lock_time or p.dt
        for dof in self._brake_dofs:
            A[r0, dof] = 1.0
            b[r0] = -v[dof] / tl
            r0 += 1
        bfix = self._bfix
        for task in self._active:
            rows = self._rows_of(task)
            kp, kd = gains[task.name]
            r0 = ak.hard_into(
                A, b, bfix, r0, r0 - self.mc, task.J, rows, task.ffa, task.ff, task.e, task.jdv, kp, kd, v
            )
        # inequalities: friction pyramids, (torque limits above), base velocity, CoM support
        r0 = 0
        for cp, c0 in zip(self.points, self._cone_cols):
            r0 = ak.cone_into(G, hh, r0, c0, cp.k, cp._cs, cp._mu_c, cp.n, cp.t1, cp.t2, cp.f_min)
        qp.lb.fill(-np.inf)
        qp.ub.fill(np.inf)
        return self._rest(q, v, r_tau)

    def _faults_into(self, q, v) -> None:
        """f at q (every measure term, :attr:`AccelerationStepInfo.f`) and the fault term's
        ½ w scale ‖J v̇ − r‖² added to H, c (when the QP has it)."""
        p, qp, nv = self.params, self.qp, self.wb.nv
        f = 0.0
        for ft in self._report:
            f += ft.compute(q, v)
        if self.faults:
            Hv, cv = qp.H[:nv, :nv], qp.c[:nv]
            for ft in self.faults:
                w = p.gain * ft.term.scale
                Hv += w * (ft.J.T @ ft.J)
                cv -= w * (ft.J.T @ ft.r)
        self.info.f = f

    def _rest(self, q, v, r_tau: int) -> WholeBodyQP:
        """The build's rows after the torque limits (base velocity, CoM support) and the bounds."""
        p, qp, terms, nv = self.params, self.qp, self.terms, self.wb.nv
        G, hh = qp.G, qp.h
        r0 = r_tau
        if self.base_bound is not None:
            self.base_bound.rows_into(v, G[r0 : r0 + 6, :nv], hh[r0 : r0 + 6])
            r0 += 6
        for lim in self.limits:
            k = 2 * lim.rows
            com_support_rows(
                lim,
                self.wb,
                terms,
                self._jcom,
                v,
                self.T,
                self.c2,
                p.com_limit_omega,
                G[r0 : r0 + k, :nv],
                hh[r0 : r0 + k],
            )
            r0 += k
        # bounds (opened by the caller)
        self.joint_bounds.apply(q, v, qp.lb, qp.ub)
        if self._any_passive:  # a free-swinging joint is moved by the others, not bounded (the plant's stop is)
            qp.lb[:nv][self._passive] = -np.inf
            qp.ub[:nv][self._passive] = np.inf
        if self.base_bound is not None:
            self.base_bound.apply(v, qp.lb, qp.ub)
        return qp

    # -- the step ------------------------------------------------------------------------------------

    def step(self, q, v, t: float) -> np.ndarray:
        """τ (nv generalised forces; see the module text) for the state (q, v) at time t."""
        q, v = self._check(q, v)
        qp = self._build(q, v, t)
        info = self.info
        info.s, info.infeasible, info.stuck, info.relaxed, info.contacts_relaxed = 1.0, False, False, False, False
        x = self.backend.solve(qp)
        plan = self._plan
        if plan is not None and plan.takes(x):
            ok, res, scale = plan.finish(x, self._tol)  # the acceptance check and τ's recovery
            if ok:
                return self._done(res, scale)
        elif acceptable(qp, x, self._tol):
            return self._finish(x, v)
        return self._finish(self._fallback_stages(qp, t), v)

    def _fallback_stages(self, qp: WholeBodyQP, t: float):
        """The step's x when the QP's first solution is not acceptable: the priorities' stages
        (scaled, relaxed, contacts relaxed; :mod:`.priorities`), None when stuck (the module text)."""
        info = self.info
        x, s, failed = self._scaler.solve(qp, self.mc, self._bfix, self.backend, self._stage1, self._tol)
        self.solver_failures += int(failed)
        info.s, info.infeasible = s, True
        self.infeasible_steps += 1
        if x is None:
            p = self.params
            x = relaxed(qp, self.mc, self._bfix, p.relax_weight, self._fallback, self._tol, self.wb.joint_dof)
            info.relaxed = x is not None
            self.relaxed_steps += int(x is not None)
            if x is None:
                x = contacts_relaxed(
                    qp, len(self.U_dofs), self.mc, self._bfix, p.relax_weight, p.contact_relax_weight,
                    self.p_cone + len(self.hi_dofs) + len(self.lo_dofs), self._fallback, self._tol,
                )  # fmt: skip
                info.contacts_relaxed = x is not None
                self.contacts_relaxed_steps += int(x is not None)
                if x is not None and self.contacts_relaxed_steps == 1:
                    log.warning("t=%.4f: the contacts and limits admit no step: contacts followed as weighted terms", t)
            if x is None:
                info.stuck = True
                self.stuck_steps += 1
                if self.stuck_steps == 1:
                    log.warning("t=%.4f: stuck: the dynamics, contacts and limits admit no step", t)
            elif info.relaxed:
                log.info("t=%.4f: hard tasks infeasible even at s = 0; followed as weighted terms", t)
        else:
            log.info("t=%.4f: hard task accelerations infeasible; scaled by s=%.6f", t, s)
        return x

    def _finish(self, x, v) -> np.ndarray:
        """τ from the solution x (None: stuck) into the kept buffers (:func:`.recovery.finish_into`);
        returns a copy of τ (the info's v̇, forces and τ are the buffers, rewritten each step)."""
        terms = self.terms
        solved = x is not None
        res, scale = finish_into(
            x if solved else self._vdot, solved, terms.M, terms.h, self._Jl, self.A_dofs, self._clip,
            self.actuation.lower, self.actuation.upper, self._vdot, self._lam, self._tau,
        )  # fmt: skip
        return self._done(res, scale)

    def _done(self, res: float, scale: float) -> np.ndarray:
        """The info of a finished step (v̇, λ and τ in the kept buffers; the residual, its scale)."""
        info = self.info
        info.vdot, info.forces, info.tau = self._vdot, self._forces, self._tau
        if self.wb.nv:
            info.dynamics_residual, info.dynamics_scale = res, scale
        else:
            info.dynamics_residual, info.dynamics_scale = 0.0, 1.0
        self._errors()
        return self._tau.copy()

    def _errors(self) -> None:
        info = self.info
        pe = re = 0.0
        for task in self.tasks:
            info.errors[task.name] = task.errors()
            if task.hard and not task.is_contact and task.error_kind == "frame":
                pe, re = max(pe, task.position_error), max(re, task.rotation_error)
        info.position_error, info.rotation_error = pe, re
        info.task_error = float(np.hypot(pe, re))

    # -- failures (issue 15) ---------------------------------------------------------------------------

    def fail_joint(self, name: str, mode: str = "free_swinging", damping: float | None = None) -> None:
        """Hinge/slide joint `name` has failed (the controller knows from the next step on).

        ``free_swinging``: its dof leaves the actuated set (its dynamics row becomes an equality
        with τ_i = 0 exactly, its torque-limit rows go); `damping` (N m s/rad, the plant's failure
        damping) replaces the model's joint damping in h (None: the model's kept). ``locked``: the
        row v̇_i = −v_i / t_lock (``lock_time``, default dt) is added; the joint keeps its actuator
        as the brake (no torque-limit rows). Either way the joint leaves every posture and joint
        task row that targets it (a task chasing a failed joint's target throws the robot over:
        ``shared/reference/wbc/README.md``) and the fault measure (its row and column of W zeroed);
        unless ``fault_after_failure``, the fault term leaves the QP (f is still reported). A
        free-swinging joint demotes the hard frame tasks outboard of it (:meth:`_demote`).
        """
        wb = self.wb
        i = wb.joint_index(name)
        if mode not in ("free_swinging", "locked"):
            raise InputError(f"unknown failure mode '{mode}'; allowed: free_swinging, locked")
        if name in self.failed_joints:
            raise InputError(f"joint '{name}' has already failed ({self.failed_joints[name]})")
        dof = int(wb.joint_dof[i])
        self.failed_joints[name] = mode
        if mode == "free_swinging":
            self._passive[dof] = True
            self._demote(int(wb.model.jnt_bodyid[wb.model.dof_jntid[dof]]), name)
            if damping is not None:
                if not (math.isfinite(damping) and damping >= 0):
                    raise InputError(f"failure damping must be finite and >= 0, got {damping}")
                self.terms.damping_change[dof] = float(damping) - float(wb.model.dof_damping[dof])
        else:
            self._locked.append(dof)
        for t in self.tasks:
            dofs = getattr(t, "dofs", None) if t.type == "posture" else getattr(t, "dadr", None)
            if t.type in ("posture", "joint") and dofs is not None:
                keep = self._rows[t.name]
                self._rows[t.name] = keep[np.asarray(dofs)[keep] != dof]
        for ft in self._report:
            ft.drop_joint(name)
        if not self.params.fault_after_failure:
            self.faults = []  # the QP is minimum norm from here on (AccelerationParams.fault_after_failure)
        if self.q0 is not None:
            self._layout()

    def _demote(self, body: int, joint: str) -> None:
        """The hard frame-like tasks outboard of a free-swinging joint (:func:`.failed.outboard_tasks`)
        leave the hard set and are followed as weighted terms (weight ``relax_weight``) under the
        contacts and the balance, to the end of the run (:attr:`demoted`: task -> the joint)."""
        for t in outboard_tasks(self.wb.model, self.others, body):
            self.others.remove(t)
            self.soft.append(t)
            self.demoted[t.name] = joint
            self._soft_weight[t.name] = self.params.relax_weight

    def hold(self) -> None:
        """The ``hold`` response at the torque level (module text): from the next step on every
        actuated joint that has not failed is braked to rest by its motor, the contacts kept, the
        non-contact hard tasks out of the QP. Idempotent; a joint failing later leaves the hold."""
        self.holding = True
        if self.q0 is not None:
            self._layout()

    def task(self, name: str):
        """The task named `name` (an InputError lists the tasks when there is none)."""
        for t in self.tasks:
            if t.name == name:
                return t
        raise InputError(f"no task named '{name}'; tasks: {', '.join(t.name for t in self.tasks)}")


__all__ = ["AccelerationController", "AccelerationStepInfo"]
