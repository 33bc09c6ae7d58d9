"""The failure loop against the physics limit (issue 16 §1): ``python -m ftqp.bench.failure_loop``.

One failure sweep (default: fig6, joint q2 failing at 16 times along the path, held, undamped,
the config's 30 s settle window, QP and minimum norm: 32 runs) is timed run by run, end to end,
in each mode, and right after each run (off its clock, so that both see the same load) its
physics is replayed with ``mujoco.mj_step(m, d, nstep=N)`` alone on a copy of the plant's model:
its nominal stretch from the state it started from (servoed model), its branch from the state
after the failure's first period (the hold made: held model), each as many steps as the run
took. The ratio Σ wall / Σ mj_step-only over the sweep says how far the loop is from the
physics. Modes, run interleaved in one process (``--repeat R``: the list of modes R times over;
medians reported):

* ``python``: every control step and physics step in Python, every row's position again per
  branch: the loop before issue 16 (:data:`ftqp.experiment.loop.settle.ENABLED`,
  :data:`ftqp.sim.hold.ENABLED`, :data:`ftqp.control.fused.ENABLED`,
  :data:`ftqp.control.compiled_step.ENABLED` and :data:`ftqp.experiment.loop.torque_row.ENABLED` False);
* ``compiled``: the held phase in one compiled call (:mod:`ftqp.sim.hold`), the nominal period's
  row and physics in another (:mod:`ftqp.experiment.loop.nominal`), the controller's kinematics
  chain in a third (:mod:`ftqp.control.fused`); metrics identical;
* ``periodic``: compiled, and the periodic stop (``periodic_stop=True``: a conservative swing ends
  after one period; peaks equal to the full window's to its sampling, P ≤ P_full ≤ P + |Δ²g|/8,
  settled fields None).

Per mode: median wall per run (ms, from the branch's start at the previous failure time: its
share of the nominal run, the branch, its metrics and verdict), runs per minute (runs / the
sweep's wall), physics steps per run, the mj_step-only time of those steps and the ratio, and
whether every row equals the ``python`` mode's (metrics and verdict, bit for bit; ``periodic``:
the peaks' largest relative difference instead). Setups are built before the clock starts (a
campaign's worker builds each once). A whole-body ``tasks:`` config (``--wholebody``, default
dual_arm_carry, left elbow, 16 times) is timed the same way, and an acceleration-level config
(``--accel``, default humanoid_reach_physics, the right elbow failing at 2 times, QP and minimum
norm, the config's settle window; its metrics with the fall's) in the ``compiled`` mode only (the
torque plant has no compiled hold loop and no periodic stop), its replay putting the recorded τ
back period by period (:class:`_Replay`). The machine and its 1-minute load
average before and after each mode are recorded.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import logging
import statistics
import sys
import time

import mujoco

from ftqp.control import compiled_step, fused
from ftqp.errors import FtqpError, InputError
from ftqp.experiment.build import FailureEvent, build
from ftqp.experiment.build.robot import load_config_robot
from ftqp.experiment.config import load_config
from ftqp.experiment.contacts import failure_aftermath
from ftqp.experiment.loop import Run, settle, torque_row
from ftqp.experiment.summary import branch_verdict
from ftqp.experiment.sweep import sweep_times
from ftqp.files import strictjson
from ftqp.provenance import load_average, machine
from ftqp.sim import hold

MODES = ("python", "compiled", "periodic")


def _setups(config: str, controllers, horizon=None) -> list:
    out = []
    for c in controllers:
        cfg = load_config(config)
        cfg.plant.type, cfg.failures = "mujoco", []
        cfg.controller.type = c
        if c != "qp":
            cfg.controller.solver = None
        out.append((c, build(cfg, horizon)))
    return out


class _Replay:
    """``mj_step(nstep=…)`` alone on a private copy of a plant's model: a segment of a run (a
    nominal stretch, a branch) as many steps as it took, from its own start state, with the
    model's damping and armature then (servoed, or held). The servo plant's torque stays the one
    at the segment's start (mj_step alone); the torque plant's (an acceleration-level run) is put
    in from the run's records period by period, ``tau`` (one row per control period of ``ratio``
    physics steps, the failed joints' entries zeroed as the plant does), so the replay follows the
    run's own motion; only the ``mj_step`` calls are timed."""

    def __init__(self, plant):
        self.model = copy.deepcopy(plant.model)
        self.data = mujoco.MjData(self.model)
        self.actuation = getattr(plant, "actuation", None)

    def __call__(self, snap, k: int, tau=None, ratio: int = 1) -> float:
        if k == 0:
            return 0.0
        m, d = self.model, self.data
        physics, arrays = (snap.physics, snap.arrays) if hasattr(snap, "physics") else snap[:2]
        m.dof_damping[:] = arrays["dof_damping"]
        m.dof_armature[:] = arrays["dof_armature"]
        mujoco.mj_setState(m, d, physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        if tau is None:
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, nstep=int(k))
            return time.perf_counter() - t0
        zero, spent, left = arrays["_zero"], 0.0, int(k)
        for row in tau:
            if left <= 0:
                break
            u = row.copy()
            u[zero] = 0.0
            if self.actuation is not None and self.actuation.mode == "motors":
                self.actuation.to_ctrl(u, d.ctrl)
            else:
                d.qfrc_applied[:] = u
            n = min(int(ratio), left)
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, nstep=n)
            spent += time.perf_counter() - t0
            left -= n
        if left > 0:
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, nstep=left)
            spent += time.perf_counter() - t0
        return spent


