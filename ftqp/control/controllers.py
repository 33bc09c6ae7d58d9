"""Controllers with one interface: ``step(q, t) -> q̇``.

* :class:`QPController` — ``math.md`` §5: minimise ½q̇ᵀHq̇ + cᵀq̇ s.t. J q̇ = ẋ_d + K(x_d − x),
  lb ≤ q̇ ≤ ub. Cost forms: ``gradient`` (H = 1, c = k∇f: with no bound active this *is* the
  paper's gradient projection), ``gauss_newton`` (H = k dt² DkᵀWDk + λ1, c = k dt DkᵀWk), ``none``.
  An infeasible step is not an error: the commanded task velocity is scaled by the largest
  feasible s ∈ [0, 1] (direction kept, one extra variable, as Drake's differential IK does).
* :class:`GradientProjection` — the paper: q̇ = J⁺v − k(1 − J⁺J)∇f, with the Fig. 8 remedy
  (null-space motion shrunk so ‖q̇‖ ≤ cap) when a scalar rate cap is set; per-joint caps shrink
  the null-space motion so that every |q̇_i| ≤ cap_i.
* :class:`MinimumNorm` — q̇ = J⁺v, no fault term; with rate caps the whole step is scaled so that
  every |q̇_i| ≤ cap_i (the task velocity scaled, direction kept, as the QP does).

Rate caps (:attr:`ControllerParams.rate_cap`): None (no cap), one number (every joint; for
gradient projection the norm ‖q̇‖, the paper's Fig. 8) or one number per joint (``inf``: that
joint is not capped). A run config's ``rate_cap`` defaults to the model's joint velocity limits
(:attr:`ftqp.model.robot.Robot.velocity_limit`), resolved by :func:`ftqp.experiment.build.build`.

The measure is f = Σ_t scale_t k_tᵀ W_t k_t (2) over one or more terms, ∇f from (3).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

try:  # np.linalg.solve's own gufunc: called with out= (same LAPACK call, no new array)
    from numpy.linalg._umath_linalg import solve as _solve
except ImportError:  # pragma: no cover - numpy without the private module: the public call

    def _solve(a, b, signature, out):
        out[...] = np.linalg.solve(a, b)


from ftqp.control import fused
from ftqp.control.qp import StepQP
from ftqp.errors import ConfigError, InputError
from ftqp.measures import kernels
from ftqp.measures.general_kernels import set_qpos
from ftqp.measures.jointwise import Jointwise, workspace
from ftqp.measures.kinds import MEASURE_KINDS, measure_kind
from ftqp.measures.weights import check_weights
from ftqp.model.kinematics import FrameTask
from ftqp.model.robot import Robot
from ftqp.solvers import default_solver, make_backend

log = logging.getLogger("ftqp.controller")


@dataclass(frozen=True)
class MeasureTerm:
    """One term scale·kᵀWk of the comprehensive measure (2)."""

    kind: str
    W: np.ndarray
    scale: float = 1.0

    def __post_init__(self):
        measure_kind(self.kind, ConfigError, field="measure.kind")
        if not (np.isfinite(self.scale) and self.scale >= 0):
            raise ConfigError(f"scale must be a finite number >= 0, got {self.scale}", field="measure.scale")


@dataclass(frozen=True)
class ControllerParams:
    """Settings of the arm controllers (:class:`QPController`, :class:`GradientProjection`,
    :class:`MinimumNorm`): the run config's ``controller:`` section plus ``dt`` and ``damping``
    (:class:`ftqp.experiment.config.ControllerSpec` documents each field); checked on creation,
    a bad value is a :class:`~ftqp.errors.ConfigError` naming ``controller.<field>``."""

    type: Literal["qp", "gradient_projection", "minimum_norm"] = "qp"
    cost: Literal["gradient", "gauss_newton", "none"] = "gradient"
    gain: float = 1.0
    solver: str | None = None
    #: rad/s (m/s): None, one number for every joint, or a tuple of one per joint (inf: uncapped)
    rate_cap: float | tuple[float, ...] | None = None
    feedback_gain: float = 10.0
    objective: Literal["minimize", "maximize"] = "minimize"
    dt: float = 0.01
    damping: float = 1e-6

    def __post_init__(self):
        if self.rate_cap is not None and not isinstance(self.rate_cap, int | float):
            try:  # a sequence of per-joint caps: keep it as an immutable tuple of floats
                object.__setattr__(self, "rate_cap", tuple(float(v) for v in np.ravel(self.rate_cap)))
            except (TypeError, ValueError):
                pass  # reported by the check below
        checks = [
            (
                self.type in ("qp", "gradient_projection", "minimum_norm"),
                "type",
                "qp, gradient_projection, minimum_norm",
            ),
            (self.cost in ("gradient", "gauss_newton", "none"), "cost", "gradient, gauss_newton, none"),
            (self.objective in ("minimize", "maximize"), "objective", "minimize, maximize"),
            (np.isfinite(self.gain) and self.gain >= 0, "gain", "a finite number >= 0"),
            (np.isfinite(self.feedback_gain) and self.feedback_gain >= 0, "feedback_gain", "a finite number >= 0"),
            (np.isfinite(self.dt) and self.dt > 0, "dt", "a number > 0 (s)"),
            (_valid_cap(self.rate_cap), "rate_cap", "null, a number > 0 (rad/s) or one number > 0 per joint"),
            (np.isfinite(self.damping) and self.damping > 0, "damping", "a number > 0"),
        ]
        for ok, name, allowed in checks:
            if not ok:
                raise ConfigError(f"got {getattr(self, name)!r}; allowed: {allowed}", field=f"controller.{name}")
        if self.cost == "gauss_newton" and self.objective == "maximize":
            raise ConfigError(
                "gauss_newton minimises a quadratic model of f and cannot maximise; use cost: gradient",
                field="controller.cost",
            )


def _valid_cap(cap) -> bool:
    if cap is None:
        return True
    if isinstance(cap, tuple):
        return len(cap) > 0 and all(not np.isnan(c) and c > 0 for c in cap)
    return isinstance(cap, int | float) and bool(np.isfinite(cap)) and cap > 0


@dataclass
class StepInfo:
    """What the last :meth:`Controller.step` did: the task velocity scale ``s``, the measure and
    the task errors at q, whether the step was scaled, and the solver."""

    s: float = 1.0  #: fraction of the commanded task velocity achieved (1 = feasible step)
    f: float = 0.0  #: the measure at q
    task_error: float = 0.0  #: ‖x_d − x‖ on the tracked axes at q (m and rad mixed)
    position_error: float = 0.0  #: ‖x_d − x‖ on the tracked position axes (m)
    rotation_error: float = 0.0  #: ‖rotation error‖ on the tracked rotation axes (rad)
    infeasible: bool = False
    solver: str = ""


def _rebuild(cls, robot, task, path, terms, params):
    return cls(robot, task, path, terms, params)


class Controller:
    """Shared state: task kinematics, the measure and the step QP's data, assembled by one
    compiled kernel (:func:`ftqp.measures.kernels.assemble`) from MuJoCo's kinematics. The controller's
    own per-step work allocates nothing but the returned q̇ (the path's sample and the solver's
    internals are theirs). Not thread-safe: one controller (and robot) per thread.

    **Copies and pickles** (``copy.deepcopy``, ``pickle``; e.g. to ship a controller to a
    worker process) are rebuilt from the constructor arguments — robot, task, path, terms,
    params; the robot is itself rebuilt with its own ``MjData`` — so every buffer the compiled
    kernels read by address belongs to the copy. The copy carries over what the next step
    depends on: :attr:`info`, :attr:`infeasible_steps`, :attr:`q0` (and ``solver_failures``).
    The QP solver's warm start is not copied: copying resets the original's stateful solver
    (:attr:`ftqp.solvers.base.Backend.stateful`) too, so after a copy at any point of a run
    ``copy.step(q, t)`` equals ``original.step(q, t)`` bit for bit, and stepping one leaves the
    other unchanged. ``copy.copy`` builds a new controller on the *same* robot (not independent).
    """

    solver_name = "closed-form"
    #: attributes a copy or pickle carries over (everything else is rebuilt)
    _CARRIED = ("info", "infeasible_steps", "q0", "failed_joints")

    def __init__(self, robot: Robot, task: FrameTask, path, terms: list[MeasureTerm], params: ControllerParams):
        if task.robot is not robot:
            raise InputError("the task frame belongs to another robot")
        self.robot, self.task, self.path, self.params = robot, task, path, params
        n, m = robot.nq, task.m
        self.terms = [
            MeasureTerm(t.kind, check_weights(t.W, n, f"W of the {t.kind} term"), float(t.scale)) for t in terms
        ]
        self.want = 0
        for t in self.terms:
            self.want |= MEASURE_KINDS[t.kind].want
        self.sign = 1.0 if params.objective == "minimize" else -1.0
        self.qp = StepQP.empty(n, m)
        self.info = StepInfo(solver=self.solver_name)
        self.infeasible_steps = 0
        self.q0: np.ndarray | None = None  #: a run's initial configuration, when built from a config
        #: joints that have failed (:meth:`fail_joint`): name -> mode
        self.failed_joints: dict[str, str] = {}
        self._fidx = np.zeros(0, dtype=np.int64)  # their indices
        self._fpassive = np.zeros(0, dtype=bool)  # free-swinging (rate measured) or locked (0)
        self._frate = np.zeros(0)  # their rates this step
        self._ws = workspace(robot)
        self._jw = Jointwise.empty(n)
        self._q = np.zeros(n)
        self._jac = np.zeros((6, n))
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]
        self._ref = np.zeros(18)
        self._ref[6:15] = np.eye(3).reshape(9)
        T = max(len(self.terms), 1)
        self._W = np.zeros((T, n, n))
        self._kinds = np.zeros(T, dtype=np.int64)
        self._scales = np.zeros(T)
        for k, term in enumerate(self.terms):
            self._W[k] = term.W
            self._kinds[k] = MEASURE_KINDS[term.kind].slot
            self._scales[k] = term.scale
        cost = {"none": kernels.COST_NONE, "gradient": kernels.COST_GRADIENT, "gauss_newton": kernels.COST_GAUSS_NEWTON}
        self.caps = rate_caps(params.rate_cap, n)
        self._grad = np.zeros(n)
        qp = self.qp
        # the record kernels.assemble reads: every buffer by name (fields: kernels.STEP_TABLE)
        self._table = kernels.STEP_TABLE.build(
            {
                "site_pos": task._pos,
                "site_mat": task._mat,
                "jac": self._jac,
                "q": self._q,
                "lower": robot.lower,
                "upper": robot.upper,
                "caps": self.caps,
                "block": self._jw.block,
                "ref": self._ref,
                "axes": np.ascontiguousarray(task.axes, dtype=np.int64),
                "W": self._W,
                "kinds": self._kinds,
                "scales": self._scales,
                "H": qp.H,
                "c": qp.c,
                "A": qp.A,
                "b": qp.b,
                "lb": qp.lb,
                "ub": qp.ub,
                "grad": self._grad,
                "tmp": np.zeros(4 * n + 18),
            },
            n=n,
            m=m,
            T=len(self.terms),
            feedback_gain=params.feedback_gain,
            gain=self.sign * params.gain,
            dt=params.dt,
            damping=params.damping,
            cost=cost[params.cost] if self.terms else kernels.COST_NONE,
            has_rot=1 if task.has_rot else 0,
        )
        self._rec = self._table.array
        # the kernel's scalar outputs, read each step through length-1 views of the record
        self._out_task, self._out_pos, self._out_rot, self._out_f = (
            self._table.view(k) for k in ("task_error", "position_error", "rotation_error", "f")
        )
        self._mj = (robot.model, robot.data)
        self._has_rot = task.has_rot
        site = task.obj == mujoco.mjtObj.mjOBJ_SITE
        self._jacfn = mujoco.mj_jacSite if site else mujoco.mj_jacBody
        self._frame_id = task.id
        self._fused: np.ndarray | bool | None = None  # ftqp.control.fused slots (False: not reachable)

    def __reduce__(self):
        self._reset_solvers()
        state = {k: getattr(self, k) for k in self._CARRIED}
        return (_rebuild, (type(self), self.robot, self.task, self.path, self.terms, self.params), state)

    def share(self) -> dict | None:
        """What a branch needs to use this controller itself instead of a copy
        (:meth:`ftqp.experiment.loop.run.Run.fork`): the carried attributes as they are now (put
        back by :meth:`unshare` when the branch ends), or None when it cannot be shared (a stateful
        solver: a copy would start it cold). A copy and this controller step alike bit for bit
        (see the class docstring), so a branch stepping this one gives the copy's numbers, as long
        as it is not told of a failure (``fail_joint``: the run copies it then)."""
        if not self._stateless():
            return None
        return {k: dataclasses.replace(v) if isinstance(v, StepInfo) else v for k, v in self._state().items()}

    def unshare(self, state: dict) -> None:
        """Back to the state :meth:`share` kept (the branch's steps undone: nothing else a next step
        reads was changed by them)."""
        for k, v in state.items():
            setattr(self, k, dataclasses.replace(v) if isinstance(v, StepInfo) else v)

    def _state(self) -> dict:
        return {k: getattr(self, k) for k in self._CARRIED if k not in ("q0", "failed_joints")}

    def _stateless(self) -> bool:
        """No solve depends on an earlier one (closed-form controllers keep no solver state)."""
        return True

    def __setstate__(self, state: dict) -> None:
        for k, v in state.items():
            if k == "failed_joints":
                continue
            if isinstance(v, StepInfo):
                v = dataclasses.replace(v)  # own copy, also for copy.copy
            elif isinstance(v, np.ndarray):
                v = v.copy()
            setattr(self, k, v)
        for name, mode in state.get("failed_joints", {}).items():
            if name not in self.failed_joints:
                self.fail_joint(name, mode)

    # -- failures (issue 8) ---------------------------------------------------------------------------
    def fail_joint(self, name: str, mode: str = "free_swinging") -> None:
        """Joint `name` has failed: from the next step on it leaves the decision variable.

        ``locked``: its rate is fixed to zero. ``free_swinging``: its rate is a passive
        disturbance, the measured rate given to :meth:`step` (``qd=``): the task velocity it
        causes, J_i q̇_i, is taken off the commanded one and the remaining joints track the rest.
        Either way its column leaves the task Jacobian (A_i = 0, lb_i = ub_i = the fixed rate),
        and the measure (2) keeps running over the remaining joints only (the rows and columns
        of W of the failed joint zeroed), so the arm keeps preparing for a second failure.
        """
        names = list(self.robot.joint_names)
        if name not in names:
            raise InputError(f"unknown joint '{name}'; joints: {', '.join(names)}")
        if mode not in ("free_swinging", "locked"):
            raise InputError(f"unknown failure mode '{mode}'; allowed: free_swinging, locked")
        if name in self.failed_joints:
            raise InputError(f"joint '{name}' has already failed ({self.failed_joints[name]})")
        i = names.index(name)
        self.failed_joints[name] = mode
        self._W[:, i, :] = 0.0
        self._W[:, :, i] = 0.0
        self._fidx = np.array([names.index(n) for n in self.failed_joints], dtype=np.int64)
        self._fpassive = np.array([m == "free_swinging" for m in self.failed_joints.values()], dtype=bool)
        self._frate = np.zeros(len(self._fidx))

    def _restrict(self, qd) -> None:
        """Take the failed joints out of the step QP just assembled (see :meth:`fail_joint`)."""
        if not len(self._fidx):
            return
        if self._fpassive.any():
            if qd is None:
                raise InputError("a free-swinging joint has failed: step(q, t, qd=...) needs the measured rates")
            rates = np.asarray(qd, dtype=float)
            for k, i in enumerate(self._fidx):
                self._frate[k] = rates[i] if self._fpassive[k] else 0.0
        qp = self.qp
        for k, i in enumerate(self._fidx):
            r = self._frate[k]
            if r != 0.0:
                qp.b -= qp.A[:, i] * r
            qp.A[:, i] = 0.0
            qp.lb[i] = qp.ub[i] = r
            self._grad[i] = 0.0

    def _fixed(self, x: np.ndarray) -> np.ndarray:
        """The step with the failed joints' rates put in (zero, or the measured passive rate)."""
        if len(self._fidx):
            x[self._fidx] = self._frate
        return x

    def _reset_solvers(self) -> None:
        """Make the next step independent of earlier ones (what a fresh copy does); see the class
        docstring. Closed-form controllers keep no solver state."""

    @property
    def grad(self) -> np.ndarray:
        """∇f at the last step's q (3)."""
        return self._grad

    def _kinematics(self, q, t: float) -> np.ndarray:
        """Kinematics, measure and the step QP's data at (q, t); returns v = ẋ_d + K e."""
        if type(q) is not np.ndarray or q.dtype != np.float64 or q.shape != (self.robot.nq,):
            q = self.robot.check_q(q)
        if not math.isfinite(t):
            raise InputError(f"t must be a finite time (s), got {t!r}")
        pos, vel, rot, omega = self.path.sample(t)
        ref = self._ref
        ref[0:3] = pos
        ref[3:6] = vel
        if rot is not None:
            ref[6:15] = rot.reshape(9)
        elif self._has_rot:
            raise InputError(
                f"the task tracks orientation ({self.task.frame}) but the path gives no rotation at t = {t}"
            )
        if omega is not None:
            ref[15:18] = omega
        iv = self._fused
        if iv is None:
            iv = fused.slots(self)
            iv = self._fused = False if iv is None else iv
        if fused.ENABLED and iv is not False:
            # the chain below in one compiled call (ftqp.control.fused: the same numbers)
            if fused.kinematics(iv, self._ws.ptr, self._ws.dims, q, self._jw.block, self._q, self._rec) != 0:
                raise InputError(f"q has non-finite entries: {np.asarray(q).tolist()}")
        else:
            model, data = self._mj
            if self.want:
                # q, MuJoCo's kinematics (in the robot's MjData) and the measures: one compiled call
                self._ws.compute_into(q, self._jw.block)
            else:
                if set_qpos(self._ws.ptr, self._ws.dims, q) != 0:  # the robot's qpos (checked finite)
                    raise InputError(f"q has non-finite entries: {np.asarray(q).tolist()}")
                mujoco.mj_kinematics(model, data)
            self._q[:] = q
            mujoco.mj_comPos(model, data)
            self._jacfn(model, data, self._jacp, self._jacr, self._frame_id)
            kernels.assemble(self._rec)
        self._read_outputs()
        return self.qp.b

    def _read_outputs(self) -> None:
        """The assembly's task errors and criterion (the step record's outputs) into :attr:`info`."""
        info = self.info
        info.task_error = float(self._out_task[0])
        info.position_error = float(self._out_pos[0])
        info.rotation_error = float(self._out_rot[0])
        info.f = float(self._out_f[0])

    def took_compiled_step(self) -> None:
        """What :meth:`step` leaves behind after an accepted step, for a step taken by
        :func:`ftqp.control.compiled_step.control` instead: :attr:`info` from the step record,
        s = 1, not infeasible (the compiled step covers only those steps)."""
        self._read_outputs()
        info = self.info
        info.s, info.infeasible = 1.0, False

    def observe(self, q, t: float, qd=None) -> None:
        """The task errors and the measure at (q, t) into :attr:`info`, without a step (a run
        after a ``hold``: the arm is still, its errors are measured against the path's pose)."""
        self._kinematics(q, t)

    def step(self, q, t: float, qd=None) -> np.ndarray:  # pragma: no cover - interface
        """The joint rates at measured joint positions q (and measured rates qd: needed once a
        joint swings free, see :meth:`fail_joint`) at time t."""
        raise NotImplementedError


