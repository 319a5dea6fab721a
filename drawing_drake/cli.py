"""The ``drawing-drake`` command."""

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path

import numpy as np

from drawing_drake import __version__
from drawing_drake.errors import InputError

_log = logging.getLogger("drawing_drake")


def _metres(text: str) -> float:
    return _finite(text)


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _add_scenario_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scenario", type=Path, default=None, help="scenario YAML file"
    )
    parser.add_argument(
        "--scenario-text",
        default=None,
        help="YAML that overrides the scenario file, e.g. '{seed: 3}'",
    )


def _add_parallel_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="independent runs in parallel processes (default 1)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a Dask scheduler (tcp://host:8786) to run them on instead; "
        "needs the cluster extra",
    )


def _add_timing(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--speed", type=_finite, default=0.025, help="path speed (m/s)"
    )
    parser.add_argument(
        "--dt", type=_finite, default=0.008, help="sample step (s)"
    )
    parser.add_argument(
        "--out", type=Path, required=True, help="reference.csv to write"
    )


def _add_start(parser, default) -> None:
    parser.add_argument(
        "--start",
        type=_metres,
        nargs=2,
        metavar=("X", "Y"),
        default=default,
        help="first point in the paper frame P (m), default %(default)s",
    )


def _add_ramp(parser) -> None:
    parser.add_argument(
        "--width", type=_metres, default=0.7e-3, help="width (m)"
    )
    parser.add_argument(
        "--width-end",
        type=_metres,
        default=None,
        help="width at the end (m); the width ramps linearly to it",
    )


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drawing-drake",
        description=(
            "Robotic pencil drawing with a wearing tip, on Drake. Files are "
            "SI (m, N, rad, s) in the paper frame P."
        ),
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}"
    )
    parser.add_argument(
        "-v", "--verbose", action="store_true", help="log debug detail"
    )
    parser.add_argument(
        "-q", "--quiet", action="store_true", help="log warnings only"
    )
    commands = parser.add_subparsers(dest="command", required=True)

    stroke = commands.add_parser(
        "stroke", help="make and check reference strokes (reference.csv)"
    )
    stroke_commands = stroke.add_subparsers(
        dest="stroke_command", required=True
    )
    make = stroke_commands.add_parser(
        "make", help="generate a reference stroke"
    )
    kinds = make.add_subparsers(dest="kind", required=True)

    paper = kinds.add_parser(
        "paper-l",
        help="the paper's stroke: right at one width, then down at another",
    )
    paper.add_argument(
        "--widths",
        type=_metres,
        nargs=2,
        metavar=("RIGHT", "DOWN"),
        default=(1.0e-3, 0.7e-3),
        help="widths of the two legs (m), default %(default)s",
    )
    paper.add_argument(
        "--leg", type=_metres, default=0.05, help="leg length (m)"
    )
    _add_start(paper, (0.05, 0.10))
    _add_timing(paper)

    line = kinds.add_parser("line", help="a straight line")
    line.add_argument("--length", type=_metres, default=0.05, help="m")
    line.add_argument(
        "--heading", type=_finite, default=0.0, help="rad from P's +x axis"
    )
    _add_ramp(line)
    _add_start(line, (0.05, 0.075))
    _add_timing(line)

    arc = kinds.add_parser("arc", help="a circular arc")
    arc.add_argument("--radius", type=_metres, default=0.03, help="m")
    arc.add_argument(
        "--sweep",
        type=_finite,
        default=math.pi / 2,
        help="rad, counter-clockwise when positive",
    )
    arc.add_argument(
        "--start-angle",
        type=_finite,
        default=-math.pi / 2,
        help="polar angle of the first point about the centre (rad)",
    )
    arc.add_argument(
        "--center",
        type=_metres,
        nargs=2,
        metavar=("X", "Y"),
        default=(0.10, 0.08),
        help="centre in P (m), default %(default)s",
    )
    _add_ramp(arc)
    _add_timing(arc)

    s_curve = kinds.add_parser("s-curve", help="one period of a sine")
    s_curve.add_argument(
        "--length", type=_metres, default=0.08, help="extent along x (m)"
    )
    s_curve.add_argument("--amplitude", type=_metres, default=0.01, help="m")
    _add_ramp(s_curve)
    _add_start(s_curve, (0.06, 0.075))
    _add_timing(s_curve)

    validate = stroke_commands.add_parser(
        "validate", help="check a reference.csv and describe it"
    )
    validate.add_argument("file", type=Path, help="reference.csv")

    plan = commands.add_parser(
        "plan",
        help="plan a reference stroke with the paper's OCP (plan.csv)",
    )
    plan.add_argument(
        "--reference", type=Path, required=True, help="reference.csv"
    )
    _add_scenario_options(plan)
    plan.add_argument(
        "--solver",
        choices=["scp", "snopt", "ipopt"],
        default=None,
        help="scp (default: Gauss-Newton over Clarabel), or SNOPT / IPOPT "
        "polishing its solution",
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
    plan.add_argument("--out", type=Path, required=True, help="plan.csv")
    plan.add_argument(
        "--stats", type=Path, default=None, help="stats.json to write"
    )

    simulate = commands.add_parser(
        "simulate",
        help=(
            "draw a plan (or a reference, open loop) on the simulated UR5e "
            "station and write a run log"
        ),
    )
    _add_scenario_options(simulate)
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
        type=_finite,
        default=1.5,
        help="open-loop contact force (N), with --reference alone",
    )
    simulate.add_argument(
        "--meshcat",
        action="store_true",
        help="show the run in Meshcat (prints the URL; runs in real time)",
    )
    simulate.add_argument(
        "--hold",
        action="store_true",
        help="with --meshcat, keep serving after the run until Ctrl-C",
    )
    simulate.add_argument(
        "--out", type=Path, required=True, help="run directory to write"
    )

    measure = commands.add_parser(
        "measure", help="measure stroke widths in a photograph (widths.csv)"
    )
    measure.add_argument("--image", type=Path, required=True, help="photo")
    measure.add_argument(
        "--camera", type=Path, required=True, help="camera.yaml"
    )
    measure.add_argument(
        "--reference", type=Path, required=True, help="reference.csv"
    )
    measure.add_argument("--out", type=Path, required=True, help="widths.csv")
    measure.add_argument(
        "--overlay", type=Path, default=None, help="overlay.png to write"
    )
    measure.add_argument(
        "--method",
        choices=["subpixel", "contour"],
        default="subpixel",
        help="grey-level profiles (default) or the paper's contour",
    )

    camera = commands.add_parser(
        "camera", help="the calibration marker sheet and camera.yaml"
    )
    camera_commands = camera.add_subparsers(
        dest="camera_command", required=True
    )
    markers = camera_commands.add_parser(
        "markers", help="the marker sheet to print and stick on the table"
    )
    markers.add_argument("--out", type=Path, required=True, help="sheet.png")
    markers.add_argument(
        "--dpi", type=_finite, default=300.0, help="print resolution"
    )
    calibrate = camera_commands.add_parser(
        "calibrate",
        help="camera.yaml from the markers in a photo (or four corners)",
    )
    calibrate.add_argument("--image", type=Path, required=True, help="photo")
    calibrate.add_argument(
        "--corners",
        type=_finite,
        nargs=8,
        metavar="U_V",
        default=None,
        help="pixels of the sheet's corners: lower-left, lower-right, "
        "upper-right, upper-left (u v each), instead of the markers",
    )
    calibrate.add_argument(
        "--out", type=Path, required=True, help="camera.yaml to write"
    )

    calibrate = commands.add_parser(
        "calibrate", help="calibrations run on the station"
    )
    calibrations = calibrate.add_subparsers(dest="calibration", required=True)
    force_calibration = calibrations.add_parser(
        "force",
        help="sinusoidal penetration sweeps; theta, theta0 by least squares",
    )
    _add_scenario_options(force_calibration)
    _add_parallel_options(force_calibration)
    force_calibration.add_argument(
        "--out", type=Path, required=True, help="output directory"
    )

    surface_calibration = calibrations.add_parser(
        "surface",
        help="touch off on a grid; the surface map z_ref(x, y)",
    )
    _add_scenario_options(surface_calibration)
    _add_parallel_options(surface_calibration)
    surface_calibration.add_argument(
        "--out", type=Path, required=True, help="output directory"
    )

    wear_calibration = calibrations.add_parser(
        "wear",
        help="strokes at three forces; K_d (and d0) from force, path, widths",
    )
    _add_scenario_options(wear_calibration)
    _add_parallel_options(wear_calibration)
    wear_calibration.add_argument(
        "--fit-d0",
        action="store_true",
        help="fit the sharpened depth d0 too (instead of a width offset)",
    )
    wear_calibration.add_argument(
        "--out", type=Path, required=True, help="output directory"
    )

    experiment = commands.add_parser(
        "experiment", help="the paper's experiment (and others)"
    )
    experiments = experiment.add_subparsers(dest="experiment", required=True)
    paper_experiment = experiments.add_parser(
        "paper", help="gamma = 0 against gamma = 50 deg, iteration by iteration"
    )
    paper_experiment.add_argument(
        "--iterations", type=int, default=10, help="iterations per gamma"
    )
    paper_experiment.add_argument(
        "--out", type=Path, default=Path("out/paper"), help="output directory"
    )
    _add_parallel_options(paper_experiment)
    paper_experiment.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="a scenario over both configurations' own (e.g. a hardware "
        "one); each keeps its gamma",
    )
    paper_experiment.add_argument(
        "--scenario-text", default=None, help="YAML overriding both scenarios"
    )
    paper_experiment.add_argument(
        "--gamma",
        choices=("0", "50", "both"),
        default="both",
        help="which configurations to run (deg); one at a time on a robot",
    )

    diagnose = commands.add_parser(
        "diagnose",
        help=(
            "where the sim-to-real gap lies, which unmodelled effect causes "
            "it, how far it shrinks on held-out runs"
        ),
    )
    diagnose.add_argument(
        "runs", nargs="+", type=Path, metavar="RUN_DIR", help="run logs"
    )
    diagnose.add_argument(
        "--out", type=Path, required=True, help="report directory to write"
    )
    diagnose.add_argument(
        "--heldout",
        type=int,
        default=None,
        metavar="K",
        help="runs held out per fold (default: a fifth of the runs, >= 1)",
    )
    diagnose.add_argument(
        "--effects",
        default=None,
        metavar="NAMES",
        help="comma-separated catalogue effects to try (default: all)",
    )
    _add_parallel_options(diagnose)

    hardware = commands.add_parser(
        "hardware", help="the real UR5e (or the loopback emulator)"
    )
    hardware_commands = hardware.add_subparsers(dest="hardware", required=True)
    draw = hardware_commands.add_parser(
        "draw", help="draw a plan on the robot, photograph and measure it"
    )
    draw.add_argument(
        "--scenario", type=Path, required=True, help="hardware scenario YAML"
    )
    draw.add_argument(
        "--scenario-text", default=None, help="YAML overriding the scenario"
    )
    draw.add_argument("--plan", type=Path, required=True, help="plan.csv")
    draw.add_argument(
        "--reference",
        type=Path,
        default=None,
        help="reference.csv (default: the plan's own path and widths)",
    )
    draw.add_argument(
        "--camera",
        type=Path,
        default=None,
        help="camera.yaml from `drawing-drake camera calibrate`",
    )
    draw.add_argument(
        "--out", type=Path, required=True, help="run log directory"
    )
    draw.add_argument(
        "--robot-ip", default=None, help="the controller (overrides driver)"
    )
    draw.add_argument(
        "--dry-run",
        action="store_true",
        help="check the plan against the limits; connect to nothing",
    )

    emulator = commands.add_parser(
        "emulator",
        help="a loopback UR e-series controller (RTDE, dashboard, script "
        "ports) on 127.0.0.1, with an emulated arm behind it",
    )
    _add_scenario_options(emulator)
    emulator.add_argument(
        "--rate", type=_finite, default=500.0, help="control rate (Hz)"
    )
    emulator.add_argument(
        "--arm",
        choices=("kinematic", "station"),
        default="kinematic",
        help="behind the controller: the UR5e's kinematics with a servo lag "
        "and the paper's force, or the whole simulated station (graphite "
        "and camera; needs a fast machine to keep real time)",
    )
    emulator.add_argument(
        "--protective-stop-force",
        type=_finite,
        default=150.0,
        help="normal force (N) at which the emulated controller "
        "protective-stops (a UR5e's default limit is 150 N)",
    )
    emulator.add_argument(
        "--camera-file",
        type=Path,
        default=None,
        help="with --arm station: write the camera's photograph here (a "
        "hardware scenario's camera_device) whenever a program ends",
    )

    demo = commands.add_parser(
        "demo",
        help=(
            "draw the paper's stroke open loop with the tool systems and "
            "write the canvas and a summary"
        ),
    )
    demo.add_argument(
        "--out", type=Path, default=Path("out/demo"), help="output directory"
    )
    demo.add_argument(
        "--gamma-deg",
        type=_finite,
        default=50.0,
        help="pencil tilt from the paper normal (deg)",
    )
    demo.add_argument(
        "--d0", type=_metres, default=None, help="sharpened tip depth (m)"
    )
    demo.add_argument(
        "--force", type=_finite, default=1.5, help="contact force (N)"
    )
    return parser


