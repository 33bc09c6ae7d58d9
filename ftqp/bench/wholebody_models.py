"""Whole-body problems of chosen size for ``ftqp bench wholebody --scaling``: generated trees and the Panda.

Two generated families (meshless MJCF written to a folder, with a run config beside it), so that every
nv from 7 to 44 has a row:

* ``arm`` (nv ≤ 20): a fixed-base chain of nv hinges (axes cycling z, y, y, z, y, x), the hand on a
  hard position task along a 5 cm line, a soft posture task (weight 0.01), the torque measure on every
  joint (normalised weights), joint limits and a 2 rad/s rate cap;
* ``floating`` (nv ≥ 21): a free base with two 6-joint legs, a right arm of up to 7 joints, then a left
  arm of up to 7, then a torso chain of up to 12: the standard task set of ``humanoid_reach`` — both
  feet in 6D contact, the right hand on a hard position line, posture (0.01), ``com_support`` on the
  feet's corners (margin 2 cm), the torque measure on the right arm, a base velocity limit and a
  3 rad/s rate cap.

:func:`panda_config` is the real fixed-base Panda (``configs/robots/panda.xml``) with the same task set
as the ``arm`` family.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

_ARM_AXES = ("0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0", "1 0 0")
_LEG = (("hip_yaw", "0 0 1"), ("hip_roll", "1 0 0"), ("hip_pitch", "0 1 0"))
_LIMB = (("shoulder_pitch", "0 1 0"), ("shoulder_roll", "1 0 0"), ("shoulder_yaw", "0 0 1"))
_WRIST = (("wrist_yaw", "0 0 1"), ("wrist_pitch", "0 1 0"), ("wrist_roll", "1 0 0"))
_TORSO_AXES = ("0 0 1", "0 1 0", "1 0 0")


def floating_split(nv: int) -> tuple[int, int, int]:
    """(right arm, left arm, torso) joints of a floating tree of nv dofs (6 base + 2 × 6 leg joints)."""
    rest = nv - 18
    if not 3 <= rest <= 26:
        raise ValueError(f"floating trees have nv from 21 to 44, got {nv}")
    right = min(7, rest)
    left = min(7, rest - right)
    return right, left, rest - right - left


def _j(name: str, axis: str, lo: float = -2.0, hi: float = 2.0) -> str:
    return f'<joint name="{name}" axis="{axis}" range="{lo} {hi}"/>'


def arm_mjcf(nv: int) -> tuple[str, dict[str, float]]:
    """A fixed-base chain of nv hinges (MJCF text) and its start (joint name → value)."""
    link = 1.0 / nv
    body, close, start = [], [], {}
    for i in range(nv):
        name, axis = f"j{i + 1}", _ARM_AXES[i % len(_ARM_AXES)]
        pos = "0 0 0.1" if i == 0 else f"0 0 {link:.6g}"
        body.append(
            f'<body name="link{i + 1}" pos="{pos}">{_j(name, axis, -2.5, 2.5)}'
            f'<geom type="capsule" fromto="0 0 0 0 0 {link:.6g}" size="0.03"/>'
        )
        close.append("</body>")
        start[name] = 0.35 if axis == "0 1 0" else 0.1
    body.append(f'<site name="hand" pos="0 0 {link:.6g}"/>')
    xml = (
        f'<mujoco model="arm{nv}"><compiler angle="radian"/><option gravity="0 0 -9.81"/><worldbody>'
        + "".join(body)
        + "".join(close)
        + "</worldbody></mujoco>"
    )
    return xml, start


def _leg(side: str, y: float) -> str:
    s = side[0]
    parts = [f'<body name="{s}_hip" pos="0 {y} -0.05">']
    parts += [_j(f"{s}_{n}", a) for n, a in _LEG]
    parts.append('<geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.05"/>')
    parts.append(f'<body name="{s}_shin" pos="0 0 -0.4">{_j(f"{s}_knee", "0 1 0", 0.0, 2.5)}')
    parts.append('<geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04"/>')
    parts.append(f'<body name="{side}_foot" pos="0 0 -0.4">')
    parts += [_j(f"{s}_ankle_pitch", "0 1 0"), _j(f"{s}_ankle_roll", "1 0 0")]
    parts.append('<geom type="box" pos="0.03 0 -0.03" size="0.09 0.05 0.02"/>')
    corners = ((0.12, 0.05), (0.12, -0.05), (-0.06, 0.05), (-0.06, -0.05))
    parts += [f'<site name="{side}_foot_c{k}" pos="{x} {cy} -0.05"/>' for k, (x, cy) in enumerate(corners)]
    parts.append("</body></body></body>")
    return "".join(parts)


def _arm(side: str, y: float, n: int) -> str:
    s = side[0]
    joints = [_j(f"{s}_{nm}", a) for nm, a in _LIMB[: min(n, 3)]]
    parts = [f'<body name="{s}_upper" pos="0 {y} 0">', *joints]
    parts.append('<geom type="capsule" fromto="0 0 0 0 0 -0.25" size="0.035"/>')
    parts.append(f'<body name="{s}_fore" pos="0 0 -0.25">')
    if n >= 4:
        parts.append(_j(f"{s}_elbow", "0 1 0", -2.5, 0.0))
    parts.append('<geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.03"/>')
    parts.append(f'<body name="{s}_wrist" pos="0 0 -0.22">')
    parts += [_j(f"{s}_{nm}", a) for nm, a in _WRIST[: max(0, n - 4)]]
    parts.append(f'<geom type="sphere" size="0.04"/><site name="{side}_hand" pos="0 0 -0.06"/>')
    parts.append("</body></body></body>")
    return "".join(parts)


def floating_mjcf(nv: int) -> tuple[str, dict[str, float]]:
    """A floating tree of nv dofs (MJCF text; see the module text) and its stand (joint name → value)."""
    right, left, torso = floating_split(nv)
    chest = ['<body name="chest" pos="0 0 0.1">']
    close = "</body>"
    for k in range(torso):
        chest.append(f'<body name="torso{k + 1}" pos="0 0 {0.3 / max(torso, 1):.6g}">')
        chest.append(_j(f"torso{k + 1}", _TORSO_AXES[k % 3], -0.5, 0.5))
        chest.append('<geom type="sphere" size="0.05" mass="1"/>')
        close += "</body>"
    chest.append('<geom type="box" pos="0 0 0.15" size="0.08 0.15 0.12"/>')
    chest.append('<body name="shoulders" pos="0 0 0.3">')
    chest.append(_arm("right", -0.2, right))
    if left:
        chest.append(_arm("left", 0.2, left))
    chest.append("</body>" + close)
    xml = (
        f'<mujoco model="floating{nv}"><compiler angle="radian"/><option gravity="0 0 -9.81"/><worldbody>'
        '<body name="pelvis" pos="0 0 0.9"><freejoint name="floating_base"/>'
        '<geom type="box" size="0.08 0.14 0.06"/>'
        + _leg("left", 0.1)
        + _leg("right", -0.1)
        + "".join(chest)
        + "</body></worldbody></mujoco>"
    )
    stand = {}
    for s in ("l", "r"):
        stand.update({f"{s}_hip_pitch": -0.3, f"{s}_knee": 0.6, f"{s}_ankle_pitch": -0.3})
        stand.update({f"{s}_shoulder_pitch": -0.3, f"{s}_elbow": -1.2})
    return xml, stand


def _start(model: mujoco.MjModel, values: dict[str, float]) -> np.ndarray:
    q = np.array(model.qpos0, dtype=float)
    for name, v in values.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid >= 0:
            q[model.jnt_qposadr[jid]] = v
    return q


def _site(model: mujoco.MjModel, q: np.ndarray, site: str) -> list[float]:
    d = mujoco.MjData(model)
    d.qpos[:] = q
    mujoco.mj_kinematics(model, d)
    return [float(x) for x in d.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)]]


def _line(start: list[float], delta=(0.05, -0.03, 0.05), duration: float = 2.0) -> dict:
    return {
        "type": "line",
        "start": start,
        "end": [a + b for a, b in zip(start, delta, strict=True)],
        "duration": duration,
    }


def _joints(model: mujoco.MjModel, prefix: str = "") -> list[str]:
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    return [n for j, n in enumerate(names) if model.jnt_type[j] == hinge and n.startswith(prefix)]


def _arm_joints(model: mujoco.MjModel, prefix: str) -> list[str]:
    names = {f"{prefix}{n}" for n, _ in (*_LIMB, ("elbow", ""), *_WRIST)}
    return [n for n in _joints(model, prefix) if n in names]


def arm_task_config(robot: str | Path, model: mujoco.MjModel, q0: np.ndarray, hand: str, name: str) -> dict:
    """The ``arm`` task set on a fixed-base model (see the module text) as a run-config mapping."""
    return {
        "name": name,
        "robot": str(robot),
        "dt": 0.01,
        "initial": {"q": [float(x) for x in q0]},
        "tasks": [
            {
                "type": "frame",
                "name": "hand",
                "hard": True,
                "frame": hand,
                "track": "position",
                "path": _line(_site(model, q0, hand)),
            },
            {"type": "posture", "name": "posture", "weight": 0.01},
        ],
        "measure": {"kind": "torque", "weights": "normalized", "joints": _joints(model)},
        "controller": {"type": "qp", "cost": "gradient", "gain": 1.0, "feedback_gain": 10.0, "rate_cap": 2.0},
        "plots": {"enabled": False},
    }


def floating_task_config(robot: str | Path, model: mujoco.MjModel, q0: np.ndarray, name: str) -> dict:
    """The ``floating`` task set (``humanoid_reach``'s) as a run-config mapping."""
    corners = [f"{side}_foot_c{k}" for side in ("left", "right") for k in range(4)]
    return {
        "name": name,
        "robot": {"path": str(robot), "base": "floating"},
        "dt": 0.005,
        "initial": {"q": [float(x) for x in q0]},
        "tasks": [
            {"type": "contact", "name": "left_foot", "frame": "left_foot"},
            {"type": "contact", "name": "right_foot", "frame": "right_foot"},
            {
                "type": "frame",
                "name": "right_hand",
                "hard": True,
                "frame": "right_hand",
                "track": "position",
                "path": _line(_site(model, q0, "right_hand")),
            },
            {"type": "posture", "name": "posture", "weight": 0.01},
        ],
        "limits": [{"type": "com_support", "sites": corners, "margin": 0.02}],
        "measure": {"kind": "torque", "weights": "normalized", "joints": _arm_joints(model, "r_")},
        "controller": {
            "type": "qp",
            "cost": "gradient",
            "gain": 1.0,
            "feedback_gain": 10.0,
            "rate_cap": 3.0,
            "base_velocity_limit": {"linear": 1.0, "angular": 2.0},
        },
        "plots": {"enabled": False},
    }


def generated_config(nv: int, folder: str | Path) -> tuple[str, dict]:
    """(family, run-config mapping) of the generated problem with nv dofs; its MJCF is written to folder."""
    if not 7 <= nv <= 44:
        raise ValueError(f"generated problems have nv from 7 to 44, got {nv}")
    family = "arm" if nv <= 20 else "floating"
    xml, values = arm_mjcf(nv) if family == "arm" else floating_mjcf(nv)
    path = Path(folder) / f"{family}{nv}.xml"
    path.write_text(xml)
    model = mujoco.MjModel.from_xml_string(xml)
    q0 = _start(model, values)
    if family == "arm":
        return family, arm_task_config(path, model, q0, "hand", f"arm{nv}")
    if model.njnt and model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE:
        q0[:3] = model.body_pos[1]
    return family, floating_task_config(path, model, q0, f"floating{nv}")


def panda_config(robot: str | Path) -> dict:
    """The real Panda (fixed base) with the ``arm`` task set, started inside the middle of its ranges."""
    model = mujoco.MjModel.from_xml_path(str(robot))
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    limited = model.jnt_limited.astype(bool)
    q0 = np.where(limited, 0.5 * (lo + hi), 0.0)[: model.nq].copy()
    q0[3] = min(q0[3], -1.2) if limited[3] else q0[3]
    return arm_task_config(Path(robot).resolve(), model, q0, "ee", "panda")


__all__ = [
    "arm_mjcf",
    "arm_task_config",
    "floating_mjcf",
    "floating_split",
    "floating_task_config",
    "generated_config",
    "panda_config",
]
