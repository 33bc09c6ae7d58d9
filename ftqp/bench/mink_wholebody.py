"""The mink problem of a whole-body config: the same tasks and limits as ftqp's QP, for ``mink.solve_ik``.

:class:`MinkWholeBody` reads a built :class:`~ftqp.experiment.build.Setup` (its
controller's tasks, limits and parameters after ``reset(q0)``) and makes, once:

* hard tasks → mink equality constraints (``solve_ik(constraints=...)``), soft tasks → mink tasks with
  cost √w (mink's cost enters squared: ‖cost·(J Δq + α e)‖², so √w gives ftqp's weight w);
* ``contact`` (6D) → ``mink.FrameTask``; ``frame`` / ``relative_frame`` with ``track: pose`` →
  ``mink.FrameTask`` / ``mink.RelativeFrameTask``; ``com`` → ``mink.ComTask``; ``posture`` →
  ``mink.PostureTask``; ``joint`` → a ``PostureTask`` costed on those joints only (soft) or its rows
  (hard); tracked-axis subsets (``position``, ``[x, y, rz]`` …) → :class:`FrameAxesTask` /
  :class:`RelativeAxesTask`, small mink tasks on ftqp's world (or B-frame) axes: mink's own frame tasks
  are body-frame twists, whose rows are not world axes;
* joint position limits → ``ConfigurationLimit(gain=1)`` (Δq ≤ q_max − q, −Δq ≤ q − q_min: ftqp's box
  (q_max − q)/dt times dt), rate caps → ``VelocityLimit``, ``base_velocity_limit`` →
  ``FreeJointVelocityLimit`` (base frame, as ftqp's box on u), ``com_support`` → :class:`ComSupportLimit`.

**The rows.** mink's equality row is J Δq = −α e with Δq = qvel·dt; ftqp's is J u = v_ff + K e_ftqp
(u = qvel with the base's linear part in the base frame: :mod:`ftqp.control.state`; J u = J_qvel qvel).
With α = K dt and the target led by v_ff / K they are the same equation times dt for linear errors
(positions, CoM, joints, posture). mink's ``FrameTask`` error is the body twist log(T_bt): its rotation
part is ftqp's rotation vector (rotated into the frame), its translation part couples the rotation error
in (V(φ)⁻¹), so 6D frame rows agree to second order in the error — for contacts (error O(dt²)) that
is far below 1e-9; ``max_velocity_difference`` of ``ftqp bench wholebody`` records what it is.

**The cost.** ftqp: ½ uᵀ(1 + Σ w JᵀJ)u − Σ w vᵀJ u; times dt² in Δq: ½‖Δq‖² + Σ ½ w ‖J Δq − v dt‖²,
which is mink's objective with ``damping = 1`` and cost √w (:data:`DAMPING`). mink has no fault term.

**The solver.** The same one, through qpsolvers as mink calls it. daqp is given ftqp's primal tolerance in
mink's units (ftqp's backend uses ``primal_tol = 1e-9`` on u; mink's variable is Δq = u dt, so
``primal_tol = 1e-9·dt``, :func:`solver_options`); with qpsolvers' default (1e-6 on Δq, i.e. 1e-6/dt on
the velocity) a rate cap can be overrun by 4e-5 rad/s at dt = 0.01. Other solvers keep their defaults.

Targets move along ftqp's path: :meth:`MinkWholeBody.step` sets each path-following task's target at t
(``set_target``) before ``solve_ik`` — a cost a mink user pays each step, so it is inside the timed step.
"""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np

from ftqp.errors import InputError
from ftqp.model.kinematics import exp_rotation, rotation_error

#: mink's ``solve_ik(damping=...)`` that equals ftqp's identity Hessian in Δq = u dt units (see the module text)
DAMPING = 1.0


def solver_options(solver: str, dt: float) -> dict:
    """Keyword arguments for ``solve_ik`` so that the solver works to ftqp's tolerance (module text)."""
    return {"primal_tol": 1e-9 * dt} if solver == "daqp" else {}


def _frame_type(wb, name: str) -> str:
    return "site" if wb.frame(name)[0] == mujoco.mjtObj.mjOBJ_SITE else "body"


def _gain(task, dt: float) -> float:
    """α = K dt for mink's own task classes (mink needs α in [0, 1])."""
    a = task.K * dt
    if not 0.0 < a <= 1.0 + 1e-12:
        raise InputError(
            f"task '{task.name}': feedback gain K = {task.K:g} 1/s with dt = {dt:g} s gives mink's gain "
            f"K·dt = {a:g}; mink's task gains must be in (0, 1]"
        )
    return min(a, 1.0)