def _make_stroke(args):
    from drawing_drake import stroke

    common = {"speed": args.speed, "dt": args.dt}
    if args.kind == "paper-l":
        return stroke.paper_stroke(
            widths=tuple(args.widths),
            leg=args.leg,
            start=tuple(args.start),
            **common,
        )
    if args.kind == "line":
        return stroke.line_stroke(
            length=args.length,
            heading=args.heading,
            width=args.width,
            width_end=args.width_end,
            start=tuple(args.start),
            **common,
        )
    if args.kind == "arc":
        return stroke.arc_stroke(
            radius=args.radius,
            sweep=args.sweep,
            start_angle=args.start_angle,
            center=tuple(args.center),
            width=args.width,
            width_end=args.width_end,
            **common,
        )
    return stroke.s_curve_stroke(
        length=args.length,
        amplitude=args.amplitude,
        width=args.width,
        width_end=args.width_end,
        start=tuple(args.start),
        **common,
    )


def _describe(reference) -> str:
    return (
        f"{len(reference)} samples, dt {reference.dt:g} s, "
        f"{reference.duration:.3f} s, {reference.length() * 1e3:.2f} mm long, "
        f"widths {reference.width.min() * 1e3:.3f}-"
        f"{reference.width.max() * 1e3:.3f} mm"
    )


