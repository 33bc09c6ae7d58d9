"""``ftqp bench``: the benchmarks' command (each one's options, refused where they do not apply;
run, print the Markdown table, write it with ``--out``) and its parser."""

from __future__ import annotations

import numpy as np

from ftqp.errors import InputError

#: the options each benchmark uses (every other one given is refused, not silently ignored)
BENCH_OPTIONS = {
    "measures": {"repeat", "number"},
    "step": {"repeat", "number", "solvers", "rate_cap"},
    "wholebody": {"repeat", "number", "solvers", "scaling"},
    "compare": {"solvers", "horizon"},
    "physics": {"repeat", "number"},
    "campaign": {"repeat", "number", "modes"},
    "wbc": {"repeat", "number", "tsid_python", "parts"},
}


def _bench_unused(args) -> None:
    given = {
        "repeat": args.repeat is not None,
        "number": args.number is not None,
        "solvers": args.solvers is not None,
        "horizon": args.horizon is not None,
        "rate_cap": args.rate_cap is not None,
        "scaling": bool(args.scaling),
        "tsid_python": args.tsid_python is not None,
        "parts": bool(args.parts),
        "modes": args.modes is not None,
    }
    unused = [k for k, v in given.items() if v and k not in BENCH_OPTIONS[args.which]]
    if unused:
        flags = ", ".join("--" + k.replace("_", "-") for k in unused)
        allowed = ", ".join("--" + k.replace("_", "-") for k in sorted(BENCH_OPTIONS[args.which])) or "none"
        raise InputError(f"bench {args.which} does not use {flags}; its options: {allowed} (and --out)")


