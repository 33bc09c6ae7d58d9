"""The cost of one physics step of :class:`ftqp.sim.plants.MujocoPlant` (``python -m ftqp.bench.physics``).

One physics step is ``mj_step1`` (positions, velocities, ``qfrc_bias``, the mass matrix), the
servo torque (:func:`ftqp.measures.kernels.servo_into`) and ``mj_step2`` (forward dynamics and the
``implicitfast`` integration) at the 1 ms default timestep: what a physics run adds to each
control step, ``dt``/1 ms times. The control step itself is not included.

Each robot starts at rest in the middle of its joint ranges and follows a reference that moves
every joint at 0.2 rad/s (so the servo works and no limit is touched); one timed call is one
``plant.advance`` of ``steps`` physics steps. Beside it, on the same model and state: bare
``mj_step`` (what MuJoCo alone costs with this integrator) and ``mj_step1`` + ``mj_step2``
without the servo. ``repeat`` interleaved runs (garbage collector off); medians in µs per
physics step, with the machine (:func:`ftqp.provenance.host`), its load and the versions.
The target of issue 8 is ≤ 10 µs per physics step for the arms.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from ftqp.bench.measures import shipped_robots
from ftqp.errors import FtqpError, InputError
from ftqp.files import strictjson
from ftqp.model.robot import load_robot
from ftqp.provenance import host, load_average, now, versions
from ftqp.sim.plants import MujocoPlant

#: the shipped arms benchmarked by default
DEFAULT_ROBOTS = ("configs/robots/planar3.yaml", "configs/robots/k1207i.yaml", "configs/robots/panda.xml")
#: µs per physics step the arms should stay within (issue 8)
TARGET_US = 10.0
RATE = 0.2  #: rad/s on every joint during the timed steps


def _time(fn, steps: int) -> float:
    t0 = time.perf_counter_ns()
    fn()
    return (time.perf_counter_ns() - t0) / steps / 1e3


def bench_robot(path: str | Path, *, steps: int = 2000, repeat: int = 7, timestep: float = 1e-3) -> dict:
    """µs per physics step for one robot: the plant (mj_step1 + servo + mj_step2), bare mj_step,
    and mj_step1 + mj_step2 alone; medians and every run."""
    robot = load_robot(path)
    plant = MujocoPlant(robot, timestep=timestep)
    lo, hi = robot.joint_ranges()
    q0 = (lo + hi) / 2
    qd = np.full(robot.nq, RATE)
    m, d = plant.model, plant.data
    duration = steps * timestep
    sign = [1.0]

    def plant_run():  # back and forth: the reference stays within RATE·duration of q0
        sign[0] = -sign[0]
        plant.advance(plant.q, sign[0] * qd, duration)

    step, step1, step2 = mujoco.mj_step, mujoco.mj_step1, mujoco.mj_step2

    def bare():
        for _ in range(steps):
            step(m, d)

    def split():
        for _ in range(steps):
            step1(m, d)
            step2(m, d)

    plant.reset(q0)
    plant.advance(q0, -0.5 * qd, duration)  # warm up (numba dispatch, caches)
    runs = {"plant": [], "mj_step": [], "mj_step1+2": []}
    was = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeat):
            runs["plant"].append(_time(plant_run, steps))
            snap = plant.snapshot()  # the bare steps start from the plant's state, servo torque kept
            runs["mj_step"].append(_time(bare, steps))
            plant.restore(snap)
            runs["mj_step1+2"].append(_time(split, steps))
            plant.restore(snap)
    finally:
        if was:
            gc.enable()
    med = {k: statistics.median(v) for k, v in runs.items()}
    best = {k: min(v) for k, v in runs.items()}
    return {
        "robot": robot.name,
        "path": str(path),
        "nv": robot.nq,
        "us_per_step": med["plant"],
        "mj_step_us": med["mj_step"],
        "mj_step12_us": med["mj_step1+2"],
        "servo_us": med["plant"] - med["mj_step1+2"],
        "best_us_per_step": best["plant"],
        "best_mj_step_us": best["mj_step"],
        "runs_us": {k: [round(x, 4) for x in v] for k, v in runs.items()},
        "within_target": med["plant"] <= TARGET_US,
    }


def bench_physics(robots=None, *, steps: int = 2000, repeat: int = 7, timestep: float = 1e-3) -> dict:
    if steps < 1 or repeat < 1:
        raise InputError(f"steps and repeat must be >= 1, got steps={steps}, repeat={repeat}")
    paths = shipped_robots(DEFAULT_ROBOTS) if not robots else [Path(r) for r in robots]
    machine = host()
    machine["load_average"] = load_average()
    machine["date"] = now()
    machine["versions"] = versions("python", "ftqp", "numpy", "mujoco", "numba", missing="not installed")
    results = [bench_robot(p, steps=steps, repeat=repeat, timestep=timestep) for p in paths]
    machine["load_average_after"] = load_average()
    return {
        "machine": machine,
        "settings": {"steps": steps, "repeat": repeat, "timestep": timestep, "rate": RATE, "target_us": TARGET_US},
        "results": results,
    }


def format_markdown(result: dict) -> str:
    s = result["settings"]
    lines = [
        f"µs per {s['timestep'] * 1e3:g} ms physics step, median of {s['repeat']} runs of {s['steps']} steps "
        f"(target ≤ {s['target_us']:g} µs)",
        "",
        "| robot | nv | plant step | bare mj_step | mj_step1+2 | servo (difference) | plant step, best run | within target |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in result["results"]:
        lines.append(
            f"| {r['robot']} | {r['nv']} | {r['us_per_step']:.2f} | {r['mj_step_us']:.2f} | {r['mj_step12_us']:.2f} "
            f"| {r['servo_us']:.2f} | {r['best_us_per_step']:.2f} | {'yes' if r['within_target'] else 'no'} |"
        )
    m = result["machine"]
    vs = ", ".join(f"{k} {v}" for k, v in m["versions"].items())
    lines += [
        "",
        f"Machine: {m['cpu_model'] or m['machine']}, {m['cores']} cores, {m['platform']}; load average "
        f"{m['load_average']} before, {m['load_average_after']} after; {vs}; {m['date']}",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ftqp.bench.physics", description=__doc__.split("\n\n")[0])
    ap.add_argument("robots", nargs="*", help="robot files (default: the shipped planar3, k1207i and panda)")
    ap.add_argument("--steps", type=int, default=2000, help="physics steps per timed run (default 2000)")
    ap.add_argument("--repeat", type=int, default=7, help="timed runs per robot (default 7); medians reported")
    ap.add_argument("--timestep", type=float, default=1e-3, help="physics timestep, s (default 0.001)")
    ap.add_argument("--json", type=Path, help="also write the result as JSON to this file")
    args = ap.parse_args(argv)
    try:
        result = bench_physics(args.robots, steps=args.steps, repeat=args.repeat, timestep=args.timestep)
    except FtqpError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_markdown(result))
    if args.json:
        args.json.write_text(strictjson.dumps(result, indent=2) + "\n")  # NaN/inf: null
    return 0


if __name__ == "__main__":
    sys.exit(main())
