"""The rigid-body terms of one acceleration-level step at (q, v): M, h and the bias accelerations.

``compute(q, v)`` runs MuJoCo's smooth dynamics stages on the controller's own ``MjData``
(no collision, no constraint solve): ``mj_kinematics``, ``mj_comPos``, ``mj_crb`` (with armature:
the M of MuJoCo's forward dynamics), ``mj_comVel``, ``mj_passive`` and ``mj_rne`` (bias, v̇ = 0),
in one compiled call (:func:`terms_into`: the same C functions by address, :mod:`ftqp.mjc`;
the bindings' calls when the addresses cannot be found).

* ``M`` (nv × nv, dense, ``mj_fullM``) and ``h = qfrc_bias − qfrc_passive`` (nv): the equation of
  motion is M v̇ + h = Sᵀτ + J_cᵀλ (issue 14 §1), joint damping and springs counted in h (the
  README's prototype: without the passive forces the model's 0.5 N m s/rad damping is a torque
  error). ``damping_change`` (per dof) corrects the damping a failure changes in the plant.
* **the plant's implicit damping**: MuJoCo's Euler (unless ``eulerdamp`` is disabled) and its
  implicit integrators integrate joint damping D implicitly, v' = v + h (M + hD)⁻¹ f, f the
  forces at v (−Dv among them): the step's acceleration obeys (M + hD) v̇ + h = Sᵀτ + J_cᵀλ. Given
  the physics step h (``step``), ``M`` carries hD on its diagonal, so the τ the QP recovers gives
  the plant the QP's v̇. Without it a light link with damping gets a different v̇: hD/M_ii is 0.81
  on Talos' grippers and 0.065 on the humanoid's ankle rolls, which passed their joint limits in
  the physics by 1e-6–1e-5 while the QP kept them inside. RK4 integrates damping explicitly: no hD.
* **bias accelerations** (J̇v): ``mj_rnePostConstraint`` with ``qacc = 0`` gives every body's
  spatial acceleration ``cacc`` at v̇ = 0 (about the root's subtree CoM, world axes; MuJoCo seeds
  the world with −gravity, removed here). The classical acceleration of a point p fixed to body b
  (ω, v_0 the body's angular and linear velocity at the reference point o, α, a_0 likewise):
  a_p = a_0 + α × (p − o) + ω × v_p, v_p = v_0 + ω × (p − o). J̇v of every task follows from these
  (``tests/control/test_acceleration_drift.py`` checks each against central differences).
"""

from __future__ import annotations

import mujoco
import numba as nb
import numpy as np

from ftqp import mjc

