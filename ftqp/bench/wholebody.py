"""One whole-body control step, timed: ftqp's controller beside ``mink.solve_ik`` on the same tasks (``ftqp bench wholebody``).

For each ``tasks:`` config (default: every shipped one) and solver, in one process:

* **ftqp** — ``setup.controller.step(q, t)`` of the config as written (``type: qp`` with the fault
  term: kinematics, every task's J and v, the fault measure and its gradient, the QP build, the
  solve, the acceptance check, the u → qvel map);
* **mink** — :meth:`ftqp.bench.mink_wholebody.MinkWholeBody.step`: ``Configuration.update(q)``,
  the path-following tasks' ``set_target`` at t (a mink user pays this each step too), then
  ``solve_ik`` with the hard tasks as ``constraints=``, the soft ones as tasks of cost √w,
  ``damping = 1`` (ftqp's identity Hessian in Δq units) and the same limits and solver. mink has no
  fault term: the timed mink step solves the ``minimum_norm`` problem, the timed ftqp step the full one.

**The same problem.** Before timing, ftqp's ``type: minimum_norm`` controller (the QP without the
fault term, H = 1 + Σ_soft w JᵀJ) and mink are stepped at the same states; the largest
|qvel_ftqp − qvel_mink| is reported as ``max_velocity_difference`` (rad/s, m/s).

**Timing.** The states are the first ``states`` steps (q_k, t_k) of ftqp's own closed loop
(``mj_integratePos``), cycled; ``repeat`` runs of ``number`` calls each, ftqp and mink
interleaved (order alternating per run), garbage collector off, ``perf_counter_ns``
(:func:`ftqp.bench.step.time_calls`); medians in µs per step and the ratio ftqp / mink of the same
run, with the machine (:func:`ftqp.bench.step.machine_info`).

``--scaling`` (:func:`bench_scaling`) times the same pair on problems of nv = 7 … 44
(:mod:`ftqp.bench.wholebody_models`: generated trees, the Panda, the shipped configs).
"""

from __future__ import annotations

import statistics
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ftqp.bench.step import _fmt, machine_info, machine_lines, time_calls
from ftqp.errors import ConfigError, InputError

#: closed-loop states timed (cycled) and checked by default
DEFAULT_STATES = 20


# -- configs ----------------------------------------------------------------------------------------
def wholebody_configs() -> list[Path]:
    """The shipped velocity-level run configs with a ``tasks:`` list (the whole-body ones mink can
    be set beside), by name."""
    from ftqp.files.shipped import config_files
    from ftqp.schema import read_yaml

    out = []
    for _, p in sorted(config_files().items()):
        raw = read_yaml(p, "run config") or {}
        if "tasks" in raw and (raw.get("controller") or {}).get("level", "velocity") == "velocity":
            out.append(p)
    return out


def load_wholebody(config):
    """A validated ``tasks:`` run config (file, shipped name or :class:`RunConfig`); an arm config
    (``task:`` key) is an :class:`InputError` pointing to ``ftqp bench step``."""
    from ftqp.experiment.build.arm import why_not
    from ftqp.experiment.build.robot import load_config_robot
    from ftqp.experiment.config import RunConfig, load_config

    cfg = config if isinstance(config, RunConfig) else load_config(config)
    if cfg.controller.level != "velocity":
        raise InputError(
            f"{cfg.source or config}: controller.level {cfg.controller.level}; bench wholebody sets velocity-level "
            "steps beside mink (a velocity IK); the acceleration level's bench is ftqp bench wbc"
        )
    if why_not(cfg, load_config_robot(cfg)) is None:
        raise InputError(
            f"{cfg.source or config}: an arm config (one hard frame task on a fixed base); bench wholebody times whole-body configs "
            "(e.g. humanoid_reach, dual_arm_carry); for an arm use `ftqp bench step ROBOT`"
        )
    return cfg


def variant(cfg, controller_type: str, solver: str):
    """A copy of the config with another controller type and solver."""
    out = cfg.model_copy(deep=True)
    out.controller.type = controller_type
    out.controller.solver = solver
    for attr in ("_source", "_task_form", "_task_file"):
        if hasattr(cfg, attr):
            setattr(out, attr, getattr(cfg, attr))
    return out


