"""The jointwise fault-susceptibility measures of English & Maciejewski and their Jacobians.

For joint i (``math.md`` §2, §3):

* torque ``g_i`` (8, 12): the gravity torque the actuator applies to hold the arm still;
* diagonal inertia ``mii`` = M_ii (25, 28), motor armature excluded;
* acceleration ``a_i = −g_i / M_ii`` (22): the first acceleration of joint i when its torque
  vanishes and every other joint is held;
* swing angle ``swing_i`` (38, 39): the displacement of joint i from its position to where it
  settles after a free-swinging failure (hinges; zero for slides and degenerate cases).

Every Jacobian ``dX[i, j] = ∂X_i/∂q_j`` is analytic ((11, 13–16), (24), (29–35) with the
corrected (31) and (33), (41, 44, 45)).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp.errors import InputError
from ftqp.measures import kernels

# the kind table and its want bits live in ftqp.measures.kinds (re-exported here)
from ftqp.measures.kinds import KINDS, WANT_ACCELERATION, WANT_ALL, WANT_SWING, WANT_TORQUE, measure_kind  # noqa: F401
from ftqp.model.robot import Robot

_FIELDS = ("g", "dg", "mii", "dmii", "a", "da", "swing", "dswing")


class Jointwise:
    """The three jointwise measures at one configuration, with Jacobians (shape n and n×n).

    All eight arrays are views of one flat block (see :func:`ftqp.measures.kernels.measures_into`).
    """

    __slots__ = ("a", "block", "da", "dg", "dmii", "dswing", "g", "mii", "swing")

    def __init__(self, block: np.ndarray, n: int):
        nn = n * n
        self.block = block
        self.g = block[0:n]
        self.mii = block[n : 2 * n]
        self.a = block[2 * n : 3 * n]
        self.swing = block[3 * n : 4 * n]
        b = 4 * n
        self.dg = block[b : b + nn].reshape(n, n)
        self.dmii = block[b + nn : b + 2 * nn].reshape(n, n)
        self.da = block[b + 2 * nn : b + 3 * nn].reshape(n, n)
        self.dswing = block[b + 3 * nn : b + 4 * nn].reshape(n, n)

    @classmethod
    def empty(cls, n: int) -> Jointwise:
        return cls(np.zeros(4 * n + 4 * n * n), n)

    def copy(self) -> Jointwise:
        return Jointwise(self.block.copy(), self.g.shape[0])

    def measure(self, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """(k, Dk) for a measure kind: ``torque``, ``acceleration`` or ``swing``."""
        spec = measure_kind(kind)
        return getattr(self, spec.value), getattr(self, spec.jacobian)

    def as_dict(self) -> dict[str, list]:
        return {k: getattr(self, k).tolist() for k in _FIELDS}

    def __repr__(self) -> str:
        return f"Jointwise(n={self.g.shape[0]}, g={self.g}, a={self.a}, swing={self.swing})"


class Workspace:
    """Per-robot scratch buffers and the address table the compiled kernels read (built once).

    Every buffer whose address is in the table is owned here or by the robot, so it lives as long
    as this workspace.
    """

    def __init__(self, robot: Robot):
        n = robot.nq
        self.robot = robot
        self.z = np.zeros((n, 3))
        self.o = np.zeros((n, 3))
        self.s = np.zeros((n, 3))
        self.J = np.zeros((n, 3, 3))
        self.gup = np.ascontiguousarray(-robot.gravity, dtype=float)
        # motor armature in M_ii: off by default, as in the paper (Robot(armature=True) turns it on)
        self.armature = np.array(robot.model.dof_armature, dtype=float) if robot.armature else np.zeros(n)
        arrays = {
            kernels.P_XAXIS: robot._xaxis,
            kernels.P_XANCHOR: robot._xanchor,
            kernels.P_XIPOS: robot._xipos,
            kernels.P_XIMAT: robot._ximat,
            kernels.P_BMASS: robot.body_mass,
            kernels.P_BINERTIA: robot.body_inertia,
            kernels.P_SUBPTR: robot.sub_ptr,
            kernels.P_SUBIDX: robot.sub_idx if robot.sub_idx.size else np.zeros(1, np.int64),
            kernels.P_TOTMASS: robot.subtree_mass,
            kernels.P_GUP: self.gup,
            kernels.P_JTYPE: robot.jtype,
            kernels.P_REL: robot.rel,
            kernels.P_Z: self.z,
            kernels.P_O: self.o,
            kernels.P_S: self.s,
            kernels.P_J: self.J,
            kernels.P_QPOS: robot._qpos,
            kernels.P_ARM: self.armature,
        }
        self._keep = list(arrays.values())
        self.ptr = np.zeros(kernels.N_PTR, dtype=np.int64)
        for slot, arr in arrays.items():
            if not arr.flags.c_contiguous:
                raise RuntimeError("internal: kernel buffers must be C-contiguous")
            want_dtype = (
                np.int64 if slot in (kernels.P_SUBPTR, kernels.P_SUBIDX, kernels.P_JTYPE, kernels.P_REL) else np.float64
            )
            if arr.dtype != want_dtype:
                raise RuntimeError(f"internal: kernel buffer {slot} has dtype {arr.dtype}")
            self.ptr[slot] = arr.ctypes.data
        self.dims = np.array([n, robot.model.nbody, max(robot.sub_idx.size, 1)], dtype=np.int64)
        self.model = robot.model
        self.data = robot.data


def workspace(robot: Robot) -> Workspace:
    """The robot's kernel workspace, made on first use."""
    ws = robot.__dict__.get("_ws")
    if ws is None:
        ws = Workspace(robot)
        robot.__dict__["_ws"] = ws
    return ws


