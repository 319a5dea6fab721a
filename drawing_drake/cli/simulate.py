"""``drawing-drake simulate``: a plan drawn on the simulated station."""

import logging
import math
from pathlib import Path

from drawing_drake.cli.options import (
    add_meshcat_options,
    add_out,
    add_scenario_options,
    finite,
    hold_meshcat,
    start_meshcat,
    width_summary,
)
from drawing_drake.errors import InputError
from drawing_drake.outputs import Outputs

_log = logging.getLogger("drawing_drake")


def add_parser(commands) -> None:
    simulate = commands.add_parser(
        "simulate",
        help=(
            "draw a plan (or a reference, open loop) on the simulated UR5e "
            "station and write a run log"
        ),
    )
    add_scenario_options(simulate)
    simulate.add_argument("--plan", type=Path, default=None, help="plan.csv")
    simulate.add_argument(
        "--reference",
        type=Path,
        default=None,
        help=(
            "reference.csv; alone, it is drawn open loop at constant force "
            "with psi fixed"
        ),
    )
    simulate.add_argument(
        "--force",
        type=finite,
        default=1.5,
        help="open-loop contact force (N), with --reference alone",
    )
    add_meshcat_options(simulate, "the run", "the run")
    add_out(simulate, "run directory to write")
    simulate.set_defaults(func=run)


def run(args) -> int:
    from drawing_drake.measurement.raster import error_metric
    from drawing_drake.planning.nominal import nominal_plan
    from drawing_drake.planning.plan import read_plan
    from drawing_drake.planning.plan_check import check_stated_plan
    from drawing_drake.run import draw_stroke
    from drawing_drake.runlog import RUN_KIND, write_run
    from drawing_drake.scenario import LoadScenario
    from drawing_drake.stroke import ReferenceStroke, read_reference

    if args.plan is None and args.reference is None:
        raise InputError("simulate needs --plan plan.csv or --reference FILE.")
    if args.hold and not args.meshcat:
        raise InputError("--hold keeps Meshcat serving; it needs --meshcat.")
    inputs = [args.scenario, args.plan, args.reference]
    with Outputs(inputs=inputs, overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, RUN_KIND, "--out")
        scenario = LoadScenario(
            filename=args.scenario, scenario_text=args.scenario_text
        )
        reference = read_reference(args.reference) if args.reference else None
        if args.plan is not None:
            plan = read_plan(args.plan)
            check_stated_plan(plan, scenario)
            if reference is None:
                _log.warning(
                    "no --reference: the plan's own path and widths stand "
                    "in for it"
                )
                reference = ReferenceStroke(plan.t, plan.x, plan.y, plan.width)
        else:
            plan = nominal_plan(
                reference,
                scenario.tool,
                scenario.planning_model,
                force=args.force,
            )
            _log.info(
                "open loop: %.3f mm penetration for %.2f N, psi %.1f deg",
                -plan.z[0] * 1e3,
                plan.force[0],
                math.degrees(plan.psi[0]),
            )
        meshcat = start_meshcat(args)
        result = draw_stroke(scenario, plan, reference, meshcat=meshcat)
        write_run(result.log, staged)
    metric = error_metric(result.log.widths["width"], reference.width)
    measured = result.log.measured
    print(
        f"drew {len(plan)} samples ({plan.t[-1] - plan.t[0]:.2f} s): mean "
        f"measured force {float(measured['force'].mean()):.3f} N, "
        f"{width_summary(metric)}\nsimulated {result.simulated_time:.2f} s in "
        f"{result.wall_time:.2f} s\nwrote run log {args.out}"
    )
    hold_meshcat(args)
    return 0