def _cost(task, rows: int) -> np.ndarray:
    return np.full(rows, 1.0 if task.hard else math.sqrt(task.weight))


class _Lead:
    """α and the error scale of a custom task: −α e = K dt (x_d ⊖ x) + dt v_ff for any K ≥ 0."""

    def __init__(self, K: float, dt: float):
        self.alpha = K * dt if 0.0 < K * dt <= 1.0 else 1.0
        self.kd, self.d = K * dt / self.alpha, dt / self.alpha


class FrameAxesTask(mink.Task):
    """A site or body on chosen world axes (ftqp's ``frame`` convention: x_d − x and the rotation vector of
    R_d Rᵀ, both in the world frame; J the world rows of ``mj_jacSite`` / ``mj_jacBody``), as a mink task:
    e = −(K dt / α)(x_d ⊖ x) − (dt / α) ẋ_d on the tracked axes, so −α e is ftqp's row times dt."""

    def __init__(self, wb, frame: str, axes, K: float, dt: float, cost: np.ndarray):
        self.lead = _Lead(K, dt)
        super().__init__(cost=np.asarray(cost, float), gain=self.lead.alpha)
        self.k = len(axes)
        self.axes = np.asarray(axes)
        self.site = _frame_type(wb, frame) == "site"
        self.id = wb.frame(frame)[1]
        self.has_rot = bool(np.any(self.axes >= 3))
        self.pos_d, self.rot_d = np.zeros(3), np.eye(3)
        self.ff = np.zeros(6)
        self._e = np.zeros(6)
        self._jac = np.zeros((6, wb.nv))

    def set_target(self, pos, rot=None, vel=None, omega=None) -> None:
        self.pos_d[:] = pos
        if rot is not None:
            self.rot_d[:] = rot
        self.ff[:3] = 0.0 if vel is None else vel
        self.ff[3:] = 0.0 if omega is None else omega

    def _pose(self, configuration):
        d = configuration.data
        return (d.site_xpos[self.id], d.site_xmat[self.id]) if self.site else (d.xpos[self.id], d.xmat[self.id])

    def compute_error(self, configuration) -> np.ndarray:
        pos, mat = self._pose(configuration)
        e = self._e
        e[:3] = self.pos_d - pos
        e[3:] = rotation_error(self.rot_d, mat.reshape(3, 3)) if self.has_rot else 0.0
        return -(self.lead.kd * e[self.axes] + self.lead.d * self.ff[self.axes])

    def compute_jacobian(self, configuration) -> np.ndarray:
        fn = mujoco.mj_jacSite if self.site else mujoco.mj_jacBody
        fn(configuration.model, configuration.data, self._jac[:3], self._jac[3:], self.id)
        return self._jac[self.axes].copy()


class RelativeAxesTask(mink.Task):
    """Frame A relative to frame B on chosen axes of B (ftqp's ``relative_frame`` convention): p = R_Bᵀ(p_A − p_B),
    ṗ = R_Bᵀ(J_pA − J_pB + [p_A − p_B]× J_rB) q̇, ω = R_Bᵀ(J_rA − J_rB) q̇; rotation error the rotation vector of
    R_d Rᵀ with R = R_Bᵀ R_A. Fixed target, e = −(K dt / α)(x_d ⊖ x)."""

    def __init__(self, wb, frame: str, relative_to: str, axes, K: float, dt: float, cost: np.ndarray, target):
        self.lead = _Lead(K, dt)
        super().__init__(cost=np.asarray(cost, float), gain=self.lead.alpha)
        self.k, self.axes = len(axes), np.asarray(axes)
        self.a = (_frame_type(wb, frame) == "site", wb.frame(frame)[1])
        self.b = (_frame_type(wb, relative_to) == "site", wb.frame(relative_to)[1])
        self.pos_d, self.rot_d = np.array(target[0], float), np.array(target[1], float)
        self._ja, self._jb = np.zeros((6, wb.nv)), np.zeros((6, wb.nv))

    @staticmethod
    def _frame(configuration, which, jac=None):
        site, i = which
        d = configuration.data
        if jac is not None:
            (mujoco.mj_jacSite if site else mujoco.mj_jacBody)(configuration.model, d, jac[:3], jac[3:], i)
        return (d.site_xpos[i], d.site_xmat[i].reshape(3, 3)) if site else (d.xpos[i], d.xmat[i].reshape(3, 3))

    def compute_error(self, configuration) -> np.ndarray:
        pa, Ra = self._frame(configuration, self.a)
        pb, Rb = self._frame(configuration, self.b)
        e = np.concatenate([self.pos_d - Rb.T @ (pa - pb), rotation_error(self.rot_d, Rb.T @ Ra)])
        return -self.lead.kd * e[self.axes]

    def compute_jacobian(self, configuration) -> np.ndarray:
        pa, _ = self._frame(configuration, self.a, self._ja)
        pb, Rb = self._frame(configuration, self.b, self._jb)
        d = pa - pb
        cross = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
        lin = Rb.T @ (self._ja[:3] - self._jb[:3] + cross @ self._jb[3:])
        ang = Rb.T @ (self._ja[3:] - self._jb[3:])
        return np.vstack([lin, ang])[self.axes]


