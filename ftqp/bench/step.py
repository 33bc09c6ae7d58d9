"""One control step, timed: ftqp's ``QPController.step`` beside mink's ``solve_ik`` (``ftqp bench step``).

Both solve the same kind of problem on the same MuJoCo model, in the same process, interleaved:

* **ftqp** — one full step: kinematics (``mj_kinematics`` + ``mj_comPos``), pose error and
  Jacobian of the ``ee`` frame, the torque measure f = gᵀWg (2) with W ``normalized`` (46) and
  its gradient (3), the QP (H = 1, c = k∇f, J q̇ = K e as equalities, rate cap and joint limits
  as bounds) and its solution;
* **mink** — ``Configuration.update(q)`` then ``solve_ik`` with a ``FrameTask`` on the same site
  as an *equality constraint* (``constraints=``; gain K·dt so that J Δq/dt = K e, as in ftqp),
  a ``PostureTask`` as the cost (identity Hessian plus a linear term, like ftqp's), and
  ``ConfigurationLimit`` + ``VelocityLimit`` with the same rate cap and dt.

The target is a fixed pose slightly away from the start (2.5 cm, 0.05 rad). The states timed
are the first ``states`` steps of ftqp's own closed loop towards it, cycled, so solvers that
warm-start see a moving problem rather than one repeated QP.

Timing is timeit-style (qpbenchmark): ``repeat`` runs of ``number`` calls with
``time.perf_counter_ns`` and the garbage collector off; the median of the runs is reported in
µs per call, with the machine and the library versions.
"""

from __future__ import annotations

import gc
import math
import statistics
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import mujoco
import numpy as np

from ftqp.bench.measures import shipped_robots
from ftqp.control.controllers import ControllerParams, MeasureTerm, QPController
from ftqp.errors import InputError
from ftqp.measures.weights import weights_matrix
from ftqp.model.kinematics import FrameTask, exp_rotation
from ftqp.model.robot import Robot, load_robot
from ftqp.provenance import machine
from ftqp.solvers import chosen_solvers

#: the shipped 7-DOF arms benchmarked by default (found by :func:`ftqp.bench.measures.shipped_robots`)
DEFAULT_ROBOTS = ("configs/robots/panda.xml", "configs/robots/k1207i.yaml")


# -- machine and versions ---------------------------------------------------------------------------
def machine_info(solvers: Sequence[str] = ()) -> dict:
    """:func:`ftqp.provenance.machine` with the versions of mink and qpsolvers, physical and usable
    cores, the load average and each solver's version (shared with ``bench compare``)."""
    return machine("mink", "qpsolvers", solvers=solvers)


# -- timing -----------------------------------------------------------------------------------------
def time_calls(fn: Callable[[np.ndarray], object], args: Sequence[np.ndarray], number: int) -> float:
    """µs per call of fn over ``number`` calls cycling through ``args`` (GC off, perf_counter_ns)."""
    seq = [args[i % len(args)] for i in range(number)]
    was = gc.isenabled()
    gc.disable()
    try:
        t0 = time.perf_counter_ns()
        for a in seq:
            fn(a)
        t1 = time.perf_counter_ns()
    finally:
        if was:
            gc.enable()
    return (t1 - t0) / number / 1e3


# -- the problem --------------------------------------------------------------------------------------
class FixedTarget:
    """A path whose ``sample(t)`` is always one pose at rest (the interface of ftqp's paths)."""

    def __init__(self, pos: np.ndarray, rot: np.ndarray):
        self._out = (np.array(pos, float), np.zeros(3), np.array(rot, float), np.zeros(3))

    def sample(self, t: float):
        return self._out