def _run_stroke(args) -> int:
    from drawing_drake import stroke

    if args.stroke_command == "make":
        reference = _make_stroke(args)
        stroke.write_reference(reference, args.out)
        _log.info("wrote %s: %s", args.out, _describe(reference))
        return 0
    reference = stroke.read_reference(args.file)
    print(f"{args.file}: valid reference stroke: {_describe(reference)}")
    return 0


def _run_demo(args) -> int:
    from drawing_drake.config import (
        PAPER_GAMMA0_D0,
        ToolConfig,
        validate_tool,
    )
    from drawing_drake.experiments.open_loop import (
        run_open_loop,
        write_open_loop,
    )
    from drawing_drake.stroke import paper_stroke

    gamma = math.radians(args.gamma_deg)
    d0 = args.d0
    if d0 is None:
        d0 = PAPER_GAMMA0_D0 if gamma == 0 else ToolConfig().d0
    tool_config = ToolConfig(gamma=gamma, d0=d0)
    validate_tool(tool_config)
    reference = paper_stroke()
    _log.info("drawing the paper's stroke open loop: %s", _describe(reference))
    result = run_open_loop(reference, tool_config, force=args.force)
    summary = write_open_loop(result, tool_config, args.out)
    depth = summary["tip_depth_m"]
    model = summary["model_width"]
    deposited = summary["deposited_width"]
    print(
        f"tip depth d {depth['start'] * 1e3:.3f} -> {depth['end'] * 1e3:.3f}"
        f" mm at {summary['force_N']:.2f} N, psi fixed at "
        f"{math.degrees(summary['psi_rad']):.1f} deg\n"
        f"width error against the reference: model (paper's max law) "
        f"MAE {model['mae_m'] * 1e3:.4f} mm, V {model['V_m'] * 1e3:.2f} mm; "
        f"deposited MAE {deposited['mae_m'] * 1e3:.4f} mm over "
        f"{deposited['samples_measured']} samples\n"
        f"simulated {summary['duration_s']:.1f} s in "
        f"{summary['wall_time_s']:.2f} s"
    )
    out = Path(args.out)
    for name in ("canvas.png", "camera.yaml", "widths.csv", "summary.json"):
        print(f"wrote {out / name}")
    _log.debug("summary: %s", json.dumps(summary))
    return 0