def compute(ws: Workspace, q: np.ndarray, block: np.ndarray, want: int = WANT_ALL) -> None:
    """Hot path: kinematics and measures at q into a flat block (no allocation)."""
    if kernels.set_q(ws.ptr, ws.dims, q) != 0:
        raise InputError(f"q has non-finite entries: {np.asarray(q).tolist()}")
    mujoco.mj_kinematics(ws.model, ws.data)
    kernels.measures_into(ws.ptr, ws.dims, block, want)


def jointwise(robot: Robot, q, out: Jointwise | None = None) -> Jointwise:
    """All three jointwise measures and all their Jacobians at configuration q.

    ``q`` is in the order of ``robot.joint_names``, SI units. Pass ``out`` (from
    :meth:`Jointwise.empty`) to reuse its buffers in a loop.
    """
    if type(q) is not np.ndarray or q.dtype != np.float64 or q.shape != (robot.nq,):
        q = robot.check_q(q)
    if out is None:
        out = Jointwise.empty(robot.nq)
    elif out.block.shape != (4 * robot.nq * (robot.nq + 1),) or not out.block.flags.c_contiguous:
        raise InputError(f"out must be Jointwise.empty({robot.nq}) for this robot, got one of n = {out.g.shape[0]}")
    compute(workspace(robot), q, out.block)
    return out


class JointwiseBatch:
    """Measures for many configurations: attributes of shape (m, n) and (m, n, n); item k is
    the :class:`Jointwise` of row k (a view, no copy)."""

    def __init__(self, blocks: np.ndarray, n: int):
        m = blocks.shape[0]
        self.blocks, self.n = blocks, n
        vec = blocks[:, : 4 * n].reshape(m, 4, n)
        mat = blocks[:, 4 * n :].reshape(m, 4, n, n)
        self.g, self.mii, self.a, self.swing = vec[:, 0], vec[:, 1], vec[:, 2], vec[:, 3]
        self.dg, self.dmii, self.da, self.dswing = mat[:, 0], mat[:, 1], mat[:, 2], mat[:, 3]

    def __len__(self) -> int:
        return self.blocks.shape[0]

    def __getitem__(self, k: int) -> Jointwise:
        return Jointwise(self.blocks[k], self.n)


def jointwise_batch(robot: Robot, Q) -> JointwiseBatch:
    """:func:`jointwise` for every row of ``Q`` (shape m × n): arrays of shape (m, n), (m, n, n)."""
    Qa = np.ascontiguousarray(Q, dtype=float)
    if Qa.ndim != 2 or Qa.shape[1] != robot.nq:
        raise InputError(f"Q must have shape (m, {robot.nq}), got {Qa.shape}")
    if not np.all(np.isfinite(Qa)):
        raise InputError("Q has non-finite entries")
    m, n = Qa.shape
    size = 4 * n + 4 * n * n
    blocks = np.zeros((m, size))
    ws = workspace(robot)
    for k in range(m):
        compute(ws, Qa[k], blocks[k])
    return JointwiseBatch(blocks, n)