class QPController(Controller):
    """The paper's step as a QP (``math.md`` §5): the tracked axes a hard equality
    J q̇ = ẋ_d + K e, rate caps and joint limits as bounds, the linearised measure as the cost
    (``gradient``, ``gauss_newton`` or ``none``; the ``minimum_norm`` baseline is
    :class:`MinimumNorm`). A step whose equality and bounds conflict takes the largest feasible
    fraction s of the task velocity."""

    _CARRIED = (*Controller._CARRIED, "solver_failures")

    def __init__(self, robot, task, path, terms, params):
        super().__init__(robot, task, path, terms, params)
        n, m = robot.nq, task.m
        self.solver_name = params.solver or default_solver()
        self.info.solver = self.solver_name
        self.backend = make_backend(self.solver_name, n, m)
        self._tol = max(self.backend.tol, 1e-9)
        self.solver_failures = 0  #: scaled steps the solver could not solve (the arm held still)
        # the scaled problem (q̇, s) for infeasible steps, built lazily
        self._scaled: StepQP | None = None
        self._scaled_backend = None

    def _stateless(self) -> bool:
        return not self.backend.stateful

    def _reset_solvers(self) -> None:
        self.backend.reset()
        if self._scaled_backend is not None:
            self._scaled_backend.reset()

    def build(self, q, t: float, qd=None) -> StepQP:
        """The step QP at (q, t) (also used by tests to inspect the problem)."""
        self._kinematics(q, t)
        self._restrict(qd)
        return self.qp

    def step(self, q, t: float, qd=None) -> np.ndarray:
        qp = self.build(q, t, qd)
        x = self.backend.solve(qp)
        info = self.info
        # solvers meet bounds to their tolerance (~1e-9); the box is a hard limit: accept() projects
        if x is not None and kernels.accept(qp.A, qp.b, qp.lb, qp.ub, x, 1e3 * self._tol, 1e3 * self._tol):
            info.s, info.infeasible = 1.0, False
            return self._fixed(x)
        x, s = self._scaled_step(qp)
        info.s, info.infeasible = s, True
        self.infeasible_steps += 1
        log.info("t=%.4f: task velocity infeasible under the bounds; scaled by s=%.6f", t, s)
        return self._fixed(x)

    def _acceptable(self, qp: StepQP, x: np.ndarray) -> bool:
        return bool(kernels.accept(qp.A, qp.b, qp.lb, qp.ub, x, 1e3 * self._tol, 1e3 * self._tol))

    def _scaled_step(self, qp: StepQP) -> tuple[np.ndarray, float]:
        """Largest s ∈ [0, 1] with J q̇ = s v, lb ≤ q̇ ≤ ub; then the step QP at that s.

        Stage 1, in scaled variables y = q̇/σ with σ the largest finite bound magnitude (so that
        |y| ≤ 1 and the regulariser cannot compete with s): minimise ½ε‖y‖² + ½s² − s with
        ε = 1e-9, i.e. maximise s (to within ~nε). H is constant, so solver factorisations and
        preconditioners stay valid. Stage 2: the step's own QP with v replaced by s v (falls back
        to stage 1's q̇).
        """
        n = qp.n
        if self._scaled is None:
            sp = self._scaled = StepQP.empty(n + 1, qp.m)
            sp.H[:] = 0.0
            sp.H[np.arange(n), np.arange(n)] = 1e-9
            sp.H[n, n] = 1.0
            sp.c[:] = 0.0
            sp.c[n] = -1.0
            sp.b[:] = 0.0
            sp.lb[n], sp.ub[n] = 0.0, 1.0
            self._scaled_backend = make_backend(self.solver_name, n + 1, qp.m)
            self._b_full = np.zeros(qp.m)
        sp = self._scaled
        finite = np.concatenate([qp.lb[np.isfinite(qp.lb)], qp.ub[np.isfinite(qp.ub)]])
        sigma = max(1.0, float(np.max(np.abs(finite)))) if finite.size else 1.0
        np.multiply(qp.A, sigma, out=sp.A[:, :n])
        sp.A[:, n] = -qp.b
        np.divide(qp.lb, sigma, out=sp.lb[:n])
        np.divide(qp.ub, sigma, out=sp.ub[:n])
        y = self._scaled_backend.solve(sp)
        if y is None:
            # q̇ = 0, s = 0 is feasible whenever q is within its limits: the arm holds still.
            # Interior-point solvers can miss it when the box has no interior (joints on limits).
            self.solver_failures += 1
            log.warning("%s found no solution for the scaled step; holding still (s = 0)", self.solver_name)
            return np.zeros(n), 0.0
        s = float(np.clip(y[n], 0.0, 1.0)) * (1.0 - 1e-9)
        self._b_full[:] = qp.b
        try:
            qp.b *= s
            x = self.backend.solve(qp)
            if x is None or not self._acceptable(qp, x):
                x = y[:n] * sigma
                np.clip(x, qp.lb, qp.ub, out=x)
        finally:
            qp.b[:] = self._b_full
        return x, s


