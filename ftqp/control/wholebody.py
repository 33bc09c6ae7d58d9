"""The whole-body controller (issue 7 §§3–4): hard and soft tasks, box limits, inequality rows
and the fault measure as one cost term, in one QP per step.

With u the velocity variable of :mod:`ftqp.control.state` (qvel, the base's linear part in the
base frame) the step solves (:class:`ftqp.control.qp.WholeBodyQP`)::

    minimise    ½ uᵀ H u + cᵀ u
    subject to  J_h u = v_h          hard tasks (contacts first)
                G u ≤ h              com_support rows
                lb ≤ u ≤ ub          joint position limits, rate caps, base velocity limit

    H = H_f + Σ_soft w JᵀJ,   c = c_f − Σ_soft w Jᵀv

with the fault term (f = Σ scale kᵀWk (2) of ``ftqp.jointwise(robot, q, joints)``, ∇f = 2DkᵀWk (3),
Dk in u coordinates): ``gradient`` H_f = 1, c_f = ±k∇f (with no bound active and one hard task,
the paper's gradient projection); ``gauss_newton`` H_f = k dt² Σ scale DkᵀWDk + λ1,
c_f = ½ k dt ∇f; ``none`` / ``type: minimum_norm``: H_f = 1, c_f = 0 (the same QP without the
fault term: the baseline). Soft tasks enter the cost only, so they never make a step infeasible.

**Priorities on infeasible steps.** When the rows and bounds conflict, the contacts are never
scaled; the other hard tasks' commanded velocities are scaled by the largest common s ∈ [0, 1]
(stage 1: maximise s over (u, s) with J_c u = v_c, J_o u = s v_o and the limits; stage 2: the
step QP at that s). If even s = 0 is infeasible (e.g. the CoM already outside the shrunk
polygon, or a contact that cannot be held under the caps) the step is **stuck**: recorded
(:attr:`StepInfo.stuck`, :attr:`WholeBodyController.stuck_steps`), u = 0 returned, never an
exception (Drake's ``kStuck``).

``step(q, t, qd=None)`` returns qvel (nv) in MuJoCo's convention; ``qd`` (the measured velocity
of a plant) gives the rates of free-swinging failed joints (:meth:`WholeBodyController.fail_joint`:
a failed joint's dof is fixed, lb = ub = its rate) and is not used otherwise.

**The hot path.** After ``reset`` the step is built by one compiled call
(:mod:`ftqp.control.assembly`: kinematics, every known task, the fault terms, bounds, inequality
rows and daqp's buffers), solved by every step's solver (daqp: one ``daqp.Model`` kept across
steps, :class:`ftqp.solvers.inequality.DaqpInequality`) and checked, clipped and mapped to qvel
by a second compiled call; nothing large is allocated per step. :meth:`WholeBodyController.build_reference`
is the same QP built in Python from the task objects (the reference the kernel is tested against,
and the build when a hard task or a limit has a type the kernel does not know, or with
``compiled=False``). There is no shortcut: every step goes to the solver.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ftqp.control.limits import BaseVelocityLimit, JointPositionLimit, RateCap
from ftqp.control.qp import WholeBodyQP
from ftqp.control.scaling import HardTaskScaler
from ftqp.control.state import WholeBodyModel
from ftqp.control.tasks.base import Task
from ftqp.errors import ConfigError, InputError
from ftqp.measures.general import check_contacts
from ftqp.solvers.inequality import make_inequality_backend
from ftqp.solvers.registry import default_solver

log = logging.getLogger("ftqp.wholebody")

_KINDS = ("torque", "acceleration", "swing")


@dataclass(frozen=True)
class WholeBodyMeasure:
    """One fault-measure term scale·kᵀWk on a set of hinge/slide joints (None: all of them)."""

    kind: str
    W: np.ndarray
    joints: tuple[str, ...] | None = None
    scale: float = 1.0

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ConfigError(f"unknown measure kind '{self.kind}'; allowed: {', '.join(_KINDS)}", field="measure.kind")


@dataclass(frozen=True)
class WholeBodyParams:
    """Settings of the :class:`WholeBodyController`: as
    :class:`ftqp.control.controllers.ControllerParams` (type ``qp`` or ``minimum_norm`` only)
    plus the floating base's ``base_velocity_limit``."""

    type: str = "qp"  #: qp | minimum_norm
    cost: str = "gradient"  #: gradient | gauss_newton | none
    gain: float = 1.0
    solver: str | None = None
    rate_cap: float | tuple[float, ...] | None = None  #: per hinge/slide joint, as ControllerParams
    feedback_gain: float = 10.0
    objective: str = "minimize"
    dt: float = 0.01
    damping: float = 1e-6
    base_velocity_limit: tuple[float, float] | None = None  #: (linear m/s, angular rad/s), base frame

    def __post_init__(self):
        if self.type not in ("qp", "minimum_norm"):
            raise ConfigError(
                f"type {self.type!r} with a tasks list; allowed: qp, minimum_norm (gradient_projection needs a "
                "single hard task: use the task: key)",
                field="controller.type",
            )
        if self.cost not in ("gradient", "gauss_newton", "none"):
            raise ConfigError(f"got {self.cost!r}; allowed: gradient, gauss_newton, none", field="controller.cost")
        if self.objective not in ("minimize", "maximize"):
            raise ConfigError(f"got {self.objective!r}; allowed: minimize, maximize", field="controller.objective")
        if not (self.dt > 0):
            raise ConfigError(f"got {self.dt}; allowed: a number > 0 (s)", field="controller.dt")


