"""Plants: what the controller's joint rates act on, and where the measured q and q̇ come from.

Two implementations of one interface, :class:`Plant`:

* :class:`KinematicPlant` — today's runs: q ← q + dt·q̇, the commanded rate integrated exactly
  (``mj_integratePos`` when nq ≠ nv). Nothing has mass; a joint can only fail ``locked``.
* :class:`MujocoPlant` — the robot's own MuJoCo model (a copy with its own ``MjData``) stepped by
  ``mj_step1``/``mj_step2`` at :attr:`MujocoPlant.timestep` (default 1 ms), each joint driven
  by a servo torque

      τ = qfrc_bias + K_p (q_ref − q) + K_d (q̇_ref − q̇),

  the bias (gravity and Coriolis, the torque g (8) at rest) from the current state. The
  −K_d q̇ part is joint damping (``dof_damping``) integrated implicitly by MuJoCo's
  ``implicitfast`` integrator, so it is unconditionally stable however light the link; the
  rest is applied as ``qfrc_applied``. Within one control period the reference moves at the
  commanded rate, q_ref(t_k + s) = q_ref + s·q̇_ref, so position and rate references agree.

**Default gains** (``kp=None``, ``kd=None``): every joint gets the same closed-loop natural
frequency ω = 2π·:data:`BANDWIDTH_HZ` (50 Hz) and damping ratio :data:`DAMPING_RATIO` (1) about
its own inertia at the reset configuration, K_p,i = ω²·M_ii(q0), K_d,i = 2ζω·M_ii(q0) (M_ii
with the model's motor armature, the inertia the motor actually drives). With bias
compensation the error of joint i then obeys M_ii ë + K_d ė + K_p e ≈ −(M q̈_ref)_i: it lags
an acceleration by about q̈_ref/ω² (1.0e-5 rad per rad/s²) and, thanks to the K_d q̇_ref term,
a constant rate not at all; after a jump of the commanded rate by Δv (a run that starts at
rest on a constant-velocity path) the error is Δv·t·e^{−ωt}. The same holds on every arm,
whatever its size: planar3's 9 kg m² shoulder and the K-1207i's 5e-4 kg m² tool roll alike;
one scalar gain cannot do that (the inertias of the shipped arms span four orders of
magnitude). Why 50 Hz: fig6 and fig8 start from rest into a constant-velocity path, and the
error one control period (10 ms) later is 1.5e-3 m at 30 Hz, 1.1e-3 m at 40 Hz and 7.5e-4 m at
50 Hz, against 6.5e-4 m and 4.5e-4 m kinematically (issue 8 allows twice the kinematic error
or 1e-3 m); on the other shipped configs 30 Hz would do. A 0.2 rad, 0.5 Hz sinusoid on every
panda joint is followed within 1.2e-3 rad at 20 Hz (the coupling M_ij q̈_j adds to the lag),
6e-4 rad at 30 Hz. The servo stays stable with margin at h = 1 ms: the discrete closed loop
(semi-implicit Euler, K_d implicit) with the gains tuned at one configuration and M at another
has spectral radius ≤ 0.984 over 1200 such pairs on each shipped arm at 50 Hz (0.974 at
80 Hz), because the implicit damping absorbs the stiff coupled modes (M⁻¹ diag(M) has
eigenvalues up to ~70 on panda).
Explicit ``kp``/``kd`` (scalar or one per joint, N m/rad and N m s/rad) replace the defaults;
``kd=None`` with a given ``kp`` is K_d,i = 2ζ√(K_p,i M_ii(q0)).

**Other model settings.** The model's actuators are disabled (the servo replaces them) and its
gravity compensation (``body_gravcomp``) is zeroed (the servo compensates gravity itself, as
the measures assume). Joint damping of the model is kept and K_d added to it; joint limits,
contacts, friction loss and springs are the model's (``joint_limits=False`` turns limits off,
e.g. to compare a settled swing with θ̂ (38–39), which knows no limits).

**Failures.** :meth:`Plant.fail` removes a joint's servo (``free_swinging``: torque zero,
viscous ``damping`` only) or locks it (``locked``); :meth:`Plant.hold_others` locks every
other joint (the ``hold`` response: rigid, not servoed). A lock is two things:

1. an ideal brake that engages at once: the locked joints' velocities become zero by an
   impulse on those joints only, so the generalised momentum (M q̇)_F of every free joint is
   conserved, q̇_F ← q̇_F + M_FF⁻¹ M_FL q̇_L (a moving arm jerks the joints left free, as a
   real rigid stop does);
2. an infinite rotor: ``dof_armature`` = :data:`HOLD_ARMATURE` (1e10) on each locked joint
   (:func:`hold_joints`, shared with :func:`ftqp.sim.failure.simulate_failure`), so whatever
   torque reaches it, its acceleration is ~τ/1e10 while the free joints move as if it were
   rigid: the first acceleration of a failed joint with all others held is a_i (22). The
   locked joints are put back on their lock position (q̇ = 0) at the end of every
   :meth:`advance` and every 50 steps of :meth:`settle` (:func:`pin`), which removes the
   ~1e-8 rad/s² drift the finite armature leaves.

The per-physics-step work (:meth:`MujocoPlant._steps`) allocates nothing: ``mj_step1``, one
compiled call (:func:`ftqp.measures.kernels.servo_into`, reading and writing preallocated buffers named in
one record, :data:`ftqp.measures.kernels.SERVO_TABLE`) and ``mj_step2``, names bound once per control period. ``python -m
ftqp.bench.physics`` times it.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import mujoco
import numpy as np

from ftqp import mjc
from ftqp.errors import InputError
from ftqp.measures import kernels
from ftqp.model.robot import Robot
from ftqp.sim import hold

#: rotor inertia (kg m², kg for slides) that holds a joint still: its acceleration under a torque
#: τ is τ/1e10 and its coupling into the free joints' accelerations ~1e-10 relative
HOLD_ARMATURE = 1e10
#: default servo bandwidth: closed-loop natural frequency of every joint, Hz
BANDWIDTH_HZ = 50.0
#: default servo damping ratio
DAMPING_RATIO = 1.0
#: default physics step, s
TIMESTEP = 1e-3
#: failure modes of :meth:`Plant.fail`
MODES = ("free_swinging", "locked")
#: a control period must be this close (s) to an integer number of physics steps
PERIOD_TOL = 1e-9
#: :meth:`MujocoPlant.settle` puts the locked joints back every this many physics steps
PIN_EVERY = 50


# -- the hold, shared with ftqp.sim.failure ---------------------------------------------------------------
def hold_joints(model: mujoco.MjModel, dofs) -> None:
    """Hold the degrees of freedom `dofs` of `model` rigidly: ``dof_armature`` = :data:`HOLD_ARMATURE`
    on each (an infinite rotor; see the module docstring)."""
    model.dof_armature[dofs] = HOLD_ARMATURE


def pin(data: mujoco.MjData, mask: np.ndarray, qpos: np.ndarray, zeros: np.ndarray) -> None:
    """Put the held joints (``mask``, over qpos = qvel indices: hinges and slides) back on `qpos`
    at rest; `zeros` is a preallocated zero vector (nothing is allocated)."""
    np.copyto(data.qpos, qpos, where=mask)
    np.copyto(data.qvel, zeros, where=mask)


def impulsive_lock(M: np.ndarray, qd: np.ndarray, locked: np.ndarray) -> np.ndarray:
    """The velocities right after an ideal brake stops the joints `locked` (bool mask) at once.

    The impulse acts on the locked joints only, so the momentum (M q̇)_F of the free joints F is
    conserved: q̇_L ← 0, q̇_F ← q̇_F + M_FF⁻¹ M_FL q̇_L. `M` is the joint-space mass matrix.
    """
    out = np.array(qd, dtype=float)
    free = ~locked
    if locked.any() and free.any():
        out[free] += np.linalg.solve(M[np.ix_(free, free)], M[np.ix_(free, locked)] @ out[locked])
    out[locked] = 0.0
    return out


def steps_per_period(duration: float, timestep: float) -> int:
    """The number of physics steps in `duration`; an :class:`InputError` unless `duration` is a
    positive multiple of `timestep` within :data:`PERIOD_TOL` s."""
    duration = float(duration)
    if not math.isfinite(duration) or duration <= 0.0:
        raise InputError(f"a control period must be positive and finite, got {duration!r} s")
    k = round(duration / timestep)
    if k < 1 or abs(k * timestep - duration) > PERIOD_TOL:
        raise InputError(
            f"the control period {duration!r} s is not a multiple of the physics timestep {timestep!r} s "
            f"(within {PERIOD_TOL:g} s); choose dt = k·{timestep!r} s"
        )
    return k


@dataclass(frozen=True)
class Failure:
    """A joint that has failed: its index, ``mode``, ``damping`` and the plant time it failed at."""

    joint: str
    index: int
    mode: str
    damping: float
    time: float


# -- the interface ------------------------------------------------------------------------------------
class Plant(ABC):
    """What a controller's joint rates drive; reads back the measured state.

    Subclasses set ``model`` (an ``MjModel``: its joints name the entries of q) before calling
    :meth:`_init_joints`.
    """

    model: mujoco.MjModel

    def _init_joints(self) -> None:
        m = self.model
        self.nq, self.nv = int(m.nq), int(m.nv)
        self.joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(m.njnt)]
        self.failures: dict[str, Failure] = {}

    # state
    @abstractmethod
    def reset(self, q0) -> None:
        """Start at rest (q̇ = 0) at q0, time 0, no failures."""

    @abstractmethod
    def advance(self, q_ref, qd_ref, duration: float) -> None:
        """Run one control period of `duration` s towards the reference (q_ref at its start,
        moving at the commanded rate qd_ref)."""

    @property
    @abstractmethod
    def q(self) -> np.ndarray:
        """Measured joint positions (a copy, length nq)."""

    @property
    @abstractmethod
    def qd(self) -> np.ndarray:
        """Measured joint rates (a copy, length nv)."""

    @property
    @abstractmethod
    def time(self) -> float:
        """Plant time, s (0 at :meth:`reset`)."""

    @abstractmethod
    def snapshot(self):
        """The plant's full state (an opaque value for :meth:`restore`)."""

    @abstractmethod
    def restore(self, snap) -> None:
        """Go back to a :meth:`snapshot`: what follows equals what followed it."""

    # failures
    @abstractmethod
    def fail(self, joint: str | int, mode: str = "free_swinging", damping: float = 0.0) -> Failure:
        """Joint `joint` fails now: ``free_swinging`` (its torque is lost, viscous `damping`
        N m s/rad remains) or ``locked`` (it stops and stays)."""

    @abstractmethod
    def hold_others(self, failed_joint: str | int) -> None:
        """The ``hold`` response: every joint but the failed one is locked where it is."""

    @abstractmethod
    def brake(self, joint: str | int) -> None:
        """The ``brake_then_continue`` response: failed joint `joint` is braked to a stop now and
        stays locked (an ideal brake, as :meth:`fail` with ``locked``)."""

    @abstractmethod
    def settle(self, joint: str | int, tol: float = 1e-3, window: float = 0.5, timeout: float = 30.0) -> float | None:
        """Run on until failed joint `joint` has settled (|q̇| < `tol` for `window` s) or `timeout` s
        after its failure; the settle time (from the failure to the start of the quiet window)
        or None."""

    # shared checks
    def joint_index(self, joint: str | int) -> int:
        """The index of a hinge or slide joint given by name or index, or an :class:`InputError`
        listing the joints."""
        m = self.model
        if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool):
            j = int(joint)
            if not 0 <= j < m.njnt:
                raise InputError(f"joint index {j} out of range 0..{m.njnt - 1}; joints: {', '.join(self.joint_names)}")
        elif isinstance(joint, str):
            if joint not in self.joint_names:
                raise InputError(f"unknown joint '{joint}'; joints: {', '.join(self.joint_names)}")
            j = self.joint_names.index(joint)
        else:
            raise InputError(f"a joint is a name or an index, got {joint!r}; joints: {', '.join(self.joint_names)}")
        if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise InputError(f"joint '{self.joint_names[j]}' is not a hinge or slide joint: it cannot fail")
        return j

    def _vector(self, x, n: int, what: str) -> np.ndarray:
        arr = np.asarray(x, dtype=float)
        if arr.shape != (n,):
            raise InputError(f"{what} must have {n} entries, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(
                f"{what} has non-finite entries at {np.flatnonzero(~np.isfinite(arr)).tolist()}: {arr.tolist()}"
            )
        return arr

    def _check_mode(self, joint: str | int, mode: str, damping: float) -> tuple[int, float]:
        if mode not in MODES:
            raise InputError(f"unknown failure mode '{mode}'; allowed: {', '.join(MODES)}")
        damping = float(damping)
        if not math.isfinite(damping) or damping < 0.0:
            raise InputError(f"failure damping must be finite and >= 0 N m s/rad, got {damping!r}")
        j = self.joint_index(joint)
        if self.joint_names[j] in self.failures:
            raise InputError(f"joint '{self.joint_names[j]}' has already failed")
        return j, damping

    def _failed(self, joint: str | int) -> Failure:
        j = self.joint_index(joint)
        f = self.failures.get(self.joint_names[j])
        if f is None:
            failed = ", ".join(self.failures) or "none"
            raise InputError(
                f"joint '{self.joint_names[j]}' has not failed (failed joints: {failed}); call fail() first"
            )
        return f