def start_configuration(robot: Robot, task: FrameTask, *, seed: int = 0, tries: int = 64) -> np.ndarray:
    """A well-conditioned start inside the middle half of the joint ranges (seeded)."""
    lo, hi = robot.joint_ranges()
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    rng = np.random.default_rng(seed)
    best, best_s = mid, -1.0
    for k in range(tries):
        q = mid if k == 0 else mid + 0.5 * half * rng.uniform(-1.0, 1.0, robot.nq)
        task.update(q)
        s = float(np.linalg.svd(task.jacobian(), compute_uv=False)[-1])
        if s > best_s:
            best, best_s = q.copy(), s
    return best


class StepProblem:
    """Robot, start, target and settings shared by the ftqp controllers and the mink tasks."""

    def __init__(
        self,
        robot_path: str | Path,
        *,
        frame: str = "ee",
        weights="normalized",
        rate_cap: float = 1.0,
        dt: float = 0.01,
        feedback_gain: float = 10.0,
        gain: float = 1.0,
        posture_cost: float = 1e-2,
        states: int = 50,
        seed: int = 0,
    ):
        self.path = Path(robot_path)
        self.robot = load_robot(self.path)
        if self.robot.nq <= 6:
            raise InputError(
                f"bench step tracks a full pose: robot '{self.robot.name}' has {self.robot.nq} joints, "
                "so it is not redundant for it; use a 7-DOF arm"
            )
        self.frame = frame
        self.weights = weights
        self.rate_cap, self.dt, self.feedback_gain, self.gain = rate_cap, dt, feedback_gain, gain
        self.posture_cost = posture_cost
        self.W = weights_matrix(self.robot, weights, "torque")
        task = FrameTask(self.robot, frame, "pose")
        self.q0 = start_configuration(self.robot, task, seed=seed)
        task.update(self.q0)
        pos0, rot0 = task.position(), task.rotation()
        self.pos_d = pos0 + np.array([0.015, -0.01, 0.0175])
        self.rot_d = exp_rotation(0.05 * np.array([1.0, 2.0, -1.0]) / math.sqrt(6.0)) @ rot0
        self.target = FixedTarget(self.pos_d, self.rot_d)
        self.n_states = states
        self.states: list[np.ndarray] | None = None

    def params(self, solver: str) -> ControllerParams:
        return ControllerParams(
            type="qp",
            cost="gradient",
            gain=self.gain,
            solver=solver,
            rate_cap=self.rate_cap,
            feedback_gain=self.feedback_gain,
            dt=self.dt,
        )

    def controller(self, solver: str) -> QPController:
        """A fresh ftqp controller (its own FrameTask and solver backend)."""
        task = FrameTask(self.robot, self.frame, "pose")
        return QPController(self.robot, task, self.target, [MeasureTerm("torque", self.W)], self.params(solver))

    def closed_loop(self, solver: str) -> list[np.ndarray]:
        """The first ``states`` configurations of ftqp's closed loop (Euler, q ← q + dt q̇)."""
        if self.states is None:
            ctrl = self.controller(solver)
            q = self.q0.copy()
            out = []
            for k in range(self.n_states):
                out.append(q.copy())
                q = q + self.dt * ctrl.step(q, k * self.dt)
            self.states = out
        return self.states

    def mink_step(self, solver: str) -> Callable[[np.ndarray], np.ndarray]:
        """``q -> v``: mink's Configuration.update + solve_ik for the same problem."""
        import mink

        robot = self.robot
        conf = mink.Configuration(robot.model)
        frame_type = "site" if robot.frame(self.frame)[0] == mujoco.mjtObj.mjOBJ_SITE else "body"
        ee = mink.FrameTask(
            self.frame, frame_type, position_cost=1.0, orientation_cost=1.0, gain=self.feedback_gain * self.dt
        )
        ee.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(self.rot_d), np.asarray(self.pos_d)))
        posture = mink.PostureTask(robot.model, cost=self.posture_cost)
        posture.set_target(self.q0)
        velocities = {name: self.rate_cap for name in robot.joint_names}
        limits = [mink.ConfigurationLimit(robot.model), mink.VelocityLimit(robot.model, velocities)]
        tasks, constraints, dt, solve_ik = [posture], [ee], self.dt, mink.solve_ik

        def step(q: np.ndarray) -> np.ndarray:
            conf.update(q)
            return solve_ik(conf, tasks, dt, solver, limits=limits, constraints=constraints)

        return step


