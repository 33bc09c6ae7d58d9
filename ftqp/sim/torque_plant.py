"""The torque plant (issue 14 §2, ``plant: {type: mujoco, actuation: torque}``): the controller's τ
applied as joint torques in MuJoCo, on a floor, with the model's collision geometry.

**Stepping order.** Each physics step is ``mj_step1`` (positions, velocities, M, bias: the state
of this step), then the controller (``controller.step(qpos, qvel, time) -> τ``, nv generalised
forces) and then ``mj_step2`` (forward dynamics with that τ, integration). After a plain
``mj_step`` the data is one step stale (the README's prototype went infeasible that way). The
controller runs every physics step by default (``control_dt`` = timestep) or every
``control_dt / timestep`` steps with τ held in between (zero-order hold).

**Torques.** A model whose actuators are all plain motors on joints gets ``ctrl = τ / gear``
(:meth:`Actuation.to_ctrl`; ctrl is not clamped beyond the model's own ``ctrlrange``);
otherwise the model's actuation is switched off (``mjDSBL_ACTUATION``) and τ goes into
``qfrc_applied``. A joint failed ``free_swinging`` gets τ_i = 0 from its onset whatever the
controller says, its joint damping becoming the failure's ``damping`` (N m s/rad).
``locked``: an ideal brake (the momentum-conserving impulse of :func:`ftqp.sim.plants.impulsive_lock`)
stops it at once and an infinite rotor (:func:`ftqp.sim.plants.hold_joints`) holds it, put back
on its lock position after every :meth:`advance` (time constant 0: v_i = 0 from the lock on).

**The scene** (:attr:`TorquePlant.added` lists what was added, for the run's summary):

* a floor (a plane at z = 0, ``floor``) when the model has no plane;
* collision geometry from the contacts for bodies that have none (URDF imports strip meshes):
  a contact of ≥ 3 points becomes a box of :data:`SOLE_THICKNESS` whose bottom face is the points'
  bounding rectangle in the contact plane; a contact of fewer points a sphere of
  :data:`POINT_RADIUS` whose lowest point is each point. Added geoms have no mass (the model's
  inertias are unchanged: checked after compiling) and collide with the floor only;
* contact parameters (:class:`ContactSettings`) on every collision geom and the floor: ``cone``
  (pyramidal by default, as the controller's pyramids), ``condim`` 3, ``solref`` (0.004, 1) and
  ``solimp`` (0.95, 0.99, 0.001): stiff (the README's prototype: 0.007 mm base drift and
  0.010 mm slip over 10 s at 1 ms against 0.15 mm / 0.045 mm with the humanoid's own contact).
  MuJoCo's contacts stay soft (a contact force needs a penetration of ~solref² · g), which is why
  the QP's v̇ and forces match MuJoCo's to a tolerance, not exactly.
  ``ContactSettings(solref=None, solimp=None, ...)`` keeps the model's values.
"""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass

import mujoco
import numba as nb
import numpy as np

from ftqp.control.acceleration.actuation import Actuation
from ftqp.errors import InputError
from ftqp.sim.plants import MODES, Failure, hold_joints, impulsive_lock, steps_per_period

#: thickness (m) of a sole box added from a contact's points
SOLE_THICKNESS = 0.01
#: radius (m) of a sphere added for a point contact
POINT_RADIUS = 0.005


