"""The jointwise fault-susceptibility measures of English & Maciejewski and their Jacobians.

For joint i (``math.md`` §2, §3):

* torque ``g_i`` (8, 12): the gravity torque the actuator applies to hold the arm still;
* diagonal inertia ``mii`` = M_ii (25, 28), motor armature excluded;
* acceleration ``a_i = −g_i / M_ii`` (22): the first acceleration of joint i when its torque
  vanishes and every other joint is held;
* swing angle ``swing_i`` (38, 39): the displacement of joint i from its position to where it
  settles after a free-swinging failure (hinges; zero for slides and degenerate cases).

Every Jacobian ``dX[i, k] = ∂X_i/∂v_k`` is analytic ((11, 13–16), (24), (29–35) with the
corrected (31) and (33), (41, 44, 45)), column k the derivative along velocity coordinate k,
d/dε X(mj_integratePos(q, ε e_k)) at ε = 0; on a fixed-base arm of hinges and slides this is
∂X_i/∂q_k. The kernel is the general-dof one (:mod:`ftqp.measures.general`, floating bases, ball
joints): m measured joints (default all hinge/slide joints), Jacobians of shape (m, nv).
"""

from __future__ import annotations

import numpy as np

from ftqp.errors import InputError
from ftqp.measures.general import GeneralJointwise, GeneralModel, general_model

# the kind table and its want bits live in ftqp.measures.kinds (re-exported here)
from ftqp.measures.kinds import KINDS, WANT_ACCELERATION, WANT_ALL, WANT_SWING, WANT_TORQUE, measure_kind  # noqa: F401
from ftqp.model.robot import QUAT_TOL, Robot


