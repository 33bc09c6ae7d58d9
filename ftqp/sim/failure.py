"""Simulate a free-swinging failure in MuJoCo: what the measures predict, physically.

At rest at q, joint i loses its torque while every other joint is held (a huge rotor inertia,
and their positions put back every few steps: the hold of :mod:`ftqp.sim.plants`, ``hold_joints`` and
``pin``); the failed joint swings under gravity with viscous
damping until it settles. The result holds the first acceleration (the acceleration measure, 22),
the settled displacement (the swing angle, 38–39) and how far the end effector ends up from where
it was — the damage the paper's measures are meant to limit.

**Unstable equilibrium.** With the centre of mass of the joint's subtree directly above its axis
(e.g. planar3 upright) the gravity torque g_i (8) is zero, so nothing moves in an exact
simulation, yet the swing angle (38–39) is ±π: the joint stands balanced and any disturbance
swings it through the prediction. Such a joint (|g_i| at most 1e-6 of its largest gravity torque
over the swing, and |θ̂_i| > π/2) is flagged ``unstable_equilibrium`` and simulated from a
perturbation of :data:`PERTURBATION` rad in the direction of the predicted swing; the
displacement is still measured from q, and the time to leave the equilibrium is added to
``max_time``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from ftqp.errors import InputError
from ftqp.model.robot import Robot
from ftqp.sim.plants import HOLD_ARMATURE, hold_joints, pin

__all__ = ["EQUILIBRIUM_TOL", "HOLD_ARMATURE", "PERTURBATION", "FailureResult", "simulate_failure"]
#: rad: the disturbance that starts a joint at an unstable equilibrium swinging
PERTURBATION = 1e-6
#: |g_i| / (largest gravity torque of joint i over its swing) below which a joint whose predicted
#: swing exceeds π/2 is at an unstable equilibrium (the centre of mass within ~1e-6 rad of upright)
EQUILIBRIUM_TOL = 1e-6


@dataclass(frozen=True)
class FailureResult:
    """One simulated free-swinging failure at one configuration: the failed joint's first
    acceleration and settled displacement in MuJoCo, beside the measures' predictions."""

    joint: str
    first_acceleration: float  #: rad/s² (m/s² for a slide) right after the failure
    displacement: float  #: settled q_i − q_i(0), rad (m)
    ee_displacement: float  #: distance the end effector moved, m (nan without an end-effector frame)
    settled: bool
    time: float  #: simulated seconds
    #: the joint is balanced upright (zero gravity torque, predicted swing ≈ ±π): any disturbance swings
    #: it; the simulation started from a :data:`PERTURBATION` towards the predicted swing
    unstable_equilibrium: bool = False


