"""The fault-susceptibility measure as a mink task, for use inside mink's whole-body IK.

mink minimises Σ ‖J Δq + α e‖²_cost over the displacement Δq. With

    e(q) = W½ k(q),   J(q) = W½ Dk(q)      (W = W½ᵀ W½, rows for the nonzero eigenvalues of W)

the task's term is ‖W½(k + Dk Δq)‖² ≈ f_k(q + Δq) = kᵀWk at the displaced configuration (2) —
the Gauss–Newton model of the measure, the ``gauss_newton`` cost of ftqp's own controller with
Δq = dt q̇.

The measures are taken on the mink model itself, the whole tree, with the general-dof kernel
:mod:`ftqp.measures.general`: k holds the measures of the named hinge/slide joints (an arm
inside a humanoid, say) and Dk has one column per velocity coordinate of the mink model, column
j = d/dε k(mj_integratePos(q, ε e_j)) — mink's own tangent space (``Configuration.integrate``
is ``mj_integratePos``; its task Jacobians are (k, nv) in the same coordinates). On a floating
model the base's rotation columns are therefore the true ones: rolling the pelvis turns gravity
relative to the arm and changes its torques, and the IK sees it.

The other direction, any mink task as a soft task of ftqp's whole-body QP, is :class:`MinkTask`
(:mod:`ftqp.control.tasks.mink_task`, re-exported here).
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import mujoco
import numpy as np

from ftqp.control.tasks.mink_task import MinkTask as MinkTask
from ftqp.errors import InputError
from ftqp.measures.general import GeneralJointwise, GeneralModel, general_model
from ftqp.measures.kinds import measure_kind
from ftqp.measures.weights import check_weights
from ftqp.model.robot import Robot

#: default Levenberg–Marquardt scale λ of :class:`FaultToleranceTask` [1/rad²]; see its docstring
LM_DAMPING = 1.0


def compute(gm: GeneralModel, q: np.ndarray, out: GeneralJointwise) -> GeneralJointwise:
    """The measures of `gm`'s joints at q into `out` (the task's one kernel call per configuration)."""
    return gm.compute(q, out)


def _joint_names(model: mujoco.MjModel, joints: Sequence[str] | None) -> list[str]:
    """The named joints (checked against `model`), default all its hinge and slide joints."""
    hinge_slide = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    if joints is None:
        return [model.joint(j).name for j in range(model.njnt) if int(model.jnt_type[j]) in hinge_slide]
    names = [str(j) for j in joints]
    for name in names:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) < 0:
            raise InputError(f"the model has no joint '{name}'")
    return names


class FaultToleranceTask(mink.Task):
    """Minimise f_k = kᵀWk (2) (kind: ``torque``, ``acceleration`` or ``swing``) as a mink task.

    Args:
        robot: what names the measured joints: an ftqp :class:`~ftqp.model.robot.Robot` (its
            joints, matched by name in the mink model, and its ``armature`` setting), or a mink
            ``Configuration`` / ``mujoco.MjModel`` with `joints`. Either way the measures are
            computed on the model of the configuration mink passes (the whole tree: a floating
            base and the joints inboard of the named ones count; the others are held).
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
        joints: names of the measured hinge/slide joints (default: the robot's joints, or every
            hinge and slide joint of the model). W is len(joints) × len(joints), in this order.
        armature: add ``dof_armature`` to M_ii (default: the robot's setting, else False).

    **Floating models.** On a mink model with a free joint (a humanoid), Dk's columns for the
    base's six velocity coordinates are the true derivatives along ``mj_integratePos``: zero for
    the translations, non-zero for the rotations (gravity turns relative to the arm). The
    measures assume each measured joint's load comes through its inboard side, so measure arms,
    not stance legs (:func:`ftqp.measures.general.check_contacts` refuses the latter).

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
        self,
        robot: Robot | mink.Configuration | mujoco.MjModel,
        kind: str,
        W,
        cost: float = 1.0,
        gain: float = 1.0,
        lm_damping: float = LM_DAMPING,
        *,
        joints: Sequence[str] | None = None,
        armature: bool | None = None,
    ):
        measure_kind(kind, InputError)
        if isinstance(robot, Robot):
            names = list(robot.joint_names) if joints is None else _joint_names(robot.model, joints)
            arm = robot.armature if armature is None else bool(armature)
            self.robot: Robot | None = robot
        elif isinstance(robot, (mink.Configuration, mujoco.MjModel)):
            model = robot.model if isinstance(robot, mink.Configuration) else robot
            names = _joint_names(model, joints)
            arm = bool(armature)
            self.robot = None
        else:
            raise InputError(
                f"expected an ftqp Robot, a mink Configuration or a mujoco.MjModel, got {type(robot).__name__}"
            )
        if not names:
            raise InputError("no joint to measure")
        W = check_weights(W, len(names))
        lam, V = np.linalg.eigh(W)
        keep = lam > 1e-12 * max(float(lam.max()), 1e-300)
        self.W_half = np.sqrt(lam[keep])[:, None] * V[:, keep].T  # r × n, W_halfᵀ W_half = W
        r = self.W_half.shape[0]
        if r == 0:
            raise InputError("W is zero: the task would do nothing")
        super().__init__(cost=np.full(r, float(cost)), gain=gain, lm_damping=lm_damping)
        self.kind, self.W, self.joint_names, self.armature = kind, W, names, arm
        # (model, its GeneralModel, output buffer, q of the measure in the buffer) of the last
        # mink model seen: compared with `is`, and the model is kept alive with its map (an id()
        # key could be reused by another model). mink asks for the error and then the Jacobian at
        # the same q: the measure is computed once for both.
        self._map_cache: tuple[mujoco.MjModel, GeneralModel, GeneralJointwise, np.ndarray] | None = None
        self._valid = False  # the buffer holds the measure at the cached q

    def _map(self, model: mujoco.MjModel) -> tuple[GeneralModel, GeneralJointwise, np.ndarray]:
        """The general-dof model of the measured joints in the configuration's model."""
        cache = self._map_cache
        if cache is None or cache[0] is not model:
            for name in self.joint_names:
                if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) < 0:
                    of = f" (a joint of robot '{self.robot.name}')" if self.robot is not None else ""
                    raise InputError(f"the mink model has no joint '{name}'{of}")
            if self.robot is not None and model is self.robot.model and self.armature == self.robot.armature:
                gm = general_model(self.robot, self.joint_names)  # kept on the robot
            else:
                gm = GeneralModel(model, self.joint_names, armature=self.armature)
            self._valid = False
            cache = self._map_cache = (model, gm, gm.empty(), np.zeros(model.nq))
        return cache[1], cache[2], cache[3]

    def _measure(self, configuration: mink.Configuration) -> tuple[np.ndarray, np.ndarray]:
        """(k, Dk) at the configuration, Dk with nv columns; recomputed only when its model or q changed."""
        gm, out, q_at = self._map(configuration.model)
        q = configuration.q
        if not self._valid or not np.array_equal(q_at, q):
            self._valid = False  # a failed compute leaves no stale cache
            compute(gm, np.ascontiguousarray(q, dtype=float), out)
            q_at[:] = q
            self._valid = True
        return out.measure(self.kind)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        """e = W½ k(q)."""
        k, _ = self._measure(configuration)
        return self.W_half @ k

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        """J = W½ Dk(q), in the configuration's tangent space (nv columns, a floating base's included)."""
        _, dk = self._measure(configuration)
        return self.W_half @ dk

    def criterion(self, configuration: mink.Configuration) -> float:
        """f_k = kᵀWk at the configuration."""
        e = self.compute_error(configuration)
        return float(e @ e)