def _singular(err, flag):
    raise np.linalg.LinAlgError("Singular matrix")


class _Pinv:
    """(J⁺v, (1 − J⁺J) g) with J⁺ = Jᵀ(JJᵀ)⁻¹ for full row rank, into buffers made once.

    The same numpy / LAPACK calls as ``np.linalg.solve(J @ J.T, [v, J g])`` (its gufunc, given
    ``out=``, under the same error state), so the same bits, without allocating arrays. A singular
    JJᵀ (exactly at a kinematic singularity) falls back to ``np.linalg.pinv`` (that step allocates).
    """

    def __init__(self, m: int, n: int):
        self.JJt = np.empty((m, m))
        self.rhs = {1: np.empty((m, 1)), 2: np.empty((m, 2))}  # [v] or [v, J g]
        self.y = {1: np.empty((m, 1)), 2: np.empty((m, 2))}
        self.Jg = np.empty(m)
        self.part = np.empty(n)  # J⁺v
        self.null = np.empty(n)  # (1 − J⁺J) g
        self.tmp = np.empty(n)

    def apply(self, J: np.ndarray, v: np.ndarray, g: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """The pair, as this object's buffers (overwritten by the next call)."""
        k = 1 if g is None else 2
        rhs, y = self.rhs[k], self.y[k]
        np.matmul(J, J.T, out=self.JJt)
        rhs[:, 0] = v
        if g is not None:
            np.matmul(J, g, out=self.Jg)
            rhs[:, 1] = self.Jg
        try:
            with np.errstate(call=_singular, invalid="call", over="ignore", divide="ignore", under="ignore"):
                _solve(self.JJt, rhs, signature="dd->d", out=y)
        except np.linalg.LinAlgError:
            Jp = np.linalg.pinv(J, rcond=1e-12)
            np.matmul(Jp, v, out=self.part)
            if g is None:
                return self.part, None
            np.subtract(g, Jp @ (J @ g), out=self.null)
            return self.part, self.null
        np.matmul(J.T, y[:, 0], out=self.part)
        if g is None:
            return self.part, None
        np.matmul(J.T, y[:, 1], out=self.tmp)
        np.subtract(g, self.tmp, out=self.null)
        return self.part, self.null


class GradientProjection(Controller):
    """q̇ = J⁺v − k(1 − J⁺J)∇f. With a scalar cap the null-space part is shrunk so ‖q̇‖ ≤ cap
    (the paper's Fig. 8 remedy: a bound on the norm, not per joint); with per-joint caps it is
    shrunk so every |q̇_i| ≤ cap_i, and if J⁺v alone exceeds a cap the task velocity is scaled
    (s < 1, counted as an infeasible step)."""

    def step(self, q, t: float, qd=None) -> np.ndarray:
        return self._fixed(self._gp_step(q, t, qd))

    def __init__(self, robot, task, path, terms, params):
        super().__init__(robot, task, path, terms, params)
        n = robot.nq
        self._pinv = _Pinv(task.m, n)
        self._g = np.empty(n)  # k ∇f, signed
        self._zeros = np.zeros(n)  # the null-space part without a fault term

    def _gp_step(self, q, t: float, qd) -> np.ndarray:
        """q̇ (a new array: the step's one allocation)."""
        v = self._kinematics(q, t)
        self._restrict(qd)
        g = None
        if self.want and self.params.cost != "none":
            g = np.multiply(self.sign * self.params.gain, self._grad, out=self._g)
        qp_, qn = self._pinv.apply(self.qp.A, v, g)
        qn = self._zeros if qn is None else np.negative(qn, out=qn)
        info = self.info
        info.s, info.infeasible = 1.0, False
        cap = self.params.rate_cap
        if isinstance(cap, tuple):
            s = kernels.box_scale(qp_, self.caps)
            if s < 1.0:
                info.s, info.infeasible = s, True
                self.infeasible_steps += 1
                log.info(
                    "t=%.4f: the particular solution exceeds the joint-rate caps; task velocity scaled by %.6f", t, s
                )
                return np.multiply(s, qp_)
            return _plus_scaled(qp_, kernels.box_alpha(qp_, qn, self.caps), qn)
        if cap is not None:
            # qp_ lies in the row space of J and qn in its null space: ‖q̇‖² = ‖qp_‖² + α²‖qn‖²
            room = cap * cap - float(qp_ @ qp_)
            nn = float(qn @ qn)
            if room <= 0.0:
                alpha = 0.0
                info.infeasible = True
                self.infeasible_steps += 1
                log.info("t=%.4f: the particular solution alone exceeds the rate-norm cap", t)
            elif nn > room:
                alpha = float(np.sqrt(room / nn))
            else:
                alpha = 1.0
            return _plus_scaled(qp_, alpha, qn)
        return np.add(qp_, qn)


def _plus_scaled(p: np.ndarray, alpha: float, d: np.ndarray) -> np.ndarray:
    """p + α d as one new array (the bits of ``p + alpha * d``)."""
    out = np.multiply(alpha, d)
    out += p
    return out


class MinimumNorm(Controller):
    """q̇ = J⁺(ẋ_d + K e): no fault term. With rate caps (a scalar caps every joint) q̇ is scaled
    by the largest s ≤ 1 that keeps every |q̇_i| ≤ cap_i (the task velocity scaled, direction kept)."""

    def __init__(self, robot, task, path, terms, params):
        super().__init__(robot, task, path, terms, params)
        self._pinv = _Pinv(task.m, robot.nq)

    def step(self, q, t: float, qd=None) -> np.ndarray:
        v = self._kinematics(q, t)
        self._restrict(qd)
        info = self.info
        info.s, info.infeasible = 1.0, False
        out = self._pinv.apply(self.qp.A, v, None)[0].copy()  # q̇: the step's one new array
        if self.params.rate_cap is not None:
            s = kernels.box_scale(out, self.caps)
            if s < 1.0:
                info.s, info.infeasible = s, True
                self.infeasible_steps += 1
                log.info("t=%.4f: the minimum-norm step exceeds the joint-rate caps; scaled by %.6f", t, s)
                out *= s
        return self._fixed(out)


def rate_caps(cap, n: int) -> np.ndarray:
    """Per-joint caps (n,) from :attr:`ControllerParams.rate_cap`: inf where a joint is not capped."""
    out = np.full(n, np.inf)
    if isinstance(cap, tuple):
        if len(cap) != n:
            raise ConfigError(
                f"rate_cap has {len(cap)} entries; the robot has {n} joints (give one number per joint)",
                field="controller.rate_cap",
            )
        out[:] = cap
    elif cap is not None:
        out[:] = float(cap)
    return out


def make_controller(
    robot: Robot, task: FrameTask, path, terms: list[MeasureTerm], params: ControllerParams
) -> Controller:
    """The controller named by ``params.type``."""
    cls = {"qp": QPController, "gradient_projection": GradientProjection, "minimum_norm": MinimumNorm}[params.type]
    return cls(robot, task, path, list(terms), params)