def simulate_failure(
    robot: Robot,
    q,
    joint: str | int,
    *,
    damping_ratio: float = 2.0,
    max_time: float = 60.0,
    tol: float = 1e-7,
) -> FailureResult:
    """Free-swinging failure of `joint` at rest at `q` (MuJoCo, implicit integrator).

    Damping on the failed joint is ``damping_ratio`` times the critical value of its small
    oscillation about the hanging position (so it settles without swinging past it); joint limits,
    contacts and actuators are off. ``settled`` is False if qvel has not dropped below `tol`
    within `max_time`. At an unstable equilibrium (see the module docstring) the joint starts from a
    small perturbation towards the predicted swing and ``unstable_equilibrium`` is True.
    """
    q = robot.check_q(q)
    if isinstance(joint, str):
        if joint not in robot.joint_names:
            raise InputError(f"unknown joint '{joint}'; joints: {', '.join(robot.joint_names)}")
        i = robot.joint_names.index(joint)
    else:
        i = int(joint)
        if not 0 <= i < robot.nq:
            raise InputError(f"joint index {i} out of range 0..{robot.nq - 1}")
    if robot.jtype[i] != 0:
        raise InputError(
            f"joint '{robot.joint_names[i]}' is prismatic: with gravity along it there is no rest position "
            "to swing to (use the torque or acceleration measure)"
        )
    m = copy.deepcopy(robot.model)
    m.opt.disableflags |= int(
        mujoco.mjtDisableBit.mjDSBL_LIMIT | mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_ACTUATION
    )
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT
    m.dof_damping[:] = 0.0
    m.dof_frictionloss[:] = 0.0
    m.jnt_stiffness[:] = 0.0
    others = np.arange(robot.nq) != i
    m.dof_armature[:] = 0.0
    hold_joints(m, others)  # the hold of ftqp.sim.plants: an infinite rotor on every other joint
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    first = float(d.qacc[i])
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    M_ii = float(full[i, i])
    # the failed joint is a pendulum: stiffness about its hanging position |s_i×z_i|·|ĝ×z_i|
    stiffness = _restoring(robot, q, i)
    ee = _ee_point(robot, m, d)
    if stiffness <= 1e-12 * max(1.0, M_ii):  # axis along gravity or COM on the axis: no motion
        return FailureResult(robot.joint_names[i], first, 0.0, 0.0 if ee is not None else float("nan"), True, 0.0)
    c = damping_ratio * 2.0 * np.sqrt(stiffness * M_ii)
    m.dof_damping[i] = c
    period = 2 * np.pi * np.sqrt(M_ii / stiffness)
    m.opt.timestep = min(0.002, period / 200)
    # unstable equilibrium: g_i = 0 with the predicted swing ≈ ±π (38-39)
    from ftqp.measures.jointwise import jointwise

    swing = float(jointwise(robot, q).swing[i])
    unstable = abs(float(d.qfrc_bias[i])) <= EQUILIBRIUM_TOL * stiffness and abs(swing) > np.pi / 2
    if unstable:
        d.qpos[i] = q[i] + np.copysign(PERTURBATION, swing)
        mujoco.mj_forward(m, d)
        # leaving it: M θ'' + c θ' − k θ = 0 grows as e^{λt}, λ = (√(c² + 4Mk) − c) / 2M
        lam = (np.sqrt(c * c + 4.0 * M_ii * stiffness) - c) / (2.0 * M_ii)
        max_time = max_time + float(np.log(1.0 / PERTURBATION) / lam)
    t, settled = 0.0, False
    zeros = np.zeros(robot.nq)
    while t < max_time:
        for _ in range(50):
            mujoco.mj_step(m, d)
        pin(d, others, q, zeros)  # back on q at rest: removes the armature hold's tiny drift
        t = float(d.time)
        if abs(d.qvel[i]) < tol and abs(d.qacc[i]) < 10 * tol / max(m.opt.timestep, 1e-9):
            settled = True
            break
    mujoco.mj_forward(m, d)
    ee_after = _ee_point(robot, m, d)
    return FailureResult(
        joint=robot.joint_names[i],
        first_acceleration=first,
        displacement=float(d.qpos[i] - q[i]),
        ee_displacement=float(np.linalg.norm(ee_after - ee)) if ee is not None else float("nan"),
        settled=settled,
        time=t,
        unstable_equilibrium=bool(unstable),
    )


def _restoring(robot: Robot, q: np.ndarray, i: int) -> float:
    """|s_i × z_i|·|ĝ × z_i|: the largest gravity torque of hinge i over its swing (the pendulum's
    stiffness about the hanging position)."""
    robot._qpos[:] = q
    mujoco.mj_kinematics(robot.model, robot.data)
    j = int(robot.joint_ids[i])  # MuJoCo's joint id of hinge/slide joint i
    z = robot.data.xaxis[j]
    # first moment of the bodies moved by joint i about its anchor
    bodies = robot.sub_idx[robot.sub_ptr[i] : robot.sub_ptr[i + 1]]
    s = (robot.body_mass[bodies, None] * (robot.data.xipos[bodies] - robot.data.xanchor[j])).sum(axis=0)
    return float(np.linalg.norm(np.cross(s, z)) * np.linalg.norm(np.cross(-robot.gravity, z)))


def _ee_point(robot: Robot, m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray | None:
    if robot.ee_frame is None:
        return None
    obj, idx = robot.frame(robot.ee_frame)
    return (d.site_xpos[idx] if obj == mujoco.mjtObj.mjOBJ_SITE else d.xpos[idx]).copy()
