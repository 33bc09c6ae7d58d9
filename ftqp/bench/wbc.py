"""One acceleration-level step timed on the peers' problem (issue 14 §5): ``python -m ftqp.bench.wbc``.

The problem of ``shared/reference/wbc/tsid_talos_bench.py`` (TSID 1.10): two 6D sole contacts as 4
corner points with 3D forces in pyramids (μ = 0.3, f_min = 5 N, force regularisation 1e-5), a CoM
task (K_p 10, weight 1), a posture task (K_p 1, K_d 2, weight 0.1), a right-hand pose task 10 cm
forward and 10 cm up from its start (K_p 30, weight 1), torque limits (Talos: 1.45 × the URDF
effort, as the TSID script) and joint velocity bounds (0.8 × the limits); integrated with the QP's
own accelerations (v ← v + dt v̇, q ← q ⊕ dt (v + ½dt v̇)), dt = 2 ms, no physics engine. Robots:
example-robot-data Talos (``talos_reduced``, fusestatic off; needs the robots extra) and the
meshless humanoid. Printed per robot: the QP size, the median and 10–90 % range of one
``controller.step`` (kinematics, M and h, every task, contacts, the fault term when on, build,
solve, τ recovery) and of ``controller.build`` alone, over N steps with the first 50 dropped
(``time.perf_counter``), the load average and the library versions.

**Beside TSID.** TSID needs its own venv (``shared/reference/wbc/README.md``: pin 4.0.0,
libpinocchio 4.0.0, the libtsid 1.10.0 wheel renamed to py3-none, ``pip install --no-deps
tsid==1.10.0``). Give its python with ``--tsid-python`` (or ``FTQP_TSID_PYTHON``) and the TSID
script with ``--tsid-script`` (or ``FTQP_TSID_SCRIPT``); its output is printed after ftqp's, from
the same run (``ROBOT=g1`` for the humanoid row: TSID's G1, the robot the humanoid is modelled on),
with one BLAS/OpenMP thread (with several on this 2-core machine TSID's solve median was 15 ms).
Without them the bench says how to make the venv and times ftqp alone. Not done: the check that
ftqp's ``minimum_norm`` solution equals TSID's where the weights are identical.

Measured 2026-12-24 (load average 8.4 on 2 cores, one thread each, n = 1000): Talos, the same QP
size as TSID's (62 variables, 18 equalities, 104 inequalities): ftqp 1030 µs median (build 674 µs:
Python, not compiled), TSID 251 µs (computeProblemData 57, solve 185): ftqp is 4.1× TSID, not the
≤ 0.5× of issue 14 §5. Humanoid (58/18/96) 1552 µs beside TSID's G1 (59/18/98) 339 µs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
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
TSID_HELP = (
    "TSID not given: make its venv as shared/reference/wbc/README.md says (python3 -m venv tsid-venv; "
    "tsid-venv/bin/pip install pin==4.0.0 libpinocchio==4.0.0 <libtsid-1.10.0 wheel renamed py3-none>; "
    "tsid-venv/bin/pip install eiquadprog; tsid-venv/bin/pip install --no-deps tsid==1.10.0; tsid-venv/bin/pip "
    "install example-robot-data) and pass --tsid-python "
    "tsid-venv/bin/python --tsid-script tsid_talos_bench.py"
)


def problem(name: str):
    """(robot, controller, q0) of the benchmark problem on `name` (talos | humanoid)."""
    import ftqp
    from ftqp.control.acceleration import AccelerationController, AccelerationParams
    from ftqp.control.tasks import ComTask, ContactTask, FrameTask, PostureTask

    if name == "talos":
        robot = ftqp.load_robot("example-robot-data:talos_reduced", base="floating", compiler={"fusestatic": False})
        sole = [[-0.10, -0.065, 0.0], [-0.10, 0.065, 0.0], [0.10, -0.065, 0.0], [0.10, 0.065, 0.0]]
        feet = [("left_sole_link", {"points": sole}), ("right_sole_link", {"points": sole})]
        hand, tau_scale = "wrist_right_ft_tool_link", 1.45
        q0 = robot.neutral()
        for k, val in TALOS_Q.items():
            q0[robot.qpos_names.index(k)] = val
    else:
        robot = ftqp.load_robot(HUMANOID)
        feet = [("left_foot", {}), ("right_foot", {})]
        hand, tau_scale = "right_hand", 1.0
        q0 = robot.keyframe("stand")
    tasks = [ContactTask(f"contact_{f}", f, mu=0.3, f_min=5.0, **kw) for f, kw in feet]
    tasks += [
        ComTask("com", axes=("x", "y", "z"), weight=1.0, kp=10.0),
        PostureTask("posture", weight=0.1, kp=1.0, kd=2.0),
    ]
    hand_task = FrameTask("hand", hand, track="pose", weight=1.0, kp=30.0)
    tasks.append(hand_task)
    params = AccelerationParams(dt=0.002, contact_gain=2 * np.sqrt(10.0), reg_force=1e-5, solver="daqp")
    ctl = AccelerationController(robot, tasks, params=params)
    ctl.actuation.upper *= tau_scale
    ctl.actuation.lower *= tau_scale
    ctl.joint_bounds.vmax *= 0.8
    ctl.reset(q0)
    pos, rot = hand_task.target
    hand_task.target = (pos + np.array([0.1, 0.0, 0.1]), rot)
    return robot, ctl, q0


def time_ftqp(name: str, n: int = 2000, dt: float = 0.002) -> dict:
    robot, ctl, q = problem(name)
    v = np.zeros(robot.nv)
    steps, builds = [], []
    t = 0.0
    for _ in range(n):
        t0 = time.perf_counter()
        ctl.build(q, v, t)
        t1 = time.perf_counter()
        ctl.step(q, v, t)
        t2 = time.perf_counter()
        builds.append(t1 - t0)
        steps.append(t2 - t1)
        dv = ctl.info.vdot
        vm = v + 0.5 * dt * dv
        v = v + dt * dv
        q = robot.integrate(q, vm, dt)
        t += dt
    s, b = 1e6 * np.array(steps[50:]), 1e6 * np.array(builds[50:])
    return {
        "robot": name,
        "nv": robot.nv,
        "qp": {"variables": ctl.n, "equalities": ctl.m, "inequalities": ctl.p},
        "step_us": {
            "median": float(np.median(s)),
            "p10": float(np.percentile(s, 10)),
            "p90": float(np.percentile(s, 90)),
        },
        "build_us_median": float(np.median(b)),
        "steps": n,
        "weight_N": float(robot.model.body_subtreemass[0] * 9.81),
        "normal_force_sum_N": float(ctl.info.forces[:, 2].sum()),
        "hand_error_m": ctl.info.errors["hand"]["position_error"],
        "stuck_steps": ctl.stuck_steps,
        "scaled_steps": ctl.infeasible_steps,
    }


def main(argv=None) -> None:
    import mujoco

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="talos,humanoid")
    ap.add_argument("-n", type=int, default=2000)
    ap.add_argument("--tsid-python", default=os.environ.get("FTQP_TSID_PYTHON"))
    ap.add_argument("--tsid-script", default=os.environ.get("FTQP_TSID_SCRIPT"))
    a = ap.parse_args(argv)
    out = {
        "machine": {"cpu": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "load": os.getloadavg()},
        "versions": {"python": platform.python_version(), "mujoco": mujoco.__version__, "numpy": np.__version__},
        "ftqp": [time_ftqp(r, a.n) for r in a.robots.split(",")],
    }
    print(json.dumps(out, indent=2, allow_nan=False))
    if a.tsid_python and a.tsid_script:
        for r in a.robots.split(","):
            env = dict(os.environ, ROBOT="talos" if r == "talos" else "g1", N=str(a.n))
            for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
                env.setdefault(k, "1")  # TSID's solve takes 15 ms, not 0.2, with threads fighting a loaded machine
            res = subprocess.run([a.tsid_python, a.tsid_script], env=env, capture_output=True, text=True, check=False)
            print(f"--- TSID ({r}) ---\n{res.stdout}{res.stderr}")
    else:
        print(TSID_HELP)


if __name__ == "__main__":
    main()
