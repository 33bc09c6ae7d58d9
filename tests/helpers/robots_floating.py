"""Seeded random floating trees for the general-dof tests (a helper module, not a test file).

* :func:`random_floating_xml`: MJCF trees whose root body has a free joint (floating base), with
  ball, hinge and slide joints below it (some bodies with two joints, MuJoCo's rule kept: no
  rotation after a ball in one body), bodies welded to their parent, at least one massless
  welded body with rotational inertia, random masses, inertias and gravity direction. Some
  models add a second, fixed-base tree beside the floating one (its dofs are on "another
  branch" for every joint of the first).
* :func:`random_floating_urdf`: URDF trees of revolute and prismatic joints (plus fixed ones)
  for Pinocchio's own parser with a free-flyer root, and :func:`mujoco_from_urdf` the same text
  in MuJoCo with a free joint added to the root link through ``MjSpec``.
* :func:`random_qpos`: a configuration reached from ``qpos0`` by ``mj_integratePos`` with a
  random velocity (quaternions stay unit, the base moves and turns).

Physical inertias as in :mod:`robots_random` (principal moments obeying the triangle
inequality, random principal axes).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from tests.helpers.robots_random import (
    _fmt,
    inertia_six,
    mjcf_header,
    random_gravity,
    random_inertia,
    random_quat,
    random_unit,
    random_urdf,
)


def _joint(rng, name: str, jtype: str) -> str:
    attrs = f'name="{name}" type="{jtype}" pos="{_fmt(rng.uniform(-0.2, 0.2, size=3))}"'
    if jtype in ("hinge", "slide"):
        attrs += f' axis="{_fmt(random_unit(rng))}"'
    if jtype != "ball" and rng.random() < 0.3:
        lo, hi = (-0.5, 0.5) if jtype == "slide" else (-np.pi, np.pi)
        attrs += f' limited="true" range="{_fmt([lo, hi])}"'
    if rng.random() < 0.3:
        attrs += f' armature="{_fmt(rng.uniform(0.01, 0.3))}"'
    return f"<joint {attrs}/>"


def random_floating_xml(
    rng: np.random.Generator,
    n: int,
    *,
    ball_prob: float = 0.25,
    slide_prob: float = 0.2,
    two_joint_prob: float = 0.2,
    fixed_body_prob: float = 0.1,
    second_tree_prob: float = 0.3,
    floating: bool = True,
    name: str = "random_floating",
) -> str:
    """MJCF text of a random tree with `n` joints below a free-joint root body (`floating`),
    or hanging from the world (not `floating`). Joints are balls with probability `ball_prob`,
    slides with `slide_prob`, else hinges; a body has two joints with `two_joint_prob` ([hinge
    or slide, then ball] or [ball, slide] or [hinge, slide]), none with `fixed_body_prob`; the
    last body added is always a massless welded body with inertia (mass 0, diaginertia > 0).
    With probability `second_tree_prob` the last few joints form a second tree hanging from the
    world. No geoms, no contacts; mass properties exactly as written."""
    grav = random_gravity(rng)
    n_second = int(rng.integers(1, 3)) if (n >= 4 and rng.random() < second_tree_prob) else 0
    bodies: list[dict] = []  # parent index (-1: tree root), joints (xml), tree id
    njoint = 0

    def jtype() -> str:
        u = rng.random()
        return "ball" if u < ball_prob else ("slide" if u < ball_prob + slide_prob else "hinge")

    while njoint < n:
        tree = 1 if njoint >= n - n_second else 0
        same = [k for k, b in enumerate(bodies) if b["tree"] == tree]
        parent = int(rng.choice(same)) if same else -1
        u = rng.random()
        joints: list[str] = []
        if u < fixed_body_prob and same:
            pass
        elif u < fixed_body_prob + two_joint_prob and n - njoint >= 2 and (tree == 1 or njoint + 2 <= n - n_second):
            pair = [("hinge", "ball"), ("slide", "ball"), ("ball", "slide"), ("hinge", "slide")][
                int(rng.integers(0, 4))
            ]
            for t in pair:
                njoint += 1
                joints.append(_joint(rng, f"j{njoint}", t))
        else:
            njoint += 1
            joints.append(_joint(rng, f"j{njoint}", jtype()))
        bodies.append({"parent": parent, "joints": joints, "tree": tree})
    # a massless welded body with rotational inertia (the zero-mass case of the measures)
    bodies.append({"parent": int(rng.integers(0, len(bodies))), "joints": [], "tree": None, "massless": True})
    bodies[-1]["tree"] = bodies[bodies[-1]["parent"]]["tree"]
    children: dict[int, list[int]] = {k: [] for k in range(-1, len(bodies))}
    for k, b in enumerate(bodies):
        children[b["parent"]].append(k)

    lines = mjcf_header(name, grav)

    def emit(k: int, depth: int) -> None:
        b = bodies[k]
        ind = "  " * depth
        lines.append(
            f'{ind}<body name="b{k}" pos="{_fmt(rng.uniform(-0.5, 0.5, size=3))}" quat="{_fmt(random_quat(rng))}">'
        )
        for j in b["joints"]:
            lines.append(f"{ind}  {j}")
        if b.get("massless"):
            inertia = rng.uniform(0.01, 0.1, size=3)
            inertia.sort()
            inertia[2] = min(inertia[2], inertia[0] + inertia[1])
            lines.append(
                f'{ind}  <inertial pos="{_fmt(rng.uniform(-0.2, 0.2, size=3))}" mass="0" diaginertia="{_fmt(inertia)}"/>'
            )
        else:
            mass = float(rng.uniform(0.2, 4.0))
            six = inertia_six(random_inertia(rng, mass))
            pos = _fmt(rng.uniform(-0.3, 0.3, size=3))
            lines.append(f'{ind}  <inertial pos="{pos}" mass="{_fmt(mass)}" fullinertia="{_fmt(six)}"/>')
        for c in children[k]:
            emit(c, depth + 1)
        lines.append(f"{ind}</body>")

    roots = children[-1]
    first = [r for r in roots if bodies[r]["tree"] == 0]
    other = [r for r in roots if bodies[r]["tree"] != 0]
    # tree 0 hangs from one base body (free joint when floating)
    mass = float(rng.uniform(1.0, 8.0))
    lines.append(f'    <body name="base" pos="{_fmt(rng.uniform(-1, 1, size=3))}" quat="{_fmt(random_quat(rng))}">')
    if floating:
        lines.append('      <freejoint name="root"/>')
    else:
        lines.append(f"      {_joint(rng, 'j0', 'ball')}")
    six = inertia_six(random_inertia(rng, mass, size=0.3))
    lines.append(
        f'      <inertial pos="{_fmt(rng.uniform(-0.1, 0.1, size=3))}" mass="{_fmt(mass)}" fullinertia="{_fmt(six)}"/>'
    )
    for r in first:
        emit(r, 3)
    lines.append("    </body>")
    for r in other:
        emit(r, 2)
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def random_qpos(model: mujoco.MjModel, rng: np.random.Generator, scale: float = 1.5) -> np.ndarray:
    """qpos0 integrated by a random velocity (normal, standard deviation `scale`; slides 0.3
    of it): every joint moves, quaternions stay unit."""
    v = rng.normal(size=model.nv) * scale
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
            v[model.jnt_dofadr[j]] *= 0.3
    q = model.qpos0.copy()
    mujoco.mj_integratePos(model, q, v, 1.0)
    return q


# ---------------------------------------------------------------------------------------------
# URDF with a free-flyer root: Pinocchio's parser and MuJoCo's
# ---------------------------------------------------------------------------------------------


def random_floating_urdf(
    rng: np.random.Generator, n: int, *, prismatic_prob: float = 0.25, fixed_prob: float = 0.15
) -> str:
    """URDF text of a random tree with `n` revolute/prismatic joints (plus fixed ones) below
    the root link ``base`` (to be floating; 1-8 kg). Limits wide enough never to matter.
    :func:`tests.helpers.robots_random.random_urdf` with no continuous joints."""
    return random_urdf(
        rng,
        n,
        prismatic_prob=prismatic_prob,
        continuous_prob=0.0,
        fixed_prob=fixed_prob,
        name="random_floating_urdf",
        base_mass=(1.0, 8.0),
        limits="wide",
    )


def mujoco_from_urdf(urdf: str, gravity: np.ndarray) -> mujoco.MjModel:
    """The URDF in MuJoCo, mass properties as written, with a free joint on the root link."""
    root = ET.fromstring(urdf)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", {"discardvisual": "true", "balanceinertia": "false", "autolimits": "true"})
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    base = spec.body("base")
    base.add_freejoint(name="root")
    spec.option.gravity = np.asarray(gravity, dtype=float)
    return spec.compile()


# ---------------------------------------------------------------------------------------------
# Pinocchio model of a compiled MuJoCo model with free, ball, hinge and slide joints
# ---------------------------------------------------------------------------------------------


def _quat_mat(q) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=float) / np.linalg.norm(q))
    return mat.reshape(3, 3)


def pinocchio_general(m: mujoco.MjModel):
    """A Pinocchio model of `m` rebuilt from MuJoCo's raw arrays (body_pos/quat, jnt_pos/axis,
    body mass/ipos/iquat/inertia, gravity), the semantics of :mod:`ftqp.integrations.pinocchio` extended to
    ball joints (``JointModelSpherical`` at the anchor: MuJoCo maps a body B to
    B·T(p)·R(quat)·T(−p), Pinocchio's spherical joint rotates in its child frame, as MuJoCo's
    ball velocity) and free joints (``JointModelFreeFlyer`` at the world origin: MuJoCo's qpos is
    the body's world pose). Pinocchio joint ``jnt{k}`` is MuJoCo joint k. Massless bodies keep
    their rotational inertia. Armature zero."""
    import pinocchio as pin

    def se3(rot, pos):
        return pin.SE3(np.ascontiguousarray(rot, dtype=float), np.asarray(pos, dtype=float).copy())

    model = pin.Model()
    model.gravity.linear = np.array(m.opt.gravity, dtype=float)
    body_joint = np.zeros(m.nbody, dtype=int)
    body_in_joint = [pin.SE3.Identity()] * m.nbody
    for b in range(1, m.nbody):
        p = int(m.body_parentid[b])
        jid = int(body_joint[p])
        frame = body_in_joint[p] * se3(_quat_mat(m.body_quat[b]), m.body_pos[b])
        for k in range(int(m.body_jntadr[b]), int(m.body_jntadr[b] + m.body_jntnum[b])):
            t = int(m.jnt_type[k])
            if t == mujoco.mjtJoint.mjJNT_FREE:
                jid = model.addJoint(jid, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"jnt{k}")
                frame = pin.SE3.Identity()
                continue
            anchor = np.array(m.jnt_pos[k], dtype=float)
            if t == mujoco.mjtJoint.mjJNT_BALL:
                jm = pin.JointModelSpherical()
            else:
                axis = np.array(m.jnt_axis[k], dtype=float)
                axis /= np.linalg.norm(axis)
                hinge = t == mujoco.mjtJoint.mjJNT_HINGE
                jm = pin.JointModelRevoluteUnaligned(axis) if hinge else pin.JointModelPrismaticUnaligned(axis)
            jid = model.addJoint(jid, jm, frame * se3(np.eye(3), anchor), f"jnt{k}")
            frame = se3(np.eye(3), -anchor)
        body_joint[b] = jid
        body_in_joint[b] = frame
        if m.body_mass[b] > 0 or np.any(m.body_inertia[b] > 0):
            inertia = pin.Inertia(float(m.body_mass[b]), np.zeros(3), np.diag(np.array(m.body_inertia[b], dtype=float)))
            model.appendBodyToJoint(jid, inertia, frame * se3(_quat_mat(m.body_iquat[b]), m.body_ipos[b]))
    model.armature = np.zeros(model.nv)
    return model


def pin_q_general(m: mujoco.MjModel, pm, q: np.ndarray) -> np.ndarray:
    """MuJoCo qpos as the q of :func:`pinocchio_general` (quaternions wxyz → xyzw)."""
    qp = np.zeros(pm.nq)
    for jid in range(1, pm.njoints):
        k = int(pm.names[jid][3:])
        a, i = int(m.jnt_qposadr[k]), pm.joints[jid].idx_q
        t = int(m.jnt_type[k])
        if t == mujoco.mjtJoint.mjJNT_FREE:
            qp[i : i + 3] = q[a : a + 3]
            qp[i + 3 : i + 6], qp[i + 6] = q[a + 4 : a + 7], q[a + 3]
        elif t == mujoco.mjtJoint.mjJNT_BALL:
            qp[i : i + 3], qp[i + 3] = q[a + 1 : a + 4], q[a]
        else:
            qp[i] = q[a]
    return qp


def pin_columns_general(m: mujoco.MjModel, pm, D: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Columns of a Pinocchio tangent-space Jacobian of :func:`pinocchio_general` in MuJoCo's
    velocity order and convention: a free joint's linear velocity is in the body frame for
    Pinocchio and in the world frame for MuJoCo (columns D_lin Rᵀ); angular velocities of free
    and ball joints are in the child frame for both."""
    out = np.zeros((D.shape[0], m.nv))
    for jid in range(1, pm.njoints):
        k = int(pm.names[jid][3:])
        a, i, nv = int(m.jnt_dofadr[k]), pm.joints[jid].idx_v, pm.joints[jid].nv
        out[:, a : a + nv] = D[:, i : i + nv]
        if int(m.jnt_type[k]) == mujoco.mjtJoint.mjJNT_FREE:
            R = _quat_mat(q[m.jnt_qposadr[k] + 3 : m.jnt_qposadr[k] + 7])
            out[:, a : a + 3] = D[:, i : i + 3] @ R.T
    return out