def _run_plan(args) -> int:
    from drawing_drake.files import atomic_write_text
    from drawing_drake.planning.ocp import plan_stroke
    from drawing_drake.planning.plan import write_plan
    from drawing_drake.scenario import LoadScenario
    from drawing_drake.stroke import read_reference

    scenario = LoadScenario(
        filename=args.scenario, scenario_text=args.scenario_text
    )
    config = scenario.planner
    if args.solver:
        config.solver = args.solver
    if args.width_model:
        config.width_model = args.width_model
    if args.allow_unreachable:
        config.on_unreachable = "warn"
    reference = read_reference(args.reference)
    result = plan_stroke(
        reference,
        scenario.tool,
        scenario.planning_model,
        surface=scenario.surface_map,
        config=config,
    )
    write_plan(result.plan, args.out)
    stats = result.stats
    if args.stats:
        atomic_write_text(args.stats, json.dumps(stats, indent=2) + "\n")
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


def _read_image(path: Path) -> np.ndarray:
    import cv2

    if not path.is_file():
        raise InputError(f"{path}: no such image file.")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        raise InputError(f"{path}: is not an image OpenCV can read.")
    return image[:, :, ::-1].copy()


def _run_measure(args) -> int:
    import cv2

    from drawing_drake.csv_table import format_table
    from drawing_drake.files import atomic_write_bytes, atomic_write_text
    from drawing_drake.measurement.raster import error_metric
    from drawing_drake.measurement.widths import measure_widths
    from drawing_drake.runlog import WIDTH_COLUMNS, read_camera_yaml
    from drawing_drake.stroke import read_reference

    image = _read_image(args.image)
    H = read_camera_yaml(args.camera)
    reference = read_reference(args.reference)
    widths, edges = measure_widths(
        image, H, reference, method=args.method, source=str(args.image)
    )
    table = {"t": reference.t, "x": reference.x, "y": reference.y}
    table["width"] = widths
    atomic_write_text(args.out, format_table(table, WIDTH_COLUMNS))
    if args.overlay:
        overlay = _overlay(image, H, reference, edges)
        ok, png = cv2.imencode(".png", overlay[:, :, ::-1])
        atomic_write_bytes(args.overlay, png.tobytes())
    metric = error_metric(widths, reference.width)
    print(
        f"measured {metric['samples_measured']} of {len(reference)} samples "
        f"({args.method}): V {metric['V_m'] * 1e3:.3f} mm, mean absolute "
        f"error {metric['mae_m'] * 1e3:.4f} mm\nwrote {args.out}"
        + (f" and {args.overlay}" if args.overlay else "")
    )
    return 0