@dataclass(frozen=True)
class ContactSettings:
    """MuJoCo contact parameters of the plant (None: the model's own)."""

    cone: str | None = "pyramidal"  #: pyramidal | elliptic
    condim: int | None = 3
    solref: tuple[float, ...] | None = (0.004, 1.0)
    solimp: tuple[float, ...] | None = (0.95, 0.99, 0.001)
    friction: float | None = None  #: sliding friction of every collision geom and the floor
    noslip_iterations: int | None = None

    def __post_init__(self):
        if self.cone not in (None, "pyramidal", "elliptic"):
            raise InputError(f"contact cone must be pyramidal or elliptic, got {self.cone!r}")
        if self.condim is not None and self.condim not in (1, 3, 4, 6):
            raise InputError(f"condim must be 1, 3, 4 or 6, got {self.condim}")
        if self.solref is not None and len(self.solref) != 2:
            raise InputError(f"solref needs 2 numbers, got {self.solref}")
        if self.solimp is not None and len(self.solimp) not in (3, 5):
            raise InputError(f"solimp needs 3 or 5 numbers, got {self.solimp}")
        if self.friction is not None and not (self.friction > 0):
            raise InputError(f"friction must be > 0, got {self.friction}")


MODEL_CONTACT = ContactSettings(cone=None, condim=None, solref=None, solimp=None)


@nb.njit(cache=True, nogil=True)
def _apply_into(tau, zero, out, motor, gear, ctrl, motors):
    """out ← τ with the free-swinging dofs' entries 0; with `motors`, ctrl_a ← out_dof / gear for
    each dof's plain motor a (:meth:`Actuation.to_ctrl`)."""
    for i in range(out.shape[0]):
        out[i] = 0.0 if zero[i] else tau[i]
    if motors:
        for i in range(motor.shape[0]):
            if motor[i] >= 0:
                ctrl[motor[i]] = out[i] / gear[i]


@nb.njit(cache=True, nogil=True)
def _any(mask):
    """Any entry of the boolean array `mask` set."""
    for i in range(mask.shape[0]):
        if mask[i]:
            return True
    return False


def _collides(g) -> bool:
    return bool(g.contype or g.conaffinity)


def build_scene(spec: mujoco.MjSpec, contacts=(), settings: ContactSettings = ContactSettings(), timestep=None):
    """Edit `spec` in place: floor, contact geometry, contact parameters (module text); returns the
    list of what was added. `contacts`: :class:`~ftqp.control.acceleration.contacts.ContactPoints`."""
    added = []
    if timestep is not None:
        spec.option.timestep = float(timestep)
    if not any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.geoms):
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], contype=1, conaffinity=1
        )
        added.append("floor: a plane at z = 0")
    for cp in contacts:
        m = cp.task.wb.model
        bname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, cp.body)
        body = spec.body(bname)
        if any(_collides(g) and g.parent.name == bname for g in spec.geoms):
            continue
        from ftqp.control.acceleration.contacts import frame_in_body

        _, pf, Rf = frame_in_body(m, cp.task.point.obj, cp.task.point.id)
        n = cp.normal_local
        pts = cp.local
        if cp.k >= 3:
            a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            t1 = a - (a @ n) * n
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(n, t1)
            u, w = pts @ t1, pts @ t2
            z0 = float(np.mean(pts @ n))
            cu, cw = 0.5 * (u.max() + u.min()), 0.5 * (w.max() + w.min())
            hu, hw = 0.5 * (u.max() - u.min()), 0.5 * (w.max() - w.min())
            if hu <= 0 or hw <= 0:
                raise InputError(f"contact '{cp.name}': its points are collinear; no sole box can be made")
            half = 0.5 * SOLE_THICKNESS
            centre_f = cu * t1 + cw * t2 + (z0 + half) * n
            Rg = Rf @ np.column_stack([t1, t2, n])  # box axes in the body
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, Rg.reshape(9))
            body.add_geom(
                name=f"{cp.name}_sole", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hu, hw, half],
                pos=pf + Rf @ centre_f, quat=quat, contype=1, conaffinity=0, mass=0.0, group=3,
            )  # fmt: skip
            added.append(f"{cp.name}: a {2 * hu:.3f} × {2 * hw:.3f} m sole box on body '{bname}'")
        else:
            for i, p in enumerate(pts):
                body.add_geom(
                    name=f"{cp.name}_point{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[POINT_RADIUS, 0, 0],
                    pos=pf + Rf @ (p + POINT_RADIUS * n), contype=1, conaffinity=0, mass=0.0, group=3,
                )  # fmt: skip
            added.append(f"{cp.name}: {cp.k} contact sphere(s) of radius {POINT_RADIUS} m on body '{bname}'")
    s = settings
    if s.cone is not None:
        spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL if s.cone == "pyramidal" else mujoco.mjtCone.mjCONE_ELLIPTIC
    if s.noslip_iterations is not None:
        spec.option.noslip_iterations = int(s.noslip_iterations)
    for g in spec.geoms:
        if not _collides(g):
            continue
        if s.condim is not None:
            g.condim = int(s.condim)
        if s.solref is not None:
            g.solref = list(s.solref)
        if s.solimp is not None:
            g.solimp = list(s.solimp) + ([0.5, 2.0] if len(s.solimp) == 3 else [])
        if s.friction is not None:
            g.friction = [float(s.friction), g.friction[1], g.friction[2]]
    return added


