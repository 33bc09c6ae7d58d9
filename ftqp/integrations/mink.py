"""The fault-susceptibility measure as a mink task, for use inside mink's whole-body IK.

mink minimises Σ ‖J Δq + α e‖²_cost over the displacement Δq. With

    e(q) = W½ k(q),   J(q) = W½ Dk(q)      (W = W½ᵀ W½, rows for the nonzero eigenvalues of W)

the task's term is ‖W½(k + Dk Δq)‖² ≈ f_k(q + Δq) = kᵀWk at the displaced configuration (2) —
the Gauss–Newton model of the measure, the ``gauss_newton`` cost of ftqp's own controller with
Δq = dt q̇. Measures and Jacobians come from :func:`ftqp.jointwise` on the ftqp robot; joints are
matched to the mink configuration by name, so the robot may be an arm inside a larger mink model
(the measure then sees the arm as if its base were fixed).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from ftqp.errors import InputError
from ftqp.measures.jointwise import KINDS, Jointwise, compute, workspace
from ftqp.measures.weights import check_weights
from ftqp.model.robot import Robot

#: default Levenberg–Marquardt scale λ of :class:`FaultToleranceTask` [1/rad²]; see its docstring
LM_DAMPING = 1.0


class FaultToleranceTask(mink.Task):
    """Minimise f_k = kᵀWk (2) (kind: ``torque``, ``acceleration`` or ``swing``) as a mink task.

    Args:
        robot: the ftqp robot whose joints the measure is taken on (matched by name in the
            mink model).
        kind: ``torque``, ``acceleration`` or ``swing``.
        W: n × n symmetric positive semidefinite weights (e.g. eq (46),
            :func:`ftqp.measures.weights.normalized`).
        cost: mink's cost c on the residual: the task's term is c²‖W½(k + Dk Δq)‖², in the
            units of f (e.g. (N·m)² for torques); it weighs the task against other soft tasks.
        gain: mink's task gain α in [0, 1]: the term is ‖c(J Δq + α e)‖². α = 1 aims each step
            at the minimum of the Gauss–Newton model (mink's dead-beat); the step is a
            displacement Δq = v·dt, so α acts per step, whatever dt is.
        lm_damping: mink's Levenberg–Marquardt scale λ [1/rad², 1/m² for slide joints]: mink adds
            μ‖Δq‖² with μ = λ‖cαe‖² = λc²α²f(q), so (without other tasks or constraints) the step
            solves (DkᵀWDk + λα²f I) Δq = −α DkᵀWk. μ grows with f, so λ does not depend on
            the scale of W or on ``cost``.

    **Why λ = 1 by default.** f does not vanish at its minimum over the self-motion (gravity
    torques stay), so the Gauss–Newton curvature h_GN = 2‖W½Dk t‖² along a self-motion direction
    t leaves out Σ eᵢ tᵀ∇²eᵢ t and can be far below the true curvature h of f along the
    self-motion. Near a rest point each step multiplies the distance to it by
    m = 1 − α h / (h_GN + 2λα²f). Measured on example-robot-data's xArm7, Baxter (left arm) and
    Panda with the hand held in 6D and UR5 with the hand position held (59 rest points off the
    joint limits, 8 random starts per arm, W identity and eq (46)): h/h_GN up to 18.7 (UR5),
    9.9 (xArm7), 9.4 (Panda), 5.8 (Baxter); with λ = 0, 21 of 59 have |m| > 1. The least λ
    with |m| < 1 at all 59 is 0.50; λ = 1 gives every |m| ≤ 0.97. In closed loop (gain 1,
    dt = 0.01 s, URDF velocity limits as ``mink.VelocityLimit``, ``ConfigurationLimit``, the
    hand as a mink equality constraint; 128 runs, 32 starts per arm): with λ = 0, 56 runs never
    came to rest (after 1000 steps still chattering at the velocity limit, 1.9–5.4 rad/s); with
    λ = 1, 123 were at rest (‖q̇‖ < 1e-3 rad/s) within 300 steps (median 57) and 127 within
    1000. The one left chatters beside a hand singularity (Panda, smallest singular value of
    the hand Jacobian 0.006); λ = 2 settles it, but λ = 1.5, 2 and 3 leave more runs short of
    rest at 300 steps (9, 10, 18 against 5). The damping also bounds the step: the fault term
    alone never asks for ‖Δq‖ > 1/(2√λ) rad, whatever Dk is (with λ = 0 and no velocity limit,
    first steps reached 411 rad/s at dt = 0.01 s). ``lm_damping=0`` gives the undamped
    Gauss–Newton model; a ``mink.VelocityLimit`` is still advised.

    The Jacobian stays exact: λ changes the step, never e or J.
    """

    def __init__(
        self, robot: Robot, kind: str, W, cost: float = 1.0, gain: float = 1.0, lm_damping: float = LM_DAMPING
    ):
        if kind not in KINDS:
            raise InputError(f"unknown measure kind '{kind}'; allowed: {', '.join(KINDS)}")
        W = check_weights(W, robot.nq)
        lam, V = np.linalg.eigh(W)
        keep = lam > 1e-12 * max(float(lam.max()), 1e-300)
        self.W_half = np.sqrt(lam[keep])[:, None] * V[:, keep].T  # r × n, W_halfᵀ W_half = W
        r = self.W_half.shape[0]
        if r == 0:
            raise InputError("W is zero: the task would do nothing")
        super().__init__(cost=np.full(r, float(cost)), gain=gain, lm_damping=lm_damping)
        self.robot, self.kind, self.W = robot, kind, W
        self._jw = Jointwise.empty(robot.nq)
        self._ws = workspace(robot)
        # (model, qpos addresses, dof addresses) of the last mink model seen: compared with `is`,
        # and the model is kept alive with its map (an id() key could be reused by another model)
        self._map_cache: tuple[mujoco.MjModel, np.ndarray, np.ndarray] | None = None
        # configuration (model, copy of q) of the measure in self._jw: mink asks for the error
        # and then the Jacobian at the same q; the measure is computed once for both
        self._at: tuple[mujoco.MjModel, np.ndarray] | None = None

    def _map(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """qpos and dof addresses, in the configuration's model, of the robot's joints."""
        cache = self._map_cache
        if cache is None or cache[0] is not model:
            qadr, vadr = [], []
            for name in self.robot.joint_names:
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                if jid < 0:
                    raise InputError(f"the mink model has no joint '{name}' (a joint of robot '{self.robot.name}')")
                qadr.append(model.jnt_qposadr[jid])
                vadr.append(model.jnt_dofadr[jid])
            cache = self._map_cache = (model, np.array(qadr), np.array(vadr))
        return cache[1], cache[2]

    def _measure(self, configuration: mink.Configuration) -> tuple[np.ndarray, np.ndarray]:
        """(k, Dk) at the configuration; recomputed only when its model or q changed."""
        model, q = configuration.model, configuration.q
        at = self._at
        if at is None or at[0] is not model or not np.array_equal(at[1], q):
            self._at = None  # a failed compute leaves no stale cache
            qadr, _ = self._map(model)
            compute(self._ws, np.ascontiguousarray(q[qadr]), self._jw.block)
            self._at = (model, np.array(q, dtype=float, copy=True))
        return self._jw.measure(self.kind)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        """e = W½ k(q)."""
        k, _ = self._measure(configuration)
        return self.W_half @ k

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        """J = W½ Dk(q), placed in the configuration's tangent space (nv columns)."""
        _, dk = self._measure(configuration)
        _, vadr = self._map(configuration.model)
        J = np.zeros((self.W_half.shape[0], configuration.model.nv))
        J[:, vadr] = self.W_half @ dk
        return J

    def criterion(self, configuration: mink.Configuration) -> float:
        """f_k = kᵀWk at the configuration."""
        e = self.compute_error(configuration)
        return float(e @ e)