def _check_ftqp(ctrl: QPController, states: list[np.ndarray]) -> tuple[int, int]:
    """(steps where ftqp scaled the task velocity, steps with a bound active) over ``states``."""
    before, active = ctrl.infeasible_steps, 0
    for q in states:
        x = ctrl.step(q, 0.0)
        qp = ctrl.qp
        active += bool(np.any((x <= qp.lb + 1e-9) | (x >= qp.ub - 1e-9)))
    return ctrl.infeasible_steps - before, active


def _check_mink(step, states: list[np.ndarray]) -> str | None:
    import mink

    try:
        for q in states:
            v = step(q)
            if not np.all(np.isfinite(v)):
                return "non-finite velocity"
    except mink.NoSolutionFound as exc:
        return f"NoSolutionFound: {exc}"
    return None


# -- the benchmark ----------------------------------------------------------------------------------
def bench_step(
    robots: list[str] | None = None,
    solvers: list[str] | None = None,
    repeat: int = 7,
    number: int = 300,
    *,
    breakdown: bool = True,
    progress: Callable[[str], None] | None = None,
    **problem_kwargs,
) -> dict:
    """Median µs per control step, ftqp vs mink, for each robot and solver (see the module text).

    ``robots``: robot files (default: the shipped 7-DOF arms that exist); ``solvers``: QP solvers
    (default: every installed one). Returns ``{"machine", "settings", "results", "breakdown"}``;
    each result row has ``robot, solver, ftqp_us, mink_us, ratio`` (ftqp / mink) and the runs.
    """
    if repeat < 1 or number < 1:
        raise InputError(f"repeat and number must be >= 1, got repeat={repeat}, number={number}")
    from qpsolvers.warnings import SparseConversionWarning

    # qpsolvers warns on every osqp/clarabel call (mink's dense G, A); both sides pay the call
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SparseConversionWarning)
        return _bench_step(robots, solvers, repeat, number, breakdown, progress, problem_kwargs)


def _bench_step(robots, solvers, repeat, number, breakdown, progress, problem_kwargs) -> dict:
    if robots is None:
        robots = [str(p) for p in shipped_robots(DEFAULT_ROBOTS)]
    solvers = chosen_solvers(solvers)
    say = progress or (lambda msg: None)
    results: list[dict] = []
    prof: dict[str, dict] = {}
    settings: dict = {}
    for path in robots:
        say(f"{Path(path).name}: setting up (normalised weights, closed loop)")
        prob = StepProblem(path, **problem_kwargs)
        states = prob.closed_loop(solvers[0])
        settings = {
            "repeat": repeat,
            "number": number,
            "states": len(states),
            "frame": prob.frame,
            "track": "pose",
            "weights": prob.weights if isinstance(prob.weights, str) else "custom",
            "rate_cap": prob.rate_cap,
            "dt": prob.dt,
            "feedback_gain": prob.feedback_gain,
            "gain": prob.gain,
            "mink_posture_cost": prob.posture_cost,
            "mink_equality": "FrameTask via solve_ik(constraints=...)",
        }
        ftqp_fns, mink_fns, rows = {}, {}, {}
        for s in solvers:
            ctrl = prob.controller(s)
            mstep = prob.mink_step(s)
            scaled, active = _check_ftqp(ctrl, states)  # also warms up
            rows[s] = {
                "robot": prob.robot.name,
                "file": str(path),
                "nq": prob.robot.nq,
                "solver": s,
                "ftqp_infeasible_steps": scaled,
                "ftqp_states_with_active_bound": active,
                "mink_error": _check_mink(mstep, states),
                "ftqp_runs_us": [],
                "mink_runs_us": [],
            }
            ftqp_fns[s] = lambda q, step=ctrl.step: step(q, 0.0)
            mink_fns[s] = mstep
        for r in range(repeat):
            say(f"{prob.robot.name}: repeat {r + 1}/{repeat}")
            for s in solvers:
                row = rows[s]
                order = ("ftqp", "mink") if r % 2 == 0 else ("mink", "ftqp")
                for who in order:
                    if who == "mink" and row["mink_error"] is not None:
                        continue
                    fn = ftqp_fns[s] if who == "ftqp" else mink_fns[s]
                    row[f"{who}_runs_us"].append(time_calls(fn, states, number))
        for s in solvers:
            row = rows[s]
            row["ftqp_us"] = statistics.median(row["ftqp_runs_us"])
            row["mink_us"] = statistics.median(row["mink_runs_us"]) if row["mink_runs_us"] else None
            row["ratio"] = row["ftqp_us"] / row["mink_us"] if row["mink_us"] else None
            results.append(row)
        if breakdown:
            say(f"{prob.robot.name}: breakdown of the ftqp step")
            prof[prob.robot.name] = step_breakdown(prob, solvers[0], repeat=repeat, number=number)
    return {"machine": machine_info(solvers), "settings": settings, "results": results, "breakdown": prof}