def mink_solvers(names: Sequence[str] | None, cfg=None) -> list[str]:
    """The solvers to time: `names`, or the config's (default: ftqp's default); each must be installed
    for ftqp and known to mink (through qpsolvers), else an :class:`InputError` naming the allowed ones."""
    import qpsolvers

    from ftqp.solvers import chosen_solvers
    from ftqp.solvers.registry import default_solver

    if names is None:
        names = [cfg.controller.solver if cfg is not None and cfg.controller.solver else default_solver()]
    names = chosen_solvers(list(names))
    allowed = [s for s in chosen_solvers() if s in qpsolvers.available_solvers]
    missing = [s for s in names if s not in qpsolvers.available_solvers]
    if missing:
        raise InputError(
            f"mink solves through qpsolvers, which has no solver {', '.join(missing)}; "
            f"allowed (installed for ftqp and mink): {', '.join(allowed) or 'none'}"
        )
    return names


# -- one problem ----------------------------------------------------------------------------------
class WholeBodyPair:
    """ftqp's controller as configured, its ``minimum_norm`` twin and mink's problem, for one solver."""

    def __init__(self, cfg, solver: str, states: int = DEFAULT_STATES):
        from ftqp.bench.mink_wholebody import MinkWholeBody
        from ftqp.experiment.build import build

        self.cfg, self.solver = cfg, solver
        self.setup = build(variant(cfg, cfg.controller.type, solver))
        self.baseline = build(variant(cfg, "minimum_norm", solver))
        self.mink = MinkWholeBody(self.baseline, solver)
        self.states = self.closed_loop(states)

    def closed_loop(self, n: int) -> list[tuple[np.ndarray, float]]:
        """The first n (q_k, t_k) of ftqp's closed loop (a fresh controller: the timed one stays as built)."""
        from ftqp.experiment.build import build

        s = build(variant(self.cfg, self.cfg.controller.type, self.solver))
        ctrl, wb, dt = s.controller, s.wb, float(s.params.dt)
        q, out = np.array(s.q0, dtype=float), []
        for k in range(n):
            t = k * dt
            out.append((q.copy(), t))
            q = wb.integrate(q, ctrl.step(q, t), dt)
        return out

    def ftqp_step(self, state) -> np.ndarray:
        return self.setup.controller.step(*state)

    def mink_step(self, state) -> np.ndarray:
        return self.mink.step(*state)

    def check(self) -> dict:
        """Steps both at every state: the largest |qvel| difference of ftqp ``minimum_norm`` vs mink,
        mink's failure (if any), and the steps ftqp scaled (infeasible) or got stuck on."""
        import mink

        base, ctrl = self.baseline.controller, self.setup.controller
        worst, error = 0.0, None
        b0, s0, c0 = base.infeasible_steps, ctrl.infeasible_steps, ctrl.stuck_steps
        for state in self.states:
            v_ftqp = base.step(*state)
            ctrl.step(*state)  # warm-up of the timed controller on the same states
            try:
                v_mink = self.mink.step(*state)
            except mink.NoSolutionFound as exc:
                error = f"NoSolutionFound ({exc})"
                continue
            if not np.all(np.isfinite(v_mink)):
                error = "non-finite velocity"
                continue
            worst = max(worst, float(np.max(np.abs(v_ftqp - v_mink))))
        return {
            "max_velocity_difference": worst if error is None else None,
            "mink_error": error,
            "minimum_norm_infeasible_steps": base.infeasible_steps - b0,
            "ftqp_infeasible_steps": ctrl.infeasible_steps - s0,
            "ftqp_stuck_steps": ctrl.stuck_steps - c0,
        }

    def describe(self) -> dict:
        ctrl = self.setup.controller
        wb = ctrl.wb
        return {
            "config": self.cfg.name,
            "robot": wb.name,
            "nq": wb.nq,
            "n": wb.nv,
            "solver": self.solver,
            "controller": f"{self.cfg.controller.type} ({self.cfg.controller.cost})",
            "hard_rows": int(ctrl.m),
            "soft_tasks": len(ctrl.soft),
            "inequality_rows": int(ctrl.p),
            "fault_terms": len(ctrl.measures),
            "mink_solver_options": dict(self.mink.options),
        }


def time_pair(pair: WholeBodyPair, repeat: int, number: int, row: dict) -> dict:
    """Interleaved medians (µs per step) of ftqp and mink on the pair's states, into `row`."""
    runs: dict[str, list[float]] = {"ftqp": [], "mink": []}
    fns = {"ftqp": pair.ftqp_step, "mink": pair.mink_step}
    for r in range(repeat):
        for who in ("ftqp", "mink") if r % 2 == 0 else ("mink", "ftqp"):
            if who == "mink" and row["mink_error"] is not None:
                continue
            runs[who].append(time_calls(fns[who], pair.states, number))
    row["ftqp_runs_us"], row["mink_runs_us"] = runs["ftqp"], runs["mink"]
    row["ftqp_us"] = statistics.median(runs["ftqp"])
    row["mink_us"] = statistics.median(runs["mink"]) if runs["mink"] else None
    row["ratio"] = row["ftqp_us"] / row["mink_us"] if row["mink_us"] else None
    return row