# -- kinematic --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class KinematicState:
    """The kinematic plant's state: q, q̇ and the time (what :meth:`KinematicPlant.snapshot` keeps)."""

    q: np.ndarray
    qd: np.ndarray
    time: float
    locked: np.ndarray
    failures: tuple


class KinematicPlant(Plant):
    """q ← q + duration·q̇_ref (``mj_integratePos`` for nq ≠ nv): the joints move exactly as
    commanded. q_ref's size is checked; it is not used. A ``locked`` joint's rate is zero from its failure on;
    a free-swinging failure needs physics (:class:`MujocoPlant`).

    As the kinematic run loop, a step that ends within 1e-9·max(1, |limit|) beyond a joint limit
    (rounding of q + dt·(q_max − q)/dt) is put back on the limit (nq = nv only).
    """

    def __init__(self, robot: Robot | mujoco.MjModel):
        self.model = robot.model if isinstance(robot, Robot) else robot
        self._init_joints()
        m = self.model
        self._q = np.zeros(self.nq)
        self._qd = np.zeros(self.nv)
        self._time = 0.0
        self._locked = np.zeros(self.nv, dtype=bool)
        self._ready = False
        if self.nq == self.nv:
            limited = np.array(m.jnt_limited, dtype=bool)
            rng = np.array(m.jnt_range, dtype=float)
            self._lo = np.where(limited, rng[:, 0], -np.inf)
            self._hi = np.where(limited, rng[:, 1], np.inf)
            self._eps = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(self._hi), self._hi, 0.0)))

    def reset(self, q0) -> None:
        self._q[:] = self._vector(q0, self.nq, "q0")
        self._qd[:] = 0.0
        self._time = 0.0
        self._locked[:] = False
        self.failures = {}
        self._ready = True

    def advance(self, q_ref, qd_ref, duration: float) -> None:
        if not self._ready:
            raise InputError("the plant has not been reset: call reset(q0) first")
        if np.shape(q_ref) != (self.nq,):  # the reference is not used here: its size is checked
            self._vector(q_ref, self.nq, "q_ref")
        qd = self._vector(qd_ref, self.nv, "qd_ref")
        duration = float(duration)
        if not math.isfinite(duration) or duration <= 0.0:
            raise InputError(f"a control period must be positive and finite, got {duration!r} s")
        np.copyto(self._qd, qd)
        self._qd[self._locked] = 0.0
        if self.nq == self.nv:
            q = self._q + duration * self._qd
            np.copyto(q, self._hi, where=(q > self._hi) & (q - self._hi <= self._eps))
            np.copyto(q, self._lo, where=(q < self._lo) & (self._lo - q <= self._eps))
            self._q[:] = q
        else:
            mujoco.mj_integratePos(self.model, self._q, self._qd, duration)
        self._time += duration

    @property
    def q(self) -> np.ndarray:
        return self._q.copy()

    @property
    def qd(self) -> np.ndarray:
        return self._qd.copy()

    @property
    def time(self) -> float:
        return self._time

    def snapshot(self) -> KinematicState:
        return KinematicState(
            self._q.copy(), self._qd.copy(), self._time, self._locked.copy(), tuple(self.failures.items())
        )

    def restore(self, snap: KinematicState) -> None:
        if not isinstance(snap, KinematicState):
            raise InputError(f"not a KinematicPlant snapshot: {type(snap).__name__}")
        self._q[:] = snap.q
        self._qd[:] = snap.qd
        self._time = snap.time
        self._locked[:] = snap.locked
        self.failures = dict(snap.failures)
        self._ready = True

    def fail(self, joint: str | int, mode: str = "free_swinging", damping: float = 0.0) -> Failure:
        j, damping = self._check_mode(joint, mode, damping)
        if mode != "locked":
            raise InputError(
                f"a {mode} failure of joint '{self.joint_names[j]}' needs physics: the kinematic plant "
                "has no mass (use the mujoco plant)"
            )
        self._locked[self.model.jnt_dofadr[j]] = True
        self._qd[self.model.jnt_dofadr[j]] = 0.0
        f = Failure(self.joint_names[j], j, mode, damping, self._time)
        self.failures[f.joint] = f
        return f

    def hold_others(self, failed_joint: str | int) -> None:
        self._failed(failed_joint)  # a kinematic failure is locked: every joint is now still
        self._locked[:] = True
        self._qd[:] = 0.0

    def brake(self, joint: str | int) -> None:
        self._failed(joint)  # a kinematic failure is locked already

    def settle(self, joint: str | int, tol: float = 1e-3, window: float = 0.5, timeout: float = 30.0) -> float | None:
        """A kinematic failure is ``locked``: the joint is still from its failure on, settle time 0."""
        self._failed(joint)
        return 0.0