def timed_branches(main: Run, events, controller: str) -> dict:
    """The failure runs `events` branched from `main` (as :func:`ftqp.experiment.sweep.failure_sweep`
    does: by failure time, each from the snapshot at its time): rows, per-run walls (from the
    branch's start at the previous failure time: its share of the nominal run, the branch, its
    metrics and verdict) and physics steps, and right after each run (off its clock, so that both
    see the same load) the replay of its physics with mj_step alone (:class:`_Replay`: the nominal
    stretch from the plant's state at its start, the branch from its state after the failure's
    first period, the hold made)."""
    rows, walls, steps, replays = [], [], [], []
    n_nominal = n_branch = 0
    h, plant = main.h, main.plant
    torque = main.torque
    ratio = int(getattr(plant, "ratio", 1))
    replay = _Replay(plant)
    start = plant.snapshot()
    for e in sorted(events, key=lambda e: e.at):
        t0 = time.perf_counter()
        tn, r0 = plant.time, main.rec.rows
        main.run_to(round(e.at / h) * h)
        tb, r1 = plant.time, main.rec.rows
        t1 = time.perf_counter()
        tau_nominal = main.rec.tau[r0:r1].copy() if torque else None  # the bench's, off the run's clock
        snap = main.snapshot()
        t0 += time.perf_counter() - t1
        try:
            main.fork()
            main.add(e)
            main.step()  # the failure's first period (what finish() starts with)
            t1 = time.perf_counter()
            held, r2 = plant.snapshot(), main.rec.rows  # the bench's, off the run's clock
            t0 += time.perf_counter() - t1
            main.finish()
            m = main.metrics()[0]
            if torque:
                m = failure_aftermath(main.setup, main, [m])[0]
            v, _ = branch_verdict(main.setup, main)
            te = plant.time
            t1 = time.perf_counter()
            tau_branch = main.rec.tau[r2 : main.rec.rows].copy() if torque else None
            t0 += time.perf_counter() - t1
        finally:
            main.restore(snap)
        walls.append(time.perf_counter() - t0)
        a, b = round((tb - tn) / h), round((te - tb) / h)
        replays.append(replay(start, a, tau_nominal, ratio) + replay(held, b, tau_branch, ratio))
        start = snap["plant"]
        n_nominal, n_branch = n_nominal + a, n_branch + b
        steps.append(a + b)
        rows.append({"controller": controller, **m, "verdict": v})
    return {"rows": rows, "walls": walls, "steps": steps, "replays": replays, "n": (n_nominal, n_branch)}


def _sweep(setups, joint: str, times: int, periodic: bool) -> dict:
    """The sweep of `joint` at `times` evenly spread failure times, held, per setup
    (:func:`timed_branches`), summed."""
    rows, walls, steps, replay = [], [], [], 0.0
    n_nominal = n_branch = 0
    for c, setup in setups:
        main = Run(setup, (), periodic_stop=periodic)
        events = [
            FailureEvent(joint, at, "free_swinging", 0.0, 0.0, "hold") for at in sweep_times(setup.horizon, times)
        ]
        res = timed_branches(main, events, c)
        rows += res["rows"]
        walls += res["walls"]
        steps += res["steps"]
        replay += sum(res["replays"])
        n_nominal, n_branch = n_nominal + res["n"][0], n_branch + res["n"][1]
    return {
        "rows": rows,
        "walls": walls,
        "steps": steps,
        "wall": sum(walls),
        "replay": replay,
        "n": (n_nominal, n_branch),
    }