def _check_counts(repeat: int, number: int, states: int) -> None:
    if repeat < 1 or number < 1 or states < 1:
        raise InputError(f"repeat, number and states must be >= 1, got {repeat}, {number}, {states}")


def _quiet(fn):
    """Run fn with qpsolvers' per-call sparse-conversion warning silenced (both sides pay the call)."""
    from qpsolvers.warnings import SparseConversionWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SparseConversionWarning)
        return fn()


def _settings(repeat: int, number: int, states: int) -> dict:
    from ftqp.bench.mink_wholebody import DAMPING

    return {
        "repeat": repeat,
        "number": number,
        "states": states,
        "mink_damping": DAMPING,
        "mink_equality": "hard tasks via solve_ik(constraints=...)",
        "mink_soft_cost": "sqrt(weight)",
        "mink_solver_options": "daqp: primal_tol = 1e-9·dt (ftqp's 1e-9 on the velocity, in mink's Δq units)",
        "mink_fault_term": "none (mink has none): its step is ftqp's minimum_norm problem",
    }


# -- the benchmarks ---------------------------------------------------------------------------------
def bench_wholebody(
    configs: Sequence | None = None,
    solvers: Sequence[str] | None = None,
    repeat: int = 7,
    number: int = 200,
    *,
    states: int = DEFAULT_STATES,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Median µs per whole-body step, ftqp vs mink, per config and solver (see the module text).

    ``configs``: ``tasks:`` run configs (files, shipped names or RunConfig; default: the shipped
    whole-body ones); ``solvers``: default each config's own. Returns ``{"benchmark", "machine",
    "settings", "results"}``; each row has ``config, robot, n (nv), solver, ftqp_us, mink_us, ratio,
    max_velocity_difference`` and the runs.
    """
    _check_counts(repeat, number, states)
    skipped: list[dict] = []
    plan = []
    for c in configs or wholebody_configs():
        try:
            cfg = load_wholebody(c)
        except (ConfigError, InputError) as exc:
            if configs:  # asked for by name: the error is the answer
                raise
            skipped.append({"config": str(c), "reason": str(exc)})
            continue
        plan.append((cfg, mink_solvers(solvers, cfg)))
    say = progress or (lambda msg: None)

    def run() -> list[dict]:
        rows = []
        for cfg, names in plan:
            for s in names:
                say(f"{cfg.name} ({s}): building, closed loop, checking against mink")
                try:
                    pair = WholeBodyPair(cfg, s, states)
                except (ConfigError, InputError) as exc:
                    if configs:  # asked for by name: the error is the answer
                        raise
                    skipped.append({"config": cfg.name, "reason": str(exc)})  # e.g. a robot not installed
                    break
                row = pair.describe() | pair.check()
                say(f"{cfg.name} ({s}): timing {repeat} × {number} steps each")
                rows.append(time_pair(pair, repeat, number, row))
        return rows

    results = _quiet(run)
    used = sorted({r["solver"] for r in results})
    return {
        "benchmark": "wholebody",
        "machine": machine_info(used),
        "settings": _settings(repeat, number, states),
        "results": results,
        "skipped": skipped,
    }


def scaling_problems(folder: str | Path, nvs: Sequence[int] = range(7, 45)) -> list[tuple[str, object]]:
    """(family, RunConfig) of the scaling table: generated trees at each nv, the Panda, the shipped
    whole-body configs (those that do not load, e.g. without example-robot-data, are left out by
    :func:`bench_scaling` with the reason)."""
    from ftqp.bench.wholebody_models import generated_config, panda_config
    from ftqp.experiment.config import parse_config
    from ftqp.files.shipped import robots_dir

    out = []
    for nv in nvs:
        family, raw = generated_config(int(nv), folder)
        out.append((family, parse_config(raw)))
    rd = robots_dir()
    if rd is not None and (rd / "panda.xml").exists():
        out.append(("real", parse_config(panda_config(rd / "panda.xml"))))
    for path in wholebody_configs():
        out.append(("real", path))
    return out


def bench_scaling(
    nvs: Sequence[int] = range(7, 45),
    solver: str | None = None,
    repeat: int = 5,
    number: int = 100,
    *,
    states: int = DEFAULT_STATES,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Step time against nv: ftqp and mink side by side on each problem of :func:`scaling_problems`
    (one solver, default daqp when installed). Rows as :func:`bench_wholebody`'s plus ``family``;
    ``skipped`` lists the real models that could not be loaded, with the reason."""
    _check_counts(repeat, number, states)
    bad = [n for n in nvs if not 7 <= int(n) <= 44]
    if bad:
        raise InputError(f"scaling nv values must be in 7 … 44, got {bad}")
    (s,) = mink_solvers([solver] if solver else None)
    say = progress or (lambda msg: None)

    def run() -> tuple[list[dict], list[dict]]:
        rows, skipped = [], []
        with tempfile.TemporaryDirectory(prefix="ftqp-scaling-") as tmp:
            for family, spec in scaling_problems(tmp, nvs):
                try:
                    cfg = load_wholebody(spec)
                    pair = WholeBodyPair(cfg, s, states)
                except (ConfigError, InputError) as exc:
                    if family != "real":
                        raise
                    skipped.append({"config": str(spec), "reason": str(exc)})
                    continue
                say(f"{family} {cfg.name} (nv {pair.setup.wb.nv}): checking and timing")
                row = {"family": family} | pair.describe() | pair.check()
                rows.append(time_pair(pair, repeat, number, row))
        rows.sort(key=lambda r: (r["n"], r["family"] != "real", r["config"]))
        return rows, skipped

    rows, skipped = _quiet(run)
    return {
        "benchmark": "wholebody_scaling",
        "machine": machine_info([s]),
        "settings": _settings(repeat, number, states) | {"solver": s},
        "results": rows,
        "skipped": skipped,
    }


