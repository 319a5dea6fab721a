"""``drawing-drake calibrate``: calibrations run on the station."""

from pathlib import Path

from drawing_drake.cli.options import (
    add_out,
    add_parallel_options,
    add_scenario_options,
)
from drawing_drake.outputs import Outputs


def add_parser(commands) -> None:
    calibrate = commands.add_parser(
        "calibrate", help="calibrations run on the station"
    )
    calibrations = calibrate.add_subparsers(dest="calibration", required=True)
    force = calibrations.add_parser(
        "force",
        help="sinusoidal penetration sweeps; theta, theta0 by least squares",
    )
    surface = calibrations.add_parser(
        "surface",
        help="touch off on a grid; the surface map z_ref(x, y)",
    )
    wear = calibrations.add_parser(
        "wear",
        help="strokes at three forces; K_d (and d0) from force, path, widths",
    )
    wear.add_argument(
        "--fit-d0",
        action="store_true",
        help="fit the sharpened depth d0 too (instead of a width offset)",
    )
    force.add_argument(
        "--sweep-cycles",
        type=int,
        default=1,
        metavar="N",
        help="sinusoidal periods (3 s each) per place (default 1)",
    )
    for parser in (force, surface, wear):
        add_scenario_options(parser)
        add_parallel_options(parser)
        add_out(parser, "output directory")
        parser.set_defaults(func=run)


def run(args) -> int:
    from drawing_drake.errors import InputError
    from drawing_drake.experiments.runner import check_parallel
    from drawing_drake.learning.calibration import (
        calibrate_force,
        calibrate_surface,
        calibrate_wear,
        interval_study_text,
    )
    from drawing_drake.scenario import LoadScenario

    check_parallel(args.jobs, args.scheduler)
    if args.calibration == "force" and args.sweep_cycles < 1:
        raise InputError(
            f"--sweep-cycles {args.sweep_cycles}: must be at least 1."
        )
    parallel = {
        "jobs": args.jobs,
        "scheduler": args.scheduler,
        "progress": not args.quiet,
    }
    kind = f"{args.calibration} calibration"
    out = Path(args.out)
    with Outputs(inputs=[args.scenario], overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, kind, "--out")
        scenario = LoadScenario(
            filename=args.scenario, scenario_text=args.scenario_text
        )
        if args.calibration == "surface":
            surface = calibrate_surface(scenario, staged, **parallel)
            message = (
                f"surface map about {surface.origin} m: coefficients "
                f"{surface.coefficients}\nwrote {out / 'surface.yaml'}"
                f" and {out / 'surface.png'}"
            )
        elif args.calibration == "wear":
            from drawing_drake.measurement.widths import SYSTEMATIC_PX

            fit = calibrate_wear(
                scenario, staged, fit_d0=args.fit_d0, **parallel
            )
            second = (
                f"d0 = {fit['d0'] * 1e3:.4f} +- {fit['d0_ci95'] * 1e3:.4f} mm"
                if args.fit_d0
                else f"width offset {fit['width_offset'] * 1e3:.4f} +- "
                f"{fit['width_offset_ci95'] * 1e3:.4f} mm"
            )
            message = (
                f"K_d = {fit['K_d']:.4g} +- {fit['K_d_ci95']:.2g} 1/N, "
                f"{second} (95 %); a camera error of "
                f"{SYSTEMATIC_PX} px could move K_d by up to "
                f"{fit['K_d_bound']:.2g}; "
                f"residual {fit['residual_std'] * 1e6:.1f} "
                f"um over {fit['samples']} widths\nwrote "
                f"{out / 'wear.yaml'} and {out / 'wear.png'}"
            )
        else:
            fit = calibrate_force(
                scenario, staged, cycles=args.sweep_cycles, **parallel
            )
            message = (
                f"theta = {fit['theta']:.1f} +- {fit['theta_ci95']:.1f} N/m, "
                f"theta0 = {fit['theta0']:.3f} +- {fit['theta0_ci95']:.3f} N "
                f"(95 %), residual {fit['residual_std']:.3f} N over "
                f"{fit['samples']} samples\n"
                f"{interval_study_text(fit['interval_study'])}\nwrote "
                f"{out / 'force.yaml'}, {out / 'force.png'} and "
                f"{out / 'force_interval.png'}"
            )
    print(message)
    return 0