def _overlay(image, H, reference, edges) -> np.ndarray:
    """The photo with the reference (blue) and measured edges (red)."""
    import cv2

    H_inv = np.linalg.inv(H)

    def pixels(points):
        p = H_inv @ np.vstack([points.T, np.ones(len(points))])
        return (p[:2] / p[2]).T

    overlay = image.copy()
    path = pixels(reference.positions()).round().astype(np.int32)
    cv2.polylines(overlay, [path.reshape(-1, 1, 2)], False, (40, 80, 255), 1)
    for side in (0, 1):
        points = edges[:, side]
        points = points[np.all(np.isfinite(points), axis=1)]
        for u, v in pixels(points).round().astype(int):
            cv2.circle(overlay, (int(u), int(v)), 1, (255, 40, 40), -1)
    return overlay


def _run_camera(args) -> int:
    import cv2

    from drawing_drake.files import atomic_write_bytes
    from drawing_drake.measurement.markers import (
        MarkerLayout,
        detect_homography,
        homography_from_points,
        marker_sheet,
    )
    from drawing_drake.runlog import write_camera_yaml

    layout = MarkerLayout()
    if args.camera_command == "markers":
        if not (50 <= args.dpi <= 2400):
            raise InputError(f"--dpi {args.dpi!r}: must be in [50, 2400].")
        sheet = marker_sheet(layout, args.dpi)
        ok, png = cv2.imencode(".png", sheet)
        atomic_write_bytes(args.out, png.tobytes())
        print(
            f"wrote {args.out}: {layout.sheet[0] * 1e3:.0f} x "
            f"{layout.sheet[1] * 1e3:.0f} mm at {args.dpi:g} dpi; print at "
            "100 % scale, markers 0-3 at the corners"
        )
        return 0
    image = _read_image(args.image)
    if args.corners is not None:
        w, h = layout.sheet
        paper = [(0, 0), (w, 0), (w, h), (0, h)]
        H = homography_from_points(np.reshape(args.corners, (4, 2)), paper)
    else:
        H = detect_homography(image, layout)
    write_camera_yaml(args.out, H)
    print(f"wrote {args.out}")
    return 0