# -- output -----------------------------------------------------------------------------------------
def _diff(v) -> str:
    return "—" if v is None else f"{v:.1e}"


def _notes(r: dict) -> str:
    notes = []
    if r.get("mink_error"):
        notes.append(f"mink: {r['mink_error']}")
    for key, what in (("ftqp_infeasible_steps", "ftqp scaled"), ("ftqp_stuck_steps", "ftqp stuck")):
        if r.get(key):
            notes.append(f"{what} {r[key]} steps")
    return "; ".join(notes)


def _skipped(result: dict) -> list[str]:
    return [line for sk in result.get("skipped", []) for line in ("", f"Skipped {sk['config']}: {sk['reason']}")]


def _intro(s: dict) -> str:
    return (
        f"One whole-body control step per call, median of {s['repeat']} interleaved runs of {s['number']} calls "
        f"over the first {s['states']} states of ftqp's closed loop (µs per step). ftqp: the config's controller "
        "with the fault term; mink: `solve_ik` with the same tasks (hard ones as `constraints=`, soft ones with "
        f"cost √w), the same limits and solver, damping {s['mink_damping']:g}, and no fault term (mink has none). "
        "|Δv| is the largest velocity difference of ftqp's `minimum_norm` step (the same QP without the fault "
        "term) and mink's at those states."
    )


#: (heading, alignment, cell) of the leading columns: the config table, the scaling table
_LEAD = {
    "wholebody": (
        ("config", "---", "config"), ("nv", "---:", "n"), ("hard rows", "---:", "hard_rows"), ("solver", "---", "solver"),
    ),
    "wholebody_scaling": (("nv", "---:", "n"), ("problem", "---", "config"), ("family", "---", "family")),
}  # fmt: skip


def format_markdown(result: dict) -> str:
    """The whole-body table, or the scaling table for a ``wholebody_scaling`` result, as Markdown."""
    s, kind = result["settings"], result["benchmark"]
    title = "Whole-body step against nv" if kind == "wholebody_scaling" else "Whole-body step"
    lines = [f"# {title}: ftqp vs mink", "", _intro(s) + (f" Solver: {s['solver']}." if "solver" in s else ""), ""]
    lead = _LEAD[kind]
    tail = ("ftqp (µs)", "mink (µs)", "ftqp / mink", "max \\|Δv\\|", "notes")
    lines.append("| " + " | ".join([h for h, _, _ in lead] + list(tail)) + " |")
    lines.append("| " + " | ".join([a for _, a, _ in lead] + ["---:"] * 4 + ["---"]) + " |")
    for r in result["results"]:
        cells = [str(r[k]) for _, _, k in lead]
        cells += [_fmt(r["ftqp_us"]), _fmt(r["mink_us"]), _fmt(r["ratio"], 2)]
        cells += [_diff(r["max_velocity_difference"]), _notes(r)]
        lines.append("| " + " | ".join(cells) + " |")
    lines += _skipped(result)
    return "\n".join([*lines, "", *machine_lines(result["machine"])])


__all__ = [
    "DEFAULT_STATES",
    "WholeBodyPair",
    "bench_scaling",
    "bench_wholebody",
    "format_markdown",
    "load_wholebody",
    "mink_solvers",
    "scaling_problems",
    "variant",
    "wholebody_configs",
]