class RowsTask(mink.Task):
    """Some rows of a mink task (a hard ``com`` on chosen axes, a hard ``joint`` or ``posture`` task)."""

    def __init__(self, inner: mink.Task, rows):
        self.inner, self.rows = inner, np.asarray(rows)
        super().__init__(cost=np.ones(len(self.rows)), gain=inner.gain)
        self.k = len(self.rows)

    def compute_error(self, configuration) -> np.ndarray:
        return self.inner.compute_error(configuration)[self.rows]

    def compute_jacobian(self, configuration) -> np.ndarray:
        return self.inner.compute_jacobian(configuration)[self.rows]


class ComSupportLimit(mink.Limit):
    """ftqp's ``com_support`` rows in mink's coordinates: n_iᵀ J_c,xy Δq ≤ d_i − margin − n_iᵀ c (ftqp's
    dt n_iᵀ J_c,xy u ≤ … with J u = J_qvel qvel and Δq = qvel dt); the polygon is ftqp's (taken at its reset)."""

    def __init__(self, model, normals: np.ndarray, offsets: np.ndarray, margin: float, body: int):
        self.normals, self.h0 = np.array(normals, float), np.array(offsets, float) - margin
        self.body, self.model = int(body), model
        self._jac = np.zeros((3, model.nv))

    def compute_qp_inequalities(self, configuration, dt: float) -> mink.Constraint:
        mujoco.mj_jacSubtreeCom(configuration.model, configuration.data, self._jac, self.body)
        c = configuration.data.subtree_com[self.body][:2]
        return mink.Constraint(G=self.normals @ self._jac[:2], h=self.h0 - self.normals @ c)