def _run_calibrate(args) -> int:
    from drawing_drake.experiments.runner import check_parallel
    from drawing_drake.learning.calibration import (
        calibrate_force,
        calibrate_surface,
        calibrate_wear,
    )
    from drawing_drake.scenario import LoadScenario

    check_parallel(args.jobs, args.scheduler)
    scenario = LoadScenario(
        filename=args.scenario, scenario_text=args.scenario_text
    )
    parallel = {
        "jobs": args.jobs,
        "scheduler": args.scheduler,
        "progress": not args.quiet,
    }
    out = Path(args.out)
    if args.calibration == "surface":
        surface = calibrate_surface(scenario, out, **parallel)
        print(
            f"surface map about {surface.origin} m: coefficients "
            f"{surface.coefficients}\nwrote {out / 'surface.yaml'}"
            f" and {out / 'surface.png'}"
        )
        return 0
    if args.calibration == "wear":
        fit = calibrate_wear(scenario, out, fit_d0=args.fit_d0, **parallel)
        second = (
            f"d0 = {fit['d0'] * 1e3:.4f} +- {fit['d0_ci95'] * 1e3:.4f} mm"
            if args.fit_d0
            else f"width offset {fit['width_offset'] * 1e3:.4f} +- "
            f"{fit['width_offset_ci95'] * 1e3:.4f} mm"
        )
        print(
            f"K_d = {fit['K_d']:.4g} +- {fit['K_d_ci95']:.2g} 1/N, {second} "
            f"(95 %), residual {fit['residual_std'] * 1e6:.1f} um over "
            f"{fit['samples']} widths\nwrote {out / 'wear.yaml'} and "
            f"{out / 'wear.png'}"
        )
        return 0
    fit = calibrate_force(scenario, out, **parallel)
    print(
        f"theta = {fit['theta']:.1f} +- {fit['theta_ci95']:.1f} N/m, theta0 ="
        f" {fit['theta0']:.3f} +- {fit['theta0_ci95']:.3f} N (95 %), "
        f"residual {fit['residual_std']:.3f} N over {fit['samples']} samples"
        f"\nwrote {out / 'force.yaml'} and {out / 'force.png'}"
    )
    return 0


