"""``ftqp bench measures``: one :func:`ftqp.jointwise` call beside Pinocchio, same model, same run.

ftqp computes kinematics, all three measures and all their Jacobians (g, M_ii, a, θ̂ and
∂/∂q of each); Pinocchio's ``computeGeneralizedGravityDerivatives`` computes g and ∂g only.
Timings are interleaved (each repeat times every contender once) and the median per call is
reported, with the ratio measured in the same run.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ftqp.errors import ConfigError, InputError
from ftqp.files import strictjson
from ftqp.files.shipped import robot_files, shipped_root
from ftqp.provenance import machine, machine_line

#: the shipped 7-DOF arms, relative to the working directory or to the shipped files' root
DEFAULT_ROBOTS = ("configs/robots/k1207i.yaml", "configs/robots/panda.xml")


def shipped_robots(names=DEFAULT_ROBOTS) -> list[Path]:
    """The shipped robot files `names` (relative paths): each from the working directory if it
    is there, else from :func:`ftqp.files.shipped.shipped_root` (the repository root in a checkout,
    ``ftqp/_shipped`` in an installed wheel); a :class:`ConfigError` naming the paths tried if a
    robot is in neither (``ftqp bench measures`` and ``bench step``)."""
    root = shipped_root()
    found = []
    for name in names:
        tried = [Path.cwd() / name] + ([root / name] if root is not None else [])
        path = next((p for p in tried if p.is_file()), None)
        if path is None:
            raise ConfigError(
                f"default robot not found; tried {' and '.join(map(str, tried))} "
                f"(name robot files, or shipped robots by name: {', '.join(robot_files())})",
                file=name,
            )
        found.append(path)
    return found


def _per_call(fn, qs: np.ndarray, number: int) -> float:
    """Seconds per call of fn(q), cycling through configurations qs."""
    m = len(qs)
    t0 = time.perf_counter_ns()
    for k in range(number):
        fn(qs[k % m])
    return (time.perf_counter_ns() - t0) * 1e-9 / number


def bench_measures(robots=None, *, repeat: int = 7, number: int = 2000, batch: int = 2000, seed: int = 0) -> dict:
    if repeat < 1 or number < 1:
        raise InputError(f"repeat and number must be >= 1, got repeat={repeat}, number={number}")
    from ftqp.bench import need_pinocchio

    pin = need_pinocchio("bench measures")

    from ftqp import Jointwise, jointwise, jointwise_batch, load_robot
    from ftqp.integrations.pinocchio import pinocchio_from_mujoco

    rows = []
    for path in robots or shipped_robots():
        robot = load_robot(path)
        ref = pinocchio_from_mujoco(robot.model)
        pm, pd = ref.model, ref.data
        rng = np.random.default_rng(seed)
        lo, hi = robot.joint_ranges()
        qs = rng.uniform(lo, hi, size=(64, robot.nq))
        qs_pin = np.ascontiguousarray(qs[:, ref.perm])
        out = Jointwise.empty(robot.nq)
        contenders = {
            "ftqp.jointwise": lambda q: jointwise(robot, q),
            "ftqp.jointwise(out=)": lambda q: jointwise(robot, q, out=out),
            "pin.computeGeneralizedGravityDerivatives": None,
            "pin.computeGeneralizedGravity": None,
        }
        times: dict[str, list[float]] = {k: [] for k in contenders}
        for fn in (contenders["ftqp.jointwise"], contenders["ftqp.jointwise(out=)"]):
            _per_call(fn, qs, 200)  # warm-up (JIT, caches)
        gd = pin.computeGeneralizedGravityDerivatives
        gg = pin.computeGeneralizedGravity
        for _ in range(repeat):
            times["ftqp.jointwise"].append(_per_call(contenders["ftqp.jointwise"], qs, number))
            times["ftqp.jointwise(out=)"].append(_per_call(contenders["ftqp.jointwise(out=)"], qs, number))
            times["pin.computeGeneralizedGravityDerivatives"].append(_per_call(lambda q: gd(pm, pd, q), qs_pin, number))
            times["pin.computeGeneralizedGravity"].append(_per_call(lambda q: gg(pm, pd, q), qs_pin, number))
        med = {k: float(np.median(v)) * 1e6 for k, v in times.items()}
        Q = rng.uniform(lo, hi, size=(batch, robot.nq))
        jointwise_batch(robot, Q[:10])
        bt = []
        for _ in range(max(3, repeat // 2)):
            t0 = time.perf_counter_ns()
            jointwise_batch(robot, Q)
            bt.append((time.perf_counter_ns() - t0) * 1e-9)
        rows.append(
            {
                "robot": robot.name,
                "file": str(path),
                "nq": robot.nq,
                "median_us": med,
                "ratio_jointwise_vs_pin_gravity_derivatives": med["ftqp.jointwise"]
                / med["pin.computeGeneralizedGravityDerivatives"],
                "ratio_out_vs_pin_gravity_derivatives": med["ftqp.jointwise(out=)"]
                / med["pin.computeGeneralizedGravityDerivatives"],
                "batch_configs_per_s": float(batch / np.median(bt)),
                "batch_size": batch,
            }
        )
    return {"benchmark": "measures", "repeat": repeat, "number": number, "rows": rows, "machine": machine("pin")}


def format_markdown(result: dict) -> str:
    lines = [
        "| robot | n | ftqp.jointwise (µs) | ftqp.jointwise(out=) (µs) | Pinocchio gravity derivatives (µs) "
        "| ratio | ratio (out=) | Pinocchio gravity (µs) | jointwise_batch (configs/s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in result["rows"]:
        m = r["median_us"]
        lines.append(
            f"| {r['robot']} | {r['nq']} | {m['ftqp.jointwise']:.2f} | {m['ftqp.jointwise(out=)']:.2f} "
            f"| {m['pin.computeGeneralizedGravityDerivatives']:.2f} | {r['ratio_jointwise_vs_pin_gravity_derivatives']:.2f}× "
            f"| {r['ratio_out_vs_pin_gravity_derivatives']:.2f}× | {m['pin.computeGeneralizedGravity']:.2f} "
            f"| {r['batch_configs_per_s']:,.0f} |"
        )
    lines.append("")
    lines.append(
        f"Medians of {result['repeat']} interleaved repeats × {result['number']} calls. "
        f"Machine: {machine_line(result['machine'])}"
    )
    return "\n".join(lines)


def write(result: dict, text: str, out: str | Path | None) -> list[Path]:
    if out is None:
        return []
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / f"{result['benchmark']}.md", out / f"{result['benchmark']}.json"
    md.write_text(text + "\n")
    js.write_text(strictjson.dumps(result, indent=2) + "\n")  # NaN/inf: null, listed under "nulls"
    return [md, js]