# -- MuJoCo -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MujocoState:
    """A :class:`MujocoPlant` snapshot: the physics (``mj_getState``, ``mjSTATE_INTEGRATION``) and
    the plant's own state (servo references and masks, locks, the model fields failures change)."""

    physics: np.ndarray
    arrays: dict
    failures: tuple


class MujocoPlant(Plant):
    """The robot's own MuJoCo model stepped at `timestep` s, each joint driven by a PD servo with
    bias compensation (see the module docstring for the servo, the default gains and the locks).

    ``kp``, ``kd``: None (the defaults: `bandwidth` Hz, `damping_ratio`, scaled by each joint's
    inertia at the reset configuration), a scalar or one value per joint (N m/rad, N m s/rad;
    N/m, N s/m for slides). The gains are fixed at :meth:`reset`.

    Copies (``copy.deepcopy``) and pickles are rebuilt from the constructor arguments and carry
    the state (:meth:`snapshot`): a copy continues exactly as the original would, on its own
    model and ``MjData``.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        timestep: float = TIMESTEP,
        kp=None,
        kd=None,
        bandwidth: float = BANDWIDTH_HZ,
        damping_ratio: float = DAMPING_RATIO,
        joint_limits: bool = True,
    ):
        if not isinstance(robot, Robot):
            raise InputError(f"MujocoPlant needs an ftqp Robot (ftqp.load_robot), got {type(robot).__name__}")
        timestep = float(timestep)
        if not math.isfinite(timestep) or timestep <= 0.0:
            raise InputError(f"the physics timestep must be positive and finite, got {timestep!r} s")
        for name, v in (("bandwidth", bandwidth), ("damping_ratio", damping_ratio)):
            if not math.isfinite(float(v)) or float(v) <= 0.0:
                raise InputError(f"servo {name} must be positive and finite, got {v!r}")
        self.robot = robot
        self._args = dict(
            timestep=timestep, kp=kp, kd=kd, bandwidth=bandwidth, damping_ratio=damping_ratio, joint_limits=joint_limits
        )
        m = copy.deepcopy(robot.model)
        m.opt.timestep = timestep
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        if not joint_limits:
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
        m.body_gravcomp[:] = 0.0
        self.model = m
        self._init_joints()
        if self.nq != self.nv:
            raise InputError("MujocoPlant drives hinge and slide joints only (nq = nv)")
        n = self.nv
        self.timestep = timestep
        self.bandwidth = float(bandwidth)
        self.damping_ratio = float(damping_ratio)
        self._kp_arg = self._gain(kp, "kp")
        self._kd_arg = self._gain(kd, "kd")
        self._damping0 = np.array(m.dof_damping, dtype=float)  # the model's own joint damping
        self._armature0 = np.array(m.dof_armature, dtype=float)
        self.data = mujoco.MjData(m)
        d = self.data
        # views into MjData (stable buffers)
        self._qpos, self._qvel, self._qfrc, self._bias = d.qpos, d.qvel, d.qfrc_applied, d.qfrc_bias
        # servo gains and per-step buffers
        self.kp = np.zeros(n)
        self.kd = np.zeros(n)
        self._on = np.ones(n)  # 1 for servoed joints, 0 for failed or locked ones
        self._kp_on = np.zeros(n)  # kp where servoed, 0 elsewhere
        self._kdqd_on = np.zeros(n)  # kd·q̇_ref where servoed, 0 elsewhere
        self._r = np.zeros(n)  # the reference of the current physics step
        self._hqd = np.zeros(n)  # h·q̇_ref: how far the reference moves in one step
        self._locked = np.zeros(n, dtype=bool)
        self._lock_q = np.zeros(n)
        self._zeros = np.zeros(n)
        # the record kernels.servo_into reads (every buffer above is written in place, never rebound)
        self._servo = kernels.SERVO_TABLE.build(
            {
                "qfrc": self._qfrc,
                "qpos": self._qpos,
                "bias": self._bias,
                "ref": self._r,
                "hqd": self._hqd,
                "kp": self._kp_on,
                "kdqd": self._kdqd_on,
                "on": self._on,
            },
            n=n,
        )
        self._ready = False
        self._cfns: np.ndarray | None = None  # mj_step1, mj_step2, model, data addresses (_steps)

    def __reduce__(self):
        # Rebuild from the constructor arguments, then restore the state: the record of the
        # servo kernel (addresses of this plant's buffers) must never be copied.
        return (_rebuild_mujoco, (self.robot, self._args, self.snapshot() if self._ready else None))

    def _gain(self, g, name: str) -> np.ndarray | None:
        if g is None:
            return None
        arr = np.asarray(g, dtype=float)
        if arr.ndim == 0:
            arr = np.full(self.nv, float(arr))
        if arr.shape != (self.nv,):
            raise InputError(
                f"servo {name} must be a scalar or one value per joint ({', '.join(self.joint_names)}), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise InputError(f"servo {name} must be finite and >= 0, got {arr.tolist()}")
        return arr

    # -- state --------------------------------------------------------------------------------------
    def reset(self, q0) -> None:
        m, d = self.model, self.data
        q0 = self._vector(q0, self.nq, "q0")
        mujoco.mj_resetData(m, d)
        m.dof_damping[:] = self._damping0
        m.dof_armature[:] = self._armature0
        d.qpos[:] = q0
        mujoco.mj_forward(m, d)
        M = np.zeros((self.nv, self.nv))
        mujoco.mj_fullM(m, d, M)
        mii = np.diag(M).copy()
        w = 2.0 * math.pi * self.bandwidth
        self.kp[:] = w * w * mii if self._kp_arg is None else self._kp_arg
        if self._kd_arg is not None:
            self.kd[:] = self._kd_arg
        elif self._kp_arg is None:
            self.kd[:] = 2.0 * self.damping_ratio * w * mii
        else:
            self.kd[:] = 2.0 * self.damping_ratio * np.sqrt(self.kp * mii)
        m.dof_damping[:] = self._damping0 + self.kd  # −K_d q̇: implicit joint damping
        self._on[:] = 1.0
        self._locked[:] = False
        self._kp_on[:] = self.kp
        self._kdqd_on[:] = 0.0
        self._r[:] = q0
        self._hqd[:] = 0.0
        self.failures = {}
        self._ready = True

    def _steps(self, k: int) -> None:
        """`k` physics steps, each: state-dependent terms, the servo torque, integration. The hot
        path: nothing is allocated; one compiled call (:func:`ftqp.sim.hold.servo_steps`, the same
        C functions) when MuJoCo's entry points are reachable, else names bound once."""
        fns = self._cfns
        if fns is None:
            fns = self._cfns = _c_entry(self.model, self.data)
        if fns.size and hold.ENABLED:
            hold.servo_steps(fns, self._servo.array, k)
            return
        m, d, table = self.model, self.data, self._servo.array
        step1, servo, step2 = mujoco.mj_step1, kernels.servo_into, mujoco.mj_step2
        for _ in range(k):
            step1(m, d)  # positions, velocities, qfrc_bias, M
            servo(table)  # τ into qfrc_applied; the reference moves on
            step2(m, d)  # forward dynamics, implicitfast integration

    def advance(self, q_ref, qd_ref, duration: float) -> None:
        """One control period: ``duration``/:attr:`timestep` physics steps (an :class:`InputError`
        unless that is an integer within 1e-9 s). The servo reference starts at q_ref and moves at
        qd_ref: q_ref(t + s) = q_ref + s·qd_ref."""
        if not self._ready:
            raise InputError("the plant has not been reset: call reset(q0) first")
        q_ref = self._vector(q_ref, self.nq, "q_ref")
        qd_ref = self._vector(qd_ref, self.nv, "qd_ref")
        k = steps_per_period(duration, self.timestep)
        self._r[:] = q_ref
        np.multiply(qd_ref, self.timestep, out=self._hqd)
        np.multiply(qd_ref, self.kd, out=self._kdqd_on)
        np.multiply(self._kdqd_on, self._on, out=self._kdqd_on)
        self._steps(k)
        if self._locked.any():
            pin(self.data, self._locked, self._lock_q, self._zeros)

    @property
    def q(self) -> np.ndarray:
        return self._qpos.copy()

    @property
    def qd(self) -> np.ndarray:
        return self._qvel.copy()

    @property
    def qacc(self) -> np.ndarray:
        """The joint accelerations of the last physics step (MuJoCo's forward dynamics at the state
        the step started from; with the implicit damping the velocity update divides by M + h·D)."""
        return np.array(self.data.qacc)

    @property
    def time(self) -> float:
        return float(self.data.time)

    _ARRAYS = ("kp", "kd", "_on", "_kp_on", "_kdqd_on", "_r", "_hqd", "_locked", "_lock_q")

    def snapshot(self) -> MujocoState:
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        phys = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, phys, spec)
        arrays = {k: getattr(self, k).copy() for k in self._ARRAYS}
        arrays["dof_damping"] = m.dof_damping.copy()
        arrays["dof_armature"] = m.dof_armature.copy()
        return MujocoState(phys, arrays, tuple(self.failures.items()))

    def restore(self, snap: MujocoState) -> None:
        if not isinstance(snap, MujocoState):
            raise InputError(f"not a MujocoPlant snapshot: {type(snap).__name__}")
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        if snap.physics.shape != (mujoco.mj_stateSize(m, spec),):
            raise InputError("this snapshot is of another model")
        mujoco.mj_setState(m, d, snap.physics, spec)
        for k in self._ARRAYS:
            getattr(self, k)[:] = snap.arrays[k]
        m.dof_damping[:] = snap.arrays["dof_damping"]
        m.dof_armature[:] = snap.arrays["dof_armature"]
        self.failures = dict(snap.failures)
        self._ready = True

    # -- failures -----------------------------------------------------------------------------------
    def _servo_off(self, dof: int) -> None:
        self._on[dof] = 0.0
        self._kp_on[dof] = 0.0
        self._kdqd_on[dof] = 0.0

    def _lock(self, mask: np.ndarray) -> None:
        """Lock the joints `mask` now: an ideal brake (momentum-conserving impulse), then an infinite
        rotor (:func:`hold_joints`), servo off, no damping; they stay at their current position."""
        m, d = self.model, self.data
        new = mask & ~self._locked
        if not new.any():
            return
        mujoco.mj_forward(m, d)
        M = np.zeros((self.nv, self.nv))
        mujoco.mj_fullM(m, d, M)
        locked = self._locked | new
        d.qvel[:] = impulsive_lock(M, d.qvel, locked)
        for dof in np.flatnonzero(new):
            self._servo_off(int(dof))
        hold_joints(m, new)
        m.dof_damping[new] = 0.0
        self._lock_q[new] = d.qpos[new]
        self._locked[:] = locked
        mujoco.mj_forward(m, d)

    def fail(self, joint: str | int, mode: str = "free_swinging", damping: float = 0.0) -> Failure:
        """Joint `joint` fails now. ``free_swinging``: its servo is removed (torque 0) and its
        joint damping becomes `damping` (N m s/rad; implicit); its armature is the model's.
        ``locked``: an ideal brake stops it at once and holds it (see the module docstring)."""
        if not self._ready:
            raise InputError("the plant has not been reset: call reset(q0) first")
        j, damping = self._check_mode(joint, mode, damping)
        dof = int(self.model.jnt_dofadr[j])
        if mode == "locked":
            mask = np.zeros(self.nv, dtype=bool)
            mask[dof] = True
            self._lock(mask)
        elif not self._locked[dof]:
            self._servo_off(dof)
            self.model.dof_damping[dof] = damping
        f = Failure(self.joint_names[j], j, mode, damping, self.time)
        self.failures[f.joint] = f
        return f

    def hold_others(self, failed_joint: str | int) -> None:
        """Lock every joint but `failed_joint` (which must have failed) where it is now."""
        f = self._failed(failed_joint)
        mask = np.ones(self.nv, dtype=bool)
        mask[int(self.model.jnt_dofadr[f.index])] = False
        self._lock(mask)

    def brake(self, joint: str | int) -> None:
        """Lock failed joint `joint` now: the momentum-conserving brake impulse and the hold of
        :meth:`fail` ``locked`` (a free-swinging joint braked into a locked one, English &
        Maciejewski 2001)."""
        f = self._failed(joint)
        mask = np.zeros(self.nv, dtype=bool)
        mask[int(self.model.jnt_dofadr[f.index])] = True
        self._lock(mask)

    def settle(self, joint: str | int, tol: float = 1e-3, window: float = 0.5, timeout: float = 30.0) -> float | None:
        """Step on (servoed joints hold the reference where the last period left it, at rest) until
        failed joint `joint` has had |q̇| < `tol` for `window` s, or until `timeout` s after its
        failure. Returns the settle time (s from the failure to the start of that window; the
        window starts no earlier than this call) or None. The plant stops at the end of the
        window, or at the timeout."""
        f = self._failed(joint)
        for name, v in (("tol", tol), ("window", window)):
            if not math.isfinite(float(v)) or float(v) <= 0.0:
                raise InputError(f"settle {name} must be positive and finite, got {v!r}")
        if not math.isfinite(float(timeout)) or float(timeout) < 0.0:
            raise InputError(f"settle timeout must be finite and >= 0 s, got {timeout!r}")
        h = self.timestep
        dof = int(self.model.jnt_dofadr[f.index])
        quiet_steps = max(1, math.ceil(float(window) / h - 1e-9))
        end_steps = round((f.time + float(timeout) - self.time) / h)
        self._hqd[:] = 0.0
        self._kdqd_on[:] = 0.0
        qvel, tol = self._qvel, float(tol)
        any_locked = bool(self._locked.any())
        run = 0
        quiet_since = self.time if abs(qvel[dof]) < tol else None
        for k in range(max(0, end_steps)):
            if quiet_since is not None and run >= quiet_steps:
                break
            self._steps(1)
            if any_locked and (k + 1) % PIN_EVERY == 0:
                pin(self.data, self._locked, self._lock_q, self._zeros)
            if abs(qvel[dof]) < tol:
                if quiet_since is None:
                    quiet_since, run = self.time, 0
                run += 1
            else:
                quiet_since, run = None, 0
        if any_locked:
            pin(self.data, self._locked, self._lock_q, self._zeros)
        if quiet_since is not None and run >= quiet_steps:
            return quiet_since - f.time
        return None


def _c_entry(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The addresses :func:`ftqp.sim.hold.servo_steps` calls (empty when one is not reachable)."""
    addrs = [mjc.address("mj_step1"), mjc.address("mj_step2"), mjc.struct_address(model), mjc.struct_address(data)]
    return np.array(addrs if all(addrs) else [], dtype=np.int64)


def _rebuild_mujoco(robot: Robot, args: dict, snap: MujocoState | None) -> MujocoPlant:
    plant = MujocoPlant(robot, **args)
    if snap is not None:
        plant.restore(snap)
    return plant


#: plant types by name (the ``plant: {type: ...}`` of a run config)
PLANTS = {"kinematic": KinematicPlant, "mujoco": MujocoPlant}

__all__ = [
    "BANDWIDTH_HZ",
    "DAMPING_RATIO",
    "HOLD_ARMATURE",
    "MODES",
    "PLANTS",
    "TIMESTEP",
    "Failure",
    "KinematicPlant",
    "KinematicState",
    "MujocoPlant",
    "MujocoState",
    "Plant",
    "hold_joints",
    "impulsive_lock",
    "pin",
    "steps_per_period",
]
