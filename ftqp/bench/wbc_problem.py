"""The peers' acceleration-level problem (issue 14 §5) as ftqp builds it (:func:`problem`: the
problem of ``shared/reference/wbc/tsid_talos_bench.py``, TSID 1.10, on Talos or the meshless
humanoid; :mod:`ftqp.bench.wbc` has its terms), and the environment TSID's processes run in
(:func:`tsid_env`). :mod:`ftqp.bench.wbc` times it; :mod:`ftqp.bench.wbc_same_problem` checks it
against TSID's solution."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

HUMANOID = Path(__file__).resolve().parents[2] / "configs" / "robots" / "humanoid.xml"

#: Talos half-sitting (configs/talos_reach.yaml's initial q: soles flat on z = 0)
TALOS_Q = {
    "floating_base_z": 1.01927218,
    "torso_2_joint": 0.006761,
    "arm_left_1_joint": 0.25847,
    "arm_left_2_joint": 0.173046,
    "arm_left_3_joint": -0.0002,
    "arm_left_4_joint": -0.525366,
    "arm_left_7_joint": 0.1,
    "arm_right_1_joint": -0.25847,
    "arm_right_2_joint": -0.173046,
    "arm_right_3_joint": 0.0002,
    "arm_right_4_joint": -0.525366,
    "arm_right_7_joint": 0.1,
    "leg_left_3_joint": -0.411354,
    "leg_left_4_joint": 0.859395,
    "leg_left_5_joint": -0.448041,
    "leg_right_3_joint": -0.411354,
    "leg_right_4_joint": 0.859395,
    "leg_right_5_joint": -0.448041,
}


def problem(name: str, q0=None, reg_acceleration: float = 1e-6, reg_force: float = 1e-5):
    """(robot, controller, q0) of the benchmark problem on `name` (talos | humanoid); `q0` (MuJoCo's
    qpos layout) replaces the start (the same-problem check's TSID state)."""
    import ftqp
    from ftqp.control.acceleration import AccelerationController, AccelerationParams
    from ftqp.control.tasks import ComTask, ContactTask, FrameTask, PostureTask

    if name == "talos":
        robot = ftqp.load_robot("example-robot-data:talos_reduced", base="floating", compiler={"fusestatic": False})
        sole = [[-0.10, -0.065, 0.0], [-0.10, 0.065, 0.0], [0.10, -0.065, 0.0], [0.10, 0.065, 0.0]]
        feet = [("left_sole_link", {"points": sole}), ("right_sole_link", {"points": sole})]
        # TSID's hand frame is the joint frame of gripper_right_joint: this body's frame
        hand, tau_scale = "gripper_right_motor_double_link", 1.45
        start = robot.neutral()
        for k, val in TALOS_Q.items():
            start[robot.qpos_names.index(k)] = val
    else:
        robot = ftqp.load_robot(HUMANOID)
        feet = [("left_foot", {}), ("right_foot", {})]
        hand, tau_scale = "right_hand", 1.0
        start = robot.keyframe("stand")
    if q0 is not None:
        start = np.asarray(q0, dtype=float)
    tasks = [ContactTask(f"contact_{f}", f, mu=0.3, f_min=5.0, **kw) for f, kw in feet]
    tasks += [
        ComTask("com", axes=("x", "y", "z"), weight=1.0, kp=10.0),
        PostureTask("posture", weight=0.1, kp=1.0, kd=2.0),
    ]
    hand_task = FrameTask("hand", hand, track="pose", weight=1.0, kp=30.0)
    tasks.append(hand_task)
    params = AccelerationParams(
        dt=0.002,
        contact_gain=2 * np.sqrt(10.0),
        reg_acceleration=reg_acceleration,
        reg_force=reg_force,
        solver="daqp",
        type="minimum_norm",
        # TSID's dynamics are continuous (no plant step): the plant's implicit damping h·D left out
        implicit_damping=False,
    )
    ctl = AccelerationController(robot, tasks, params=params)
    ctl.actuation.upper *= tau_scale
    ctl.actuation.lower *= tau_scale
    ctl.joint_bounds.vmax *= 0.8
    ctl.reset(start)
    pos, rot = hand_task.target
    hand_task.target = (pos + np.array([0.1, 0.0, 0.1]), rot)
    return robot, ctl, start


def tsid_env(robot: str, n: int) -> dict:
    """The environment of a TSID process: its robot (``talos`` or ``g1``), N steps, one BLAS/OpenMP thread."""
    env = dict(os.environ, ROBOT="talos" if robot == "talos" else "g1", N=str(n))
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(k, "1")  # TSID's solve takes 15 ms, not 0.2, with threads fighting a loaded machine
    return env


__all__ = ["HUMANOID", "TALOS_Q", "problem", "tsid_env"]
