"""``drawing-drake draw``: a whole SVG drawing with one wearing pencil.

The paths are read, placed, checked against the tip and the arm, and
ordered (``drawing.plan``); ``--dry-run`` writes that plan
(``drawing.yaml`` and one reference stroke per path). Without it each path
is planned from the estimated tip, drawn on the scenario's station (the
robot for a ``!Ur5eRtdeDriver`` driver) and the estimate corrected by the
camera (``drawing.draw``), written as one run log per path, the sheet, the
width errors and ``drawing.yaml`` (``drawing.drawn``; docs/design.md).
"""

from pathlib import Path

from drawing_drake.cli.options import (
    add_meshcat_options,
    add_out,
    add_scenario_options,
    finite,
    hold_meshcat,
    start_meshcat,
)
from drawing_drake.drawing.hatch import DEFAULT_OVERLAP
from drawing_drake.errors import InputError
from drawing_drake.outputs import Outputs


def add_parser(commands) -> None:
    draw = commands.add_parser(
        "draw",
        help="draw a whole SVG drawing with one wearing pencil, path by "
        "path, correcting the tip's estimate from the camera (--dry-run: "
        "write its plan only)",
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
        "--hatch-overlap",
        type=finite,
        default=DEFAULT_OVERLAP,
        metavar="F",
        help="fills: neighbouring hatch lines overlap by this fraction of "
        "their width (default %(default)s)",
    )
    draw.add_argument(
        "--hatch-angle",
        type=finite,
        default=None,
        metavar="RAD",
        help="fills: the hatch lines' direction from P's x axis (rad); "
        "default the direction of fewest lines",
    )
    draw.add_argument(
        "--correct-every",
        type=int,
        default=1,
        metavar="K",
        help="correct the tip's estimated depth from the camera's widths "
        "after every K paths; 0 draws open loop (default %(default)s)",
    )
    draw.add_argument(
        "--resharpen-every",
        type=int,
        default=0,
        metavar="K",
        help="pause to re-sharpen the pencil after every K paths; 0 never "
        "(default %(default)s)",
    )
    draw.add_argument(
        "--resharpen-error",
        type=float,
        default=None,
        metavar="E",
        help="also re-sharpen after a path whose width error exceeds E (m, "
        "as every width here, in (0, 0.02]; e.g. 5e-05 for 50 um): the "
        "mean absolute "
        "error, measured less asked, over the samples the camera's "
        "correction trusts (away from ends, corners and tight curves); "
        "default never",
    )
    draw.add_argument(
        "--hardware",
        action="store_true",
        help="draw on the robot: the scenario must have a !Ur5eRtdeDriver "
        "driver (that driver alone already draws on the robot)",
    )
    draw.add_argument(
        "--dry-run",
        action="store_true",
        help="write the plan of the drawing only (drawing.yaml, paths/*.csv)",
    )
    add_meshcat_options(
        draw,
        "the drawing forming (every finished path stays on the sheet while "
        "the arm draws the next; simulation only)",
        "the drawing",
    )
    add_out(
        draw,
        "output directory (drawing.yaml, paths/, and when drawn sheet.png, "
        "widths.png, widths.svg, summary.md)",
    )
    draw.set_defaults(func=run)