def cli_bench(args, console, err_console) -> int:
    """``ftqp bench WHICH``: run the benchmark, print its Markdown table, write it with ``--out``."""
    from ftqp.bench import measures as bm
    from ftqp.files.outdir import check_out_folder

    _bench_unused(args)
    for flag, v in (("--rate-cap", args.rate_cap), ("--horizon", args.horizon)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise InputError(
                f"{flag} must be a finite number > 0 ({'rad/s' if flag == '--rate-cap' else 's'}), got {v}"
            )
    if args.repeat is None:
        args.repeat = 1 if args.which == "campaign" else 7
    if args.which == "compare" and args.out is None:
        args.out = "results/bench-compare"
    if args.out is not None:
        check_out_folder(args.out)  # before the benchmark runs, not after

    solvers = args.solvers.split(",") if args.solvers else None
    if args.which == "measures":
        result = bm.bench_measures(args.targets or None, repeat=args.repeat, number=args.number or 2000)
        text = bm.format_markdown(result)
    elif args.which == "step":
        from ftqp.bench import step as bs

        extra = {} if args.rate_cap is None else {"rate_cap": args.rate_cap}
        result = bs.bench_step(
            args.targets or None, solvers, repeat=args.repeat, number=args.number or 300, **extra,
            progress=lambda msg: err_console.print(msg, highlight=False, markup=False),
        )  # fmt: skip
        result.setdefault("benchmark", "step")
        text = bs.format_markdown(result)
    elif args.which == "wholebody":
        from ftqp.bench import wholebody as bw

        def say(msg: str) -> None:
            err_console.print(msg, highlight=False, markup=False)

        if args.scaling:
            if args.targets:
                raise InputError("bench wholebody --scaling takes no configs (it generates its problems)")
            if solvers is not None and len(solvers) != 1:
                raise InputError(f"bench wholebody --scaling times one solver, got --solvers {args.solvers}")
            result = bw.bench_scaling(
                solver=solvers[0] if solvers else None, repeat=args.repeat, number=args.number or 100, progress=say
            )
        else:
            result = bw.bench_wholebody(
                args.targets or None, solvers, repeat=args.repeat, number=args.number or 200, progress=say
            )
        text = bw.format_markdown(result)
    elif args.which == "campaign":
        from ftqp.bench import campaign as bcamp

        if len(args.targets) > 1:
            raise InputError("bench campaign takes at most one campaign file")
        if args.targets and args.number is not None:
            raise InputError(
                "bench campaign --number sets the runs of the default campaign; a campaign file has its own"
            )
        modes = None
        if args.modes is not None:
            modes = [m.strip() for m in args.modes.split(",") if m.strip()]
            if not modes:
                raise InputError("bench campaign --modes: allowed: serial, N, N:untuned, N:chunk=K (comma-separated)")
            for m in modes:
                bcamp.parse_mode(m)  # a bad mode refused before anything runs
        result = bcamp.bench_campaign(
            args.targets[0] if args.targets else None,
            modes=modes,
            runs=args.number,
            repeat=args.repeat,
            progress=lambda msg: err_console.print(msg, highlight=False, markup=False),
        )
        text = bcamp.format_markdown(result)
    elif args.which == "wbc":
        from ftqp.bench import wbc

        bad = [t for t in args.targets if t not in wbc.ROBOTS]
        if bad:
            raise InputError(f"bench wbc: unknown robot {', '.join(bad)}; allowed: {', '.join(wbc.ROBOTS)}")
        robots = list(dict.fromkeys(args.targets)) or list(wbc.ROBOTS)
        tsid_python = wbc.check_tsid_python(args.tsid_python)
        result = wbc.bench_wbc(
            robots, number=args.number or 2000, repeat=args.repeat, with_parts=args.parts, tsid_python=tsid_python,
            progress=lambda msg: err_console.print(msg, highlight=False, markup=False),
        )  # fmt: skip
        text = wbc.format_markdown(result)
    elif args.which == "physics":
        from ftqp.bench import physics as bp

        result = bp.bench_physics(args.targets or None, steps=args.number or 2000, repeat=args.repeat)
        result.setdefault("benchmark", "physics")
        text = bp.format_markdown(result)
    else:
        from ftqp.bench import compare as bc

        if not args.targets:
            raise InputError("bench compare needs one or more run configs, e.g. configs/fig5.yaml configs/fig6.yaml")
        out = args.out
        result = bc.bench_compare(args.targets, solvers=solvers, horizon=args.horizon, out_dir=out)
        print(bc.format_markdown(result))
        console.print(f"wrote {out}/compare.md and {out}/compare.json")
        return 0
    print(text)  # Markdown, unwrapped
    for path in bm.write(result, text, args.out):
        console.print(f"wrote {path}")
    return 0


def add_bench_parser(sub, positive_int):
    """The ``bench`` subparser (`positive_int`: the CLI's argument type of counts)."""
    b = sub.add_parser("bench", help="benchmarks (medians and ratios, with the machine)")
    b.add_argument(
        "which",
        choices=["measures", "step", "wholebody", "compare", "physics", "campaign", "wbc"],
        help="measures: one jointwise call vs Pinocchio; step: one control step vs mink.solve_ik; "
        "wholebody: one whole-body step of tasks: configs vs mink.solve_ik on the same tasks; "
        "compare: run configs under every controller and solver; physics: µs per 1 ms MuJoCo plant step; "
        "campaign: failure runs per minute, serial vs Dask LocalCluster with 1, 2 and all workers, and 2 workers "
        "untuned and with 4 runs a task (--number: runs of the default campaign, 400; --repeat: interleaved "
        "rounds, 1); wbc: one acceleration-level step (Talos, the humanoid) beside TSID 1.10 (--tsid-python)",
    )
    b.add_argument(
        "targets",
        nargs="*",
        help="robot files or shipped names (measures, step; default: k1207i panda), run configs (compare; "
        "wholebody: tasks: configs, default the shipped ones) "
        "or one campaign file (campaign; default: a small fig6 campaign)",
    )
    b.add_argument("--repeat", type=positive_int, default=None, help="timing repeats, median reported (default: 7)")
    b.add_argument(
        "--number",
        type=positive_int,
        default=None,
        help="calls per repeat (default: measures 2000, step 300, wholebody 200, wholebody --scaling 100; "
        "campaign: the runs of the default campaign, 400)",
    )
    b.add_argument("--solvers", default=None, help="comma-separated QP solvers (default: every installed one)")
    b.add_argument("--horizon", type=float, default=None, help="compare: seconds of each run (default: full)")
    b.add_argument(
        "--rate-cap",
        type=float,
        default=None,
        help="step: joint-rate cap in rad/s (default 1.0; lower it to press on the bounds)",
    )
    b.add_argument(
        "--scaling",
        action="store_true",
        help="wholebody: step time against nv = 7 … 44 (generated trees, the Panda, the shipped configs)",
    )
    b.add_argument(
        "--tsid-python",
        default=None,
        metavar="PYTHON",
        help="wbc: the python of TSID 1.10's venv (default: $FTQP_TSID_PYTHON; without it ftqp is timed alone "
        "and the commands that make the venv are printed)",
    )
    b.add_argument("--parts", action="store_true", help="wbc: also the median of each part of one step")
    b.add_argument(
        "--modes",
        default=None,
        help="campaign: comma-separated modes, each serial, N (a LocalCluster of N workers), N:untuned or "
        "N:chunk=K (default: serial, 1, 2, all cores, 2:untuned, 2:chunk=4)",
    )
    b.add_argument(
        "--out",
        default=None,
        help="write Markdown + JSON into this folder (default: measures, step print only; "
        "compare writes results/bench-compare)",
    )
    return b


__all__ = ["BENCH_OPTIONS", "add_bench_parser", "cli_bench"]
