"""``mink``: any mink task (``mink.Task`` or ``mink.tasks.BaseTask``) as a soft task of the
whole-body QP (issue 7 §3), its term mapped exactly.

**mink's term.** In the displacement Δq = q̇·dt (MuJoCo's qvel: a free joint's linear part in
the world frame) a mink task contributes ½ Δqᵀ H_m Δq + c_mᵀ Δq to ``mink.solve_ik``'s cost; a
``mink.Task`` (error e, Jacobian J, cost weights W, gain α, ``lm_damping`` λ) has the residual
form (``compute_qp_residual``)::

    ½ ‖W J Δq + α W e‖² + ½ μ ‖Δq‖²,    μ = λ ‖α W e‖²
    (H_m = (WJ)ᵀ WJ + μ 1,  c_m = α (WJ)ᵀ W e)

and a task without one (``KineticEnergyRegularizationTask``: H_m = cost M / dt², c_m = 0) gives
(H_m, c_m) itself (``compute_qp_objective``). mink's solver uses the residual when a task has one,
and so does this adapter.

**The map.** ftqp's variable u is qvel with the base's linear part in the base frame (qvel = T u,
:mod:`ftqp.control.state`), so Δq = dt T u. The adapter's term is mink's, per unit of u (divided
by dt²) and times the weight w::

    w · O_m(dt T u) / dt²  =  ½ w ‖J_f T u − v_f‖²  + const

    residual form:  J_f = [W J; √μ 1],   v_f = [−(α/dt) W e; 0]      (k + nv rows; k when μ = 0)
    objective form: J_f = Lᵀ,            v_f = −L⁻¹ c_m / dt          (H_m = L Lᵀ)

(ftqp's soft term w‖J u − v‖² enters its cost ½ uᵀHu + cᵀu as H += w JᵀJ, c −= w Jᵀv: the same
½-form as mink's), so that ``update`` fills the ordinary task buffers (J in qvel coordinates, rows × nv, as every
task; the controller right-multiplies by T) and the controller adds H += w (J_f T)ᵀ J_f T =
w Tᵀ H_m T and c −= w (J_f T)ᵀ v_f = (w/dt) Tᵀ c_m (T is orthogonal, so the damping rows give
w μ 1 in u too). mink's gain α plays ftqp's feedback gain K = α/dt (α = 1: dead-beat). A
semidefinite H_m is factored by its eigenvalues; a c_m outside the range of H_m has no
least-squares form and is an error.

**Against mink.solve_ik.** ftqp's minimum-norm term ½‖u‖² is mink's ``damping = 1`` in this
scaling: ``mink.solve_ik(configuration, tasks, dt, solver, damping=1/w, limits=[ConfigurationLimit(model,
gain=1)], constraints=C)`` and ftqp's ``minimum_norm`` controller with ``[MinkTask(t, w) for t in
tasks]`` and hard rows spanning the same as C return the same qvel (tested to 1e-6 on the
humanoid and the Panda).

The task is evaluated on a ``mink.Configuration`` of the controller's model (one per model, shared
by its mink tasks), updated at q each step, and the task is read anew each step, so it keeps
working after the user changes it (``set_target``, ``set_cost``).
Tasks built on another model (other nq or nv, other equality constraints), tasks that raise, and results of the wrong shape
are :class:`~ftqp.errors.InputError` naming the task. Errors for the summary: frame tasks report
‖e‖ of mink's twist error split into translation (m) and rotation (rad), ``ComTask`` its position
error (m), the rest ‖e‖ as ``joint_error``, each on the coordinates with a nonzero cost; a task
with no error (a pure regulariser) reports 0. Soft only; mink tasks are a Python-API feature
(no YAML form).
"""

from __future__ import annotations

import math
import weakref

import mujoco
import numpy as np

from ftqp.control.tasks.base import Task
from ftqp.errors import InputError


class _SharedConfiguration:
    """One ``mink.Configuration`` per controller model, shared by its mink tasks and updated once
    per configuration q (the first task of a step runs the kinematics, the others reuse them)."""

    def __init__(self, model: mujoco.MjModel):
        import mink

        self.configuration = mink.Configuration(model)
        self.q = np.full(model.nq, np.nan)

    def at(self, q: np.ndarray):
        if (self.q != q).any():  # NaN at the start: never equal
            self.configuration.update(q)
            self.q[:] = q
        return self.configuration


_SHARED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _shared(wb) -> _SharedConfiguration:
    sh = _SHARED.get(wb)
    if sh is None:
        sh = _SHARED[wb] = _SharedConfiguration(wb.model)
    return sh


def _default_name(task) -> str:
    frame = getattr(task, "frame_name", None)
    return type(task).__name__ + (f"[{frame}]" if isinstance(frame, str) else "")