class TorquePlant:
    """MuJoCo driven by a torque controller (see the module text).

    Args:
        robot: an :class:`ftqp.Robot` loaded from a file (its MjSpec is rebuilt) or a ``mujoco.MjSpec``.
        contacts: the controller's :class:`~ftqp.control.acceleration.contacts.ContactPoints`
            (``controller.points``), used for bodies without collision geometry.
        timestep: physics step (s); None: the model's.
        control_dt: the controller's period (s), a multiple of the timestep; None: every step.
        contact: :class:`ContactSettings` (default stiff, pyramidal); :data:`MODEL_CONTACT` keeps the model's.
        reference: the model the controller uses (default the robot's): the plant's must have the
            same dofs and inertias.
    """

    def __init__(
        self, robot, *, contacts=(), timestep=None, control_dt=None, contact=ContactSettings(), reference=None
    ):
        from ftqp.model.robot import robot_spec

        spec = robot if isinstance(robot, mujoco.MjSpec) else robot_spec(robot)
        ref = reference if reference is not None else getattr(robot, "model", None)
        self.settings = contact
        self.added = build_scene(spec, contacts, contact, timestep)
        m = spec.compile()
        if ref is not None:
            same = (
                (m.nq, m.nv, m.nbody) == (ref.nq, ref.nv, ref.nbody)
                and np.allclose(m.body_mass, ref.body_mass, rtol=0, atol=1e-12)
                and np.allclose(m.body_inertia, ref.body_inertia, rtol=0, atol=1e-12)
            )
            if not same:
                raise InputError("the plant's model differs from the controller's in its dofs or inertias")
        self.actuation = Actuation(m)
        if self.actuation.mode == "applied_actuation_off":
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        self.model = m
        self.data = mujoco.MjData(m)
        self.timestep = float(m.opt.timestep)
        self.control_dt = self.timestep if control_dt is None else float(control_dt)
        self.ratio = steps_per_period(self.control_dt, self.timestep)
        self.nq, self.nv = int(m.nq), int(m.nv)
        self.joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(m.njnt)]
        self.floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self._damping0 = np.array(m.dof_damping)
        self._armature0 = np.array(m.dof_armature)
        self.tau = np.zeros(self.nv)  #: the torque held (last controller output, failed joints zeroed)
        self._zero = np.zeros(self.nv, dtype=bool)
        self._locked = np.zeros(self.nv, dtype=bool)
        self._lock_q = np.zeros(self.nq)
        self._zeros = np.zeros(self.nv)
        self._since = 0
        self._period = (None, 0)  # the last advance's (duration, physics steps)
        self.failures: dict[str, Failure] = {}
        self._ready = False

    def describe(self) -> dict:
        """What the run's summary reports: the settings, the added geometry, the actuation path."""
        return {
            "contact": asdict(self.settings),
            "added": list(self.added),
            "timestep": self.timestep,
            "control_dt": self.control_dt,
            "actuation": self.actuation.mode,
        }

    # -- state -----------------------------------------------------------------------------------------
    def reset(self, q0, v0=None) -> None:
        """Start at q0 (and v0, default rest) at t = 0: failures, locks and the model's damping and
        armature undone."""
        m, d = self.model, self.data
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (self.nq,) or not np.all(np.isfinite(q0)):
            raise InputError(f"q0 must be {self.nq} finite numbers")
        mujoco.mj_resetData(m, d)
        m.dof_damping[:] = self._damping0
        m.dof_armature[:] = self._armature0
        d.qpos[:] = q0
        if v0 is not None:
            d.qvel[:] = np.asarray(v0, dtype=float)
        mujoco.mj_forward(m, d)
        self.tau[:] = 0.0
        self._zero[:] = False
        self._locked[:] = False
        self._since = 0
        self.failures = {}
        self._ready = True

    def _apply(self, tau: np.ndarray) -> None:
        d, act = self.data, self.actuation
        if type(tau) is np.ndarray and tau.dtype == np.float64 and tau.shape == self.tau.shape:  # one compiled call
            motors = act.mode == "motors"
            _apply_into(tau, self._zero, self.tau, act.motor, act.gear, d.ctrl, motors)
            if not motors:
                d.qfrc_applied[:] = self.tau
            return
        self.tau[:] = tau
        self.tau[self._zero] = 0.0
        if act.mode == "motors":
            act.to_ctrl(self.tau, d.ctrl)
        else:
            d.qfrc_applied[:] = self.tau

    def advance(self, controller, duration: float, callback=None) -> None:
        """Run `duration` s (a multiple of the timestep): per physics step mj_step1, the controller
        (every ``ratio`` steps; τ held between), mj_step2; ``callback(plant)`` after each step."""
        if not self._ready:
            raise InputError("the plant has not been reset: call reset(q0) first")
        m, d = self.model, self.data
        if duration == self._period[0]:
            k = self._period[1]
        else:
            k = steps_per_period(duration, self.timestep)
            self._period = (duration, k)
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for _ in range(k):
            step1(m, d)
            if self._since == 0:
                self._apply(controller.step(d.qpos, d.qvel, d.time))
            step2(m, d)
            self._since = (self._since + 1) % self.ratio
            if callback is not None:
                callback(self)
        if _any(self._locked):
            mask = self._qmask()
            d.qpos[mask] = self._lock_q[mask]
            d.qvel[self._locked] = 0.0

    def _qmask(self) -> np.ndarray:
        mask = np.zeros(self.nq, dtype=bool)
        m = self.model
        for dof in np.flatnonzero(self._locked):
            mask[m.jnt_qposadr[m.dof_jntid[dof]]] = True
        return mask

    @property
    def q(self) -> np.ndarray:
        """The plant's qpos now (a copy)."""
        return self.data.qpos.copy()

    @property
    def qd(self) -> np.ndarray:
        """The plant's qvel now (a copy)."""
        return self.data.qvel.copy()

    @property
    def qacc(self) -> np.ndarray:
        """MuJoCo's forward-dynamics acceleration of the last step (at the state the controller saw)."""
        return self.data.qacc.copy()

    @property
    def time(self) -> float:
        """The plant's time (s)."""
        return float(self.data.time)

    def snapshot(self):
        """The plant's whole state (MuJoCo's integration state, the held torque, failures and locks, the
        edited damping and armature), for :meth:`restore` (a sweep branches from it)."""
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        phys = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, phys, spec)
        arrays = {k: copy.copy(getattr(self, k)) for k in ("tau", "_zero", "_locked", "_lock_q", "_since")}
        arrays["dof_damping"] = m.dof_damping.copy()
        arrays["dof_armature"] = m.dof_armature.copy()
        return (phys, arrays, tuple(self.failures.items()))

    def restore(self, snap) -> None:
        """Back to a :meth:`snapshot`."""
        m, d = self.model, self.data
        phys, arrays, failures = snap
        mujoco.mj_setState(m, d, phys, mujoco.mjtState.mjSTATE_INTEGRATION)
        for k in ("tau", "_zero", "_locked", "_lock_q"):
            getattr(self, k)[:] = arrays[k]
        self._since = arrays["_since"]
        m.dof_damping[:] = arrays["dof_damping"]
        m.dof_armature[:] = arrays["dof_armature"]
        self.failures = dict(failures)
        mujoco.mj_forward(m, d)
        self._ready = True

    # -- failures --------------------------------------------------------------------------------------
    def fail(self, joint: str, mode: str = "free_swinging", damping: float = 0.0) -> Failure:
        """Joint `joint` fails now (see the module text)."""
        if not self._ready:
            raise InputError("the plant has not been reset: call reset(q0) first")
        if mode not in MODES:
            raise InputError(f"unknown failure mode '{mode}'; allowed: {', '.join(MODES)}")
        if not (math.isfinite(damping) and damping >= 0):
            raise InputError(f"failure damping must be finite and >= 0 N m s/rad, got {damping!r}")
        m = self.model
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, str(joint))
        if j < 0 or int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise InputError(f"'{joint}' is not a hinge or slide joint of the plant")
        if joint in self.failures:
            raise InputError(f"joint '{joint}' has already failed")
        dof = int(m.jnt_dofadr[j])
        if mode == "free_swinging":
            self._zero[dof] = True
            m.dof_damping[dof] = float(damping)
            self._apply(self.tau)
        else:
            self._lock(dof)
        f = Failure(str(joint), j, mode, float(damping), self.time)
        self.failures[f.joint] = f
        return f

    def _lock(self, dof: int) -> None:
        """The ideal brake (momentum-conserving impulse) and the infinite rotor on `dof`, now."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        M = np.zeros((self.nv, self.nv))
        mujoco.mj_fullM(m, d, M)
        locked = self._locked.copy()
        locked[dof] = True
        d.qvel[:] = impulsive_lock(M, d.qvel, locked)
        hold_joints(m, [dof])
        m.dof_damping[dof] = 0.0
        self._locked[dof] = True
        mask = self._qmask()
        self._lock_q[mask] = d.qpos[mask]
        mujoco.mj_forward(m, d)

    def brake(self, joint: str) -> None:
        """``brake_then_continue``: failed joint `joint` is braked to a stop now and stays locked
        (the brake of a ``locked`` failure); the controller is told with ``fail_joint`` … ``locked``
        semantics by the caller (its row becomes v̇_i = −v_i/t_lock)."""
        f = self.failures.get(str(joint))
        if f is None:
            raise InputError(f"joint '{joint}' has not failed (failed joints: {', '.join(self.failures) or 'none'})")
        self._lock(int(self.model.jnt_dofadr[f.index]))

    # -- contact forces --------------------------------------------------------------------------------
    def contact_forces(self) -> dict[str, np.ndarray]:
        """Per body touching the floor: the summed world-frame force the floor exerts on it (N),
        from ``mj_contactForce`` at the current state (after a step: the step's forces)."""
        m, d = self.model, self.data
        out: dict[str, np.ndarray] = {}
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            mujoco.mj_contactForce(m, d, i, f6)
            frame = np.asarray(c.frame).reshape(3, 3)
            world = frame.T @ f6[:3]  # the force of geom1 on geom2 (normal from geom1 to geom2)
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if g2 == self.floor:
                body, world = int(m.geom_bodyid[g1]), -world
            else:
                body = int(m.geom_bodyid[g2])
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"
            out[name] = out.get(name, np.zeros(3)) + world
        return out


__all__ = ["MODEL_CONTACT", "POINT_RADIUS", "SOLE_THICKNESS", "ContactSettings", "TorquePlant", "build_scene"]