class MinkWholeBody:
    """mink's tasks, constraints and limits for a whole-body setup; :meth:`step` (q, t) → qvel (module text)."""

    def __init__(self, setup, solver: str, damping: float = DAMPING):
        ctrl = setup.controller
        self.wb = wb = ctrl.wb
        self.dt = float(ctrl.params.dt)
        self.solver, self.damping = solver, float(damping)
        self.options = solver_options(solver, self.dt)
        self.model = wb.model
        self.configuration = mink.Configuration(wb.model)
        self.configuration.update(np.asarray(setup.q0, float))
        self.tasks: list = []
        self.constraints: list = []
        self._moving: list = []  #: (mink task, ftqp task) whose target follows a path
        for task in ctrl.tasks:
            self._add(task)
        self.limits = self._limits(ctrl)

    # -- tasks ------------------------------------------------------------------------------------

    def _add(self, task) -> None:
        kind, dt = task.type, self.dt
        if kind in ("contact", "frame"):
            axes = np.asarray(task.axes)
            if len(axes) == 6:
                m = mink.FrameTask(
                    task.frame, _frame_type(self.wb, task.frame), position_cost=_cost(task, 3),
                    orientation_cost=_cost(task, 3), gain=_gain(task, dt),
                )  # fmt: skip
            else:
                m = FrameAxesTask(self.wb, task.frame, axes, task.K, dt, _cost(task, len(axes)))
            if getattr(task, "path", None) is not None:
                self._moving.append((m, task))
            else:
                pos, rot = task.target
                self._set_frame(m, task, pos, rot, None, None)
        elif kind == "relative_frame":
            axes = np.asarray(task.axes)
            if len(axes) == 6:
                ft = (_frame_type(self.wb, task.frame), _frame_type(self.wb, task.relative_to))
                m = mink.RelativeFrameTask(
                    task.frame, ft[0], task.relative_to, ft[1], position_cost=_cost(task, 3),
                    orientation_cost=_cost(task, 3), gain=_gain(task, dt),
                )  # fmt: skip
                p, R = task.target
                m.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(R), np.asarray(p, float)))
            else:
                m = RelativeAxesTask(
                    self.wb, task.frame, task.relative_to, axes, task.K, dt, _cost(task, len(axes)), task.target
                )
        elif kind == "com":
            if task.body_name is not None or not np.isclose(
                self.model.body_subtreemass[1], self.model.body_subtreemass[0]
            ):
                raise InputError(
                    f"task '{task.name}': mink's ComTask measures the subtree of body 1; this com task needs "
                    "the whole model's CoM with body 1 holding all of the mass"
                )
            cost = np.zeros(3)
            cost[task.axes] = 1.0 if task.hard else math.sqrt(task.weight)
            m = mink.ComTask(cost=cost, gain=_gain(task, dt))
            target = np.array(self.configuration.data.subtree_com[1], float)
            target[task.axes] = task.target
            m.set_target(target)
            if task.hard and len(task.axes) < 3:
                m = RowsTask(m, task.axes)
        elif kind in ("posture", "joint"):
            target = np.array(task.target if kind == "posture" else self.configuration.q, float)
            dofs = task.dofs if kind == "posture" else task.dadr
            if kind == "joint":
                target[task.qadr] = task.targets
            cost = np.zeros(self.model.nv)
            cost[dofs] = 1.0 if task.hard else math.sqrt(task.weight)
            m = mink.PostureTask(self.model, cost=cost, gain=_gain(task, dt))
            m.set_target(target)
            if task.hard:
                m = RowsTask(m, dofs)
        else:
            raise InputError(f"task '{task.name}': no mink counterpart for task type '{kind}'")
        (self.constraints if task.hard else self.tasks).append(m)

    def _set_frame(self, m, task, pos, rot, vel, omega) -> None:
        """A frame task's target at t: mink's FrameTask is led by v_ff / K (α = K dt); the axes task takes v_ff."""
        if isinstance(m, FrameAxesTask):
            m.set_target(pos, rot, vel, omega)
            return
        if rot is None:
            raise InputError(f"task '{task.name}' tracks a pose but its target gives no rotation")
        if vel is not None:
            pos = np.asarray(pos) + np.asarray(vel) / task.K
            if omega is not None:
                rot = exp_rotation(np.asarray(omega) / task.K) @ rot
        m.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), np.asarray(pos, float)))

    # -- limits -----------------------------------------------------------------------------------

    def _limits(self, ctrl) -> list:
        wb, model = self.wb, self.model
        limits: list = []
        if np.any(np.isfinite(wb.lower) | np.isfinite(wb.upper)):
            limits.append(mink.ConfigurationLimit(model, gain=1.0))
        caps = np.asarray(ctrl.caps, float)
        finite = {n: float(c) for n, c in zip(wb.joint_names, caps, strict=True) if np.isfinite(c)}
        if finite:
            limits.append(mink.VelocityLimit(model, finite))
        bvl = ctrl.params.base_velocity_limit
        if bvl is not None:
            limits.append(mink.FreeJointVelocityLimit(model, bvl[0], bvl[1]))
        for lim in ctrl.limits:
            if not hasattr(lim, "normals"):
                raise InputError(f"limit {type(lim).__name__}: no mink counterpart (com_support has one)")
            limits.append(ComSupportLimit(model, lim.normals, lim.offsets, lim.margin, lim.body))
        return limits

    # -- the step ---------------------------------------------------------------------------------

    def step(self, q: np.ndarray, t: float) -> np.ndarray:
        """qvel (nv): ``Configuration.update(q)``, the moving targets at t, then ``mink.solve_ik``."""
        self.configuration.update(q)
        for m, task in self._moving:
            pos, vel, rot, omega = task.path.sample(t)
            self._set_frame(m, task, pos, rot, vel, omega)
        return mink.solve_ik(
            self.configuration, self.tasks, self.dt, self.solver, damping=self.damping,
            limits=self.limits, constraints=self.constraints, **self.options,
        )  # fmt: skip


__all__ = [
    "DAMPING",
    "ComSupportLimit",
    "FrameAxesTask",
    "MinkWholeBody",
    "RelativeAxesTask",
    "RowsTask",
    "solver_options",
]