@dataclass
class StepInfo:
    """What the last :meth:`WholeBodyController.step` did: the scale s of the hard tasks' commanded
    velocity, the fault measure, whether the step was scaled or stuck, the solver, and every task's
    errors at q (``errors``, by task name)."""

    s: float = 1.0  #: fraction of the non-contact hard tasks' commanded velocity achieved
    f: float = 0.0  #: the fault measure at q
    infeasible: bool = False  #: the step was scaled (s < 1)
    stuck: bool = False  #: even s = 0 was infeasible: u = 0 returned
    solver: str = ""
    #: the largest position (m) / rotation (rad) error over the hard frame-like tasks at q
    position_error: float = 0.0
    rotation_error: float = 0.0
    task_error: float = 0.0
    errors: dict = field(default_factory=dict)  #: per task name: its errors at q


class WholeBodyController:
    """See the module text. ``tasks``: :class:`~ftqp.control.tasks.base.Task` objects (unbound);
    ``limits``: inequality limits (:class:`~ftqp.control.limits.ComSupport`)."""

    def __init__(
        self, robot, tasks: list[Task], measures: list[WholeBodyMeasure] = (), params=None, limits=(), compiled=True
    ):
        self.params = p = params or WholeBodyParams()
        self.wb = wb = robot if isinstance(robot, WholeBodyModel) else WholeBodyModel(robot)
        self.robot = robot
        self.tasks = list(tasks)
        if not self.tasks:  # as the YAML form: a controller with nothing to do is a mistake
            raise InputError("a whole-body controller needs at least one task (hard or soft)")
        names = [t.name for t in self.tasks]
        if len(set(names)) != len(names):
            raise InputError(f"task names must be unique: {names}")
        for t in self.tasks:
            t.bind(wb, p.feedback_gain, p.dt)
        hard = [t for t in self.tasks if t.hard]
        self.contacts = [t for t in hard if t.is_contact]
        self.others = [t for t in hard if not t.is_contact]
        self.hard = self.contacts + self.others
        self.soft = [t for t in self.tasks if not t.hard]
        self.mc = sum(t.rows for t in self.contacts)
        self.m = sum(t.rows for t in self.hard)
        if self.m > wb.nv:
            raise InputError(f"the hard tasks have {self.m} rows but the robot has only nv = {wb.nv} dofs")
        self.limits = list(limits)
        for lim in self.limits:
            lim.bind(wb, p.dt)
        self.measures = [] if p.type == "minimum_norm" or p.cost == "none" else list(measures)
        self._gm = {}
        for term in self.measures:
            if term.joints not in self._gm:
                from ftqp.measures.general import GeneralModel

                gm = GeneralModel(wb.model, None if term.joints is None else list(term.joints), data=wb.data)
                self._gm[term.joints] = (gm, gm.empty())
            gm = self._gm[term.joints][0]
            if term.W.shape != (gm.m, gm.m):
                raise InputError(f"W of the {term.kind} term must be {gm.m}×{gm.m} (its joints)")
        #: every fault-measure joint set for reporting f even for minimum_norm
        self._report = list(measures)
        for term in self._report:  # no measured joint may carry a contact (math.md, general dofs §7)
            check_contacts(wb.model, term.joints, [t.frame for t in self.contacts])
        for term in self._report:
            if term.joints not in self._gm:
                from ftqp.measures.general import GeneralModel

                gm = GeneralModel(wb.model, None if term.joints is None else list(term.joints), data=wb.data)
                self._gm[term.joints] = (gm, gm.empty())
        self.sign = 1.0 if p.objective == "minimize" else -1.0
        self.box = [JointPositionLimit(wb, p.dt), RateCap(wb, p.rate_cap)]
        if p.base_velocity_limit is not None:
            self.box.append(BaseVelocityLimit(wb, *p.base_velocity_limit))
        self.caps = self.box[1].caps
        self.solver_name = p.solver or default_solver()
        self.backend = make_inequality_backend(self.solver_name)
        self._scaled_backend = make_inequality_backend(self.solver_name)
        self.p = self._rows_ineq()
        self.qp = WholeBodyQP.empty(wb.nv, self.m, self.p)
        self.info = StepInfo(solver=self.solver_name)
        self.infeasible_steps = 0
        self.stuck_steps = 0
        self.solver_failures = 0
        self.q0: np.ndarray | None = None
        self._grad = np.zeros(wb.nv)
        self._u = np.zeros(wb.nv)
        self._tol = 1e-6
        #: build each step with the compiled kernel (:mod:`ftqp.control.assembly`) when every hard
        #: task and limit is of a type it knows; False: always the reference build
        self.compiled = bool(compiled)
        self._plan = None
        self._scaler = HardTaskScaler()  # the scaled step (stage-1 QP allocated once per shape)
        #: joints that have failed (:meth:`fail_joint`): name -> mode
        self.failed_joints: dict[str, str] = {}
        self._fdof = np.zeros(0, dtype=np.int64)  # their dofs (u = qvel there: hinge/slide)
        self._fpassive = np.zeros(0, dtype=bool)  # free-swinging (rate measured) or locked (0)
        self._frate = np.zeros(0)  # their rates this step

    # -- copies and pickles: the compiled step holds raw addresses into this controller's buffers
    # and MjData, the fault measures share that MjData: both are rebuilt on the copy's own --------

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_plan"] = None
        state["_gm"] = dict.fromkeys(self._gm)
        return state

    def __setstate__(self, state):
        from ftqp.measures.general import GeneralModel

        self.__dict__.update(state)
        wb = self.wb
        for joints in self._gm:
            gm = GeneralModel(wb.model, None if joints is None else list(joints), data=wb.data)
            self._gm[joints] = (gm, gm.empty())
        if self.compiled and self.q0 is not None:
            from ftqp.control.assembly import compile_step

            self._plan = compile_step(self)

    def _rows_ineq(self) -> int:
        return sum(lim.rows for lim in self.limits)

    # -- state ------------------------------------------------------------------------------------

    def reset(self, q0) -> None:
        """Targets that default to the start (contacts, fixed frames, posture) taken at q0."""
        q0 = self._check(q0)
        self.wb.kinematics(q0)
        for t in self.tasks:
            t.reset(q0)
        for lim in self.limits:
            lim.reset(q0)
        p = self._rows_ineq()
        if p != self.qp.p:
            self.p = p
            self.qp = WholeBodyQP.empty(self.wb.nv, self.m, p)
        self.q0 = q0.copy()
        if self.compiled:
            from ftqp.control.assembly import compile_step

            self._plan = compile_step(self)

    def _check(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.wb.nq,) or not np.all(np.isfinite(q)):
            raise InputError(f"q must be {self.wb.nq} finite numbers (MuJoCo's qpos layout), got shape {q.shape}")
        return q

    # -- the QP -----------------------------------------------------------------------------------

    def build(self, q, t: float, qd=None) -> WholeBodyQP:
        """The step QP at (q, t), in u coordinates (also for tests to inspect): the compiled
        assembly (:mod:`ftqp.control.assembly`) when available, else :meth:`build_reference`;
        `qd` (measured qvel) is needed once a joint swings free (:meth:`fail_joint`)."""
        if not math.isfinite(t):
            raise InputError(f"t must be a finite time (s), got {t!r}")
        plan = self._plan
        if plan is None or self.q0 is None:
            return self.build_reference(q, t, qd)
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (self.wb.nq,):
            self._check(q)
        plan.build(q, t)  # non-finite q: InputError from the kernel's check
        self.info.f = plan.f
        self._restrict(qd)
        return self.qp

    def build_reference(self, q, t: float, qd=None) -> WholeBodyQP:
        """The step QP built in plain Python from the task and limit objects, one by one: the
        reference the compiled kernel is tested against (to 1e-10), and the build for task or
        limit types the kernel does not know."""
        q = self._check(q)
        if self.q0 is None:
            self.reset(q)
            if self._plan is not None:
                return self.build(q, t, qd)
        wb, qp, prm = self.wb, self.qp, self.params
        wb.kinematics(q)
        r = 0
        for task in self.hard:
            task.update(q, t)
            wb.to_u_jacobian(task.J)
            qp.A[r : r + task.rows] = task.J
            qp.b[r : r + task.rows] = task.v
            r += task.rows
        # cost: fault term, then soft tasks
        H, c = qp.H, qp.c
        H[:] = 0.0
        c[:] = 0.0
        f = self._fault(q)
        if self.measures and prm.cost == "gauss_newton":
            H.flat[:: wb.nv + 1] += prm.damping
            c += 0.5 * self.sign * prm.gain * prm.dt * self._grad
        else:
            H.flat[:: wb.nv + 1] = 1.0
            if self.measures:
                c += self.sign * prm.gain * self._grad
        for task in self.soft:
            task.update(q, t)
            wb.to_u_jacobian(task.J)
            H += task.weight * (task.J.T @ task.J)
            c -= task.weight * (task.J.T @ task.v)
        # bounds and inequality rows
        qp.lb[:] = -np.inf
        qp.ub[:] = np.inf
        for box in self.box:
            box.apply(q, qp.lb, qp.ub)
        r = 0
        for lim in self.limits:
            lim.apply(qp.G[r : r + lim.rows], qp.h[r : r + lim.rows])
            r += lim.rows
        self.info.f = f
        self._restrict(qd)
        return qp

    # -- failures (issue 8 in tasks: runs) --------------------------------------------------------

    def fail_joint(self, name: str, mode: str = "free_swinging") -> None:
        """Hinge/slide joint `name` has failed: from the next step on it leaves the decision
        variable, as in the arm controllers (:meth:`ftqp.control.controllers.Controller.fail_joint`).

        The exact form used here: its dof's bounds are fixed, lb_i = ub_i = r_i, with r_i = 0 for
        ``locked`` and r_i = the measured rate given to :meth:`step` (``qd=``) for
        ``free_swinging`` (a passive disturbance). With u_i fixed the QP over the remaining dofs
        is the one with column i removed: the hard rows J u = v become J_rest u_rest = v − J_i r_i,
        the inequality rows likewise, and the soft tasks' cross terms H_ij r_i enter the cost of
        the others. Both builds (compiled and :meth:`build_reference`) apply it after assembling
        (:meth:`_restrict`). The fault measure keeps running over the remaining joints (the row
        and column of the failed joint in W of every term that measures it zeroed), so the robot
        keeps preparing for a second failure.
        """
        import dataclasses

        i = self.wb.joint_index(name)  # an InputError listing the hinge/slide joints
        if mode not in ("free_swinging", "locked"):
            raise InputError(f"unknown failure mode '{mode}'; allowed: free_swinging, locked")
        if name in self.failed_joints:
            raise InputError(f"joint '{name}' has already failed ({self.failed_joints[name]})")
        self.failed_joints[name] = mode
        self._fdof = np.append(self._fdof, np.int64(self.wb.joint_dof[i]))
        self._fpassive = np.append(self._fpassive, mode == "free_swinging")
        self._frate = np.zeros(len(self._fdof))
        new = {}
        for term in self._report:
            names = self._gm[term.joints][0].names
            if name in names:
                k = names.index(name)
                W = np.array(term.W, dtype=float)
                W[k, :] = 0.0
                W[:, k] = 0.0
                new[id(term)] = dataclasses.replace(term, W=W)
        self._report = [new.get(id(t), t) for t in self._report]
        self.measures = [new.get(id(t), t) for t in self.measures]
        if self._plan is not None:
            from ftqp.control.assembly import compile_step

            self._plan = compile_step(self)

    def _restrict(self, qd) -> None:
        """Fix the failed joints' dofs in the step QP just built (see :meth:`fail_joint`)."""
        n = len(self._fdof)
        if not n:
            return
        if self._fpassive.any():
            if qd is None:
                raise InputError("a free-swinging joint has failed: step(q, t, qd=...) needs the measured rates")
            rates = np.asarray(qd, dtype=float)
            if rates.shape != (self.wb.nv,) or not np.all(np.isfinite(rates)):
                raise InputError(f"qd must be {self.wb.nv} finite numbers (MuJoCo's qvel), got shape {rates.shape}")
            for k in range(n):
                self._frate[k] = rates[self._fdof[k]] if self._fpassive[k] else 0.0
        qp = self.qp
        qp.lb[self._fdof] = self._frate
        qp.ub[self._fdof] = self._frate
        if self._plan is not None:
            self._plan.fix_bounds(self._fdof, self._frate)

    def _fault(self, q) -> float:
        """f = Σ scale kᵀWk over the terms (reported for every controller), ∇f (u coordinates) for
        the cost terms; Gauss–Newton adds k dt² scale DkᵀWDk to H."""
        g = self._grad
        g[:] = 0.0
        prm = self.params
        fsum = 0.0
        computed = {}
        for joints, (gm, out) in self._gm.items():
            gm.compute(q, out)
            computed[joints] = out
        for term in self._report:
            out = computed[term.joints]
            k, dk = out.measure(term.kind)
            wk = term.W @ k
            fsum += term.scale * float(k @ wk)
        if self.measures:
            H = self.qp.H
            for term in self.measures:
                out = computed[term.joints]
                k, dk = out.measure(term.kind)
                D = dk.copy()
                self.wb.to_u_jacobian(D)
                wk = term.W @ k
                g += term.scale * 2.0 * (D.T @ wk)
                if prm.cost == "gauss_newton":
                    H += (prm.gain * prm.dt * prm.dt * term.scale) * (D.T @ term.W @ D)
        return fsum

    # -- the step ---------------------------------------------------------------------------------

    def _ok(self, qp: WholeBodyQP, x) -> bool:
        if x is None or not np.all(np.isfinite(x)):
            return False
        eq, ineq, viol = qp.residuals(x)
        scale = 1.0 + float(np.max(np.abs(qp.b))) if qp.m else 1.0
        return eq <= self._tol * scale and ineq <= self._tol * scale and viol <= self._tol * scale

    def step(self, q, t: float, qd=None) -> np.ndarray:
        """qvel (nv) for the step at (q, t); see the module text. ``qd`` (measured qvel) is used
        only for the rates of free-swinging failed joints (:meth:`fail_joint`)."""
        qp = self.build(q, t, qd)
        plan = self._plan
        info = self.info
        info.s, info.infeasible, info.stuck = 1.0, False, False
        if plan is not None:
            x = plan.solve()
            out = np.empty(self.wb.nv)
            if x is not None and plan.finish(x, out):  # residual check, clip, qvel = T x
                plan.errors(info)
                return out
        else:
            x = self.backend.solve(qp)
            if self._ok(qp, x):
                np.clip(x, qp.lb, qp.ub, out=x)
                self._errors()
                return self.wb.to_qvel(x)
        x, s = self._scaled_step(qp)
        info.s, info.infeasible = s, True
        self.infeasible_steps += 1
        if x is None:
            info.stuck = True
            self.stuck_steps += 1
            if self.stuck_steps == 1:  # once; the run's summary counts them (stuck_steps, first_stuck_t)
                log.warning("t=%.4f: stuck: the contacts and limits admit no step even with s = 0", t)
            else:
                log.debug("t=%.4f: stuck again (%d steps)", t, self.stuck_steps)
            x = np.zeros(self.wb.nv)
        else:
            log.info("t=%.4f: hard task velocities infeasible; scaled by s=%.6f", t, s)
        np.clip(x, qp.lb, qp.ub, out=x)
        self._errors()
        return self.wb.to_qvel(x)

    def observe(self, q, t: float, qd=None) -> None:
        """The task errors and the measure at (q, t) into :attr:`info` (and the tasks), without a
        step (a run after a ``hold``: the robot is still, its errors are measured against the
        tasks' references at the hold)."""
        self.build(q, t, qd)
        self._errors()
        self.info.stuck = False

    def _errors(self) -> None:
        info = self.info
        if self._plan is not None:
            self._plan.errors(info)
            return
        pe = re = 0.0
        for task in self.tasks:
            info.errors[task.name] = task.errors()
            if task.hard and task.error_kind == "frame":
                pe, re = max(pe, task.position_error), max(re, task.rotation_error)
        info.position_error, info.rotation_error = pe, re
        info.task_error = float(np.hypot(pe, re))

    def _scaled_step(self, qp: WholeBodyQP) -> tuple[np.ndarray | None, float]:
        """Largest s ∈ [0, 1] with J_c u = v_c, J_o u = s v_o, G u ≤ h, lb ≤ u ≤ ub, then the step
        QP with v_o scaled by s (:class:`ftqp.control.scaling.HardTaskScaler`, b_f = 0; stage 2
        falls back to stage 1's u). (None, 0) when stage 1 is infeasible: stuck."""
        x, s, failed = self._scaler.solve(qp, self.mc, None, self.backend, self._scaled_backend, self._ok)
        self.solver_failures += int(failed)
        return x, s

    def task(self, name: str) -> Task:
        """The task named `name` (an InputError listing the task names otherwise)."""
        for t in self.tasks:
            if t.name == name:
                return t
        raise InputError(f"no task named '{name}'; tasks: {', '.join(t.name for t in self.tasks)}")


__all__ = ["StepInfo", "WholeBodyController", "WholeBodyMeasure", "WholeBodyParams"]