def _load1() -> float:
    la = load_average()
    return float(la[0]) if la else float("nan")


def _same(a: list[dict], b: list[dict]) -> bool:
    return len(a) == len(b) and all(x == y for x, y in zip(a, b))


def _peak_diff(a: list[dict], b: list[dict]) -> float:
    return max(
        abs(x["peak_ee_displacement"] - y["peak_ee_displacement"]) / max(abs(x["peak_ee_displacement"]), 1e-12)
        for x, y in zip(a, b)
    )


#: the switches of the compiled loop's parts (each False: its Python path, the loop before issue 16)
SWITCHES = (settle, hold, fused, compiled_step, torque_row)


def _set(mode: str) -> bool:
    for m in SWITCHES:
        m.ENABLED = mode != "python"
    return mode == "periodic"


def bench_case(config: str, joint: str, times: int, controllers, modes=MODES, repeat: int = 3) -> dict:
    """One sweep in every mode, `repeat` times over, interleaved (see the module docstring)."""
    setups = {m: [_setups(config, controllers) for _ in range(repeat)] for m in modes}
    per: dict[str, list[dict]] = {m: [] for m in modes}
    was = [m.ENABLED for m in SWITCHES]
    try:
        _set("compiled")
        _sweep(_setups(config, controllers[:1]), joint, 1, False)  # compiles/loads the kernels
        for r in range(repeat):
            for m in modes:
                periodic = _set(m)
                la0 = _load1()
                res = _sweep(setups[m][r], joint, times, periodic)
                res["load"] = (la0, _load1())
                per[m].append(res)
    finally:
        for m, on in zip(SWITCHES, was):
            m.ENABLED = on
    out = {}
    ref = per[modes[0]][0]["rows"]
    for m in modes:
        rs = per[m]
        runs = len(rs[0]["rows"])
        walls = [w for r in rs for w in r["walls"]]
        ratio = [r["wall"] / r["replay"] for r in rs]
        out[m] = {
            "runs": runs,
            "median_wall_per_run_ms": 1e3 * statistics.median(walls),
            "runs_per_min": statistics.median(60.0 * runs / r["wall"] for r in rs),
            "physics_steps_per_run": statistics.median(rs[0]["steps"]),
            "mj_step_only_per_run_ms": 1e3 * statistics.median(r["replay"] / runs for r in rs),
            "ratio_wall_to_mj_step": statistics.median(ratio),
            "ratios": ratio,
            "load_average": [r["load"] for r in rs],
            "rows_equal_to_" + modes[0]: all(_same(ref, r["rows"]) for r in rs),
            "peak_max_rel_diff_to_" + modes[0]: max(_peak_diff(ref, r["rows"]) for r in rs),
        }
    return out


def bench_failure_loop(
    config: str = "fig6",
    joint: str = "q2",
    times: int = 16,
    controllers=("qp", "minimum_norm"),
    wholebody: str | None = "dual_arm_carry",
    wb_joint: str = "left_elbow_joint",
    wb_times: int = 16,
    repeat: int = 3,
    modes=MODES,
    accel: str | None = "humanoid_reach_physics",
    accel_joint: str = "right_elbow_joint",
    accel_times: int = 2,
) -> dict:
    """The sweep case in every mode, the whole-body case and the acceleration-level case (see the
    module docstring); the result with the machine."""
    result = {
        "benchmark": "failure_loop",
        "machine": machine(solvers=[]),
        "case": {"config": config, "joint": joint, "times": times, "controllers": list(controllers)},
        "modes": bench_case(config, joint, times, controllers, modes, repeat=repeat),
    }
    if wholebody:
        result["wholebody_case"] = {"config": wholebody, "joint": wb_joint, "times": wb_times}
        result["wholebody"] = bench_case(wholebody, wb_joint, wb_times, ("qp",), modes, repeat=repeat)
    if accel:
        # the torque plant has no compiled hold loop and no periodic stop: one mode
        result["acceleration_case"] = {"config": accel, "joint": accel_joint, "times": accel_times}
        with _quiet():
            result["acceleration"] = bench_case(
                accel, accel_joint, accel_times, controllers, ("compiled",), repeat=repeat
            )
    return result