def _run_experiment(args) -> int:
    from drawing_drake.experiments.paper import run_paper_experiment
    from drawing_drake.experiments.runner import check_parallel

    if not (1 <= args.iterations <= 100):
        raise InputError(
            f"--iterations {args.iterations}: must be in [1, 100]."
        )
    check_parallel(args.jobs, args.scheduler)
    start = time.perf_counter()
    errors = run_paper_experiment(
        args.out,
        iterations=args.iterations,
        jobs=args.jobs,
        scheduler=args.scheduler,
        progress=not args.quiet,
        scenario_text=args.scenario_text,
        scenario_file=args.scenario,
        gammas=("0", "50") if args.gamma == "both" else (args.gamma,),
    )
    for gamma, values in errors.items():
        shown = ", ".join(f"{v * 1e3:.1f}" for v in values)
        print(f"gamma = {gamma} deg: V per iteration (mm): {shown}")
    print(f"took {time.perf_counter() - start:.1f} s")
    for name in ("summary.md", "errors.csv", "comparison.png"):
        print(f"wrote {Path(args.out) / name}")
    return 0


def _run_diagnose(args) -> int:
    from drawing_drake.diagnosis.diagnose import diagnose
    from drawing_drake.diagnosis.report import write_report
    from drawing_drake.experiments.runner import check_parallel

    check_parallel(args.jobs, args.scheduler)
    effects = None
    if args.effects is not None:
        effects = [n.strip() for n in args.effects.split(",") if n.strip()]
        if not effects:
            raise InputError(
                f"--effects {args.effects!r}: give one or more effect names, "
                "comma-separated."
            )
    start = time.perf_counter()
    diagnosis = diagnose(
        args.runs,
        heldout=args.heldout,
        effects=effects,
        jobs=args.jobs,
        scheduler=args.scheduler,
        progress=not args.quiet,
    )
    write_report(diagnosis, args.out)
    verdict = diagnosis.report["verdict"]
    effect = verdict["effect"]
    if isinstance(effect, list):
        effect = " + ".join(effect)
    shrink = verdict["shrink"]
    print(
        f"{len(diagnosis.runs)} runs, {diagnosis.heldout} held out per fold: "
        f"{verdict['status']}"
        + (f", {effect}" if effect else "")
        + (f", held-out gap shrink {shrink:.0%}" if shrink is not None else "")
    )
    print(verdict["advice"])
    print(f"took {time.perf_counter() - start:.1f} s")
    print(f"wrote {Path(args.out) / 'report.json'} and report.html")
    return 0


def _run_hardware(args) -> int:
    from drawing_drake.hardware.run import run_on_hardware
    from drawing_drake.hardware.safety import driver_of
    from drawing_drake.planning.plan import read_plan
    from drawing_drake.runlog import read_camera_yaml, write_run
    from drawing_drake.scenario import LoadScenario
    from drawing_drake.stroke import ReferenceStroke, read_reference

    scenario = LoadScenario(
        filename=args.scenario, scenario_text=args.scenario_text
    )
    driver = driver_of(scenario)
    if args.robot_ip is not None:
        driver.robot_ip = args.robot_ip
    plan = read_plan(args.plan)
    if args.reference is not None:
        reference = read_reference(args.reference)
    else:
        reference = ReferenceStroke(plan.t, plan.x, plan.y, plan.width)
    if len(reference) != len(plan):
        raise InputError(
            f"--reference {args.reference}: {len(reference)} samples, the "
            f"plan {len(plan)}; give the reference the plan was made for."
        )
    H = None
    if not args.dry_run:
        if args.camera is None:
            raise InputError(
                "hardware draw needs --camera camera.yaml (make it with "
                "`drawing-drake camera calibrate` on the marker sheet), or "
                "--dry-run."
            )
        H = read_camera_yaml(args.camera)
    run = run_on_hardware(scenario, plan, reference, H, dry_run=args.dry_run)
    check = run.check
    print(
        f"plan checked: {check.duration:.2f} s of motion, tip up to "
        f"{check.max_tip_speed * 1e3:.1f} mm/s, joints up to "
        f"{check.max_joint_speed:.2f} rad/s, force up to {check.max_force:.2f}"
        f" N, z {check.lowest_z * 1e3:.2f} to {check.highest_z * 1e3:.2f} mm"
    )
    if args.dry_run:
        print("dry run: nothing was sent to the robot")
        return 0
    if run.log is not None:
        write_run(run.log, args.out)
        print(f"wrote run log {args.out}")
    if run.stopped:
        print(
            f"drawing-drake: the run stopped: {run.stopped}; the arm was "
            "stopped" + (" and the log kept" if run.log else ""),
            file=sys.stderr,
        )
        return 3
    return 0


