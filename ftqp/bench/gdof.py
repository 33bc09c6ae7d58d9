"""General-dof measures against Pinocchio's gravity derivatives, n = 6 to 44 velocity coordinates.

``PYTHONPATH=$PWD python -m ftqp.bench.gdof [--out DIR] [--repeat R] [--number N] [--sizes N ...]``

Three families of models, each written once as URDF text and loaded by both libraries (MuJoCo
with a free joint added to the root link, Pinocchio with a free-flyer root):

* ``chain``: a fixed-base serial chain of n revolute joints (the arm case; ``ftqp.jointwise`` is
  timed too);
* ``floating chain``: a free base and a serial chain of n − 6 revolute joints;
* ``floating tree``: a free base and four limbs of (n − 6)/4 revolute joints (a humanoid's shape).

Per call, ftqp sets q, runs MuJoCo's kinematics and computes g, M_ii, a and θ̂ of every hinge
with their (m, nv) Jacobians (:meth:`ftqp.measures.general.GeneralModel.compute`); Pinocchio's
``computeGeneralizedGravityDerivatives`` computes g and ∂g only. Timings are interleaved (each
repeat times every contender once); medians per call; ratios from the same run.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ftqp.files import strictjson
from ftqp.provenance import host, machine, machine_line

SIZES = (6, 10, 14, 20, 26, 32, 38, 44)
FAMILIES = ("chain", "floating chain", "floating tree")


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.atleast_1d(v))


def chain_urdf(rng: np.random.Generator, parents: list[int]) -> str:
    """URDF text: link ``base`` and one revolute joint per entry of `parents` (index of the
    parent link, 0 = base), random origins, axes and physical inertias."""
    lines = ['<robot name="bench">']

    def link(name: str) -> None:
        mass = float(rng.uniform(0.5, 3.0))
        a, b, c = (float(x) for x in mass * (0.1 * rng.uniform(0.2, 1.0, size=3)) ** 2)
        lines.append(
            f'  <link name="{name}"><inertial><origin xyz="{_fmt(rng.uniform(-0.1, 0.1, size=3))}" rpy="0 0 0"/>'
            f'<mass value="{mass!r}"/><inertia ixx="{b + c!r}" iyy="{a + c!r}" izz="{a + b!r}" ixy="0" ixz="0" iyz="0"/>'
            "</inertial></link>"
        )

    link("l0")
    for k, p in enumerate(parents, start=1):
        link(f"l{k}")
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        lines.append(
            f'  <joint name="j{k}" type="revolute"><parent link="l{p}"/><child link="l{k}"/>'
            f'<origin xyz="{_fmt(rng.uniform(-0.3, 0.3, size=3))}" rpy="{_fmt(rng.uniform(-1, 1, size=3))}"/>'
            f'<axis xyz="{_fmt(axis)}"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        )
    lines.append("</robot>")
    return "\n".join(lines).replace('link="l0"', 'link="base"').replace('name="l0"', 'name="base"') + "\n"


def family_parents(family: str, n: int) -> tuple[list[int], bool]:
    """(parent list, floating) for a family at nv = n."""
    if family == "chain":
        return list(range(n)), False
    joints = n - 6
    if family == "floating chain":
        return list(range(joints)), True
    # four limbs from the base, as equal as possible
    limbs = [joints // 4 + (1 if k < joints % 4 else 0) for k in range(4)]
    parents, nxt = [], 1
    for length in limbs:
        prev = 0
        for _ in range(length):
            parents.append(prev)
            prev = nxt
            nxt += 1
    return parents, True


def build(urdf: str, floating: bool):
    """(MjModel, pinocchio Model) of one URDF text; gravity −9.81 z in both."""
    import xml.etree.ElementTree as ET

    import mujoco

    from ftqp.bench import need_pinocchio

    pin = need_pinocchio("bench gdof")

    root = ET.fromstring(urdf)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", {"discardvisual": "true", "balanceinertia": "false"})
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    if floating:
        spec.body("base").add_freejoint(name="root")
    model = spec.compile()
    pm = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer()) if floating else pin.buildModelFromXML(urdf)
    return model, pm


def _pin_q(model, pm, q: np.ndarray, floating: bool) -> np.ndarray:
    import mujoco

    qp = np.zeros(pm.nq)
    first = 1
    if floating:
        qp[:3], qp[3:6], qp[6] = q[:3], q[4:7], q[3]
        first = 2
    for jid in range(first, pm.njoints):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pm.names[jid])
        qp[pm.joints[jid].idx_q] = q[model.jnt_qposadr[j]]
    return qp


def _per_call(fn, args: list, number: int) -> float:
    m = len(args)
    t0 = time.perf_counter_ns()
    for k in range(number):
        fn(args[k % m])
    return (time.perf_counter_ns() - t0) * 1e-3 / number


def bench_gdof(sizes=SIZES, families=FAMILIES, *, repeat: int = 101, number: int = 200, seed: int = 0) -> dict:
    import mujoco

    from ftqp.bench import need_pinocchio

    pin = need_pinocchio("bench gdof")

    import ftqp
    from ftqp.measures.general import GeneralModel

    rows = []
    for family in families:
        for n in sizes:
            rng = np.random.default_rng([seed, n])
            parents, floating = family_parents(family, n)
            if not parents:
                continue  # a floating base alone has no hinge to measure
            urdf = chain_urdf(rng, parents)
            model, pm = build(urdf, floating)
            if not model.nv == n == pm.nv:
                raise RuntimeError(f"internal: {family} n={n} built nv={model.nv} (MuJoCo), {pm.nv} (Pinocchio)")
            pd = pm.createData()
            gm = GeneralModel(model)
            out = gm.empty()
            qs = []
            for _ in range(32):
                q = model.qpos0.copy()
                mujoco.mj_integratePos(model, q, rng.normal(size=model.nv), 1.0)
                qs.append(q)
            qps = [_pin_q(model, pm, q, floating) for q in qs]
            # the same numbers (g rows) before timing anything
            gm.compute(qs[0], out)
            g_pin = pin.computeGeneralizedGravity(pm, pd, qps[0])
            rows_pin = [pm.joints[pm.getJointId(nm)].idx_v for nm in gm.names]
            agree = float(np.max(np.abs(out.g - g_pin[rows_pin])) / np.max(np.abs(g_pin[rows_pin])))
            contenders = {
                "ftqp.measures.general": (lambda q: gm.compute(q, out), qs),
                "pin.computeGeneralizedGravityDerivatives": (
                    lambda q: pin.computeGeneralizedGravityDerivatives(pm, pd, q),
                    qps,
                ),
            }
            if not floating:
                robot = ftqp.Robot(model, "bench")
                jo = ftqp.Jointwise.empty(robot.nq)
                contenders["ftqp.jointwise"] = (lambda q: ftqp.jointwise(robot, q, out=jo), qs)
            for fn, args in contenders.values():
                _per_call(fn, args, 200)
            times: dict[str, list[float]] = {k: [] for k in contenders}
            for _ in range(repeat):
                for k, (fn, args) in contenders.items():
                    times[k].append(_per_call(fn, args, number))
            med = {k: float(np.median(v)) for k, v in times.items()}
            low = {k: float(np.min(v)) for k, v in times.items()}
            rows.append(
                {
                    "family": family,
                    "nv": n,
                    "measured_joints": gm.m,
                    "median_us": med,
                    "min_us": low,
                    "ratio": med["ftqp.measures.general"] / med["pin.computeGeneralizedGravityDerivatives"],
                    "ratio_min": low["ftqp.measures.general"] / low["pin.computeGeneralizedGravityDerivatives"],
                    # the two timed back to back in each repeat: the ratio least moved by other load
                    "ratio_paired": float(
                        np.median(
                            np.array(times["ftqp.measures.general"])
                            / np.array(times["pin.computeGeneralizedGravityDerivatives"])
                        )
                    ),
                    "fused": gm.fused,
                    "g_agreement": agree,
                }
            )
    return {
        "benchmark": "gdof",
        "repeat": repeat,
        "number": number,
        "rows": rows,
        "machine": machine("pin", solvers=[]),
        "host": host(),
    }


def format_markdown(result: dict) -> str:
    lines = [
        "| model | nv | hinges measured | ftqp.measures.general (µs) | Pinocchio gravity derivatives (µs) | ratio "
        "| paired ratio | ftqp.jointwise (µs) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in result["rows"]:
        m = r["median_us"]
        arm = m.get("ftqp.jointwise")
        lines.append(
            f"| {r['family']} | {r['nv']} | {r['measured_joints']} | {m['ftqp.measures.general']:.2f} "
            f"| {m['pin.computeGeneralizedGravityDerivatives']:.2f} | {r['ratio']:.2f}× | {r['ratio_paired']:.2f}× "
            f"| {'' if arm is None else f'{arm:.2f}'} |"
        )
    lines.append("")
    lines.append(
        f"Medians of {result['repeat']} interleaved repeats × {result['number']} calls (q cycling over 32 "
        f"configurations); ratio = ratio of the medians; paired ratio = median over repeats of the ratio "
        "within one repeat (the two timed back to back: least moved by other load). "
        f"Load average {result['machine'].get('load_average')}. Machine: {machine_line(result['machine'])}"
    )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ftqp.bench.gdof", description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=101)
    ap.add_argument("--number", type=int, default=200)
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--out", type=Path, default=None, help="folder for gdof.md and gdof.json")
    args = ap.parse_args(argv)
    result = bench_gdof(tuple(args.sizes), repeat=args.repeat, number=args.number)
    text = format_markdown(result)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "gdof.md").write_text(text + "\n")
        (args.out / "gdof.json").write_text(strictjson.dumps(result, indent=2) + "\n")  # NaN/inf: null
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