def run(args) -> int:
    from drawing_drake.drawing import drawn, result
    from drawing_drake.drawing.draw import (
        check_every,
        check_resharpen_error,
    )
    from drawing_drake.drawing.plan import plan_drawing
    from drawing_drake.drawing.svg import read_svg
    from drawing_drake.scenario import LoadScenario, Ur5eRtdeDriver

    check_every(args.correct_every, "--correct-every", "correct the depth")
    check_every(args.resharpen_every, "--resharpen-every", "re-sharpen")
    check_resharpen_error(args.resharpen_error)
    check_meshcat(args)
    kind = result.KIND if args.dry_run else drawn.KIND
    inputs = [args.drawing, args.scenario]
    with Outputs(inputs=inputs, overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, kind, "--out")
        scenario = LoadScenario(
            filename=args.scenario, scenario_text=args.scenario_text
        )
        hardware = isinstance(scenario.driver, Ur5eRtdeDriver)
        if args.hardware and not hardware:
            raise InputError(
                f"--hardware: the scenario's driver is "
                f"{type(scenario.driver).__name__}; drawing on the robot "
                "needs a !Ur5eRtdeDriver scenario (e.g. "
                "models/scenarios/ur5e_hardware.yaml)."
            )
        if args.meshcat and hardware:
            raise InputError(
                "--meshcat shows the simulated station; this scenario's "
                "!Ur5eRtdeDriver driver draws on the robot, which Meshcat "
                "does not show."
            )
        drawing = read_svg(args.drawing)
        plan = plan_drawing(
            drawing,
            scenario,
            speed=args.speed,
            dt=args.dt,
            offset=args.offset,
            fit=args.fit,
            resharpen_every=args.resharpen_every,
            hatch_overlap=args.hatch_overlap,
            hatch_angle=args.hatch_angle,
        )
        name = None if args.scenario is None else str(args.scenario)
        if args.dry_run:
            result.write_drawing_plan(plan, staged, name)
        else:
            meshcat = start_meshcat(args)
            done = drawn.write_drawing(
                plan,
                scenario,
                staged,
                scenario_name=name,
                correct_every=args.correct_every,
                resharpen_every=args.resharpen_every,
                resharpen_error=args.resharpen_error,
                meshcat=meshcat,
            )
    print(summary(plan, args.out, drawn=not args.dry_run))
    if not args.dry_run:
        print(drawn_summary(done, args.out))
    hold_meshcat(args)
    return 0


def check_meshcat(args) -> None:
    """``--meshcat`` and ``--hold`` where they can act, or InputError."""
    if args.hold and not args.meshcat:
        raise InputError("--hold keeps Meshcat serving; it needs --meshcat.")
    if args.meshcat and args.dry_run:
        raise InputError(
            "--meshcat shows the drawing as it is drawn; --dry-run draws "
            "nothing."
        )


def drawn_summary(drawing, out) -> str:
    """A few lines about a drawn drawing."""
    from drawing_drake.drawing.drawn import drawing_error

    error = drawing_error(drawing)
    shown = "not measured" if error != error else f"{error * 1e6:.1f} um"
    last = drawing.paths[-1]
    world = (
        ""
        if last.world is None
        else f", the world's {last.world[1] * 1e3:.4f} mm"
    )
    return "\n".join(
        [
            f"width error (mean absolute) {shown} over the drawing",
            f"tip depth after the last path: estimated "
            f"{last.estimated[1] * 1e3:.4f} mm{world}",
            f"wrote {Path(out) / 'drawing.yaml'}, sheet.png, widths.png, "
            f"widths.svg, summary.md and {len(drawing.paths)} runs in "
            f"{Path(out) / 'paths'}",
        ]
    )


def summary(plan, out, *, drawn: bool = False) -> str:
    """A few lines about a drawing plan (``drawn``: without the files)."""
    skipped = sum(plan.skipped.values())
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
    lines.extend(fill_summary(fill) for fill in plan.fills)
    if not drawn:
        lines.append(
            f"wrote {Path(out) / 'drawing.yaml'} and {len(plan.paths)} "
            f"paths in {Path(out) / 'paths'}"
        )
    return "\n".join(lines)


def fill_summary(fill) -> str:
    """One line about a hatched fill: its passes against a round tip's."""
    return (
        f"fill {fill.label}: {fill.lines} hatch lines at "
        f"{fill.spacing[0] * 1e3:.3f}-{fill.spacing[1] * 1e3:.3f} mm "
        f"(the ellipse's major width {fill.width * 1e3:.3f} mm at d = "
        f"{fill.depth[0] * 1e3:.3f} mm, {fill.overlap:.0%} overlap); a "
        f"round tip of the same wear ({fill.round_width * 1e3:.3f} mm) "
        f"needs {fill.round_lines}: {fill.ratio:.2f}x"
    )
