"""Robots: one representation (a MuJoCo model) loaded from DH YAML, MJCF or URDF.

A :class:`Robot` holds the compiled ``mujoco.MjModel``, one ``mujoco.MjData`` used as a scratch
workspace, its coordinates (nq positions, nv velocities: a floating base and ball joints make
them differ) with their names and the address maps of its hinge/slide joints, and per-joint
data (types, limits, velocity limits, the bodies each joint moves). Everything here is computed
once per robot.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ftqp.errors import ConfigError, FtqpError, InputError, InvalidFrame, RobotError
from ftqp.files.shipped import resolve_robot
from ftqp.model.urdf import (
    ERD_PREFIX,
    CompilerOptionError,
    _mujoco_error,
    _urdf_text,
    _weld_mimic,
    example_robot_data_urdf,
    urdf_base,
    urdf_compiler,
    urdf_velocity_limits,
)

HINGE = 0
SLIDE = 1

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)

#: a configuration's quaternions (free and ball joints) must have norm 1 within this: |‖quat‖ − 1|
#: ≤ QUAT_TOL (:meth:`Robot.check_q`); MuJoCo normalises them in its kinematics and integration
QUAT_TOL = 1e-6
#: the name prefix of the floating base's coordinates in :attr:`Robot.qpos_names` / ``dof_names``
BASE_PREFIX = "floating_base"


@dataclass(eq=False)
class Robot:
    """A robot: a tree of hinge, slide and ball joints, on a fixed or a floating base (a free
    joint at the root, :attr:`base`).

    **Coordinates.** ``q`` is MuJoCo's qpos (length :attr:`nq`, one name per entry in
    :attr:`qpos_names`: the free joint ``floating_base_x, _y, _z, _qw, _qx, _qy, _qz``, a ball
    ``NAME_qw..qz``, a hinge/slide its name); velocities have length :attr:`nv`
    (:attr:`dof_names`: ``floating_base_vx, vy, vz, wx, wy, wz``, ``NAME_wx..wz``). Move q only
    with :meth:`integrate` (``mj_integratePos``) and compare with :meth:`difference`. For a
    fixed-base arm of hinges and slides nq = nv = n and q is ordered as :attr:`joint_names`.

    **Joints.** :attr:`joint_names` are the hinge and slide joints, the ones the measures, rate
    caps and joint tasks speak of; :attr:`joint_qpos` / :attr:`joint_dof` give each one's index
    in q and in v; :attr:`lower`, :attr:`upper`, :attr:`velocity_limit` are per joint, and
    :attr:`dof_lower`, :attr:`dof_upper`, :attr:`dof_velocity_limit` the same per velocity
    coordinate with ±inf on free and ball dofs (never silently given a limit).

    **Not thread-safe.** A Robot owns one ``MjData`` and one kernel workspace that every call on
    it (:func:`ftqp.jointwise`, a :class:`ftqp.model.kinematics.FrameTask`, a controller) writes
    into, so two threads using one Robot — or two controllers built on it — get each other's
    results. Use one Robot per thread; ``copy.deepcopy(robot)`` gives an independent one.

    **Copies and pickles** are rebuilt from the constructor arguments (model, name, source,
    ee_frame, armature, base): a copy has its own ``MjData``, views and caches, none of the
    original's state (``copy.copy`` shares the ``MjModel``, ``copy.deepcopy`` copies it).

    **The model is read at construction.** Masses, inertias, gravity, joint limits and the
    tree are copied into the Robot (and its workspace) when it is made; editing
    ``robot.model`` afterwards is not seen. Load or construct a new Robot after editing the
    model (e.g. ``Robot(model, name)``).

    **Velocity limits** (:attr:`velocity_limit`, rad/s or m/s per joint, ``inf`` where unknown;
    a run config's default rate caps) come from the compiled model, first found wins:

    1. a custom numeric ``velocity_limit:<joint>`` with one positive number — MJCF
       ``<custom><numeric name="velocity_limit:joint1" data="2.175"/></custom>``; :func:`load_robot`
       writes these for a URDF's ``<limit velocity="...">`` and a DH file's ``velocity_limit``;
    2. the ``ctrlrange`` of a ``<velocity>`` actuator on that joint (``ctrllimited``, lower < 0 <
       upper): the smaller magnitude of the two ends.
    """

    model: mujoco.MjModel
    name: str
    source: Path | None = None
    ee_frame: str | None = None
    #: add each joint's motor armature (``dof_armature``) to M_ii, so a_i is the acceleration of a
    #: joint whose rotor still turns with it; off by default, as in the paper
    armature: bool = False
    #: ``"floating"`` (the model has a free joint: the floating base) or ``"fixed"``; None: read
    #: from the model. A Robot is made from a compiled model, so this only checks it:
    #: :func:`load_robot` adds or welds the free joint.
    base: str | None = None
    data: mujoco.MjData = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = self.model
        if m.njnt == 0:
            raise RobotError(f"robot '{self.name}' has no joints")
        free = [j for j in range(m.njnt) if int(m.jnt_type[j]) == _FREE]
        if len(free) > 1:
            raise RobotError(
                f"robot '{self.name}' has {len(free)} free joints "
                f"({', '.join(_joint_label(m, j) for j in free)}); a robot has at most one floating base "
                "(other free bodies belong to a scene, not to the robot)"
            )
        for j in free:
            if int(m.body_parentid[m.jnt_bodyid[j]]) != 0:  # MuJoCo refuses this too; kept for clarity
                raise RobotError(f"robot '{self.name}': the free {_joint_label(m, j)} is not on a child of the world")
        kind = "floating" if free else "fixed"
        if self.base is None:
            self.base = kind
        elif self.base not in BASES:
            raise InputError(f"base must be one of {', '.join(BASES)}, got {self.base!r}")
        elif self.base != kind:
            raise RobotError(
                f"robot '{self.name}': base={self.base!r} but the model "
                + ("has a free joint (a floating base)" if free else "has no free joint (a fixed base)")
                + "; load_robot(path, base=...) adds or welds the free joint"
            )
        if m.neq:
            raise RobotError(
                f"robot '{self.name}': equality constraints couple joints, and the measures assume each joint "
                f"can fail alone; remove the <equality> element(s): {', '.join(_equality_label(m, e) for e in range(m.neq))}"
            )
        if m.ntendon:
            tendons = [_name(m, mujoco.mjtObj.mjOBJ_TENDON, t) or f"#{t}" for t in range(m.ntendon)]
            warnings.warn(
                f"robot '{self.name}' has {m.ntendon} tendon(s) ({', '.join(tendons)}); ftqp's measures ignore "
                "them (each joint is taken to fail alone, without the tendons' coupling)",
                stacklevel=3,
            )
        jt = [int(t) for t in m.jnt_type]
        #: MuJoCo joint ids of the hinge and slide joints (the measurable ones), in model order
        self.joint_ids = np.array([j for j in range(m.njnt) if jt[j] in (_HINGE, _SLIDE)], dtype=np.int64)
        if self.joint_ids.size == 0:
            raise RobotError(f"robot '{self.name}' has no hinge or slide joint")
        ids = self.joint_ids
        self.data = mujoco.MjData(m)
        n = int(ids.size)
        #: number of position coordinates (len(q), MuJoCo's qpos layout) and of velocity coordinates
        self.nq = int(m.nq)
        self.nv = int(m.nv)
        #: the hinge and slide joints: what the measures, rate caps and joint tasks speak of
        self.joint_names = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, int(j)) or f"joint{int(j)}" for j in ids]
        #: joint i's position in q (qpos address) and in v (dof address)
        self.joint_qpos = np.array([m.jnt_qposadr[j] for j in ids], dtype=np.int64)
        self.joint_dof = np.array([m.jnt_dofadr[j] for j in ids], dtype=np.int64)
        self.qpos_names, self.dof_names = _coordinate_names(m)
        #: the free joint's qpos and dof addresses (None on a fixed base)
        self.base_qpos = int(m.jnt_qposadr[free[0]]) if free else None
        self.base_dof = int(m.jnt_dofadr[free[0]]) if free else None
        #: (qpos address, joint name) of every quaternion in q (free and ball joints)
        self._quats = [
            (int(m.jnt_qposadr[j]) + (3 if jt[j] == _FREE else 0), _joint_label(m, j))
            for j in range(m.njnt)
            if jt[j] in (_FREE, _BALL)
        ]
        self.jtype = np.array([HINGE if jt[j] == _HINGE else SLIDE for j in ids], dtype=np.int64)
        self.jbody = np.array([m.jnt_bodyid[j] for j in ids], dtype=np.int64)
        nb = m.nbody
        parent = np.array(m.body_parentid, dtype=np.int64)
        # in_subtree[b, c]: body c is b or a descendant of b
        in_subtree = np.zeros((nb, nb), dtype=bool)
        for c in range(nb):
            b = c
            while True:
                in_subtree[b, c] = True
                if b == 0:
                    break
                b = parent[b]
        # Bodies moved by each joint, as a CSR list. A body matters if it has mass (s_i (10), J_i (26))
        # or rotational inertia (J_i (26)): a massless body with inertia (e.g. a welded rotor, or a
        # link whose mass was lumped elsewhere) adds to M_ii and to ∂M_ii/∂q_j though not to g_i.
        inertial = (np.asarray(m.body_mass) > 0) | np.any(np.asarray(m.body_inertia) > 0, axis=1)
        lists = [np.flatnonzero(in_subtree[self.jbody[i]] & inertial) for i in range(n)]
        self.sub_ptr = np.zeros(n + 1, dtype=np.int64)
        self.sub_ptr[1:] = np.cumsum([len(x) for x in lists])
        self.sub_idx = np.concatenate(lists).astype(np.int64) if self.sub_ptr[-1] else np.zeros(0, np.int64)
        self.subtree_mass = np.array([m.body_subtreemass[b] for b in self.jbody], dtype=float)
        if np.any(self.subtree_mass <= 0):
            zero = [self.joint_names[i] for i in np.flatnonzero(self.subtree_mass <= 0)]
            raise RobotError(f"robot '{self.name}': joints {zero} move no mass; the measures are undefined")
        self.body_mass = np.array(m.body_mass, dtype=float)
        self.body_inertia = np.array(m.body_inertia, dtype=float)
        limited = np.array([m.jnt_limited[j] for j in ids], dtype=bool)
        rng = np.array([m.jnt_range[j] for j in ids], dtype=float).reshape(n, 2)
        #: position limits of the hinge/slide joints (length n; -inf/inf where unlimited)
        self.lower = np.where(limited, rng[:, 0], -np.inf)
        self.upper = np.where(limited, rng[:, 1], np.inf)
        #: the same per velocity coordinate (length nv): free and ball dofs are never given one (±inf)
        self.dof_lower = np.full(self.nv, -np.inf)
        self.dof_upper = np.full(self.nv, np.inf)
        self.dof_lower[self.joint_dof] = self.lower
        self.dof_upper[self.joint_dof] = self.upper
        #: joint velocity limits (rad/s, m/s), inf where the model gives none (see the class text)
        self.velocity_limit = model_velocity_limits(m, self.joint_names, self.name, ids)
        #: the same per velocity coordinate (length nv; inf on free and ball dofs)
        self.dof_velocity_limit = np.full(self.nv, np.inf)
        self.dof_velocity_limit[self.joint_dof] = self.velocity_limit
        self.gravity = np.array(m.opt.gravity, dtype=float)
        # Views into MjData (stable buffers): read after mj_kinematics, never re-fetched per call.
        self._qpos = self.data.qpos
        self._xaxis = self.data.xaxis
        self._xanchor = self.data.xanchor
        self._xipos = self.data.xipos
        self._ximat = self.data.ximat
        if self.ee_frame is None:
            self.ee_frame = _default_frame(m)

    def default_frame(self) -> str:
        """The end-effector frame used when a task names none (:attr:`ee_frame`: given, else a site
        called ee, end_effector, attachment_site or tcp, else the only leaf body), or an
        :class:`InvalidFrame` listing the candidates (sites and leaf bodies) when the tree has
        several leaves and none of these names."""
        if self.ee_frame is not None:
            return self.ee_frame
        cands = _frame_candidates(self.model)
        raise InvalidFrame(
            f"robot '{self.name}' has several leaves and no site named ee, end_effector, attachment_site or tcp: "
            f"name the end-effector frame (a task's frame:, or ee_frame=); candidates: "
            f"{', '.join(cands) if cands else '(no named sites or leaf bodies)'}"
        )

    def __reduce__(self):
        # Rebuild from the constructor arguments: the MjData, the views into it (_qpos, _xaxis, …)
        # and the cached kernel workspace (raw buffer addresses) must not be copied.
        return (type(self), (self.model, self.name, self.source, self.ee_frame, self.armature, self.base))

    # -- frames -----------------------------------------------------------------------------------
    def frame_names(self) -> list[str]:
        """Names of every site and body (sites first), the frames a task may name."""
        m = self.model
        sites = [_name(m, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(m.nsite)]
        bodies = [_name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, m.nbody)]
        return [n for n in sites + bodies if n]

    def frame(self, name: str) -> tuple[mujoco.mjtObj, int]:
        """(object type, id) of a site or body called `name`; sites win over bodies."""
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid >= 0:
            return mujoco.mjtObj.mjOBJ_SITE, sid
        bid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid >= 0:
            return mujoco.mjtObj.mjOBJ_BODY, bid
        raise InvalidFrame(
            f"robot '{self.name}' has no site or body named '{name}'; valid frames: {', '.join(self.frame_names())}"
        )

    # -- configurations ---------------------------------------------------------------------------
    def check_q(self, q: np.ndarray | list[float], what: str = "q") -> np.ndarray:
        """``q`` as a float array of length :attr:`nq` (MuJoCo's qpos layout, :attr:`qpos_names`)
        with finite entries and unit quaternions (free and ball joints: |‖quat‖ − 1| ≤
        :data:`QUAT_TOL`, as left by :meth:`integrate`), or an :class:`InputError`."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            names = self.qpos_names if len(self.qpos_names) <= 12 else [*self.qpos_names[:12], "..."]
            raise InputError(f"{what} must have nq = {self.nq} entries ({', '.join(names)}), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = [self.qpos_names[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise InputError(f"{what} has non-finite entries for {bad}")
        for adr, label in self._quats:
            norm = float(np.linalg.norm(arr[adr : adr + 4]))
            if abs(norm - 1.0) > QUAT_TOL:
                raise InputError(
                    f"{what}: the quaternion of the {label} ({', '.join(self.qpos_names[adr : adr + 4])}) has norm "
                    f"{norm:.9g}; it must be a unit quaternion (|norm - 1| <= {QUAT_TOL:g}); normalise it, "
                    "or move q with robot.integrate"
                )
        return arr

    def integrate(self, q, v, dt: float = 1.0, out: np.ndarray | None = None) -> np.ndarray:
        """The configuration reached from ``q`` (length nq) moving with velocity ``v`` (length nv,
        :attr:`dof_names`) for time ``dt`` (MuJoCo's ``mj_integratePos``: quaternions move on the
        sphere and stay unit). ``out`` (length nq, may be ``q`` itself) avoids allocating."""
        va = np.asarray(v, dtype=float)
        if va.shape != (self.nv,):
            raise InputError(f"v must have nv = {self.nv} entries, got shape {va.shape}")
        if out is None:
            out = np.array(q, dtype=float)
            if out.shape != (self.nq,):
                raise InputError(f"q must have nq = {self.nq} entries, got shape {out.shape}")
        elif out is not q:
            out[:] = q
        if out.dtype != np.float64 or out.shape != (self.nq,) or not out.flags.c_contiguous:
            raise InputError(f"out must be a C-contiguous float array of length nq = {self.nq}")
        mujoco.mj_integratePos(self.model, out, np.ascontiguousarray(va), float(dt))
        return out

    def difference(self, q1, q2, out: np.ndarray | None = None) -> np.ndarray:
        """The velocity v (length nv) with ``integrate(q1, v, 1) = q2`` (MuJoCo's
        ``mj_differentiatePos``; a rotation's difference is in the body frame of ``q1``)."""
        a = np.ascontiguousarray(q1, dtype=float)
        b = np.ascontiguousarray(q2, dtype=float)
        if a.shape != (self.nq,) or b.shape != (self.nq,):
            raise InputError(f"q1 and q2 must have nq = {self.nq} entries, got shapes {a.shape} and {b.shape}")
        if out is None:
            out = np.zeros(self.nv)
        mujoco.mj_differentiatePos(self.model, out, 1.0, a, b)
        return out

    def keyframe_names(self) -> list[str]:
        """Names of the model's keyframes (MJCF ``<keyframe><key name=...>``)."""
        return [_name(self.model, mujoco.mjtObj.mjOBJ_KEY, k) for k in range(self.model.nkey)]

    def keyframe(self, name: str) -> np.ndarray:
        """The configuration (qpos, length nq) of the keyframe called `name`, or an
        :class:`InputError` listing the keyframes."""
        k = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, str(name))
        if k < 0:
            names = [n or "(unnamed)" for n in self.keyframe_names()]
            raise InputError(
                f"robot '{self.name}' has no keyframe named '{name}'; keyframes: "
                f"{', '.join(names) if names else '(none)'}"
            )
        return np.array(self.model.key_qpos[k], dtype=float)

    def neutral(self) -> np.ndarray:
        """The model's reference configuration ``qpos0`` (length nq)."""
        return np.array(self.model.qpos0, dtype=float)

    def joint_ranges(self, default: float = np.pi) -> tuple[np.ndarray, np.ndarray]:
        """Joint ranges with unlimited joints replaced by [-default, default] (for sampling)."""
        lo = np.where(np.isfinite(self.lower), self.lower, -default)
        hi = np.where(np.isfinite(self.upper), self.upper, default)
        return lo, hi


def _name(m: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(m, obj, i) or ""


def _joint_label(m: mujoco.MjModel, j: int) -> str:
    """``joint 'name'`` (or ``joint #j``) ``of body ...``."""
    jname = _name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
    return f"joint {repr(jname) if jname else f'#{j}'} of {_body_label(m, int(m.jnt_bodyid[j]))}"


def _coordinate_names(m: mujoco.MjModel) -> tuple[list[str], list[str]]:
    """One name per position coordinate and one per velocity coordinate: the free joint
    ``floating_base_x, _y, _z, _qw, _qx, _qy, _qz`` / ``floating_base_vx, vy, vz, wx, wy, wz``
    (world-frame position, orientation; velocities as MuJoCo's free-joint dofs), a ball joint
    ``NAME_qw..qz`` / ``NAME_wx..wz``, a hinge or slide joint its name."""
    qn: list[str] = []
    dn: list[str] = []
    for j in range(m.njnt):
        t = int(m.jnt_type[j])
        name = _name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        if t == _FREE:
            qn += [f"{BASE_PREFIX}_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
            dn += [f"{BASE_PREFIX}_{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
        elif t == _BALL:
            qn += [f"{name}_{c}" for c in ("qw", "qx", "qy", "qz")]
            dn += [f"{name}_{c}" for c in ("wx", "wy", "wz")]
        else:
            qn.append(name)
            dn.append(name)
    return qn, dn


def _body_label(m: mujoco.MjModel, b: int) -> str:
    """``body 'name'``, or for an unnamed body its id and its parent."""
    name = _name(m, mujoco.mjtObj.mjOBJ_BODY, b)
    if name:
        return f"body '{name}'"
    parent = int(m.body_parentid[b])
    pname = "world" if parent == 0 else (_name(m, mujoco.mjtObj.mjOBJ_BODY, parent) or f"#{parent}")
    return f"unnamed body #{b} (child of '{pname}')"


def _equality_label(m: mujoco.MjModel, e: int) -> str:
    kind = mujoco.mjtEq(int(m.eq_type[e])).name.removeprefix("mjEQ_").lower()
    name = _name(m, mujoco.mjtObj.mjOBJ_EQUALITY, e)
    objtype = {
        int(mujoco.mjtEq.mjEQ_JOINT): mujoco.mjtObj.mjOBJ_JOINT,
        int(mujoco.mjtEq.mjEQ_TENDON): mujoco.mjtObj.mjOBJ_TENDON,
    }.get(int(m.eq_type[e]), mujoco.mjtObj(int(m.eq_objtype[e])))
    objs = [_name(m, objtype, int(i)) or f"#{int(i)}" for i in (m.eq_obj1id[e], m.eq_obj2id[e]) if int(i) >= 0]
    label = f"{kind} '{name}'" if name else f"{kind} #{e}"
    return label + (f" ({', '.join(objs)})" if objs else "")


def _leaf_bodies(m: mujoco.MjModel) -> list[int]:
    has_child = set(int(p) for p in m.body_parentid[1:])
    return [b for b in range(1, m.nbody) if b not in has_child]


def _frame_candidates(m: mujoco.MjModel) -> list[str]:
    """Named sites and leaf bodies: the frames an end effector can be."""
    sites = [_name(m, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(m.nsite)]
    leaves = [_name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in _leaf_bodies(m)]
    return [n for n in dict.fromkeys(sites + leaves) if n]


def _default_frame(m: mujoco.MjModel) -> str | None:
    """A site called ee, end_effector, attachment_site or tcp; else the only leaf body; else None
    (several leaves: :meth:`Robot.default_frame` then lists the candidates)."""
    names = [_name(m, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(m.nsite)]
    for cand in ("ee", "end_effector", "attachment_site", "tcp"):
        if cand in names:
            return cand
    leaves = _leaf_bodies(m)
    if len(leaves) == 1:
        return _name(m, mujoco.mjtObj.mjOBJ_BODY, leaves[0]) or None
    return None


VELOCITY_LIMIT_PREFIX = "velocity_limit:"


def model_velocity_limits(
    m: mujoco.MjModel, joint_names: list[str], robot: str = "robot", joint_ids=None
) -> np.ndarray:
    """Per-joint velocity limits of a compiled model (inf where none is given): custom numerics
    ``velocity_limit:<joint>``, else the ``ctrlrange`` of a velocity actuator on the joint.
    `joint_ids`: the MuJoCo ids of `joint_names` (default 0, 1, ...)."""
    n = len(joint_names)
    index = {int(j): i for i, j in enumerate(range(n) if joint_ids is None else joint_ids)}
    out = np.full(n, np.inf)
    from_numeric = np.zeros(n, dtype=bool)
    for k in range(m.nnumeric):
        name = _name(m, mujoco.mjtObj.mjOBJ_NUMERIC, k)
        if not name.startswith(VELOCITY_LIMIT_PREFIX):
            continue
        joint = name[len(VELOCITY_LIMIT_PREFIX) :]
        if joint not in joint_names:
            raise RobotError(
                f"robot '{robot}': custom numeric '{name}' names no joint; joints: {', '.join(joint_names)}"
            )
        adr, size = int(m.numeric_adr[k]), int(m.numeric_size[k])
        data = np.array(m.numeric_data[adr : adr + size], dtype=float)
        if size != 1 or not (np.isfinite(data[0]) and data[0] > 0):
            raise RobotError(
                f"robot '{robot}': custom numeric '{name}' must hold one number > 0 (rad/s or m/s), got {data.tolist()}"
            )
        i = joint_names.index(joint)
        out[i] = data[0]
        from_numeric[i] = True
    trn_joint = int(mujoco.mjtTrn.mjTRN_JOINT)
    for a in range(m.nu):
        if int(m.actuator_trntype[a]) != trn_joint or not m.actuator_ctrllimited[a]:
            continue
        gain, bias = m.actuator_gainprm[a], m.actuator_biasprm[a]
        kv = float(gain[0])
        velocity = (
            int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_AFFINE)
            and kv > 0
            and bias[0] == 0.0
            and bias[1] == 0.0
            and bias[2] == -kv
        )
        lo, hi = (float(v) for v in m.actuator_ctrlrange[a])
        j = index.get(int(m.actuator_trnid[a, 0]), -1)
        if velocity and lo < 0.0 < hi and 0 <= j < n and not from_numeric[j]:
            out[j] = min(out[j], -lo, hi)
    return out


def add_velocity_limits(spec: mujoco.MjSpec, limits: dict[str, float]) -> None:
    """Record velocity limits in a model spec as custom numerics ``velocity_limit:<joint>`` (read
    back by :func:`model_velocity_limits`) for the joints the spec has."""
    names = {j.name for j in spec.joints}
    for joint, v in limits.items():
        if joint in names:
            spec.add_numeric(name=f"{VELOCITY_LIMIT_PREFIX}{joint}", data=[float(v)])


BASES = ("fixed", "floating")


class FloatingBase(RobotError):
    """A floating-base URDF loaded without saying ``base``, or a model ``base="floating"`` cannot
    give a free joint."""


def _weld_free(spec: mujoco.MjSpec) -> None:
    """Delete the free joints of the world's children: each such body is then welded to the world
    where it stands (``base="fixed"``)."""
    if not any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in spec.joints):
        return
    if len(spec.keys):
        # keyframes lose the free joints' coordinates (7 positions, 6 velocities each); the
        # spec's joints are in qpos order
        size = {mujoco.mjtJoint.mjJNT_FREE: (7, 6), mujoco.mjtJoint.mjJNT_BALL: (4, 3)}
        qdrop, vdrop, qa, va = [], [], 0, 0
        for j in spec.joints:
            nq, nv = size.get(j.type, (1, 1))
            if j.type == mujoco.mjtJoint.mjJNT_FREE:
                qdrop += range(qa, qa + 7)
                vdrop += range(va, va + 6)
            qa, va = qa + nq, va + nv
        for key in spec.keys:
            if len(key.qpos) == qa:
                key.qpos = np.delete(np.asarray(key.qpos, dtype=float), qdrop)
            if len(key.qvel) == va:
                key.qvel = np.delete(np.asarray(key.qvel, dtype=float), vdrop)
    for j in list(spec.joints):
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            spec.delete(j)


def _add_free(spec: mujoco.MjSpec, path: Path) -> None:
    """``base="floating"``: give the robot's root body a free joint named ``floating_base`` (its
    initial pose is where the body stands), unless a top-level body already has one. The root is
    the world's only child that carries joints; several such children are an error."""
    tops = []
    b = spec.worldbody.first_body()
    while b is not None:
        tops.append(b)
        b = spec.worldbody.next_body(b)
    for b in tops:
        if any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in b.joints):
            return

    def has_joints(body) -> bool:
        if len(body.joints):
            return True
        c = body.first_body()
        while c is not None:
            if has_joints(c):
                return True
            c = body.next_body(c)
        return False

    roots = [b for b in tops if has_joints(b)]
    if len(roots) != 1:
        names = ", ".join(repr(b.name) for b in roots) or "(none)"
        raise FloatingBase(
            f"{path}: base='floating' needs one root body (a child of the world carrying the joints) to put the "
            f"free joint on; found {len(roots)}: {names}"
        )
    root = roots[0]
    if len(root.joints):
        raise FloatingBase(
            f"{path}: base='floating': the root body '{root.name}' has joints of its own; a free joint must be its "
            "body's only joint: add a parent body with a free joint in the model"
        )
    if spec.keys:
        raise FloatingBase(
            f"{path}: base='floating' adds 7 position coordinates, which the model's keyframes do not have; add the "
            'free joint (<freejoint name="floating_base"/>) to the model and its keyframes instead'
        )
    root.add_freejoint(name=BASE_PREFIX)


def load_robot(
    path: str | Path,
    *,
    ee_frame: str | None = None,
    armature: bool = False,
    compiler: Mapping[str, Any] | None = None,
    base: str | None = None,
) -> Robot:
    """Load a robot from a DH YAML (``.yaml``/``.yml``), MJCF (``.xml``) or URDF (``.urdf``) file,
    the name of a shipped robot (``"planar3"``, ``"k1207i"``, ``"panda"``; a path that exists wins),
    or ``"example-robot-data:<name>"`` for a URDF of the optional example-robot-data package.

    Gravity is whatever the model says (DH: its ``gravity`` key; MJCF: ``<option gravity>``;
    URDF: MuJoCo's default, −z). Joint velocity limits (:attr:`Robot.velocity_limit`, the default
    rate caps of a run): DH ``velocity_limit`` per joint; URDF ``<limit velocity>``; MJCF a custom
    numeric ``velocity_limit:<joint>`` or a ``<velocity>`` actuator's ``ctrlrange`` (see :class:`Robot`). ``armature=True`` adds motor armature to M_ii (and so to the
    acceleration measure); the default leaves it out, as the paper does.

    URDF only: ``compiler`` sets MuJoCo ``<compiler>`` options (:data:`ftqp.model.urdf.URDF_COMPILER_OPTIONS`,
    e.g. ``{"balanceinertia": True, "boundmass": 1e-4, "boundinertia": 1e-6}``); an inertia
    MuJoCo refuses gives an error naming the option that fixes it. A URDF ``<mimic>`` joint
    (MuJoCo makes it an equality) is welded at its zero position, with a warning: it is neither
    commanded nor measured. Any other equality constraint is refused; tendons give a warning.

    ``base``: ``"floating"`` gives the root body a free joint named ``floating_base`` (URDF: the
    root link; MJCF or DH: the world's only child carrying joints) unless the model has one;
    ``"fixed"`` welds the root to the world (an MJCF free joint of a top-level body is deleted,
    the body welded where it stands); ``None`` (default) takes the model as it is (an MJCF free
    joint is a floating base), except for a URDF that describes a floating-base robot (see
    :func:`urdf_base`; MuJoCo's import would attach it to the world): that needs ``base`` said.

    The Robot is not thread-safe (one ``MjData`` and workspace): use one Robot per thread;
    ``copy.deepcopy(robot)`` gives an independent one. Mass properties and gravity are read
    here: after editing the model, load or construct a new Robot.
    """
    from ftqp.model.dh import load_dh

    if isinstance(path, str) and path.startswith(ERD_PREFIX):
        return load_robot(
            example_robot_data_urdf(path[len(ERD_PREFIX) :]),
            ee_frame=ee_frame,
            armature=armature,
            compiler=compiler,
            base=base,
        )
    path = Path(resolve_robot(path))  # a file, or a shipped robot's name ("planar3", "k1207i", "panda")
    if base not in (None, *BASES):
        raise InputError(f"base must be one of {', '.join(BASES)} (or None), got {base!r}")
    suffix = path.suffix.lower()
    if compiler and suffix != ".urdf":
        raise ConfigError(
            "compiler options apply to URDF files only (an MJCF file sets its own <compiler>; a DH file has none)",
            file=path,
            field="compiler",
        )
    try:
        opts = urdf_compiler(compiler)
    except CompilerOptionError as exc:
        raise ConfigError(str(exc), file=path, field=f"compiler.{exc.key}" if exc.key else "compiler") from None
    try:
        if suffix in (".yaml", ".yml"):
            dh, spec = load_dh(path)
            if base == "floating":
                _add_free(spec, path)
            model = spec.compile()
            return Robot(
                model=model, name=dh.name, source=path, ee_frame=ee_frame or "ee", armature=armature, base=base
            )
        spec = _file_spec(path, suffix, opts, base)
        model = spec.compile()
    except ET.ParseError as exc:
        raise ConfigError(f"not valid XML: {exc}", file=path) from None
    except ValueError as exc:  # MuJoCo compile / parse errors
        if isinstance(exc, FtqpError):
            raise
        raise ConfigError(_mujoco_error(exc, suffix == ".urdf"), file=path) from None
    name = spec.modelname if spec.modelname not in ("", "MuJoCo Model") else path.stem  # MuJoCo's default name
    robot = Robot(model=model, name=name, source=path, ee_frame=ee_frame, armature=armature, base=base)
    # how it was loaded (weights on a floating base load it again with base="fixed")
    robot.__dict__["_load"] = (path, {"ee_frame": ee_frame, "armature": armature, "compiler": compiler})
    robot.__dict__["_load_base"] = base
    return robot


def _file_spec(path: Path, suffix: str, opts: Mapping[str, str], base: str | None) -> mujoco.MjSpec:
    """The MjSpec of an MJCF or URDF file as :func:`load_robot` compiles it (meshes stripped from
    a URDF, mimic joints welded, velocity limits written, the base added or welded)."""
    from ftqp.schema import read_text

    if suffix == ".xml":
        read_text(path, "MJCF robot")
        spec = mujoco.MjSpec.from_file(str(path))
    elif suffix == ".urdf":
        root = ET.fromstring(read_text(path, "URDF robot"))
        kind, why = urdf_base(root)
        if kind == "floating" and base is None:
            raise FloatingBase(
                f"{path}: this URDF describes a floating-base robot ({why}), and MuJoCo's URDF import "
                'attaches its root to the world: say which you mean, load_robot(path, base="floating") '
                '(a free joint at the root) or base="fixed" (the root welded to the world); in a run config '
                "robot: {path: ..., base: floating | fixed}; on the command line --base floating or --base fixed"
            )
        spec = mujoco.MjSpec.from_string(_urdf_text(root, opts))
        _weld_mimic(spec, path)
        add_velocity_limits(spec, urdf_velocity_limits(root))
    else:
        raise ConfigError(
            f"unknown robot file type '{suffix}'; allowed: .yaml/.yml (DH), .xml (MJCF), .urdf", file=path
        )
    if base == "fixed":
        _weld_free(spec)
    elif base == "floating":
        _add_free(spec, path)
    return spec


def robot_spec(robot: Robot) -> mujoco.MjSpec:
    """A fresh MjSpec of a robot loaded from a file by :func:`load_robot` (to edit it, e.g. a
    plant's floor and contact geometry, and compile it again); an :class:`InputError` for a robot
    made from a compiled model only."""
    from ftqp.model.dh import load_dh

    load = robot.__dict__.get("_load")
    if load is not None:
        path, kw = load
        return _file_spec(
            Path(path), Path(path).suffix.lower(), urdf_compiler(kw.get("compiler")), robot.__dict__.get("_load_base")
        )
    src = robot.source
    if src is not None and Path(src).suffix.lower() in (".yaml", ".yml"):
        _, spec = load_dh(Path(src))
        if robot.base == "floating":
            _add_free(spec, Path(src))
        return spec
    raise InputError(
        f"robot '{robot.name}' was not loaded from a file (ftqp.load_robot): give its mujoco.MjSpec instead"
    )


def robot_from_xml(xml: str, name: str = "robot", ee_frame: str | None = None) -> Robot:
    """A robot from an MJCF string (tests and examples)."""
    return Robot(model=mujoco.MjModel.from_xml_string(xml), name=name, ee_frame=ee_frame)
