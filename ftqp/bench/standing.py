"""Standing in physics with the acceleration-level controller: the figures of issue 14 §3.

``python -m ftqp.bench.standing [--duration 10] [--timestep 0.001] [--model-contact]`` stands the
meshless humanoid (``configs/robots/humanoid.xml``, keyframe ``stand``) on the torque plant for
`duration` s with two 6D sole contacts (4 box corners each), a CoM task and a posture task,
the controller at the physics rate, and prints (JSON): the base drift (m) from t = 0 and from 1 s
on, the largest horizontal slip and lift of any sole corner (m, their sites), the least QP corner
normal force (N), the largest |τ|/limit, the stuck/scaled step counts and the median wall time of
one controller step (µs, ``time.perf_counter`` around ``controller.step``; the machine's load
average is printed beside it). Nothing is asserted: ``tests/sim/test_torque_plant.py`` asserts
the 1 s version.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import mujoco
import numpy as np

HUMANOID = Path(__file__).resolve().parents[2] / "configs" / "robots" / "humanoid.xml"


def stand(duration: float = 10.0, timestep: float = 0.001, model_contact: bool = False, robot_path=HUMANOID) -> dict:
    import ftqp
    from ftqp.control.acceleration import AccelerationController, AccelerationParams
    from ftqp.control.tasks import ComTask, ContactTask, PostureTask
    from ftqp.sim.torque_plant import MODEL_CONTACT, ContactSettings, TorquePlant

    robot = ftqp.load_robot(robot_path)
    tasks = [
        ContactTask("left_foot", "left_foot"),
        ContactTask("right_foot", "right_foot"),
        ComTask("com", axes=("x", "y", "z"), weight=10.0),
        PostureTask("posture", weight=1.0),
    ]
    ctl = AccelerationController(robot, tasks, params=AccelerationParams(dt=timestep))
    q0 = robot.keyframe("stand")
    ctl.reset(q0)
    plant = TorquePlant(
        robot, contacts=ctl.points, timestep=timestep, contact=MODEL_CONTACT if model_contact else ContactSettings()
    )
    plant.reset(q0)
    m, d = plant.model, plant.data
    sites = [
        mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s}_foot_c{i}") for s in ("left", "right") for i in range(4)
    ]
    c0 = d.site_xpos[sites].copy()
    b0 = d.qpos[:3].copy()
    rec = {"slip": 0.0, "lift": 0.0, "fmin": np.inf, "ratio": 0.0, "b1": None, "drift1": 0.0}
    times: list[float] = []
    upper = ctl.actuation.upper
    act = ctl.actuation.actuated

    class Timed:
        def step(self, q, v, t):
            t0 = time.perf_counter()
            tau = ctl.step(q, v, t)
            times.append(time.perf_counter() - t0)
            return tau

    def check(p):
        c = d.site_xpos[sites]
        rec["slip"] = max(rec["slip"], float(np.max(np.linalg.norm((c - c0)[:, :2], axis=1))))
        rec["lift"] = max(rec["lift"], float(np.max(c[:, 2] - c0[:, 2])))
        rec["fmin"] = min(rec["fmin"], float(ctl.info.forces[:, 2].min()))
        rec["ratio"] = max(rec["ratio"], float(np.max(np.abs(p.tau[act]) / upper[act])))
        if p.time >= 1.0:
            if rec["b1"] is None:
                rec["b1"] = d.qpos[:3].copy()
            rec["drift1"] = max(rec["drift1"], float(np.linalg.norm(d.qpos[:3] - rec["b1"])))

    plant.advance(Timed(), duration, check)
    return {
        "duration_s": duration,
        "timestep_s": timestep,
        "contact": "model" if model_contact else plant.describe()["contact"],
        "base_drift_m": float(np.linalg.norm(d.qpos[:3] - b0)),
        "base_drift_xyz_m": (d.qpos[:3] - b0).tolist(),
        "base_drift_after_1s_m": rec["drift1"],
        "max_corner_slip_m": rec["slip"],
        "max_corner_lift_m": rec["lift"],
        "least_qp_corner_force_N": rec["fmin"],
        "max_torque_ratio": rec["ratio"],
        "stuck_steps": ctl.stuck_steps,
        "scaled_steps": ctl.infeasible_steps,
        "step_us_median": 1e6 * float(np.median(times)),
        "step_us_p90": 1e6 * float(np.percentile(times, 90)),
        "load_average": os.getloadavg(),
        "cpus": os.cpu_count(),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--timestep", type=float, default=0.001)
    ap.add_argument("--model-contact", action="store_true", help="the model's own contact parameters")
    a = ap.parse_args(argv)
    print(json.dumps(stand(a.duration, a.timestep, a.model_contact), indent=2))


if __name__ == "__main__":
    main()
