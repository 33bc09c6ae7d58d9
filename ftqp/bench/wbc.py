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

**Beside TSID.** TSID needs its own venv (``shared/reference/wbc/README.md``; the commands are
:data:`TSID_HELP`, printed when it is not given). Give its python with ``--tsid-python`` (or
``FTQP_TSID_PYTHON``) and the TSID script with ``--tsid-script`` (or ``FTQP_TSID_SCRIPT``): each
``--repeat`` runs ftqp and then TSID on each robot, interleaved (``ROBOT=g1`` for the humanoid row:
TSID's G1, the robot the humanoid is modelled on), with one BLAS/OpenMP thread for TSID (with
several on this 2-core machine TSID's solve median was 15 ms). ``--parts`` adds the median of each
part of one step (:func:`parts`).

**The same problem.** With TSID's python, :func:`ftqp.bench.wbc_same_problem.same_problem` solves TSID's problem once at its
first state (:mod:`ftqp.bench.tsid_problem` in TSID's venv: half-sitting, v = 0) and ftqp's
``minimum_norm`` QP at the same state, twice: as the bench builds it, and with TSID's terms where
the two formulations differ (:func:`ftqp.bench.wbc_same_problem.tsid_terms`: TSID regularises each sole's wrench, adds 1e-8
to H, uses the circumscribed pyramid and bounds each sole's summed normal force), and reports
max |v̇ difference|, |λ difference| (each corner, and each sole's sum) and |τ difference|.

Measured 2026-12-24 (2 cores shared, two sets of 3 interleaved runs of n = 2000 at load averages
2.3 and 5.1): Talos (62 variables, 18 equalities, 104 inequalities, as TSID's) one step
**86–95 µs** (build 42–45; parts: M, h 11, the tasks, contact points and QP blocks 17 in the same
compiled call, :mod:`ftqp.control.acceleration.plan`; solve 31 with the guessed active set of
:mod:`ftqp.solvers.active_set`; the acceptance check and τ's recovery 5), TSID 216–239 µs: ftqp
is **0.36–0.43×** TSID, issue 14 §5's ≤ 0.5× (before: 303–334 µs with the build in Python,
1.40–1.46×; 1000–1154 µs before issue 14's speed work, 4c1e2d4). Humanoid (58/18/96) 74–81 µs
(one run 124 in a load spike) beside TSID's G1 (59/18/98) 201–221 µs (0.37×; that run 0.62). The same problem at TSID's
first state: as the bench builds it, v̇ differs by up to 0.30 (of 2.4), τ by 30 N m (of 109), each
sole's force sum by 108 N (ftqp spreads the load by ‖λ‖², TSID by the soles' wrenches); with TSID's
terms in ftqp's QP, v̇ within 0.4 on the grippers (at their upper limit: ftqp's approach to the
limit less ``limit_margin`` pulls them in at ω²δ = 0.4 rad/s²; 3.3e-5 before the margin), τ
within 8.6e-4 N m; without ftqp's position bounds too, v̇ within
1e-14, forces 2e-11 N, τ 6e-13 N m: the same QP, solved to rounding.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np

from ftqp.bench.wbc_problem import problem, tsid_env

TSID_HELP = """TSID not given (--tsid-python, or FTQP_TSID_PYTHON): ftqp timed alone.
Make TSID 1.10's venv (shared/reference/wbc/README.md, "Installing them"; `pip install tsid` builds
against pin 4.1.0 and crashes):
  python3.11 -m venv /work/tsid-venv
  pip download --no-deps --only-binary=:all: --python-version 3.14 --platform manylinux_2_28_x86_64 libtsid==1.10.0 -d /tmp/w
  # libtsid is published for cp314 only; a C++ library package, renamed py3-none it runs under 3.11:
  cp /tmp/w/libtsid-1.10.0-0-cp314-cp314-manylinux_2_28_x86_64.whl /tmp/w/libtsid-1.10.0-0-py3-none-manylinux_2_28_x86_64.whl
  /work/tsid-venv/bin/pip install pin==4.0.0 libpinocchio==4.0.0 /tmp/w/libtsid-1.10.0-0-py3-none-manylinux_2_28_x86_64.whl
  /work/tsid-venv/bin/pip install --no-deps tsid==1.10.0
  /work/tsid-venv/bin/pip install example-robot-data==6.0.0
then: ftqp bench wbc --tsid-python /work/tsid-venv/bin/python --repeat 3 --parts"""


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
    s, b = 1e6 * np.array(steps[WARMUP:]), 1e6 * np.array(builds[WARMUP:])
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


def parts(name: str, n: int = 300) -> dict:
    """Median µs per part of one step (the state after 200 closed-loop steps, each part repeated
    n times). With the compiled build (:mod:`ftqp.control.acceleration.plan`): MuJoCo's rigid-body
    terms (its stage 1), the tasks, contact points and QP blocks (stage 2), the whole build, the
    solve, the acceptance check with τ's recovery (one call), and the whole step; on the Python
    build (a tree before it, or a controller without the plan): the rigid-body terms, each task's
    update and J̇v, the contact points, the build, the solve, the acceptance check and τ's recovery."""
    from ftqp.control.acceleration.priorities import acceptable

    robot, ctl, q = problem(name)
    v = np.zeros(robot.nv)
    t, dt = 0.0, 0.002
    for _ in range(200):
        ctl.step(q, v, t)
        dv = ctl.info.vdot
        q, v, t = robot.integrate(q, v + 0.5 * dt * dv, dt), v + dt * dv, t + dt

    def med(f):
        ts = []
        for _ in range(n):
            t0 = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t0)
        return round(1e6 * float(np.median(ts)), 1)

    terms = ctl.terms
    plan = ctl._plan_for() if hasattr(ctl, "_plan_for") else None
    if plan is not None:
        from ftqp.control.acceleration.plan_kernels import build_into

        qp = ctl.build(q, v, t)
        out = {"M_h_bias (MuJoCo)": med(lambda: build_into(plan.array, 1))}
        out["tasks, contact points, QP blocks (compiled stage 2)"] = med(lambda: build_into(plan.array, 2))
        out["build (all of the above + Python: targets, bounds)"] = med(lambda: ctl.build(q, v, t))
        out["solve"] = med(lambda: ctl.backend.solve(qp))
        x = ctl.backend.solve(qp)
        out["acceptance check + tau recovery (one call)"] = med(lambda: plan.finish(x, 1e-6))
        out["step"] = med(lambda: ctl.step(q, v, t))
        return out
    fast = getattr(ctl, "_frames", None)  # what build runs (an older tree: the tasks' own)
    try:
        from ftqp.control.acceleration.frames import FAST as fast_types
    except ImportError:
        fast_types = ()

    def update(task):
        return fast.update(task, q, t) if type(task) in fast_types else task.update(q, t)

    def drift(task):
        terms._com.clear()
        return fast.drift(task, terms) if fast is not None else task.drift(terms)

    out = {"M_h_bias (MuJoCo)": med(lambda: terms.compute(q, v))}
    out["tasks update"] = round(sum(med(lambda task=task: update(task)) for task in ctl.tasks), 1)
    out["tasks J̇v"] = round(sum(med(lambda task=task: drift(task)) for task in ctl.tasks), 1)
    out["contact points"] = round(sum(med(cp.update) for cp in ctl.points), 1)
    qp = ctl.build(q, v, t)
    out["build (all of the above + QP blocks)"] = med(lambda: ctl.build(q, v, t))
    out["solve"] = med(lambda: ctl.backend.solve(qp))
    x = ctl.backend.solve(qp)
    out["acceptance check"] = med(lambda: acceptable(qp, x, 1e-6))
    out["tau recovery (_finish)"] = med(lambda: ctl._finish(x, v))
    out["step"] = med(lambda: ctl.step(q, v, t))
    return out


def time_tsid(python: str, script: str, robot: str, n: int) -> dict:
    """TSID's bench script's medians (µs) from its printed lines, and its output."""
    res = subprocess.run([python, script], env=tsid_env(robot, n), capture_output=True, text=True, check=False)
    out = {"output": res.stdout.strip()}
    for line in res.stdout.splitlines():
        parts_ = line.split()
        if len(parts_) > 2 and parts_[0] in ("computeProblemData", "solve", "total") and parts_[1] == "median":
            out[parts_[0] + "_us"] = float(parts_[2])
    if res.returncode != 0:
        out["error"] = res.stderr.strip()[-2000:]
    return out


#: steps dropped at the start of each timed run (ftqp's and the TSID script's): the first steps
#: compile and warm the caches
WARMUP = 50
#: the fewest steps a run may have: the warm-up and as many timed
MIN_STEPS = 2 * WARMUP

#: the robots of the bench (``ftqp bench wbc ROBOT ...``)
ROBOTS = ("talos", "humanoid")
#: TSID's step script shipped with ftqp (run by TSID's python; :mod:`ftqp.bench.tsid_step`)
TSID_SCRIPT = Path(__file__).with_name("tsid_step.py")


def check_tsid_python(python: str | None) -> str | None:
    """`python` (TSID's interpreter; not given: ``$FTQP_TSID_PYTHON``) if it runs and imports tsid;
    an InputError saying how to make TSID's venv otherwise (neither given: None, ftqp is timed alone)."""
    from ftqp.errors import InputError

    python = python or os.environ.get("FTQP_TSID_PYTHON") or None
    if python is None:
        return None
    res = None
    try:
        res = subprocess.run(
            [python, "-c", "import tsid, pinocchio"], capture_output=True, text=True, check=False, timeout=120
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise InputError(
            f"--tsid-python {python}: cannot run it ({exc}); give the python of TSID 1.10's venv\n{TSID_HELP}"
        ) from None
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or ["?"])[-1]
        raise InputError(
            f"--tsid-python {python}: it cannot import tsid and pinocchio ({tail}); give the python of TSID 1.10's "
            "venv\n"
            f"{TSID_HELP}"
        )
    return python


def bench_wbc(
    robots=ROBOTS,
    number: int = 2000,
    repeat: int = 1,
    with_parts: bool = False,
    tsid_python: str | None = None,
    tsid_script: str | None = None,
    progress=None,
) -> dict:
    """The bench of the module text as a result dict (``machine``, ``versions``, ``runs``,
    ``summary`` per robot with the ftqp/TSID ratio, ``parts_us`` with `with_parts`,
    ``same_problem`` when TSID is given and Talos benched). `tsid_script` defaults to the shipped
    :data:`TSID_SCRIPT`; without `tsid_python` ftqp is timed alone."""
    from ftqp.errors import InputError
    from ftqp.provenance import machine

    if number < MIN_STEPS:
        raise InputError(
            f"bench wbc --number {number}: allowed: {MIN_STEPS} or more (the first {WARMUP} steps are not timed)"
        )
    robots = list(robots)
    tsid = tsid_python is not None
    script = str(tsid_script or TSID_SCRIPT)
    out = {
        "benchmark": "wbc",
        "machine": {**machine("daqp"), "load_before": list(os.getloadavg())},
        "number": number,
        "repeat": repeat,
        "tsid": None if not tsid else {"python": tsid_python, "script": script},
        "runs": [],
    }
    for k in range(repeat):
        for r in robots:
            if progress is not None:
                progress(f"round {k + 1}/{repeat}: {r}: ftqp" + (", then TSID" if tsid else ""))
            row = {"run": k, "load": os.getloadavg()[0], "ftqp": time_ftqp(r, number)}
            if tsid:
                row["tsid"] = time_tsid(tsid_python, script, r, number)
                row["tsid"].pop("output") if k else None
                t_ftqp, t_tsid = row["ftqp"]["step_us"]["median"], row["tsid"].get("total_us")
                row["ratio_ftqp_to_tsid"] = None if not t_tsid else round(t_ftqp / t_tsid, 3)
            out["runs"].append(row)
    summary = {}
    for r in robots:
        rows = [x for x in out["runs"] if x["ftqp"]["robot"] == r]
        f = [x["ftqp"]["step_us"]["median"] for x in rows]
        summary[r] = {"ftqp_step_us_median_of_runs": float(np.median(f)), "ftqp_range": [min(f), max(f)]}
        ts = [x["tsid"].get("total_us") for x in rows if "tsid" in x and x["tsid"].get("total_us")]
        ratios = [x["ratio_ftqp_to_tsid"] for x in rows if x.get("ratio_ftqp_to_tsid")]
        if ts:
            summary[r].update(
                tsid_total_us_median_of_runs=float(np.median(ts)),
                tsid_range=[min(ts), max(ts)],
                ratio=round(float(np.median(f)) / float(np.median(ts)), 3),
                ratio_range=[min(ratios), max(ratios)],
            )
        errors = [x["tsid"]["error"] for x in rows if "tsid" in x and "error" in x["tsid"]]
        if errors:
            summary[r]["tsid_error"] = errors[-1]
    out["summary"] = summary
    out["machine"]["load_after"] = list(os.getloadavg())
    if with_parts:
        out["parts_us"] = {r: parts(r) for r in robots}
    if tsid and "talos" in robots:
        from ftqp.bench.wbc_same_problem import same_problem

        out["same_problem"] = same_problem(tsid_python)
    return out


def format_markdown(result: dict) -> str:
    """The bench's table: per robot the QP's size, ftqp's step (median of the runs' medians and the
    range), TSID's and their ratio; the parts and the same-problem figures when measured."""
    from ftqp.provenance import machine_line

    m = result["machine"]
    load = " → ".join(f"{m[k][0]:.1f}" for k in ("load_before", "load_after") if k in m)
    lines = [
        "# One acceleration-level step beside TSID (ftqp bench wbc)",
        "",
        f"{machine_line(m)}; 1-minute load {load}.",
        "",
        f"{result['repeat']} interleaved round(s) of {result['number']} closed-loop steps per robot; "
        "the medians of one step (kinematics, M and h, tasks, contacts, build, solve, τ).",
        "",
        "| robot | QP (variables / equalities / inequalities) | ftqp step µs (range) | TSID step µs (range) | ftqp / TSID |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r, s in result["summary"].items():
        qp = next(x["ftqp"]["qp"] for x in result["runs"] if x["ftqp"]["robot"] == r)
        lo, hi = s["ftqp_range"]
        label = f"{r} (TSID: G1)" if r == "humanoid" and "ratio" in s else r  # TSID's robot of that row
        row = f"| {label} | {qp['variables']} / {qp['equalities']} / {qp['inequalities']} | "
        row += f"{s['ftqp_step_us_median_of_runs']:.0f} ({lo:.0f}–{hi:.0f}) | "
        if "ratio" in s:
            tl, th = s["tsid_range"]
            rl, rh = s["ratio_range"]
            row += (
                f"{s['tsid_total_us_median_of_runs']:.0f} ({tl:.0f}–{th:.0f}) | {s['ratio']:.2f} ({rl:.2f}–{rh:.2f}) |"
            )
        else:
            row += "– | – |"
        lines.append(row)
    if result.get("tsid") is None:
        lines += [
            "",
            "TSID not given (`--tsid-python`): ftqp timed alone.",
            "",
            "```",
            TSID_HELP.split("\n", 1)[1],
            "```",
        ]
    errs = {r: s["tsid_error"] for r, s in result["summary"].items() if "tsid_error" in s}
    for r, e in errs.items():
        lines += ["", f"TSID failed on {r}: {e.splitlines()[-1] if e else '?'}"]
    for r, p in (result.get("parts_us") or {}).items():
        lines += ["", f"Parts of one ftqp step on {r} (median µs):", ""]
        lines += [f"- {k}: {v}" for k, v in p.items()]
    same = result.get("same_problem")
    if same and "error" not in same:
        lines += ["", "The same problem at TSID's first state (ftqp's minimum_norm QP against TSID's solution):", ""]
        for label, d in same.items():
            if isinstance(d, dict) and "max_abs_vdot_diff_joints" in d:
                lines.append(
                    f"- {label}: max |Δv̇| {d['max_abs_vdot_diff_joints']:.2g} (joints), "
                    f"{d['max_abs_vdot_diff_base']:.2g} (base); max |Δλ| {d['max_abs_force_diff_N']:.2g} N; "
                    f"max |Δτ| {d['max_abs_tau_diff_Nm']:.2g} N m"
                )
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    """``python -m ftqp.bench.wbc``: the JSON of :func:`bench_wbc` (``ftqp bench wbc`` prints the table)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="talos,humanoid")
    ap.add_argument("-n", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each, ftqp and TSID interleaved")
    ap.add_argument("--parts", action="store_true", help="also the per-part medians of one step")
    ap.add_argument("--tsid-python", help="default: $FTQP_TSID_PYTHON")
    ap.add_argument("--tsid-script", default=os.environ.get("FTQP_TSID_SCRIPT"))
    a = ap.parse_args(argv)
    out = bench_wbc(a.robots.split(","), a.n, a.repeat, a.parts, check_tsid_python(a.tsid_python), a.tsid_script)
    print(json.dumps(out, indent=2, allow_nan=False))
    if out["tsid"] is None:
        print(TSID_HELP)


if __name__ == "__main__":
    main()
