"""``drawing-drake experiment``: the paper's experiment."""

import time
from pathlib import Path

from drawing_drake.cli.options import add_out, add_parallel_options
from drawing_drake.errors import InputError
from drawing_drake.outputs import Outputs

KIND = "paper experiment"


def add_parser(commands) -> None:
    experiment = commands.add_parser(
        "experiment", help="the paper's experiment (and others)"
    )
    experiments = experiment.add_subparsers(dest="experiment", required=True)
    paper = experiments.add_parser(
        "paper", help="gamma = 0 against gamma = 50 deg, iteration by iteration"
    )
    paper.add_argument(
        "--iterations", type=int, default=10, help="iterations per gamma"
    )
    add_out(paper, "output directory", default=Path("out/paper"))
    add_parallel_options(paper)
    paper.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="a scenario over both configurations' own (e.g. a hardware "
        "one); each keeps its gamma",
    )
    paper.add_argument(
        "--scenario-text", default=None, help="YAML overriding both scenarios"
    )
    paper.add_argument(
        "--gamma",
        choices=("0", "50", "both"),
        default="both",
        help="which configurations to run (deg); one at a time on a robot",
    )
    paper.add_argument(
        "--protocol",
        choices=("improved", "paper", "both", "study"),
        default="improved",
        help="how strokes are measured and planned, the tip and the sensor: "
        "the project's (improved), the paper's, both, or the study (both, "
        "and the paper's with each element in turn taken from improved)",
    )
    paper.add_argument(
        "--closed-loop",
        action="store_true",
        help="draw each iteration open loop and closed loop (the stroke "
        "re-planned while drawn), on a table tilted 0.3 %%; writes "
        "closed_loop.csv, closed_loop.png and summary.md",
    )
    paper.set_defaults(func=run)


def run(args) -> int:
    from drawing_drake.experiments.paper import run_paper_experiment
    from drawing_drake.experiments.runner import check_parallel

    if not (1 <= args.iterations <= 100):
        raise InputError(
            f"--iterations {args.iterations}: must be in [1, 100]."
        )
    check_parallel(args.jobs, args.scheduler)
    if args.closed_loop:
        return _run_closed_loop(args)
    start = time.perf_counter()
    with Outputs(inputs=[args.scenario], overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, KIND, "--out")
        errors = run_paper_experiment(
            staged,
            iterations=args.iterations,
            jobs=args.jobs,
            scheduler=args.scheduler,
            progress=not args.quiet,
            scenario_text=args.scenario_text,
            scenario_file=args.scenario,
            gammas=("0", "50") if args.gamma == "both" else (args.gamma,),
            protocol=args.protocol,
        )
    for (protocol, gamma), values in errors.items():
        shown = ", ".join(f"{v * 1e3:.1f}" for v in values)
        print(f"{protocol}, gamma = {gamma} deg: V per iteration (mm): {shown}")
    print(f"took {time.perf_counter() - start:.1f} s")
    for name in ("summary.md", "errors.csv", "comparison.png"):
        print(f"wrote {Path(args.out) / name}")
    return 0


def _run_closed_loop(args) -> int:
    from drawing_drake.experiments.closed_loop import (
        run_closed_loop_experiment,
    )

    if args.protocol != "improved":
        raise InputError(
            f"--closed-loop with --protocol {args.protocol}: the closed "
            "loop runs the improved protocol only."
        )
    start = time.perf_counter()
    with Outputs(inputs=[args.scenario], overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, KIND, "--out")
        results = run_closed_loop_experiment(
            staged,
            iterations=args.iterations,
            jobs=args.jobs,
            scheduler=args.scheduler,
            scenario_text=args.scenario_text,
            scenario_file=args.scenario,
            gammas=("0", "50") if args.gamma == "both" else (args.gamma,),
        )
    for (mode, gamma), records in sorted(results.items()):
        shown = ", ".join(f"{r.V * 1e3:.2f}" for r in records)
        times = [t for r in records for t in r.replan_times]
        timing = (
            f"; re-plans median {sorted(times)[len(times) // 2] * 1e3:.1f} "
            f"ms, worst {max(times) * 1e3:.1f} ms"
            if times
            else ""
        )
        print(
            f"{mode} loop, gamma = {gamma} deg: V per iteration (mm): "
            f"{shown}{timing}"
        )
    print(f"took {time.perf_counter() - start:.1f} s")
    for name in ("summary.md", "closed_loop.csv", "closed_loop.png"):
        print(f"wrote {Path(args.out) / name}")
    return 0
