"""Seeded random robots for tests (a helper module, not a test file).

Two families, both with physical mass properties and a random gravity vector:

* :func:`random_dh_params` / :func:`random_dh_robot`: serial arms written as DH YAML files
  (schema :class:`ftqp.model.dh.DHRobot`), revolute and prismatic joints mixed, optional payload;
* :func:`random_tree_xml` / :func:`random_tree_robot`: branched MJCF trees of hinge and slide
  joints with random axes and anchors, bodies with random ``pos``/``quat``, explicit
  ``<inertial fullinertia>``, some bodies carrying two joints and some none (welded to
  their parent), random ``<option gravity>``.

Every generator takes a ``numpy.random.Generator`` and is deterministic given its state, so
``np.random.default_rng(seed)`` reproduces a robot. :func:`random_q` samples a configuration.

Also shared by the physics, reference and Jacobian tests: the shipped robots (:data:`SHIPPED`,
skipped when absent) and :func:`worst_errors`, the worst error per check over a test module.

Physical inertias: a rigid body's principal moments are I1 = b + c, I2 = a + c, I3 = a + b
with a, b, c >= 0 the second moments of its mass distribution along the principal axes, which
is exactly the set of moments obeying the triangle inequality; the principal axes are then
turned by a uniformly random rotation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

import ftqp
from ftqp.model.robot import Robot, robot_from_xml
from tests.conftest import PANDA, ROBOTS

G0 = 9.81

PLANAR3 = ROBOTS / "planar3.yaml"
K1207I = ROBOTS / "k1207i.yaml"
#: the shipped robots as ``pytest.mark.parametrize`` values (those not written yet are skipped)
SHIPPED = [
    PLANAR3,
    pytest.param(
        K1207I, marks=pytest.mark.skipif(not K1207I.exists(), reason="configs/robots/k1207i.yaml not written yet")
    ),
    pytest.param(
        PANDA, marks=pytest.mark.skipif(not PANDA.exists(), reason="configs/robots/panda.xml not written yet")
    ),
]


def worst_errors(title: str, key: str = "{}"):
    """``(worst, record, fixture)`` for a test module: the dict of the worst error per check,
    ``record(check, err)`` to update it, and a module-scoped autouse fixture that prints
    ``title: <key>=<err>, ...`` at the end (seen with ``-s``). Assign all three at module level."""
    worst: dict[str, float] = {}

    def record(name: str, err: float) -> None:
        worst[name] = max(worst.get(name, 0.0), err)

    @pytest.fixture(scope="module", autouse=True)
    def print_worst():
        yield
        print(f"\n{title}: " + ", ".join(f"{key.format(k)}={v:.2e}" for k, v in sorted(worst.items())))

    return worst, record, print_worst


# ---------------------------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------------------------


def random_unit(rng: np.random.Generator) -> np.ndarray:
    """A direction uniformly distributed on the unit sphere."""
    while True:
        v = rng.normal(size=3)
        nrm = np.linalg.norm(v)
        if nrm > 1e-3:
            return v / nrm


def random_quat(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unit quaternion (w, x, y, z), MuJoCo's order, with w >= 0."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a (not necessarily normalised) quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random 3x3 rotation matrix."""
    return quat_to_mat(random_quat(rng))


def random_inertia(rng: np.random.Generator, mass: float, size: float = 0.15) -> np.ndarray:
    """A physical 3x3 inertia about the centre of mass (kg m^2) of a body of `mass` kg and
    characteristic half-size about `size` m: PSD, principal moments obeying the triangle
    inequality, principal axes randomly rotated."""
    # second moments of the mass distribution along the principal axes (kg m^2), >= 0
    sec = mass * (size * rng.uniform(0.05, 1.0, size=3)) ** 2
    a, b, c = sec
    moments = np.array([b + c, a + c, a + b])
    rot = random_rotation(rng)
    inertia = rot @ np.diag(moments) @ rot.T
    return 0.5 * (inertia + inertia.T)


def inertia_six(inertia: np.ndarray) -> list[float]:
    """``[ixx, iyy, izz, ixy, ixz, iyz]`` (the order of DH YAML ``inertia`` and MJCF
    ``fullinertia``)."""
    return [
        float(inertia[0, 0]),
        float(inertia[1, 1]),
        float(inertia[2, 2]),
        float(inertia[0, 1]),
        float(inertia[0, 2]),
        float(inertia[1, 2]),
    ]


def random_gravity(rng: np.random.Generator, magnitude: float | None = None) -> np.ndarray:
    """A gravity vector in a random direction with magnitude ~9.81 (±10 %) unless given."""
    mag = G0 * rng.uniform(0.9, 1.1) if magnitude is None else magnitude
    return mag * random_unit(rng)


