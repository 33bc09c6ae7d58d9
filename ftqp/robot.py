"""Robots: one representation (a MuJoCo model) loaded from DH YAML, MJCF or URDF.

A :class:`Robot` holds the compiled ``mujoco.MjModel``, one ``mujoco.MjData`` used as a scratch
workspace, and the per-robot index arrays the measures need (joint types, the tree relation
between joints, the bodies each joint moves). Everything here is computed once per robot.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from ftqp.errors import ConfigError, FtqpError, InputError, InvalidFrame, RobotError
from ftqp.shipped import resolve_robot

HINGE = 0
SLIDE = 1

# rel[i, j] of :attr:`Robot.rel`
NONE = 0  #: j and i on different branches: every partial derivative is zero
INBOARD = 1  #: j ⪯ i: j is i or lies on the path from the root to i
OUTBOARD = 2  #: j ≻ i: j is in the subtree moved by i


@dataclass(eq=False)
class Robot:
    """A robot arm of hinge and slide joints; ``q`` is ordered as :attr:`joint_names`.

    **Not thread-safe.** A Robot owns one ``MjData`` and one kernel workspace that every call on
    it (:func:`ftqp.jointwise`, a :class:`ftqp.kinematics.FrameTask`, a controller) writes
    into, so two threads using one Robot — or two controllers built on it — get each other's
    results. Use one Robot per thread; ``copy.deepcopy(robot)`` gives an independent one.

    **Copies and pickles** are rebuilt from the constructor arguments (model, name, source,
    ee_frame, armature): a copy has its own ``MjData``, views and caches, none of the
    original's state (``copy.copy`` shares the ``MjModel``, ``copy.deepcopy`` copies it).

    **The model is read at construction.** Masses, inertias, gravity, joint limits and the
    tree are copied into the Robot (and its workspace) when it is made; editing
    ``robot.model`` afterwards is not seen. Load or construct a new Robot after editing the
    model (e.g. ``Robot(model, name)``).
    """

    model: mujoco.MjModel
    name: str
    source: Path | None = None
    ee_frame: str | None = None
    #: add each joint's motor armature (``dof_armature``) to M_ii, so a_i is the acceleration of a
    #: joint whose rotor still turns with it; off by default, as in the paper
    armature: bool = False
    data: mujoco.MjData = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = self.model
        if m.njnt == 0:
            raise RobotError(f"robot '{self.name}' has no joints")
        bad = [
            (_name(m, mujoco.mjtObj.mjOBJ_JOINT, j), int(m.jnt_type[j]))
            for j in range(m.njnt)
            if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        ]
        if bad:
            kinds = {int(mujoco.mjtJoint.mjJNT_FREE): "free", int(mujoco.mjtJoint.mjJNT_BALL): "ball"}
            names = ", ".join(f"{n} ({kinds.get(t, t)})" for n, t in bad)
            raise RobotError(
                f"robot '{self.name}': only hinge (revolute) and slide (prismatic) joints are supported; found {names}"
            )
        self.data = mujoco.MjData(m)
        n = m.njnt
        self.nq = n
        self.joint_names = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(n)]
        self.jtype = np.array(
            [HINGE if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE) else SLIDE for j in range(n)],
            dtype=np.int64,
        )
        self.jbody = np.array(m.jnt_bodyid, dtype=np.int64)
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
        self.rel = np.zeros((n, n), dtype=np.int64)
        for i in range(n):
            bi = self.jbody[i]
            for j in range(n):
                bj = self.jbody[j]
                if bi == bj:
                    # joints of one body act in their listed order: earlier ones are inboard
                    self.rel[i, j] = INBOARD if j <= i else OUTBOARD
                elif in_subtree[bj, bi]:
                    self.rel[i, j] = INBOARD
                elif in_subtree[bi, bj]:
                    self.rel[i, j] = OUTBOARD
        # Bodies moved by each joint, as a CSR list (only bodies with mass matter).
        lists = [np.flatnonzero(in_subtree[self.jbody[i]] & (m.body_mass > 0)) for i in range(n)]
        self.sub_ptr = np.zeros(n + 1, dtype=np.int64)
        self.sub_ptr[1:] = np.cumsum([len(x) for x in lists])
        self.sub_idx = np.concatenate(lists).astype(np.int64) if self.sub_ptr[-1] else np.zeros(0, np.int64)
        self.subtree_mass = np.array([m.body_subtreemass[b] for b in self.jbody], dtype=float)
        if np.any(self.subtree_mass <= 0):
            zero = [self.joint_names[i] for i in np.flatnonzero(self.subtree_mass <= 0)]
            raise RobotError(f"robot '{self.name}': joints {zero} move no mass; the measures are undefined")
        self.body_mass = np.array(m.body_mass, dtype=float)
        self.body_inertia = np.array(m.body_inertia, dtype=float)
        limited = np.array(m.jnt_limited, dtype=bool)
        rng = np.array(m.jnt_range, dtype=float)
        self.lower = np.where(limited, rng[:, 0], -np.inf)
        self.upper = np.where(limited, rng[:, 1], np.inf)
        self.gravity = np.array(m.opt.gravity, dtype=float)
        # Views into MjData (stable buffers): read after mj_kinematics, never re-fetched per call.
        self._qpos = self.data.qpos
        self._xaxis = self.data.xaxis
        self._xanchor = self.data.xanchor
        self._xipos = self.data.xipos
        self._ximat = self.data.ximat
        if self.ee_frame is None:
            self.ee_frame = _default_frame(m)

    def __reduce__(self):
        # Rebuild from the constructor arguments: the MjData, the views into it (_qpos, _xaxis, …)
        # and the cached kernel workspace (raw buffer addresses) must not be copied.
        return (type(self), (self.model, self.name, self.source, self.ee_frame, self.armature))

    # -- frames -----------------------------------------------------------------------------------
    def frame_names(self) -> list[str]:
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
        """``q`` as a float array of length nq with finite entries, or an :class:`InputError`."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InputError(
                f"{what} must have {self.nq} entries (joints {', '.join(self.joint_names)}), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise InputError(f"{what} has non-finite entries for joints {bad}")
        return arr

    def joint_ranges(self, default: float = np.pi) -> tuple[np.ndarray, np.ndarray]:
        """Joint ranges with unlimited joints replaced by [-default, default] (for sampling)."""
        lo = np.where(np.isfinite(self.lower), self.lower, -default)
        hi = np.where(np.isfinite(self.upper), self.upper, default)
        return lo, hi


