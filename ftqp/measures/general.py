"""Jointwise measures on any kinematic tree: floating bases, ball, hinge and slide joints (nq ≠ nv).

:func:`jointwise_general` gives the measures of English & Maciejewski for a set of hinge and
slide joints of a MuJoCo model (default: all of them), each with its Jacobian of shape (m, nv):

* torque ``g`` (8, 12), diagonal inertia ``mii`` (25, 28), acceleration ``a = −g/mii`` (22)
  and swing angle ``swing`` (38, 39), as in :mod:`ftqp.measures.jointwise`;
* column k of every Jacobian is the derivative along velocity coordinate k,
  d/dε X(mj_integratePos(q, ε e_k)) at ε = 0, so a floating base's rotation columns are
  non-zero (gravity turns relative to the arm) and its translation columns are zero.

The derivation (every dof as a world twist acting on its body's subtree) is
``docs/math.md`` § "General dofs"; the kernel is :mod:`ftqp.measures.general_kernels`. At rest, ``g`` is
MuJoCo's ``qfrc_bias`` at the measured dofs and ``mii`` the diagonal of ``qM`` (without
``dof_armature`` unless ``armature=True``).

:func:`check_contacts` refuses measured joints that carry a contact's load through their
outboard side (the paper's "others held" model does not apply there).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from ftqp import mjc
from ftqp.errors import InputError, RobotError
from ftqp.measures import general_kernels as gk
from ftqp.measures.kinds import measure_kind

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_TYPE_NAMES = {_HINGE: "hinge", _SLIDE: "slide", _BALL: "ball", _FREE: "free"}

_FIELDS = ("g", "dg", "mii", "dmii", "a", "da", "swing", "dswing")


def _name(m: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(m, obj, i) or ""


class GeneralJointwise:
    """Measures of m joints at one configuration: ``g, mii, a, swing`` (m) and ``dg, dmii, da,
    dswing`` (m × nv), all views of one flat block ``[g, mii, a, swing, dg, dmii, da, dswing]``."""

    __slots__ = ("a", "block", "da", "dg", "dmii", "dswing", "g", "mii", "nv", "swing")

    def __init__(self, block: np.ndarray, m: int, nv: int):
        mn = m * nv
        self.block = block
        self.nv = nv
        self.g = block[0:m]
        self.mii = block[m : 2 * m]
        self.a = block[2 * m : 3 * m]
        self.swing = block[3 * m : 4 * m]
        b = 4 * m
        self.dg = block[b : b + mn].reshape(m, nv)
        self.dmii = block[b + mn : b + 2 * mn].reshape(m, nv)
        self.da = block[b + 2 * mn : b + 3 * mn].reshape(m, nv)
        self.dswing = block[b + 3 * mn : b + 4 * mn].reshape(m, nv)

    @classmethod
    def empty(cls, m: int, nv: int) -> GeneralJointwise:
        """A zeroed result for m joints and nv velocity dofs, to pass as ``out=``."""
        return cls(np.zeros(4 * m + 4 * m * nv), m, nv)

    def copy(self) -> GeneralJointwise:
        """An independent copy (its own buffer)."""
        return type(self)(self.block.copy(), self.g.shape[0], self.nv)

    def __reduce__(self):
        # copies and pickles rebuild the views on the copied block: copied slot by slot, each
        # view would become an array of its own, and the kernel, which writes the block, would
        # leave the copy's g, a, ... at the values they had when it was made
        return (type(self), (self.block, self.g.shape[0], self.nv))

    def measure(self, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """(k, Dk) for ``torque``, ``acceleration`` or ``swing``."""
        spec = measure_kind(kind, InputError)
        return getattr(self, spec.value), getattr(self, spec.jacobian)

    def as_dict(self) -> dict[str, list]:
        """Every measure and Jacobian as nested lists (JSON)."""
        return {k: getattr(self, k).tolist() for k in _FIELDS}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(m={self.g.shape[0]}, nv={self.nv}, g={self.g}, a={self.a}, swing={self.swing})"


class GeneralModel:
    """A MuJoCo model of any tree (free, ball, hinge, slide joints) prepared for the measures of
    the hinge and slide joints named in `joints` (names or joint ids; default all of them).

    Everything but the kinematics is computed here, once: dof kinds and world-axis sources, the
    inboard (rotational) and outboard dof lists of every measured joint, and the address table
    of the kernel. Owns one ``MjData``: **not thread-safe** (one model per thread). The model is
    read at construction; build a new GeneralModel after editing it.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        joints: Sequence[str | int] | None = None,
        *,
        armature: bool = False,
        data: mujoco.MjData | None = None,
    ):
        m = model
        self.model = m
        #: the MjData the kinematics are computed in: its own, or `data` (an ftqp.Robot's, so one
        #: compiled call leaves the robot's kinematics at q for its frame Jacobians)
        self.data = mujoco.MjData(m) if data is None else data
        self.nq, self.nv, self.armature = int(m.nq), int(m.nv), bool(armature)
        jtype = np.array(m.jnt_type, dtype=int)
        self.joint_names = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        measurable = [j for j in range(m.njnt) if jtype[j] in (_HINGE, _SLIDE)]
        if joints is None:
            ids = measurable
        else:
            ids = [self._joint_id(j) for j in joints]
            bad = [
                f"{self.joint_names[j] or f'joint #{j}'} is {_TYPE_NAMES[jtype[j]]}"
                for j in ids
                if jtype[j] not in (_HINGE, _SLIDE)
            ]
            if bad:
                raise InputError(f"only hinge and slide joints can be measured; {', '.join(bad)}")
            if len(set(ids)) != len(ids):
                raise InputError(f"joints named twice: {list(joints)}")
        if not ids:
            raise RobotError("the model has no hinge or slide joint to measure")
        self.joints = np.array(ids, dtype=np.int64)
        self.names = [self.joint_names[j] or f"joint{j}" for j in ids]
        self.dofs = np.array([m.jnt_dofadr[j] for j in ids], dtype=np.int64)
        nb = m.nbody
        parent = np.array(m.body_parentid, dtype=np.int64)
        if np.any(parent[1:] >= np.arange(1, nb)):
            raise RobotError("internal: MuJoCo bodies are expected in tree order (parent id < child id)")
        submass = np.array(m.body_subtreemass, dtype=float)
        zero = [self.names[i] for i, j in enumerate(ids) if submass[m.jnt_bodyid[j]] <= 0]
        if zero:
            raise RobotError(f"joints {zero} move no mass; the measures are undefined")
        # -- dofs: kind, joint, body, axis index --------------------------------------------------
        nv = m.nv
        dkind = np.zeros(nv, dtype=np.int64)
        djnt = np.array(m.dof_jntid, dtype=np.int64)
        dbody = np.array(m.dof_bodyid, dtype=np.int64)
        dax = np.zeros(nv, dtype=np.int64)
        for j in range(m.njnt):
            adr = m.jnt_dofadr[j]
            t = jtype[j]
            if t == _HINGE:
                dkind[adr] = gk.K_HINGE
            elif t == _SLIDE:
                dkind[adr] = gk.K_SLIDE
            elif t == _BALL:
                dkind[adr : adr + 3] = gk.K_BALL
                dax[adr : adr + 3] = range(3)
            else:
                dkind[adr : adr + 3] = gk.K_FREE_T
                dkind[adr + 3 : adr + 6] = gk.K_FREE_R
                dax[adr : adr + 3] = range(3)
                dax[adr + 3 : adr + 6] = range(3)
        rotational = (dkind != gk.K_SLIDE) & (dkind != gk.K_FREE_T)
        # -- inboard / outboard dof lists ---------------------------------------------------------
        # body b is in the subtree of body a: walk up from b
        ancestors = [set() for _ in range(nb)]
        for b in range(1, nb):
            ancestors[b] = ancestors[parent[b]] | {int(parent[b])}
        anc, out = [], []
        for j in ids:
            b = int(m.jnt_bodyid[j])
            inb, outb = [], []
            for k in range(nv):
                bk = int(dbody[k])
                jk = int(djnt[k])
                if bk == b:
                    (inb if jk <= j else outb).append(k)
                elif bk in ancestors[b]:
                    inb.append(k)
                elif b in ancestors[bk]:
                    outb.append(k)
            anc.append(inb)
            out.append(outb if jtype[j] == _HINGE else [])
        self.inboard = [np.array([k for k in x if rotational[k]], dtype=np.int64) for x in anc]
        self.outboard = [np.array(x, dtype=np.int64) for x in out]
        dneed = np.zeros(nv, dtype=np.int64)
        for x in out:
            dneed[x] = 1

        def csr(lists):
            ptr = np.zeros(len(lists) + 1, dtype=np.int64)
            ptr[1:] = np.cumsum([len(x) for x in lists])
            idx = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists]) if ptr[-1] else np.zeros(1, np.int64)
            return ptr, np.ascontiguousarray(idx, dtype=np.int64)

        zeros = [sorted(set(range(nv)) - set(a) - set(o)) for a, o in zip(anc, out, strict=True)]
        # inboard dofs as runs of consecutive indices (a chain: one run); translations in a run
        # have ω = 0 and so get zero entries
        runs = []
        for x in anc:
            r = []
            for k in sorted(x):
                if r and r[-1][1] == k:
                    r[-1][1] = k + 1
                else:
                    r.append([k, k + 1])
            runs.append(r)
        anc_ptr = np.zeros(len(runs) + 1, dtype=np.int64)
        anc_ptr[1:] = np.cumsum([len(r) for r in runs])
        anc_rng = np.array([x for r in runs for x in r] or [[0, 0]], dtype=np.int64)
        # a subtree's bodies have consecutive ids and dofs follow bodies: outboard dofs are a range
        out_rng = np.zeros((max(len(out), 1), 2), dtype=np.int64)
        for i, x in enumerate(out):
            if x:
                if x != list(range(x[0], x[-1] + 1)):
                    raise RobotError("internal: a joint's outboard dofs are not consecutive in this model")
                out_rng[i] = (x[0], x[-1] + 1)
        z_ptr, z_idx = csr(zeros)
        nm = len(ids)
        self.gup = np.ascontiguousarray(-np.array(m.opt.gravity, dtype=float))
        arm = np.array([m.dof_armature[d] for d in self.dofs], dtype=float) if armature else np.zeros(nm)
        d = self.data
        #: world angular velocity ω_k of every dof (3, nv) at the last computed q (0 for translations)
        self._omega = np.zeros((3, nv))
        arrays = {
            gk.G_XPOS: d.xpos,
            gk.G_XMAT: d.xmat,
            gk.G_XIPOS: d.xipos,
            gk.G_XIMAT: d.ximat,
            gk.G_XANCHOR: d.xanchor,
            gk.G_XAXIS: d.xaxis,
            gk.G_PARENT: parent,
            gk.G_BMASS: np.array(m.body_mass, dtype=float),
            gk.G_BINERTIA: np.array(m.body_inertia, dtype=float),
            gk.G_DKIND: dkind,
            gk.G_DJNT: djnt,
            gk.G_DBODY: dbody,
            gk.G_DAX: dax,
            gk.G_DNEED: dneed,
            gk.G_MJNT: self.joints,
            gk.G_MTYPE: np.array([gk.M_HINGE if jtype[j] == _HINGE else gk.M_SLIDE for j in ids], dtype=np.int64),
            gk.G_MBODY: np.array([m.jnt_bodyid[j] for j in ids], dtype=np.int64),
            gk.G_ANCPTR: anc_ptr,
            gk.G_ANCIDX: anc_rng,
            gk.G_OUTRNG: out_rng,
            gk.G_GUP: self.gup,
            gk.G_ARM: np.ascontiguousarray(arm),
            gk.G_BM: np.zeros(nb),
            gk.G_BF: np.zeros((nb, 3)),
            gk.G_BJ: np.zeros((nb, 6)),
            gk.G_OMEGA: self._omega,
            gk.G_DELTA: np.zeros((3, nv)),
            gk.G_AK: np.zeros((6, nv)),
            gk.G_QPOS: d.qpos,
            gk.G_ZPTR: z_ptr,
            gk.G_ZIDX: z_idx,
            gk.G_ROOT: np.array(m.body_rootid, dtype=np.int64),
            gk.G_MJFN: None,
            gk.G_MJMODEL: None,
            gk.G_MJDATA: None,
        }
        ints = {gk.G_PARENT, gk.G_DKIND, gk.G_DJNT, gk.G_DBODY, gk.G_DAX, gk.G_DNEED, gk.G_MJNT, gk.G_MTYPE}
        ints |= {gk.G_MBODY, gk.G_ANCPTR, gk.G_ANCIDX, gk.G_OUTRNG, gk.G_ZPTR, gk.G_ZIDX, gk.G_ROOT}
        if len(arrays) != gk.N_GPTR:
            raise RuntimeError("internal: address table incomplete")
        self._keep = [a for a in arrays.values() if a is not None]
        self.ptr = np.zeros(gk.N_GPTR, dtype=np.int64)
        # one compiled call (q, kinematics, measures) when MuJoCo's C entry point is reachable
        fn = mjc.address("mj_kinematics")
        addr_m, addr_d = getattr(m, "_address", 0), getattr(self.data, "_address", 0)
        self.fused = bool(fn and addr_m and addr_d)
        self.ptr[gk.G_MJFN], self.ptr[gk.G_MJMODEL], self.ptr[gk.G_MJDATA] = (
            (fn, addr_m, addr_d) if self.fused else (0, 0, 0)
        )
        for slot, arr in arrays.items():
            if arr is None:
                continue
            want = np.int64 if slot in ints else np.float64
            if arr.dtype != want or not arr.flags.c_contiguous:
                raise RuntimeError(f"internal: kernel buffer {slot} must be C-contiguous {want.__name__}")
            if arr.size == 0:
                arr = np.zeros(1, dtype=want)
                self._keep.append(arr)
            self.ptr[slot] = arr.ctypes.data
        self.dims = np.zeros(gk.N_DIMS, dtype=np.int64)
        self.dims[gk.D_NBODY] = nb
        self.dims[gk.D_NV] = nv
        self.dims[gk.D_M] = nm
        self.dims[gk.D_NANC] = anc_ptr[-1]
        self.dims[gk.D_NOUT] = sum(len(x) for x in out)
        self.dims[gk.D_NQ] = m.nq
        self.dims[gk.D_NJNT] = m.njnt
        self.dims[gk.D_NZERO] = z_ptr[-1]
        self.m = nm

    def __reduce__(self):
        # copies and pickles are rebuilt from the constructor arguments: the address table points
        # into this object's own buffers and MjData, which must never be shared or copied
        return (_rebuild, (self.model, self.joints.tolist(), self.armature))

    def _joint_id(self, j: str | int) -> int:
        if isinstance(j, (int, np.integer)) and not isinstance(j, bool):
            if 0 <= j < self.model.njnt:
                return int(j)
            raise InputError(f"joint id {j} out of range 0..{self.model.njnt - 1}")
        jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, str(j))
        if jid < 0:
            names = [n for n in self.joint_names if n]
            raise InputError(f"no joint named '{j}'; joints: {', '.join(names)}")
        return jid

    def empty(self) -> GeneralJointwise:
        """An output buffer for :meth:`compute` / :func:`jointwise_general` (``out=``)."""
        return GeneralJointwise.empty(self.m, self.nv)

    def compute(self, q: np.ndarray, out: GeneralJointwise) -> GeneralJointwise:
        """Hot path: kinematics at q (length nq, MuJoCo's qpos layout, a C-contiguous float
        array) and the measures into `out` (from :meth:`empty`); one compiled call, nothing is
        allocated."""
        self.compute_into(q, out.block)
        return out

    def compute_into(self, q: np.ndarray, block: np.ndarray) -> None:
        """:meth:`compute` into a flat block (length 4m + 4m·nv, layout of :class:`GeneralJointwise`)."""
        if self.fused:
            if gk.compute_into(self.ptr, self.dims, q, block) != 0:
                raise InputError(f"q has non-finite entries: {np.asarray(q).tolist()}")
            return
        if gk.set_qpos(self.ptr, self.dims, q) != 0:
            raise InputError(f"q has non-finite entries: {np.asarray(q).tolist()}")
        mujoco.mj_kinematics(self.model, self.data)
        gk.general_into(self.ptr, self.dims, block)

    def compute_unfused(self, q: np.ndarray, out: GeneralJointwise) -> GeneralJointwise:
        """:meth:`compute` with MuJoCo's kinematics called from Python between two kernels."""
        if gk.set_qpos(self.ptr, self.dims, q) != 0:
            raise InputError(f"q has non-finite entries: {np.asarray(q).tolist()}")
        mujoco.mj_kinematics(self.model, self.data)
        gk.general_into(self.ptr, self.dims, out.block)
        return out

    def check_q(self, q) -> np.ndarray:
        """q as a C-contiguous float array of length nq, or an InputError (wrong shape, non-finite)."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InputError(f"q must have nq = {self.nq} entries (MuJoCo's qpos layout), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"q has non-finite entries at {np.flatnonzero(~np.isfinite(arr)).tolist()}")
        return np.ascontiguousarray(arr)


def _rebuild(model: mujoco.MjModel, joints: list[int], armature: bool) -> GeneralModel:
    return GeneralModel(model, joints, armature=armature)


def general_model(model, joints: Sequence[str | int] | None = None, *, armature: bool = False) -> GeneralModel:
    """A :class:`GeneralModel` from a ``mujoco.MjModel`` (built anew), an :class:`ftqp.Robot`
    (its model and armature setting; built once per joint set and kept on the robot) or a
    GeneralModel (returned as is when `joints` is None or the same)."""
    if isinstance(model, GeneralModel):
        if joints is None or [model._joint_id(j) for j in joints] == model.joints.tolist():
            return model
        return GeneralModel(model.model, joints, armature=model.armature)
    if isinstance(model, mujoco.MjModel):
        return GeneralModel(model, joints, armature=armature)
    inner = getattr(model, "model", None)
    if isinstance(inner, mujoco.MjModel) and hasattr(model, "__dict__"):  # ftqp.Robot: cached on it
        arm = armature or bool(getattr(model, "armature", False))
        cache = model.__dict__.setdefault("_gdof", {})
        key = (None if joints is None else tuple(joints), arm)
        gm = cache.get(key)
        if gm is None:
            # the robot's own MjData: like every call on a Robot, the measures leave its kinematics at q
            data = getattr(model, "data", None)
            gm = cache[key] = GeneralModel(
                inner, joints, armature=arm, data=data if isinstance(data, mujoco.MjData) else None
            )
        return gm
    raise InputError(f"expected a mujoco.MjModel, an ftqp.Robot or a GeneralModel, got {type(model).__name__}")


def jointwise_general(
    model, q, joints: Sequence[str | int] | None = None, *, out: GeneralJointwise | None = None
) -> GeneralJointwise:
    """The measures g, mii, a, swing of the named hinge/slide joints (default all) at
    configuration q (MuJoCo qpos layout, length nq) and their Jacobians of shape (m, nv),
    column k = d/dε X(mj_integratePos(q, ε e_k)) at ε = 0.

    `model`: a ``mujoco.MjModel`` (a :class:`GeneralModel` is built on each call: slow), an
    :class:`ftqp.Robot` (its GeneralModel is kept on it) or, for loops, a :class:`GeneralModel`
    built once; pass ``out`` (from :meth:`GeneralModel.empty`) to reuse its buffer.
    """
    gm = general_model(model, joints)
    if type(q) is not np.ndarray or q.dtype != np.float64 or q.shape != (gm.nq,) or not q.flags.c_contiguous:
        q = gm.check_q(q)
    if out is None:
        out = gm.empty()
    elif out.block.shape != (4 * gm.m * (gm.nv + 1),) or out.nv != gm.nv or not out.block.flags.c_contiguous:
        raise InputError(f"out must be GeneralModel.empty() of this model (m = {gm.m}, nv = {gm.nv})")
    return gm.compute(q, out)


# ---------------------------------------------------------------------------------------------
# contacts
# ---------------------------------------------------------------------------------------------


def _contact_body(m: mujoco.MjModel, c: str | int) -> tuple[int, str]:
    """Body id and display name of a contact given as a body or site name (or body id)."""
    if isinstance(c, (int, np.integer)) and not isinstance(c, bool):
        if 0 <= c < m.nbody:
            return int(c), _name(m, mujoco.mjtObj.mjOBJ_BODY, int(c)) or f"body #{c}"
        raise InputError(f"contact body id {c} out of range 0..{m.nbody - 1}")
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, str(c))
    if sid >= 0:
        return int(m.site_bodyid[sid]), f"site '{c}'"
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, str(c))
    if bid >= 0:
        return bid, f"body '{c}'"
    raise InputError(f"contact '{c}' is not a site or body of the model")


def check_contacts(model, joints: Sequence[str | int] | None, contacts: Sequence[str | int]) -> None:
    """Refuse measured joints that carry a hard contact's load the other way.

    The measures assume the load reaches joint i through its inboard side (the root holds, the
    bodies it moves hang from it). If one of the bodies joint i moves (its outboard subtree) is
    in hard contact, e.g. a stance foot, that contact carries the subtree and the "others held"
    model does not apply; measuring it raises an :class:`InputError` naming the joint and the
    contact. `contacts`: body or site names (or body ids); `joints`: as :func:`jointwise_general`.
    """
    gm = general_model(model, joints)
    m = gm.model
    parent = np.array(m.body_parentid)
    for c in contacts:
        cb, cname = _contact_body(m, c)
        chain = set()
        b = cb
        while b > 0:
            chain.add(b)
            b = int(parent[b])
        for i, j in enumerate(gm.joints):
            if int(m.jnt_bodyid[j]) in chain:
                raise InputError(
                    f"joint '{gm.names[i]}' moves {cname}, which is in hard contact: the contact carries the "
                    "load of the bodies the joint moves, so its fault measures (which assume the load comes "
                    "through the joint's inboard side) do not apply; leave it out of `joints` "
                    "(re-rooting at contacts is not designed yet)"
                )


__all__ = ["GeneralJointwise", "GeneralModel", "check_contacts", "general_model", "jointwise_general"]