#: the C functions :func:`terms_into` calls, in its order (:data:`_FNS` slots)
_NAMES = (
    "mj_kinematics",
    "mj_comPos",
    "mj_crb",
    "mj_comVel",
    "mj_passive",
    "mj_rne",
    "mj_fullM",
    "mj_rnePostConstraint",
)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of 3-vectors (or of rows of n × 3 arrays): ``np.cross`` costs ~20× more on these sizes."""
    if a.ndim == 1 and b.ndim == 1:
        return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


@nb.njit(cache=True, nogil=True)
def _point_acc(c, a, o, p, g):
    r0, r1, r2 = p[0] - o[0], p[1] - o[1], p[2] - o[2]
    w0, w1, w2 = c[0], c[1], c[2]
    v0 = c[3] + (w1 * r2 - w2 * r1)
    v1 = c[4] + (w2 * r0 - w0 * r2)
    v2 = c[5] + (w0 * r1 - w1 * r0)
    out = np.empty(3)
    out[0] = a[3] + (a[1] * r2 - a[2] * r1) + (w1 * v2 - w2 * v1) + g[0]
    out[1] = a[4] + (a[2] * r0 - a[0] * r2) + (w2 * v0 - w0 * v2) + g[1]
    out[2] = a[5] + (a[0] * r1 - a[1] * r0) + (w0 * v1 - w1 * v0) + g[2]
    return out


@nb.njit(cache=True, nogil=True)
def _subtree_acc(cfrc_int, bodies, mass, g):
    """(Σ over `bodies` of cfrc_int's linear part) / mass + gravity."""
    out = np.zeros(3)
    for b in bodies:
        for a in range(3):
            out[a] += cfrc_int[b, 3 + a]
    for a in range(3):
        out[a] = out[a] / mass + g[a]
    return out


def implicit_step(model, step: float | None) -> float:
    """The h of the module text's (M + hD) for a plant stepping `model` by `step` seconds: `step`
    when its integrator treats joint damping implicitly (Euler with ``eulerdamp``, implicit,
    implicitfast), else 0 (a failure may add damping to a dof that had none)."""
    if step is None:
        return 0.0
    integ = int(model.opt.integrator)
    if integ == int(mujoco.mjtIntegrator.mjINT_RK4):
        return 0.0
    if integ == int(mujoco.mjtIntegrator.mjINT_EULER) and model.opt.disableflags & int(
        mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    ):
        return 0.0
    return float(step)


@nb.njit(cache=True, nogil=True)
def terms_into(
    fns, m, d, q, v, qpos, qvel, qacc, qfrc_bias, qfrc_passive, bias, M, h, vbuf, dchange, changed, damp0, hstep
):
    """:meth:`RigidBodyTerms.compute` in one call: the C functions of `fns` (addresses, in the order
    of :data:`_NAMES`) on the structs at `m`, `d` (addresses), MuJoCo's arrays passed as views;
    `hstep` > 0: M's diagonal gets hstep (damp0 + dchange), the plant's implicit damping."""
    for j in range(q.shape[0]):
        qpos[j] = q[j]
    for j in range(v.shape[0]):
        qvel[j] = v[j]
        vbuf[j] = v[j]
    mjc.call2(fns[0], m, d)
    mjc.call2(fns[1], m, d)
    mjc.call2(fns[2], m, d)
    mjc.call2(fns[3], m, d)
    mjc.call2(fns[4], m, d)
    mjc.call_rne(fns[5], m, d, 0, bias.ctypes.data)
    for j in range(v.shape[0]):
        qfrc_bias[j] = bias[j]
    mjc.call3(fns[6], m, d, M.ctypes.data)
    if hstep > 0.0:
        for j in range(v.shape[0]):
            M[j, j] += (damp0[j] + dchange[j]) * hstep
    for j in range(v.shape[0]):
        h[j] = bias[j] - qfrc_passive[j]
    if changed:
        for j in range(v.shape[0]):
            h[j] += dchange[j] * v[j]
    qacc[:] = 0.0
    mjc.call2(fns[7], m, d)


class RigidBodyTerms:
    """M, h and bias accelerations of a :class:`~ftqp.control.state.WholeBodyModel` at (q, v)."""

    def __init__(self, wb, step: float | None = None):
        self.wb = wb
        m = wb.model
        self.nv = int(m.nv)
        self.M = np.zeros((self.nv, self.nv))
        self.h = np.zeros(self.nv)
        self.v = np.zeros(self.nv)
        #: per dof: damping added (+) or removed (−) in the plant since the model was read
        self.damping_change = np.zeros(self.nv)
        #: h of the module text's hD (0: damping explicit, as RK4 or no physics step given)
        self.implicit_step = implicit_step(m, step)
        self._damping = np.array(m.dof_damping, dtype=float)
        self._hd = np.zeros(self.nv)
        self.gravity = np.array(m.opt.gravity, dtype=float)
        self.mass = np.array(m.body_mass, dtype=float)
        self.root = np.array(m.body_rootid, dtype=np.int64)
        parent = np.array(m.body_parentid, dtype=np.int64)
        nb = m.nbody
        #: in_subtree[b]: mask of the bodies in the subtree of body b
        self.in_subtree = np.zeros((nb, nb), dtype=bool)
        for c in range(nb):
            b = c
            while True:
                self.in_subtree[b, c] = True
                if b == 0:
                    break
                b = int(parent[b])
        self._bias = np.zeros(self.nv)
        self._com = {}
        self._subtree_mass = np.array(m.body_subtreemass, dtype=float)
        self._world_children = np.flatnonzero((parent == 0) & (np.arange(nb) > 0)).astype(np.int64)
        self._one = np.arange(nb, dtype=np.int64).reshape(nb, 1)  # body b alone, for _subtree_acc
        self._views()

    def _views(self) -> None:
        d = self.wb.data
        self.cacc, self.cvel = d.cacc, d.cvel
        self.xipos, self.subtree_com = d.xipos, d.subtree_com
        self._cfrc_int = d.cfrc_int
        # the compiled path (terms_into): the C functions' and structs' addresses (this process's)
        fns = np.array([mjc.address(n) for n in _NAMES], dtype=np.int64)
        ms, ds = mjc.struct_address(self.wb.model), mjc.struct_address(d)
        self._fast = (fns, ms, ds) if (fns.all() and ms and ds) else None

    def __getstate__(self):
        state = self.__dict__.copy()
        for k in ("cacc", "cvel", "xipos", "subtree_com", "_cfrc_int", "_fast"):
            state.pop(k, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._views()

    def compute(self, q: np.ndarray, v: np.ndarray) -> None:
        """M(q) (``M``, with the rotors' armature) and h = qfrc_bias − qfrc_passive (``h``, with a failed
        joint's damping change) at (q, v), and the bias accelerations at v̇ = 0 (``cacc``) that the
        tasks' J̇v read: MuJoCo's kinematics, composite inertia, RNE and post-constraint passes."""
        wb = self.wb
        m, d = wb.model, wb.data
        if self._fast is not None and q.dtype == np.float64 and v.dtype == np.float64:
            fns, ms, ds = self._fast
            dc = self.damping_change
            terms_into(
                fns, ms, ds, q, v, d.qpos, d.qvel, d.qacc, d.qfrc_bias, d.qfrc_passive,
                self._bias, self.M, self.h, self.v, dc, bool(dc.any()), self._damping, self.implicit_step,
            )  # fmt: skip
            self._com.clear()
            return
        d.qpos[:] = q
        d.qvel[:] = v
        self.v[:] = v
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_passive(m, d)
        mujoco.mj_rne(m, d, 0, self._bias)
        d.qfrc_bias[:] = self._bias
        mujoco.mj_fullM(m, d, self.M)
        if self.implicit_step > 0.0:
            np.add(self._damping, self.damping_change, out=self._hd)
            self._hd *= self.implicit_step
            self.M.flat[:: self.nv + 1] += self._hd
        np.subtract(self._bias, d.qfrc_passive, out=self.h)
        if self.damping_change.any():
            self.h += self.damping_change * v
        d.qacc[:] = 0.0
        mujoco.mj_rnePostConstraint(m, d)
        self._com.clear()

    # -- velocities and bias accelerations (world frame) ------------------------------------------------

    def _ref(self, b: int) -> np.ndarray:
        return self.subtree_com[self.root[b]]

    def omega(self, b: int) -> np.ndarray:
        """World angular velocity of body `b` (rad/s, a view of MuJoCo's ``cvel``)."""
        return self.cvel[b, :3]

    def point_vel(self, b: int, p: np.ndarray) -> np.ndarray:
        """World linear velocity (m/s) of the point `p` (world) fixed to body `b`."""
        c = self.cvel[b]
        return c[3:] + cross(c[:3], p - self._ref(b))

    def ang_acc(self, b: int) -> np.ndarray:
        """World angular acceleration of body `b` at v̇ = 0 (rad/s²): its J̇v rows."""
        return self.cacc[b, :3].copy()

    def point_acc(self, b: int, p: np.ndarray) -> np.ndarray:
        """Classical acceleration at v̇ = 0 of the world point p fixed to body b (compiled:
        a_0 + α × r + ω × (v_0 + ω × r) + gravity, r = p − o)."""
        return _point_acc(self.cvel[b], self.cacc[b], self.subtree_com[self.root[b]], p, self.gravity)

    def com_acc(self, body: int = 0) -> np.ndarray:
        """Acceleration at v̇ = 0 of the centre of mass of the subtree of `body` (0: the model).

        The linear part of ``cfrc_int`` (``mj_rnePostConstraint``: the force the parent exerts on
        the subtree, no contacts on this ``MjData``) is Σ_b m_b (a_b − gravity) over the subtree, so
        the CoM acceleration is that over the subtree's mass plus gravity (the model: summed over
        the world's children); a subtree without mass falls back to the sum over its bodies."""
        out = self._com.get(body)
        if out is not None:
            return out
        mass = self._subtree_mass[body]
        if mass > 0.0:
            out = _subtree_acc(
                self._cfrc_int, self._world_children if body == 0 else self._one[body], mass, self.gravity
            )
            self._com[body] = out
            return out
        mask = self.in_subtree[body].copy()
        mask[0] = False
        ids = np.flatnonzero(mask & (self.mass > 0))
        r = self.xipos[ids] - self.subtree_com[self.root[ids]]
        c, a = self.cvel[ids], self.cacc[ids]
        vp = c[:, 3:] + cross(c[:, :3], r)
        acc = a[:, 3:] + cross(a[:, :3], r) + cross(c[:, :3], vp)
        w = self.mass[ids]
        out = (w @ acc) / w.sum() + self.gravity
        self._com[body] = out
        return out


__all__ = ["RigidBodyTerms", "implicit_step"]