def _run_emulator(args) -> int:
    from drawing_drake.hardware.emulator import serve
    from drawing_drake.scenario import LoadScenario

    if not (1.0 <= args.rate <= 1000.0):
        raise InputError(f"--rate {args.rate}: must be in [1, 1000] Hz.")
    scenario = LoadScenario(
        filename=args.scenario, scenario_text=args.scenario_text
    )

    def ready():
        print(
            "emulator listening on 127.0.0.1: RTDE 30004, dashboard 29999, "
            f"scripts 30001-30003, {args.rate:g} Hz; Ctrl-C ends it",
            flush=True,
        )

    try:
        serve(
            scenario,
            rate=args.rate,
            arm=args.arm,
            camera_file=args.camera_file,
            protective_stop_force=args.protective_stop_force,
            ready=ready,
        )
    except OSError as error:
        raise InputError(str(error)) from None
    return 0


def _run_simulate(args) -> int:
    from drawing_drake.experiments.station_run import run_on_station
    from drawing_drake.measurement.raster import error_metric
    from drawing_drake.planning.nominal import nominal_plan
    from drawing_drake.planning.plan import read_plan
    from drawing_drake.runlog import write_run
    from drawing_drake.scenario import LoadScenario
    from drawing_drake.stroke import ReferenceStroke, read_reference

    if args.plan is None and args.reference is None:
        raise InputError("simulate needs --plan plan.csv or --reference FILE.")
    if args.hold and not args.meshcat:
        raise InputError("--hold keeps Meshcat serving; it needs --meshcat.")
    scenario = LoadScenario(
        filename=args.scenario, scenario_text=args.scenario_text
    )
    reference = read_reference(args.reference) if args.reference else None
    if args.plan is not None:
        plan = read_plan(args.plan)
        if reference is None:
            _log.warning(
                "no --reference: the plan's own path and widths stand in for it"
            )
            reference = ReferenceStroke(plan.t, plan.x, plan.y, plan.width)
    else:
        plan = nominal_plan(
            reference, scenario.tool, scenario.planning_model, force=args.force
        )
        _log.info(
            "open loop: %.3f mm penetration for %.2f N, psi %.1f deg",
            -plan.z[0] * 1e3,
            plan.force[0],
            math.degrees(plan.psi[0]),
        )
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    run = run_on_station(scenario, plan, reference, meshcat=meshcat)
    write_run(run.log, args.out)
    metric = error_metric(run.log.widths["width"], reference.width)
    measured = run.log.measured
    print(
        f"drew {len(plan)} samples ({plan.t[-1] - plan.t[0]:.2f} s): mean "
        f"measured force {float(measured['force'].mean()):.3f} N, width "
        f"MAE {metric['mae_m'] * 1e3:.4f} mm over "
        f"{metric['samples_measured']} samples, V {metric['V_m'] * 1e3:.2f}"
        f" mm\nsimulated {run.simulated_time:.2f} s in "
        f"{run.wall_time:.2f} s\nwrote run log {args.out}"
    )
    if args.hold:
        print("serving Meshcat until Ctrl-C", flush=True)
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
    return 0


def main(argv=None) -> int:
    """Run the command line; returns the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    level = logging.DEBUG if args.verbose else logging.INFO
    if args.quiet:
        level = logging.WARNING
    logging.basicConfig(level=level, format="%(name)s: %(message)s")
    try:
        if args.command == "stroke":
            return _run_stroke(args)
        if args.command == "simulate":
            return _run_simulate(args)
        if args.command == "plan":
            return _run_plan(args)
        if args.command == "measure":
            return _run_measure(args)
        if args.command == "camera":
            return _run_camera(args)
        if args.command == "experiment":
            return _run_experiment(args)
        if args.command == "calibrate":
            return _run_calibrate(args)
        if args.command == "diagnose":
            return _run_diagnose(args)
        if args.command == "emulator":
            return _run_emulator(args)
        if args.command == "hardware":
            return _run_hardware(args)
        return _run_demo(args)
    except InputError as error:
        print(f"drawing-drake: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
