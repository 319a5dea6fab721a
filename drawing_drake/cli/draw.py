"""``drawing-drake draw``: a whole SVG drawing with one wearing pencil.

For now only the plan of the drawing (``--dry-run``): the paths read,
placed, checked against the tip and the arm, and ordered, written as
``drawing.yaml`` and one reference stroke per path (docs/design.md).
"""

from pathlib import Path

from drawing_drake.cli.options import add_out, add_scenario_options, finite
from drawing_drake.errors import InputError
from drawing_drake.outputs import Outputs


def add_parser(commands) -> None:
    draw = commands.add_parser(
        "draw",
        help="plan a whole SVG drawing: its paths in order, each a "
        "reference stroke (--dry-run)",
    )
    draw.add_argument("drawing", type=Path, help="the SVG file")
    add_scenario_options(draw)
    draw.add_argument(
        "--speed",
        type=finite,
        default=0.025,
        help="drawing speed (m/s), default %(default)s",
    )
    draw.add_argument(
        "--dt",
        type=finite,
        default=0.008,
        help="sample step (s), default %(default)s",
    )
    place = draw.add_mutually_exclusive_group()
    place.add_argument(
        "--offset",
        type=finite,
        nargs=2,
        metavar=("X", "Y"),
        default=None,
        help="put the drawing's lower-left corner at (X, Y) in P (m); "
        "default its physical size at P's origin",
    )
    place.add_argument(
        "--fit",
        type=finite,
        default=None,
        metavar="MARGIN",
        help="scale the drawing uniformly onto the sheet less MARGIN (m) "
        "on every side, centred; stroke widths are not scaled",
    )
    draw.add_argument(
        "--dry-run",
        action="store_true",
        help="write the plan of the drawing only (required for now)",
    )
    add_out(draw, "output directory (drawing.yaml, paths/)")
    draw.set_defaults(func=run)


def run(args) -> int:
    from drawing_drake.drawing.plan import plan_drawing
    from drawing_drake.drawing.result import KIND, write_drawing_plan
    from drawing_drake.drawing.svg import read_svg
    from drawing_drake.scenario import LoadScenario

    if not args.dry_run:
        raise InputError(
            "draw without --dry-run: drawing on the station is not built "
            "yet; pass --dry-run to write the plan of the drawing, then "
            "plan and simulate its paths/*.csv one by one."
        )
    inputs = [args.drawing, args.scenario]
    with Outputs(inputs=inputs, overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, KIND, "--out")
        scenario = LoadScenario(
            filename=args.scenario, scenario_text=args.scenario_text
        )
        drawing = read_svg(args.drawing)
        plan = plan_drawing(
            drawing,
            scenario,
            speed=args.speed,
            dt=args.dt,
            offset=args.offset,
            fit=args.fit,
        )
        name = None if args.scenario is None else str(args.scenario)
        write_drawing_plan(plan, staged, name)
    print(summary(plan, args.out))
    return 0


def summary(plan, out) -> str:
    """A few lines about a drawing plan."""
    skipped = sum(plan.skipped.values())
    filled = sum(p.fill is not None for p in plan.paths)
    saved = plan.pen_up_svg_order - plan.pen_up
    lines = [
        f"{len(plan.paths)} paths, {plan.length * 1e3:.1f} mm pen-down, "
        f"{plan.drawing_time:.1f} s at {plan.speed * 1e3:g} mm/s "
        f"({plan.placement.how})",
        f"pen-up travel {plan.pen_up * 1e3:.1f} mm in this order, "
        f"{plan.pen_up_svg_order * 1e3:.1f} mm in the SVG's "
        f"({saved * 1e3:.1f} mm less)",
        f"tip depth {plan.paths[0].depth[0] * 1e3:.3f} -> "
        f"{plan.paths[-1].depth[1] * 1e3:.3f} mm at {plan.force:g} N",
    ]
    if skipped:
        reasons = ", ".join(
            f"{n} {why}" for why, n in sorted(plan.skipped.items())
        )
        lines.append(f"skipped {skipped}: {reasons}")
    if filled:
        lines.append(
            f"{filled} closed paths have a fill: recorded, not hatched "
            "(a later slice)"
        )
    lines.append(
        f"wrote {Path(out) / 'drawing.yaml'} and {len(plan.paths)} "
        f"paths in {Path(out) / 'paths'}"
    )
    return "\n".join(lines)
