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

``--reach``: humanoid_reach in physics (issue 14 §3's ``humanoid_reach_physics``, before the
pipeline ships it): the soles held, the right hand follows humanoid_reach's 0.21 m line (2 s,
trapezoid, hard, K_p 100), the base kept upright (soft), the CoM height (soft) and inside the 8
sole corners' polygon shrunk by 2 cm, a light posture, the torque measure of the right arm
(normalised weights on those 7 joints) as the fault term, beside ``minimum_norm``; 2.5 s at 1 ms.
Printed per controller: the run's mean f, the largest hand error, the least CoM margin, the
largest |τ|/limit, the base's height change, scaled and stuck steps.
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
        off = 0
        for cp in ctl.points:  # n · f: the normal force of each corner (the sole may tilt by ~1e-4 rad)
            fn = cp.normal_forces(ctl.info.forces[off : off + cp.k].ravel())
            rec["fmin"] = min(rec["fmin"], float(fn.min()))
            off += cp.k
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


def reach(duration: float = 2.5, timestep: float = 0.001, robot_path=HUMANOID) -> dict:
    import ftqp
    from ftqp.control.acceleration import AccelerationController, AccelerationParams
    from ftqp.control.limits import ComSupport
    from ftqp.control.tasks import ComTask, ContactTask, FrameTask, PostureTask
    from ftqp.control.wholebody import WholeBodyMeasure
    from ftqp.measures.weights import weights_matrix
    from ftqp.sim.torque_plant import TorquePlant
    from ftqp.trajectory.paths import Path3, TimeLaw

    robot = ftqp.load_robot(robot_path)
    arm = [
        f"right_{j}_joint"
        for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_yaw", "wrist_pitch", "wrist_roll")
    ]
    W = weights_matrix(robot, "normalized", "torque", arm)
    line = [[0.32500764, -0.1680579, 0.89474555], [0.47500764, -0.2680579, 0.99474555]]  # humanoid_reach.yaml
    sites = [f"{s}_foot_c{i}" for s in ("left", "right") for i in range(4)]
    out = {}
    for kind in ("qp", "minimum_norm"):
        tasks = [
            ContactTask("left_foot", "left_foot"),
            ContactTask("right_foot", "right_foot"),
            FrameTask(
                "right_hand",
                "right_hand",
                track="position",
                path=Path3(line, law=TimeLaw(2.0, "trapezoid")),
                hard=True,
                kp=100.0,
            ),
            FrameTask("upright", "pelvis", track=["rx", "ry"], weight=10.0),
            ComTask("com_height", axes=("z",), weight=1.0),
            PostureTask("posture", weight=0.01),
        ]
        support = ComSupport(sites=sites, margin=0.02)
        ctl = AccelerationController(
            robot,
            tasks,
            [WholeBodyMeasure("torque", W, tuple(arm))],
            params=AccelerationParams(dt=timestep, type=kind),
            limits=[support],
        )
        q0 = robot.keyframe("stand")
        ctl.reset(q0)
        plant = TorquePlant(robot, contacts=ctl.points, timestep=timestep)
        plant.reset(q0)
        act = ctl.actuation.actuated
        upper = ctl.actuation.upper
        rec = {"f": [], "err": 0.0, "ratio": 0.0, "margin": np.inf}

        def check(p, rec=rec, ctl=ctl, support=support):
            rec["f"].append(ctl.info.f)
            rec["err"] = max(rec["err"], ctl.info.position_error)
            rec["ratio"] = max(rec["ratio"], float(np.max(np.abs(p.tau[act]) / upper[act])))
            rec["margin"] = min(rec["margin"], support.inside_margin())

        plant.advance(ctl, duration, check)
        out[kind] = {
            "mean_f": float(np.mean(rec["f"])),
            "max_hand_error_m": rec["err"],
            "min_com_margin_m": float(rec["margin"]),
            "max_torque_ratio": rec["ratio"],
            "base_height_change_m": float(plant.q[2] - q0[2]),
            "scaled_steps": ctl.infeasible_steps,
            "stuck_steps": ctl.stuck_steps,
        }
    out["mean_f_ratio_qp_over_minimum_norm"] = out["qp"]["mean_f"] / out["minimum_norm"]["mean_f"]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--timestep", type=float, default=0.001)
    ap.add_argument("--model-contact", action="store_true", help="the model's own contact parameters")
    ap.add_argument("--reach", action="store_true", help="humanoid_reach in physics, fault term vs minimum_norm")
    a = ap.parse_args(argv)
    if a.reach:
        print(json.dumps(reach(timestep=a.timestep), indent=2, allow_nan=False))
    else:
        print(json.dumps(stand(a.duration, a.timestep, a.model_contact), indent=2, allow_nan=False))


if __name__ == "__main__":
    main()