def step_breakdown(prob: StepProblem, solver: str, *, repeat: int = 7, number: int = 300) -> dict:
    """Median µs of the parts of ``QPController.step``, each timed alone on the same states.

    Parts: MuJoCo kinematics and the frame Jacobian (``FrameTask.update`` + ``jacobian``), the
    jointwise measures with their Jacobians (``ftqp.measures.jointwise.compute``, which includes its own
    kinematics), ``build`` (everything before the solver), ``backend.solve``, the acceptance
    check, the whole ``step``, and for daqp the bare library call on prebuilt arrays; each part is
    called once per state untimed first (warm-up). ``other`` is step − build − solve − check (Python
    between them), clamped at 0; the unclamped value is ``other_raw_us``.
    """
    from ftqp.measures.jointwise import Jointwise, compute, workspace

    ctrl = prob.controller(solver)
    states = prob.closed_loop(solver)
    task, backend, robot = ctrl.task, ctrl.backend, prob.robot
    for q in states:
        ctrl.step(q, 0.0)
    qp = ctrl.build(states[-1], 0.0)
    x = backend.solve(qp)
    ws, jw = workspace(robot), Jointwise.empty(robot.nq)

    def kinematics(q):
        task.update(q)
        task.jacobian()

    parts: dict[str, Callable] = {
        "kinematics + Jacobian (mj_kinematics, mj_comPos, mj_jacSite)": kinematics,
        "measures + Jacobians (ftqp.measures.jointwise.compute, incl. kinematics)": lambda q: compute(ws, q, jw.block),
        "build (everything before the solver)": lambda q: ctrl.build(q, 0.0),
        f"backend.solve ({solver})": lambda q: backend.solve(qp),
    }
    if hasattr(ctrl, "_acceptable") and x is not None:  # None: the last state is an infeasible step
        parts["acceptance check"] = lambda q: ctrl._acceptable(qp, x.copy())
    parts["step (whole)"] = lambda q: ctrl.step(q, 0.0)
    if solver == "daqp":
        import daqp

        n, m = qp.n, qp.m
        bu, bl = np.concatenate([qp.ub, qp.b]), np.concatenate([qp.lb, qp.b])
        sense = np.zeros(n + m, dtype=np.int32)
        sense[n:] = 5  # equality rows
        H, c, A = qp.H.copy(), qp.c.copy(), qp.A.copy()
        parts["bare daqp.solve (prebuilt arrays)"] = lambda q: daqp.solve(H, c, A, bu, bl, sense, primal_tol=1e-12)
    runs: dict[str, list[float]] = {k: [] for k in parts}
    for fn in parts.values():  # warm-up, untimed: first calls (caches, lazy set-up) are not the step's cost
        time_calls(fn, states, len(states))
    for _ in range(repeat):
        for name, fn in parts.items():
            runs[name].append(time_calls(fn, states, number))
    us = {k: statistics.median(v) for k, v in runs.items()}
    check = us.get("acceptance check", 0.0)
    step_keys = ("build (everything before the solver)", f"backend.solve ({solver})")
    other = us["step (whole)"] - sum(us[k] for k in step_keys) - check
    # a difference of medians: below 0 when the parts timed alone cost more than inside the step
    # (noise, few repeats); shown as 0 with the raw value in a footnote (format_markdown)
    us["other (step − build − solve − check)"] = max(0.0, other)
    return {"solver": solver, "us": us, "other_raw_us": other}