class Jointwise(GeneralJointwise):
    """The three jointwise measures of m joints at one configuration: ``g, mii, a, swing`` (m)
    and their Jacobians ``dg, dmii, da, dswing`` (m × nv; for a fixed-base arm m = n = nv).

    All eight arrays are views of one flat block ``[g, mii, a, swing, dg, dmii, da, dswing]``
    (length 4m + 4m·nv), the layout the general kernel writes
    (:meth:`ftqp.measures.general.GeneralModel.compute_into`).
    """

    __slots__ = ()

    def __init__(self, block: np.ndarray, m: int, nv: int | None = None):
        super().__init__(block, m, m if nv is None else nv)

    @classmethod
    def empty(cls, m: int, nv: int | None = None) -> Jointwise:
        """A zeroed result for m joints and nv velocity dofs (default nv = m), to pass as ``out=``."""
        nv = m if nv is None else nv
        return cls(np.zeros(4 * m + 4 * m * nv), m, nv)

    def measure(self, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """(k, Dk) for a measure kind: ``torque``, ``acceleration`` or ``swing``."""
        spec = measure_kind(kind)
        return getattr(self, spec.value), getattr(self, spec.jacobian)


#: the prepared measure model of a robot (one per joint set, kept on the robot; it shares the
#: robot's MjData, so a call leaves the robot's kinematics at q, as every call on a Robot does)
Workspace = GeneralModel


def workspace(robot: Robot, joints=None) -> GeneralModel:
    """The robot's measure model for `joints` (hinge/slide names; default all), made on first use."""
    return general_model(robot, None if joints is None else list(joints))


def compute(ws: GeneralModel, q: np.ndarray, block: np.ndarray, want: int = WANT_ALL) -> None:
    """Hot path: kinematics and measures at q (length nq, C-contiguous float) into a flat block
    (no allocation). `want` is kept for callers; the general kernel computes all three measures."""
    ws.compute_into(q, block)


def _measured(robot: Robot, joints) -> list[str] | None:
    if joints is None:
        return None
    if isinstance(joints, str):
        joints = [joints]
    names = list(joints)
    bad = [j for j in names if j not in robot.joint_names]
    if bad:
        raise InputError(
            f"robot '{robot.name}' has no hinge/slide joint named {', '.join(map(repr, bad))}; "
            f"joints: {', '.join(robot.joint_names)}"
        )
    return None if names == robot.joint_names else names


def jointwise(robot: Robot, q, joints=None, out: Jointwise | None = None) -> Jointwise:
    """All three jointwise measures of the hinge/slide `joints` (names; default all of
    ``robot.joint_names``) and their Jacobians (m × nv) at configuration q.

    ``q`` has length ``robot.nq`` in MuJoCo's qpos layout (``robot.qpos_names``; for an arm, the
    joint angles in the order of ``robot.joint_names``), SI units, unit quaternions. Column k of
    a Jacobian is the derivative along velocity coordinate k (``robot.dof_names``): with v = ε e_k,
    d/dε X(robot.integrate(q, v, 1)). Pass ``out`` (from :meth:`Jointwise.empty`) to reuse its
    buffers in a loop.
    """
    if isinstance(joints, Jointwise):  # the former signature jointwise(robot, q, out)
        joints, out = None, joints
    gm = workspace(robot, _measured(robot, joints))
    if type(q) is not np.ndarray or q.dtype != np.float64 or q.shape != (robot.nq,) or not q.flags.c_contiguous:
        q = np.ascontiguousarray(robot.check_q(q))
    elif robot._quats:
        robot.check_q(q)
    if out is None:
        out = Jointwise.empty(gm.m, gm.nv)
    elif out.block.shape != (4 * gm.m * (gm.nv + 1),) or out.nv != gm.nv or not out.block.flags.c_contiguous:
        want = f"{gm.m}" if gm.m == gm.nv else f"{gm.m}, {gm.nv}"
        raise InputError(
            f"out must be Jointwise.empty({want}) for these joints, got one of m = {out.g.shape[0]}, nv = {out.nv}"
        )
    gm.compute_into(q, out.block)
    return out


class JointwiseBatch:
    """Measures for many configurations: attributes of shape (M, m) and (M, m, nv); item k is
    the :class:`Jointwise` of row k (a view, no copy)."""

    def __init__(self, blocks: np.ndarray, m: int, nv: int | None = None):
        nv = m if nv is None else nv
        M = blocks.shape[0]
        self.blocks, self.n, self.nv = blocks, m, nv
        vec = blocks[:, : 4 * m].reshape(M, 4, m)
        mat = blocks[:, 4 * m :].reshape(M, 4, m, nv)
        self.g, self.mii, self.a, self.swing = vec[:, 0], vec[:, 1], vec[:, 2], vec[:, 3]
        self.dg, self.dmii, self.da, self.dswing = mat[:, 0], mat[:, 1], mat[:, 2], mat[:, 3]

    def __len__(self) -> int:
        return self.blocks.shape[0]

    def __getitem__(self, k: int) -> Jointwise:
        return Jointwise(self.blocks[k], self.n, self.nv)


def jointwise_batch(robot: Robot, Q, joints=None) -> JointwiseBatch:
    """:func:`jointwise` for every row of ``Q`` (shape M × nq): arrays of shape (M, m), (M, m, nv)."""
    Qa = np.ascontiguousarray(Q, dtype=float)
    if Qa.ndim != 2 or Qa.shape[1] != robot.nq:
        raise InputError(f"Q must have shape (M, {robot.nq}), got {Qa.shape}")
    if not np.all(np.isfinite(Qa)):
        raise InputError("Q has non-finite entries")
    for adr, label in robot._quats:
        norms = np.linalg.norm(Qa[:, adr : adr + 4], axis=1)
        if np.any(np.abs(norms - 1.0) > QUAT_TOL):
            k = int(np.argmax(np.abs(norms - 1.0)))
            raise InputError(
                f"Q row {k}: the quaternion of the {label} has norm {norms[k]:.9g}; it must be a unit quaternion"
            )
    gm = workspace(robot, _measured(robot, joints))
    M = Qa.shape[0]
    size = 4 * gm.m + 4 * gm.m * gm.nv
    blocks = np.zeros((M, size))
    for k in range(M):
        gm.compute_into(Qa[k], blocks[k])
    return JointwiseBatch(blocks, gm.m, gm.nv)
