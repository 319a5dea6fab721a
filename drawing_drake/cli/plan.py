"""``drawing-drake plan``: the paper's OCP for a reference stroke."""

import json
from pathlib import Path

import numpy as np

from drawing_drake.cli.options import add_out, add_scenario_options
from drawing_drake.outputs import JSON_FILE, Outputs, csv_file


def plan_file():
    """The plan.csv output kind."""
    from drawing_drake.planning.plan import COLUMNS

    return csv_file("plan.csv", COLUMNS)


def add_parser(commands) -> None:
    plan = commands.add_parser(
        "plan",
        help="plan a reference stroke with the paper's OCP (plan.csv)",
    )
    plan.add_argument(
        "--reference", type=Path, required=True, help="reference.csv"
    )
    add_scenario_options(plan)
    plan.add_argument(
        "--solver",
        choices=["ipm", "snopt", "ipopt"],
        default=None,
        help="ipm (default: the banded interior-point method), or SNOPT / "
        "IPOPT solving the NLP from the same initial guess",
    )
    plan.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="stop the solver after S seconds of wall time with an error "
        "and no plan (overrides planner.time_limit; default: no limit)",
    )
    plan.add_argument(
        "--width-model",
        choices=["paper", "swept"],
        default=None,
        help="the paper's max() law (default) or the exact swept width",
    )
    plan.add_argument(
        "--allow-unreachable",
        action="store_true",
        help="plan the closest stroke when the tip cannot draw the reference",
    )
    add_out(plan, "plan.csv")
    plan.add_argument(
        "--stats", type=Path, default=None, help="stats.json to write"
    )
    plan.set_defaults(func=run)


def run(args) -> int:
    from drawing_drake.planning.ocp import plan_scenario
    from drawing_drake.planning.plan import write_plan
    from drawing_drake.scenario import LoadScenario
    from drawing_drake.stroke import read_reference

    inputs = [args.reference, args.scenario]
    with Outputs(inputs=inputs, overwrite=args.overwrite) as outputs:
        out = outputs.file(args.out, plan_file(), "--out")
        stats_out = outputs.file(args.stats, JSON_FILE, "--stats")
        scenario = LoadScenario(
            filename=args.scenario, scenario_text=args.scenario_text
        )
        config = scenario.planner
        if args.solver:
            config.solver = args.solver
        if args.time_limit is not None:
            config.time_limit = args.time_limit
        if args.width_model:
            config.width_model = args.width_model
        if args.allow_unreachable:
            config.on_unreachable = "warn"
        reference = read_reference(args.reference)
        result = plan_scenario(reference, scenario, config=config)
        write_plan(result.plan, out)
        stats = result.stats
        if stats_out is not None:
            stats_out.write_text(json.dumps(stats, indent=2) + "\n")
    error = result.plan.width - reference.width
    print(
        f"planned {len(reference)} samples with {stats['solver']} "
        f"({stats['status']}): cost {stats['cost']:.6g}, width RMS error "
        f"{float(np.sqrt(np.mean(error**2))) * 1e3:.4f} mm, force "
        f"{result.plan.force.min():.2f}-{result.plan.force.max():.2f} N, "
        f"{stats['build_time_s'] + stats['solve_time_s']:.3f} s\n"
        f"wrote {args.out}" + (f" and {args.stats}" if args.stats else "")
    )
    return 0
