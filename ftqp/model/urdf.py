"""URDF files as MuJoCo loads them for ftqp (:func:`ftqp.model.robot.load_robot`): the compiler
options a URDF may be given (:data:`URDF_COMPILER_OPTIONS`, :func:`urdf_compiler`), whether it
describes a floating-base robot (:func:`urdf_base`), its meshes stripped and mimic joints welded
(:func:`_urdf_text`, :func:`_weld_mimic`), its ``<limit velocity>`` (:func:`urdf_velocity_limits`),
MuJoCo's inertia errors with the option that fixes each (:func:`_mujoco_error`), and the URDFs of
the optional example-robot-data package (:func:`example_robot_data_urdf`)."""

from __future__ import annotations

import difflib
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ftqp.errors import ConfigError


def urdf_velocity_limits(urdf: str | ET.Element) -> dict[str, float]:
    """``{joint: velocity}`` from a URDF's ``<joint><limit velocity="..."/></joint>`` (text or parsed
    root; positive finite values only; fixed joints left out). MuJoCo's URDF import drops them."""
    out: dict[str, float] = {}
    root = ET.fromstring(urdf) if isinstance(urdf, str) else urdf
    for joint in root.iter("joint"):
        lim = joint.find("limit")
        name = joint.get("name")
        if lim is None or name is None or joint.get("type") == "fixed":
            continue
        try:
            v = float(lim.get("velocity", "nan"))
        except ValueError:
            continue
        if np.isfinite(v) and v > 0:
            out[name] = v
    return out


#: MuJoCo ``<compiler>`` attributes a URDF can be given (``load_robot(path, compiler={...})``,
#: ``robot: {path: ..., compiler: {...}}`` in a run config), with what each accepts. ftqp removes
#: ``<visual>`` and ``<collision>`` before import (meshes are not needed for the measures), so
#: ``discardvisual`` and ``inertiafromgeom`` have no geometry to act on.
URDF_COMPILER_OPTIONS: dict[str, str] = {
    "balanceinertia": "true | false (MuJoCo moves an inertia violating A + B >= C to the nearest valid one)",
    "boundmass": "a number >= 0 (kg): lower bound on the mass of moving bodies",
    "boundinertia": "a number >= 0 (kg m^2): lower bound on the principal inertias of moving bodies",
    "discardvisual": "true | false",
    "fusestatic": "true | false (MuJoCo's URDF default true: links on fixed joints merge into their parent; "
    "false keeps them as bodies, e.g. tool frames)",
    "inertiafromgeom": "true | false | auto",
    "angle": "radian (URDF angles are radians)",
}


class CompilerOptionError(ValueError):
    """A compiler option that MuJoCo's URDF import does not take, or a bad value; ``key`` names it."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def urdf_compiler(options: Mapping[str, Any] | None) -> dict[str, str]:
    """`options` (name -> value) as ``<compiler>`` attribute strings, or a
    :class:`CompilerOptionError` naming the option and what is allowed (:data:`URDF_COMPILER_OPTIONS`)."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise CompilerOptionError("", f"compiler options must be a mapping of option to value, got {options!r}")
    out: dict[str, str] = {}
    for key, v in options.items():
        if key not in URDF_COMPILER_OPTIONS:
            allowed = "; ".join(f"{k}: {w}" for k, w in URDF_COMPILER_OPTIONS.items())
            raise CompilerOptionError(str(key), f"unknown compiler option '{key}'; allowed: {allowed}")
        what = URDF_COMPILER_OPTIONS[key]
        if key in ("boundmass", "boundinertia"):
            if isinstance(v, str):  # YAML 1.1 reads 1e-4 (no dot) as a string
                try:
                    v = float(v)
                except ValueError:
                    pass
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v < float("inf")
            text = repr(float(v)) if ok else ""
        elif key == "inertiafromgeom":
            ok = isinstance(v, bool) or v == "auto"
            text = ("true" if v else "false") if isinstance(v, bool) else "auto"
        elif key == "angle":
            ok, text = v == "radian", "radian"
        else:
            ok = isinstance(v, bool)
            text = "true" if v else "false"
        if not ok:
            raise CompilerOptionError(str(key), f"compiler option {key} = {v!r}; allowed: {what}")
        out[key] = text
    return out


_LEG_WORDS = ("leg", "hip", "knee", "ankle", "foot", "feet", "thigh", "calf", "shin")
_FLY_WORDS = ("rotor", "propeller", "flying", "quadrotor", "multirotor", "drone")