@contextlib.contextmanager
def _quiet():
    """The controllers' per-step log lines (a falling robot's fallback stages) off while timing."""
    root = logging.getLogger("ftqp")
    was = root.level
    root.setLevel(logging.ERROR)
    try:
        yield
    finally:
        root.setLevel(was)


def format_markdown(result: dict) -> str:
    """The result as a Markdown table, one row per case and mode."""
    mach = result["machine"]
    lines = [
        f"machine: {mach.get('cpu')}, {mach.get('cores')} cores, load average {mach.get('load_average')}",
        "",
        "| case | mode | runs | median wall per run (ms) | runs/min | physics steps per run "
        "| mj_step only per run (ms) | wall / mj_step only | 1-min load (before, after) | rows equal | peak rel. diff |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    cases = (
        ("modes", result["case"]),
        ("wholebody", result.get("wholebody_case")),
        ("acceleration", result.get("acceleration_case")),
    )
    for key, case in cases:
        if key not in result:
            continue
        name = f"{case['config']} {case['joint']} x{case['times']}"
        for m, r in result[key].items():
            eq = next(v for k, v in r.items() if k.startswith("rows_equal"))
            pd = next(v for k, v in r.items() if k.startswith("peak_max"))
            load = ", ".join(f"{a:.1f}-{b:.1f}" for a, b in r["load_average"])
            lines.append(
                f"| {name} | {m} | {r['runs']} | {r['median_wall_per_run_ms']:.1f} | {r['runs_per_min']:.0f} "
                f"| {r['physics_steps_per_run']:.0f} | {r['mj_step_only_per_run_ms']:.1f} "
                f"| {r['ratio_wall_to_mj_step']:.2f} | {load} | {eq} | {pd:.1e} |"
            )
    return "\n".join(lines)


def _modes(text: str) -> tuple[str, ...]:
    out = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in out if m not in MODES]
    if bad or not out:
        raise SystemExit(f"unknown modes {bad}; allowed: {', '.join(MODES)}")
    return out


def _positive(text: str) -> int:
    """An integer >= 1 (argparse type: a bad value is a usage error naming the option)."""
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"allowed: an integer >= 1, got {text!r}")
    return v


def main(argv=None) -> int:
    """``python -m ftqp.bench.failure_loop``: run, print the table, write the JSON (``--out``)."""
    p = argparse.ArgumentParser(prog="python -m ftqp.bench.failure_loop", description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="fig6")
    p.add_argument("--joint", default="q2")
    p.add_argument("--times", type=_positive, default=16)
    p.add_argument("--repeat", type=_positive, default=3)
    p.add_argument("--wholebody", default="dual_arm_carry", help="a fixed-base tasks: config, or 'none'")
    p.add_argument("--wb-joint", default="left_elbow_joint")
    p.add_argument("--wb-times", type=_positive, default=16)
    p.add_argument(
        "--accel", default="humanoid_reach_physics", help="an acceleration-level (torque plant) config, or 'none'"
    )
    p.add_argument("--accel-joint", default="right_elbow_joint")
    p.add_argument("--accel-times", type=_positive, default=2)
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated, of {', '.join(MODES)}")
    p.add_argument("--out", help="write the result as JSON here")
    a = p.parse_args(argv)
    cases = [(a.config, a.joint), (a.wholebody, a.wb_joint), (a.accel, a.accel_joint)]
    try:  # every config and joint checked before anything runs: an error, not a traceback after minutes
        for name, joint in cases:
            if name != "none":
                robot = load_config_robot(load_config(name))
                if joint not in robot.joint_names:
                    raise InputError(f"{name}: unknown joint '{joint}'; joints: {', '.join(robot.joint_names)}")
    except FtqpError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    res = bench_failure_loop(
        a.config, a.joint, a.times, wholebody=None if a.wholebody == "none" else a.wholebody,
        wb_joint=a.wb_joint, wb_times=a.wb_times, repeat=a.repeat, modes=_modes(a.modes),
        accel=None if a.accel == "none" else a.accel, accel_joint=a.accel_joint, accel_times=a.accel_times,
    )  # fmt: skip
    print(format_markdown(res))
    if a.out:
        strictjson.write(a.out, res, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