class MinkTask(Task):
    """A mink task as an ftqp soft task of weight `weight` (see the module text for the map).

    Args:
        task: a ``mink.Task`` or ``mink.tasks.BaseTask`` (its targets set, or `from_start`).
        weight: w > 0, the factor of mink's term (per unit of u, divided by dt²).
        name: the task's name in the controller (unique; default the class name and its frame).
        from_start: call ``task.set_target_from_configuration`` at the controller's reset (ftqp's
            default of holding the initial state; mink's tasks start with no target).
        hard: must be False (an error otherwise): the adapter is a soft term.

    ``rows`` (and the shape of J, v) may change between steps: k, plus nv while μ > 0, and k itself
    for tasks whose error changes size (``EqualityConstraintTask``'s active constraints).
    """

    type = "mink"
    J = None  #: until bound: then a view of the first `rows` rows of a buffer that only grows

    def __init__(
        self, task, weight: float = 1.0, name: str | None = None, *, from_start: bool = False, hard: bool = False
    ):
        import mink
        from mink.tasks import BaseTask

        if not isinstance(task, BaseTask):
            raise InputError(
                f"MinkTask expects a mink task (a mink.Task or mink.tasks.BaseTask subclass), got {type(task).__name__}"
            )
        name = _default_name(task) if name is None else str(name)
        if hard:
            raise InputError(
                f"mink task '{name}': a MinkTask is soft (a weight); hard rows are ftqp's own tasks (frame, com, "
                "contact, ...)"
            )
        super().__init__(name, hard=False, weight=weight)
        self.task = task
        self.from_start = bool(from_start)
        if isinstance(task, (mink.FrameTask, mink.RelativeFrameTask)):
            self.error_kind, self._split = "frame", True
        elif isinstance(task, mink.ComTask):
            self.error_kind, self._split = "frame", False
        else:
            self.error_kind, self._split = "joint", False
        self.rows = 0
        self.configuration = None

    # -- binding ----------------------------------------------------------------------------------

    def _fail(self, what: str) -> InputError:
        return InputError(f"mink task '{self.name}' ({type(self.task).__name__}): {what}")

    def bind(self, wb, default_gain: float, dt: float | None = None) -> None:
        import mink

        if dt is None or not (np.isfinite(dt) and dt > 0):
            raise self._fail(f"needs the control period dt > 0 (s) to scale mink's displacement, got {dt}")
        task = self.task
        model = getattr(task, "model", None)
        theirs = None
        if isinstance(model, mujoco.MjModel):
            theirs = (int(model.nq), int(model.nv))
        elif isinstance(task, mink.PostureTask):  # keeps nq and nv (k), not the model
            theirs = (int(task.nq), int(task.k))
        if theirs is not None and theirs != (wb.nq, wb.nv):
            raise self._fail(
                f"was built on a model with nq = {theirs[0]}, nv = {theirs[1]}; the controller's model "
                f"{wb.name} has nq = {wb.nq}, nv = {wb.nv}"
            )
        ids, types = getattr(task, "_eq_ids", None), getattr(task, "_eq_types", None)
        if isinstance(task, mink.EqualityConstraintTask) and ids is not None and types is not None:
            m = wb.model
            if len(ids) and (int(np.max(ids)) >= m.neq or not np.array_equal(m.eq_type[ids], types)):
                raise self._fail(
                    f"regulates equality constraints {[int(i) for i in ids]} of another model; the controller's "
                    f"model {wb.name} has {m.neq} equality constraint(s)"
                )
        self.wb, self.dt, self.K = wb, float(dt), 0.0  # the feedback is mink's gain α (K = α/dt)
        if getattr(task, "inv_dt_sq", 0.0) is None and hasattr(task, "set_dt"):
            task.set_dt(self.dt)  # KineticEnergyRegularizationTask: mink's dt is the control period
        self._shared = _shared(wb)
        #: the mink configuration the task is evaluated on (shared by the controller's mink tasks; read only)
        self.configuration = self._shared.configuration
        self._buf = np.zeros((0, wb.nv))
        self._vbuf = np.zeros(0)
        self._shape(0)

    def _shape(self, rows: int) -> None:
        """J, v as views of the first `rows` rows of buffers that only grow."""
        if rows > self._buf.shape[0]:
            self._buf = np.zeros((rows, self.wb.nv))
            self._vbuf = np.zeros(rows)
        if rows != self.rows or self.J is None or self.J.base is not self._buf:
            self.J, self.v = self._buf[:rows], self._vbuf[:rows]
            self.rows = rows

    # -- evaluation ------------------------------------------------------------------------------

    def _call(self, method: str):
        try:
            return getattr(self.task, method)(self.configuration)
        except InputError:
            raise
        except Exception as exc:  # any failure inside the user's task: name it
            hint = ""
            if type(exc).__name__ == "TargetNotSet":
                hint = " (set its target, or MinkTask(..., from_start=True) to hold the initial state)"
            raise self._fail(f"{method} raised {type(exc).__name__}: {exc}{hint}") from exc

    def reset(self, q0: np.ndarray) -> None:
        self._shared.at(np.asarray(q0, dtype=float))
        if self.from_start:
            if not hasattr(self.task, "set_target_from_configuration"):
                raise self._fail("from_start=True but the task has no set_target_from_configuration")
            self._call("set_target_from_configuration")
        self._evaluate()  # sizes the buffers and reports a broken task before the first step

    def update(self, q: np.ndarray, t: float) -> None:
        self._shared.at(q)
        self._evaluate()

    def _evaluate(self) -> None:
        nv = self.wb.nv
        res = self._call("compute_qp_residual")
        if res is not None:
            self._from_residual(res, nv)
        else:
            self._from_objective(self._call("compute_qp_objective"), nv)
        self._record_errors()

    def _from_residual(self, res, nv: int) -> None:
        try:
            WJ, we, mu = res
            WJ, we, mu = np.asarray(WJ, dtype=float), np.asarray(we, dtype=float), float(mu)
        except (TypeError, ValueError) as exc:
            raise self._fail(f"compute_qp_residual must return (weighted Jacobian, weighted error, mu): {exc}") from exc
        if WJ.ndim != 2 or WJ.shape[1] != nv or we.shape != (WJ.shape[0],):
            raise self._fail(
                f"compute_qp_residual gave a Jacobian of shape {WJ.shape} and an error of shape {we.shape}; the "
                f"controller's model has nv = {nv} (was the task built on another model?)"
            )
        if not (math.isfinite(mu) and mu >= 0) or not math.isfinite(float(WJ.sum()) + float(we.sum())):
            raise self._fail("compute_qp_residual gave non-finite numbers or a negative LM term mu")
        k = WJ.shape[0]
        self._shape(k + nv if mu > 0.0 else k)
        J, v = self.J, self.v
        J[:k] = WJ
        np.multiply(we, 1.0 / self.dt, out=v[:k])
        if mu > 0.0:
            D = J[k:]
            D[:] = 0.0
            D.flat[:: nv + 1] = np.sqrt(mu)
            v[k:] = 0.0

    def _from_objective(self, obj, nv: int) -> None:
        try:
            H, c = obj
            H, c = np.asarray(H, dtype=float), np.asarray(c, dtype=float)
        except (TypeError, ValueError) as exc:
            raise self._fail(f"compute_qp_objective must return (H, c): {exc}") from exc
        if H.shape != (nv, nv) or c.shape != (nv,):
            raise self._fail(
                f"compute_qp_objective gave H of shape {H.shape} and c of shape {c.shape}; the controller's "
                f"model has nv = {nv} (was the task built on another model?)"
            )
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(c))):
            raise self._fail("compute_qp_objective gave non-finite numbers")
        scale = max(1.0, float(np.max(np.abs(H))))
        if np.max(np.abs(H - H.T)) > 1e-9 * scale:
            raise self._fail("its Hessian H is not symmetric")
        self._shape(nv)
        J, v = self.J, self.v
        Hs = 0.5 * (H + H.T)
        try:
            L = np.linalg.cholesky(Hs)
            J[:] = L.T
            v[:] = np.linalg.solve(L, c)
            v *= -1.0 / self.dt
            return
        except np.linalg.LinAlgError:
            pass
        lam, V = np.linalg.eigh(Hs)
        if lam[0] < -1e-9 * scale:
            raise self._fail(f"its Hessian H is not positive semidefinite (eigenvalue {lam[0]:.3g})")
        keep = lam > 1e-12 * scale
        Vk, sk = V[:, keep], np.sqrt(lam[keep])
        proj = Vk.T @ c
        if np.linalg.norm(c - Vk @ proj) > 1e-9 * (1.0 + np.linalg.norm(c)):
            raise self._fail(
                "its linear term c is not in the range of its Hessian H: the term has no least-squares form"
            )
        r = int(keep.sum())
        J[:] = 0.0
        v[:] = 0.0
        J[:r] = sk[:, None] * Vk.T
        v[:r] = -proj / (sk * self.dt)

    def _record_errors(self) -> None:
        if not hasattr(self.task, "compute_error"):
            return  # a pure regulariser: no error to report (0)
        e = np.asarray(self._call("compute_error"), dtype=float).ravel()
        cost = getattr(self.task, "cost", None)
        if isinstance(cost, np.ndarray) and cost.shape == e.shape and not cost.all():
            e = e * (cost != 0.0)
        if self._split and e.size == 6:
            self.position_error = math.sqrt(float(e[:3] @ e[:3]))
            self.rotation_error = math.sqrt(float(e[3:] @ e[3:]))
        elif self.error_kind == "frame":
            self.position_error = math.sqrt(float(e @ e))
        else:
            self.joint_error = math.sqrt(float(e @ e))


__all__ = ["MinkTask"]