def _words(name: str) -> list[str]:
    """Lower-case words of a link or joint name (split at non-letters and camelCase humps)."""
    return [w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+", name)]


def _has_word(names, words) -> bool:
    return any(w == k or w.startswith(k) or w.endswith(k) for n in names for w in _words(n) for k in words)


def urdf_base(root: ET.Element) -> tuple[str, str]:
    """("fixed" | "floating", why): whether a URDF describes a fixed-base or a floating-base robot.

    MuJoCo's URDF import attaches the root link to the world, whatever the robot, so this is
    decided from the URDF's content, in order:

    1. a joint of type ``floating`` declares a floating base;
    2. a root link called ``world`` declares a fixed base (the URDF convention for a mounted robot);
    3. legs: the rigid base (the root link and the links fixed to it) carries two or more
       movable branches whose link or joint names contain leg words (leg, hip, knee, ankle,
       foot, feet, thigh, calf, shin; as a word or a word's start or end, e.g. ``LF_HIP``,
       ``upperleg``) -- a legged robot stands on its feet, not on its root;
    4. flight: a link or joint name with rotor, propeller, flying, quadrotor, multirotor or drone;
    5. otherwise fixed: arms and hands mounted at their root link, and wheeled bases described
       from their footprint on the floor (``base_footprint``: Tiago, PR2), taken as parked.

    On the 69 URDFs of example-robot-data 6.0.0 (``tests/model/test_urdf_zoo.py``) this agrees with the
    ``free_flyer`` flag of that package's Python loaders wherever they have one, except PR2 (a free
    flyer there; parked here, like Tiago, whose loader says fixed) and hector's quadrotor_base (no
    joints and no rotor names: refused for having no joints either way); the URDFs without a
    loader (G1, Centauro, the human model, Alexander, the small Romeos, iris, SO-ARM, xArm7, ...)
    get what they are (legged or flying: floating; arms: fixed).
    """
    links = [ln.get("name", "") for ln in root.findall("link")]
    joints = root.findall("joint")
    for j in joints:
        if j.get("type") == "floating":
            return "floating", f"joint '{j.get('name')}' is of type floating"
    child_of: dict[str, tuple[str, ET.Element]] = {}
    kids: dict[str, list[tuple[str, ET.Element]]] = {}
    for j in joints:
        par, chi = j.find("parent"), j.find("child")
        if par is None or chi is None:
            continue
        child_of[chi.get("link", "")] = (par.get("link", ""), j)
        kids.setdefault(par.get("link", ""), []).append((chi.get("link", ""), j))
    roots = [ln for ln in links if ln not in child_of]
    if len(roots) != 1:
        return "fixed", "no single root link"
    if roots[0] == "world":
        return "fixed", "its root link is 'world'"
    base, todo, branches = {roots[0]}, [roots[0]], []
    while todo:
        ln = todo.pop()
        for c, j in kids.get(ln, []):
            if j.get("type") == "fixed":
                base.add(c)
                todo.append(c)
            else:
                branches.append((c, j))

    def subtree_names(c: str, j: ET.Element) -> list[str]:
        names, stack = [j.get("name", "")], [c]
        while stack:
            ln = stack.pop()
            names.append(ln)
            for cc, jj in kids.get(ln, []):
                names.append(jj.get("name", ""))
                stack.append(cc)
        return names

    legs = [c for c, j in branches if _has_word(subtree_names(c, j), _LEG_WORDS)]
    if len(legs) >= 2:
        return "floating", f"its base '{roots[0]}' carries {len(legs)} legs ({', '.join(legs)})"
    names = links + [j.get("name", "") for j in joints]
    fly = [n for n in names if _has_word([n], _FLY_WORDS)]
    if fly:
        return "floating", f"it flies (names {', '.join(fly[:4])}{', ...' if len(fly) > 4 else ''})"
    return "fixed", f"its root link '{roots[0]}' is its mounting"


def _strip_urdf_meshes(text: str, compiler: Mapping[str, str] | None = None) -> str:
    """URDF text without <visual>/<collision> (meshes are not needed for the measures), with the
    ``<mujoco><compiler>`` attributes `compiler` (strings, see :func:`urdf_compiler`)."""
    return _urdf_text(ET.fromstring(text), compiler)


def _urdf_text(root: ET.Element, compiler: Mapping[str, str] | None = None) -> str:
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in list(link.findall(tag)):
                link.remove(el)
    mj = root.find("mujoco")
    if mj is None:
        mj = ET.SubElement(root, "mujoco")
    comp = mj.find("compiler")
    if comp is None:
        comp = ET.SubElement(mj, "compiler")
    comp.set("discardvisual", "true")
    for k, v in (compiler or {}).items():
        comp.set(k, v)
    return ET.tostring(root, encoding="unicode")


def _weld_mimic(spec: mujoco.MjSpec, path: Path) -> list[str]:
    """Delete the follower joint of each URDF ``<mimic>`` (MuJoCo made each a joint equality) and
    the equality: the follower's link is then rigid with its parent at the joint's zero
    position. Returns the followers."""
    followers = []
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT:
            followers.append(eq.name1)
            spec.delete(eq)
    for name in followers:
        j = spec.joint(name)
        if j is not None:
            spec.delete(j)
    if followers:
        warnings.warn(
            f"{path}: joints {', '.join(followers)} mimic other joints (URDF <mimic>, usually gripper fingers); "
            "ftqp holds them at their zero position: they are not commanded and not measured",
            stacklevel=3,
        )
    return followers


_INERTIA_HINTS = (
    (
        "A + B >= C",
        'set compiler: {balanceinertia: true} (load_robot(path, compiler={"balanceinertia": True}); '
        "--compiler balanceinertia=true)",
    ),
    (
        "larger than mjMINVAL",
        'set compiler: {boundmass: 1e-4, boundinertia: 1e-6} (load_robot(path, compiler={"boundmass": 1e-4, '
        '"boundinertia": 1e-6}))',
    ),
    (
        "positive eigenvalues",
        "a principal moment of this inertia is zero or negative: set compiler: {boundinertia: 1e-6, "
        "balanceinertia: true} to lift zero ones; a negative one is an error in the link's <inertia>, which no "
        "option fixes",
    ),
)


def _mujoco_error(exc: Exception, urdf: bool) -> str:
    text = " ".join(str(exc).split())
    if urdf:
        for needle, hint in _INERTIA_HINTS:
            if needle in text:
                return f"MuJoCo cannot load this model: {text}; {hint}"
    return f"MuJoCo cannot load this model: {text}"


ERD_PREFIX = "example-robot-data:"


def example_robot_data_urdf(name: str) -> Path:
    """The URDF ``<name>.urdf`` shipped by the optional package example-robot-data (``pip install
    'ftqp[robots]'``), e.g. ``panda`` or ``ur5_robot``; ``load_robot("example-robot-data:panda")``."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ConfigError(
            f"robot '{ERD_PREFIX}{name}' needs the optional package example-robot-data, which is not installed: "
            "pip install 'ftqp[robots]'"
        ) from None
    urdfs = [f for f in dist.files or [] if f.name.endswith(".urdf") and "/robots/" in f"/{f}"]

    def rel(f) -> str:  # the path under robots/, without .urdf: anymal_b_simple_description/robots/anymal
        return str(f).replace("\\", "/").split("/robots/", 1)[1][: -len(".urdf")]

    key = name[: -len(".urdf")] if name.endswith(".urdf") else name
    if "/" in key:
        hits = [f for f in urdfs if rel(f) == key.strip("/") or rel(f).endswith("/" + key.strip("/"))]
    else:
        hits = [f for f in urdfs if f.name == f"{key}.urdf"]
    if len(hits) > 1:
        choices = ", ".join(f"{ERD_PREFIX}{rel(f)}" for f in sorted(hits, key=rel))
        raise ConfigError(
            f"robot '{ERD_PREFIX}{name}' is ambiguous: example-robot-data has {len(hits)} files {key}.urdf; "
            f"name one by its path: {choices}"
        )
    if not hits:
        names = sorted({f.name[: -len(".urdf")] for f in urdfs})
        stem = key.rsplit("/", 1)[-1]
        close = [n for n in names if n.startswith(stem)] + difflib.get_close_matches(stem, names, n=5, cutoff=0.6)
        close = list(dict.fromkeys(close))
        near = f"; close names: {', '.join(close)}" if close else ""
        raise ConfigError(f"example-robot-data has no robot '{name}'{near}; available: {', '.join(names)}")
    return Path(dist.locate_file(hits[0]))


__all__ = [
    "ERD_PREFIX",
    "URDF_COMPILER_OPTIONS",
    "CompilerOptionError",
    "example_robot_data_urdf",
    "urdf_base",
    "urdf_compiler",
    "urdf_velocity_limits",
]