# -- output -----------------------------------------------------------------------------------------
def _fmt(v: float | None, digits: int = 1) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def format_markdown(result: dict) -> str:
    """The result as Markdown: settings, the ftqp/mink table, the breakdown and the machine."""
    m, s = result["machine"], result["settings"]
    lines = ["# Control step: ftqp vs mink", ""]
    if s:
        lines += [
            f"One control step per call, median of {s['repeat']} runs of {s['number']} calls over "
            f"{s['states']} closed-loop states (µs per call). Pose tracking of `{s['frame']}` as equalities, "
            f"rate cap {s['rate_cap']} rad/s and joint limits, dt = {s['dt']} s, K = {s['feedback_gain']}; "
            f"ftqp: torque measure, W {s['weights']}, gradient cost (gain {s['gain']}); mink: "
            f"{s['mink_equality']}, PostureTask cost {s['mink_posture_cost']}, ConfigurationLimit + VelocityLimit.",
            "",
        ]
    lines += [
        "| robot | solver | ftqp (µs) | mink (µs) | ftqp / mink | notes |",
        "| --- | --- | ---: | ---: | ---: | --- |",
    ]
    for r in result["results"]:
        notes = [f"ftqp: a bound active in {r['ftqp_states_with_active_bound']}/{s['states']} states"] if s else []
        if r["ftqp_infeasible_steps"]:
            notes.append(f"ftqp scaled {r['ftqp_infeasible_steps']} steps")
        if r["mink_error"]:
            notes.append(f"mink: {r['mink_error']}")
        lines.append(
            f"| {r['robot']} | {r['solver']} | {_fmt(r['ftqp_us'])} | {_fmt(r['mink_us'])} | "
            f"{_fmt(r['ratio'], 2)} | {'; '.join(notes)} |"
        )
    for robot, b in result.get("breakdown", {}).items():
        lines += ["", f"## Where the ftqp step goes: {robot}, {b['solver']} (each part timed alone)", ""]
        lines += ["| part | µs |", "| --- | ---: |"]
        lines += [f"| {k} | {v:.2f} |" for k, v in b["us"].items()]
        if b.get("other_raw_us", 0.0) < 0:
            lines += [
                "",
                f"'other' is {b['other_raw_us']:.2f} µs before clamping at 0: the parts timed alone took longer "
                "than the whole step (timing noise; more --repeat narrows it).",
            ]
    return "\n".join([*lines, "", *machine_lines(m)])


def machine_lines(m: dict) -> list[str]:
    """The ``## Machine`` section of a benchmark's Markdown (:func:`machine_info`)."""
    v = m["versions"]
    sv = ", ".join(f"{k} {x}" for k, x in m["solver_versions"].items())
    return [
        "## Machine",
        "",
        f"- CPU: {m['cpu']} ({m['cores']} logical / {m['physical_cores']} physical cores, "
        f"{m['usable_cores']} usable; load average {m['load_average']} when the results were written)",
        f"- {m['platform']}, {m['date']}",
        "- " + ", ".join(f"{k} {x}" for k, x in v.items()),
        f"- solvers: {sv}",
        "",
    ]