def _name(m: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(m, obj, i) or ""


def _default_frame(m: mujoco.MjModel) -> str | None:
    names = [_name(m, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(m.nsite)]
    for cand in ("ee", "end_effector", "attachment_site", "tcp"):
        if cand in names:
            return cand
    if m.nbody > 1:
        return _name(m, mujoco.mjtObj.mjOBJ_BODY, m.nbody - 1) or None
    return None


def _strip_urdf_meshes(text: str) -> str:
    """URDF text without <visual>/<collision> (meshes are not needed for the measures)."""
    root = ET.fromstring(text)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in list(link.findall(tag)):
                link.remove(el)
    # Keep MuJoCo from merging or altering what the URDF says.
    mj = root.find("mujoco")
    if mj is None:
        mj = ET.SubElement(root, "mujoco")
    comp = mj.find("compiler")
    if comp is None:
        comp = ET.SubElement(mj, "compiler")
    comp.set("discardvisual", "true")
    comp.set("balanceinertia", "false")
    return ET.tostring(root, encoding="unicode")


def load_robot(path: str | Path, *, ee_frame: str | None = None, armature: bool = False) -> Robot:
    """Load a robot from a DH YAML (``.yaml``/``.yml``), MJCF (``.xml``) or URDF (``.urdf``) file,
    the name of a shipped robot (``"planar3"``, ``"k1207i"``, ``"panda"``; a path that exists wins),
    or ``"example-robot-data:<name>"`` for a URDF of the optional example-robot-data package.

    Gravity is whatever the model says (DH: its ``gravity`` key; MJCF: ``<option gravity>``;
    URDF: MuJoCo's default, −z). ``armature=True`` adds motor armature to M_ii (and so to the
    acceleration measure); the default leaves it out, as the paper does.

    The Robot is not thread-safe (one ``MjData`` and workspace): use one Robot per thread;
    ``copy.deepcopy(robot)`` gives an independent one. Mass properties and gravity are read
    here: after editing the model, load or construct a new Robot.
    """
    from ftqp.dh import load_dh

    if isinstance(path, str) and path.startswith(ERD_PREFIX):
        return load_robot(example_robot_data_urdf(path[len(ERD_PREFIX) :]), ee_frame=ee_frame, armature=armature)
    path = Path(resolve_robot(path))  # a file, or a shipped robot's name ("planar3", "k1207i", "panda")
    suffix = path.suffix.lower()
    try:
        if suffix in (".yaml", ".yml"):
            dh, spec = load_dh(path)
            model = spec.compile()
            return Robot(model=model, name=dh.name, source=path, ee_frame=ee_frame or "ee", armature=armature)
        if suffix == ".xml":
            spec = mujoco.MjSpec.from_file(str(path))
        elif suffix == ".urdf":
            spec = mujoco.MjSpec.from_string(_strip_urdf_meshes(path.read_text()))
        else:
            raise ConfigError(
                f"unknown robot file type '{suffix}'; allowed: .yaml/.yml (DH), .xml (MJCF), .urdf", file=path
            )
        model = spec.compile()
    except ET.ParseError as exc:
        raise ConfigError(f"not valid XML: {exc}", file=path) from None
    except ValueError as exc:  # MuJoCo compile / parse errors
        if isinstance(exc, FtqpError):
            raise
        raise ConfigError(f"MuJoCo cannot load this model: {exc}", file=path) from None
    name = spec.modelname or path.stem
    return Robot(model=model, name=name, source=path, ee_frame=ee_frame, armature=armature)


ERD_PREFIX = "example-robot-data:"


def example_robot_data_urdf(name: str) -> Path:
    """The URDF ``<name>.urdf`` shipped by the optional package example-robot-data (``pip install
    'ftqp[robots]'``), e.g. ``panda`` or ``ur5_robot``; ``load_robot("example-robot-data:panda")``."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ConfigError(
            f"robot '{ERD_PREFIX}{name}' needs the optional package example-robot-data: pip install 'ftqp[robots]'"
        ) from None
    urdfs = [f for f in dist.files or [] if f.name.endswith(".urdf") and "/robots/" in f"/{f}"]
    hits = [f for f in urdfs if f.name == f"{name}.urdf"]
    if not hits:
        names = sorted({f.name[: -len(".urdf")] for f in urdfs})
        raise ConfigError(f"example-robot-data has no robot '{name}'; available: {', '.join(names)}")
    return Path(dist.locate_file(hits[0]))


def robot_from_xml(xml: str, name: str = "robot", ee_frame: str | None = None) -> Robot:
    """A robot from an MJCF string (tests and examples)."""
    return Robot(model=mujoco.MjModel.from_xml_string(xml), name=name, ee_frame=ee_frame)