def _fmt(x) -> str:
    """Numbers for MJCF attributes, exact to double precision."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(x))


# ---------------------------------------------------------------------------------------------
# random robots, as handed to tests
# ---------------------------------------------------------------------------------------------


def mjcf_header(name: str, gravity, *, autolimits: bool = False) -> list[str]:
    """The opening lines of a generated MJCF model (mass properties as written), up to ``<worldbody>``."""
    limits = ' autolimits="true"' if autolimits else ""
    return [
        f'<mujoco model="{name}">',
        f'  <compiler angle="radian" balanceinertia="false" inertiafromgeom="false"{limits}/>',
        f'  <option gravity="{_fmt(gravity)}"/>',
        "  <worldbody>",
    ]


@dataclass
class RandomRobot:
    """A generated robot and what it was made from (to rebuild or modify it)."""

    robot: Robot
    kind: str  #: "dh" or "mjcf"
    seed_info: str  #: human-readable description for test ids and failure messages
    params: dict | None = None  #: the DH dict (kind "dh")
    xml: str | None = None  #: the MJCF text (kind "mjcf")
    path: Path | None = None  #: the file written (kind "dh"; MJCF robots are built from text)

    def __repr__(self) -> str:
        return f"RandomRobot({self.seed_info}, nq={self.robot.nq}, jtype={self.robot.jtype.tolist()})"


# ---------------------------------------------------------------------------------------------
# (a) serial DH arms
# ---------------------------------------------------------------------------------------------


def _random_link(rng: np.random.Generator, mass_range=(0.2, 5.0), com_scale=0.3) -> dict:
    mass = float(rng.uniform(*mass_range))
    return {
        "mass": mass,
        "com": [float(v) for v in rng.uniform(-com_scale, com_scale, size=3)],
        "inertia": inertia_six(random_inertia(rng, mass)),
    }


def random_dh_params(
    rng: np.random.Generator,
    n: int | None = None,
    *,
    prismatic_prob: float = 0.3,
    payload: bool | None = None,
    armature: bool = False,
    limits_prob: float = 0.5,
    gravity: np.ndarray | list[float] | None = None,
    snap_prob: float = 0.3,
    name: str = "random_dh",
) -> dict:
    """A random serial DH robot as a dict following :class:`ftqp.model.dh.DHRobot`.

    n: joints (default uniform 2..12). Each joint is prismatic with probability
    `prismatic_prob`; a, d in ±0.6 m, alpha, theta in ±π, with probability `snap_prob` each of
    alpha and a is snapped to a value common in real arms (alpha ∈ {0, ±π/2}, a = 0). Links get a
    random mass 0.2–5 kg, centre of mass within ±0.3 m of their frame and a random physical
    inertia. payload: add one (default: with probability 1/2). armature: give every joint a
    rotor inertia 0.01–0.5. limits_prob: each joint gets limits with this probability
    (revolute: a random range inside [−π, π] containing [−0.5, 0.5]; prismatic: inside
    [−0.5, 0.5] containing [−0.1, 0.1]). gravity: default :func:`random_gravity`.
    """
    if n is None:
        n = int(rng.integers(2, 13))
    if payload is None:
        payload = bool(rng.random() < 0.5)
    grav = random_gravity(rng) if gravity is None else np.asarray(gravity, dtype=float)
    joints = []
    for k in range(n):
        prismatic = bool(rng.random() < prismatic_prob)
        alpha = float(rng.uniform(-np.pi, np.pi))
        if rng.random() < snap_prob:
            alpha = float(rng.choice([0.0, np.pi / 2, -np.pi / 2]))
        a = float(rng.uniform(-0.6, 0.6))
        if rng.random() < snap_prob:
            a = 0.0
        joint = {
            "name": f"j{k + 1}",
            "type": "prismatic" if prismatic else "revolute",
            "a": a,
            "alpha": alpha,
            "d": float(rng.uniform(-0.6, 0.6)),
            "theta": float(rng.uniform(-np.pi, np.pi)),
            "link": _random_link(rng),
        }
        if rng.random() < limits_prob:
            if prismatic:
                joint["limits"] = [float(rng.uniform(-0.5, -0.1)), float(rng.uniform(0.1, 0.5))]
            else:
                joint["limits"] = [float(rng.uniform(-np.pi, -0.5)), float(rng.uniform(0.5, np.pi))]
        if armature:
            joint["armature"] = float(rng.uniform(0.01, 0.5))
        joints.append(joint)
    params = {"name": name, "gravity": [float(v) for v in grav], "joints": joints}
    if payload:
        params["payload"] = _random_link(rng, mass_range=(0.1, 3.0), com_scale=0.2)
    params["end_effector"] = {"pos": [float(v) for v in rng.uniform(-0.2, 0.2, size=3)]}
    return params


def write_dh_yaml(params: dict, path: str | Path) -> Path:
    """Write a DH dict (as from :func:`random_dh_params`) to a YAML file."""
    path = Path(path)
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def random_dh_robot(rng: np.random.Generator, tmp_dir: str | Path, tag: str = "", **kw) -> RandomRobot:
    """A random DH robot written to ``tmp_dir`` and loaded with :func:`ftqp.load_robot`.
    Keyword arguments go to :func:`random_dh_params`."""
    params = random_dh_params(rng, **kw)
    n = len(params["joints"])
    path = write_dh_yaml(params, Path(tmp_dir) / f"random_dh{tag}_{n}.yaml")
    robot = ftqp.load_robot(path)
    return RandomRobot(robot=robot, kind="dh", seed_info=f"dh{tag}", params=params, path=path)


# ---------------------------------------------------------------------------------------------
# (b) branched MJCF trees
# ---------------------------------------------------------------------------------------------


@dataclass
class _Body:
    parent: int  # index into the body list, -1 for the world
    pos: np.ndarray
    quat: np.ndarray
    joints: list[dict]
    mass: float
    ipos: np.ndarray
    inertia: np.ndarray
    children: list[int]


def random_tree_xml(
    rng: np.random.Generator,
    n: int | None = None,
    *,
    slide_prob: float = 0.3,
    two_joint_prob: float = 0.2,
    fixed_body_prob: float = 0.1,
    armature: bool = False,
    limits_prob: float = 0.3,
    gravity: np.ndarray | list[float] | None = None,
    root_prob: float = 0.15,
    massless_fixed: bool = True,
    name: str = "random_tree",
) -> str:
    """MJCF text of a random kinematic tree with exactly `n` joints (default uniform 2..12).

    Bodies are added one at a time; each hangs from the world with probability `root_prob`
    (always for the first) or else from a uniformly chosen earlier body, so trees branch. A
    body carries two joints with probability `two_joint_prob` (MuJoCo applies them in the order
    listed), none with probability `fixed_body_prob` (welded to its parent), else one. Joints are
    slides with probability `slide_prob`, else hinges, with a random unit axis and an anchor
    ``pos`` within ±0.2 m of the body origin; limits with probability `limits_prob`
    (hinge: inside [−π, π] containing [−0.5, 0.5]; slide: inside [−0.5, 0.5] containing
    [−0.1, 0.1]); armature 0.01–0.5 on every joint if `armature`. Bodies: ``pos`` within
    ±0.5 m, random ``quat``, mass 0.2–4 kg, ``<inertial>`` at a random point within ±0.3 m with
    a random physical ``fullinertia``. Gravity: default :func:`random_gravity`.

    massless_fixed: every second body without joints (the 1st, 3rd, ... drawn) gets mass 0 but
    keeps its rotational inertia (MuJoCo accepts that for bodies that do not move on their own),
    so the measures see massless-but-inertial bodies (they add to M_ii, not to g_i). The choice
    draws no random numbers, so a seed gives the same tree shape and numbers either way.

    The compiler keeps the mass properties exactly as written (``balanceinertia="false"``,
    ``inertiafromgeom="false"``); angles are in radians; there are no geoms (no contacts).
    """
    if n is None:
        n = int(rng.integers(2, 13))
    grav = random_gravity(rng) if gravity is None else np.asarray(gravity, dtype=float)
    bodies: list[_Body] = []
    roots: list[int] = []
    njoint = 0
    nfixed = 0
    while njoint < n:
        if not bodies or rng.random() < root_prob:
            parent = -1
        else:
            parent = int(rng.integers(0, len(bodies)))
        u = rng.random()
        if u < fixed_body_prob and bodies:
            nj = 0
        elif u < fixed_body_prob + two_joint_prob and n - njoint >= 2:
            nj = 2
        else:
            nj = 1
        joints = []
        for _ in range(nj):
            slide = bool(rng.random() < slide_prob)
            jnt = {
                "name": f"j{njoint + 1}",
                "type": "slide" if slide else "hinge",
                "axis": random_unit(rng),
                "pos": rng.uniform(-0.2, 0.2, size=3),
            }
            if rng.random() < limits_prob:
                if slide:
                    jnt["range"] = (rng.uniform(-0.5, -0.1), rng.uniform(0.1, 0.5))
                else:
                    jnt["range"] = (rng.uniform(-np.pi, -0.5), rng.uniform(0.5, np.pi))
            if armature:
                jnt["armature"] = rng.uniform(0.01, 0.5)
            joints.append(jnt)
            njoint += 1
        mass = float(rng.uniform(0.2, 4.0))
        body = _Body(
            parent=parent,
            pos=rng.uniform(-0.5, 0.5, size=3),
            quat=random_quat(rng),
            joints=joints,
            mass=mass,
            ipos=rng.uniform(-0.3, 0.3, size=3),
            inertia=random_inertia(rng, mass),
            children=[],
        )
        if nj == 0:
            if massless_fixed and nfixed % 2 == 0:
                body.mass = 0.0
            nfixed += 1
        bodies.append(body)
        if parent < 0:
            roots.append(len(bodies) - 1)
        else:
            bodies[parent].children.append(len(bodies) - 1)

    lines = mjcf_header(name, grav, autolimits=True)

    def emit(k: int, depth: int) -> None:
        b = bodies[k]
        ind = "  " * depth
        lines.append(f'{ind}<body name="b{k}" pos="{_fmt(b.pos)}" quat="{_fmt(b.quat)}">')
        for jnt in b.joints:
            attrs = f'name="{jnt["name"]}" type="{jnt["type"]}" axis="{_fmt(jnt["axis"])}" pos="{_fmt(jnt["pos"])}"'
            if "range" in jnt:
                attrs += f' limited="true" range="{_fmt(jnt["range"])}"'
            else:
                attrs += ' limited="false"'
            if "armature" in jnt:
                attrs += f' armature="{_fmt(jnt["armature"])}"'
            lines.append(f"{ind}  <joint {attrs}/>")
        lines.append(
            f'{ind}  <inertial pos="{_fmt(b.ipos)}" mass="{_fmt(b.mass)}" fullinertia="{_fmt(inertia_six(b.inertia))}"/>'
        )
        for c in b.children:
            emit(c, depth + 1)
        lines.append(f"{ind}</body>")

    for r in roots:
        emit(r, 2)
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def random_tree_robot(rng: np.random.Generator, tag: str = "", **kw) -> RandomRobot:
    """A random MJCF tree (:func:`random_tree_xml`, keyword arguments passed on) as a Robot."""
    xml = random_tree_xml(rng, **kw)
    robot = robot_from_xml(xml, name=f"random_tree{tag}")
    return RandomRobot(robot=robot, kind="mjcf", seed_info=f"mjcf{tag}", xml=xml)


def random_robot(rng: np.random.Generator, tmp_dir: str | Path, kind: str, tag: str = "", **kw) -> RandomRobot:
    """:func:`random_dh_robot` (kind "dh"), :func:`random_tree_robot` (kind "mjcf") or
    :func:`random_urdf_robot` (kind "urdf")."""
    if kind == "dh":
        return random_dh_robot(rng, tmp_dir, tag=tag, **kw)
    if kind == "mjcf":
        return random_tree_robot(rng, tag=tag, **kw)
    if kind == "urdf":
        return random_urdf_robot(rng, tmp_dir, tag=tag, **kw)
    raise ValueError(f"unknown kind {kind!r}; allowed: 'dh', 'mjcf', 'urdf'")


# ---------------------------------------------------------------------------------------------
# (c) branched URDF trees
# ---------------------------------------------------------------------------------------------


def _rpy(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi])


def random_urdf(
    rng: np.random.Generator,
    n: int | None = None,
    *,
    prismatic_prob: float = 0.3,
    continuous_prob: float = 0.3,
    fixed_prob: float = 0.15,
    name: str = "random_urdf",
    base_mass: tuple[float, float] = (0.2, 4.0),
    limits: str = "random",
) -> str:
    """URDF text of a random tree with exactly `n` moving joints (default uniform 2..12), plus
    some ``fixed`` joints (probability `fixed_prob` per added link; MuJoCo fuses those links into
    their parents). Each link hangs from a uniformly chosen earlier link (the first from the root
    link ``base``, which is fixed to the world). Moving joints: ``prismatic`` (limits inside
    [−0.5, 0.5]) with probability `prismatic_prob`, else ``continuous`` (probability
    `continuous_prob`) or ``revolute`` (limits inside [−π, π]); random unit axis, random origin
    (xyz within ±0.5 m, random rpy). Links: mass 0.2–4 kg, ``<inertial>`` with random origin and
    rpy and a random physical inertia. Gravity is the default (−9.81 z) for both MuJoCo and
    Pinocchio. No visuals or collisions. `base_mass`: the root link's mass range (kg);
    `limits="wide"`: every revolute joint in [−10, 10] and prismatic in [−2, 2] (never reached;
    no random draw), as :func:`tests.helpers.robots_floating.random_floating_urdf` wants.
    """
    if n is None:
        n = int(rng.integers(2, 13))
    lines = [f'<robot name="{name}">']

    def link(lname: str, mass_range=(0.2, 4.0)) -> None:
        mass = float(rng.uniform(*mass_range))
        ii = inertia_six(random_inertia(rng, mass))
        lines.append(f'  <link name="{lname}"><inertial>')
        lines.append(f'    <origin xyz="{_fmt(rng.uniform(-0.3, 0.3, size=3))}" rpy="{_fmt(_rpy(rng))}"/>')
        lines.append(f'    <mass value="{_fmt(mass)}"/>')
        lines.append(
            f'    <inertia ixx="{ii[0]!r}" iyy="{ii[1]!r}" izz="{ii[2]!r}" ixy="{ii[3]!r}" ixz="{ii[4]!r}" iyz="{ii[5]!r}"/>'
        )
        lines.append("  </inertial></link>")

    links = ["base"]
    link("base", base_mass)
    moving = 0
    k = 0
    while moving < n:
        parent = links[int(rng.integers(0, len(links)))]
        child = f"l{k}"
        u = rng.random()
        if u < fixed_prob and k > 0:
            jtype = "fixed"
        elif rng.random() < prismatic_prob:
            jtype = "prismatic"
        elif continuous_prob > 0.0 and rng.random() < continuous_prob:
            jtype = "continuous"
        else:
            jtype = "revolute"
        link(child)
        jname = f"f{k}" if jtype == "fixed" else f"j{moving + 1}"
        lines.append(f'  <joint name="{jname}" type="{jtype}">')
        lines.append(f'    <parent link="{parent}"/><child link="{child}"/>')
        lines.append(f'    <origin xyz="{_fmt(rng.uniform(-0.5, 0.5, size=3))}" rpy="{_fmt(_rpy(rng))}"/>')
        if jtype != "fixed":
            lines.append(f'    <axis xyz="{_fmt(random_unit(rng))}"/>')
            moving += 1
        if jtype != "fixed" and limits == "wide":
            lim = "-10.0" if jtype == "revolute" else "-2.0"
            lines.append(f'    <limit lower="{lim}" upper="{lim[1:]}" effort="100" velocity="2"/>')
        elif jtype == "revolute":
            lo, hi = rng.uniform(-np.pi, -0.5), rng.uniform(0.5, np.pi)
            lines.append(f'    <limit lower="{lo!r}" upper="{hi!r}" effort="100" velocity="2"/>')
        elif jtype == "prismatic":
            lo, hi = rng.uniform(-0.5, -0.1), rng.uniform(0.1, 0.5)
            lines.append(f'    <limit lower="{lo!r}" upper="{hi!r}" effort="100" velocity="1"/>')
        lines.append("  </joint>")
        links.append(child)
        k += 1
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def random_urdf_robot(rng: np.random.Generator, tmp_dir: str | Path, tag: str = "", **kw) -> RandomRobot:
    """A random URDF tree (:func:`random_urdf`) written to ``tmp_dir`` and loaded with
    :func:`ftqp.load_robot`; ``xml`` holds the URDF text."""
    text = random_urdf(rng, **kw)
    path = Path(tmp_dir) / f"random_urdf{tag}.urdf"
    path.write_text(text)
    robot = ftqp.load_robot(path)
    return RandomRobot(robot=robot, kind="urdf", seed_info=f"urdf{tag}", xml=text, path=path)


# ---------------------------------------------------------------------------------------------
# configurations
# ---------------------------------------------------------------------------------------------


def sampling_ranges(
    robot: Robot, hinge_default: float = np.pi, slide_default: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint sampling box: the joint limits, or ±`hinge_default` rad / ±`slide_default` m
    for unlimited hinges / slides."""
    default = np.where(robot.jtype == 0, hinge_default, slide_default)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -default)
    hi = np.where(np.isfinite(robot.upper), robot.upper, default)
    return lo, hi


def random_q(
    robot: Robot, rng: np.random.Generator, hinge_default: float = np.pi, slide_default: float = 0.5
) -> np.ndarray:
    """A configuration uniformly sampled within the joint limits (unlimited joints: see
    :func:`sampling_ranges`)."""
    lo, hi = sampling_ranges(robot, hinge_default, slide_default)
    return rng.uniform(lo, hi)
