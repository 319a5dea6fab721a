"""``drawing-drake hardware``: the real UR5e (or the loopback emulator)."""

import sys
from pathlib import Path

from drawing_drake.cli.options import add_out, require_extra
from drawing_drake.errors import InputError
from drawing_drake.outputs import Outputs


def add_parser(commands) -> None:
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
    add_out(draw, "run log directory")
    draw.add_argument(
        "--robot-ip", default=None, help="the controller (overrides driver)"
    )
    draw.add_argument(
        "--dry-run",
        action="store_true",
        help="check the plan against the limits; connect to nothing",
    )
    draw.set_defaults(func=run)


def run(args) -> int:
    from drawing_drake.hardware.safety import driver_of
    from drawing_drake.planning.plan import read_plan
    from drawing_drake.run import RunStopped, draw_stroke
    from drawing_drake.runlog import (
        RUN_KIND,
        read_camera_calibration,
        write_run,
    )
    from drawing_drake.scenario import LoadScenario
    from drawing_drake.stroke import ReferenceStroke, read_reference

    if not args.dry_run:
        require_extra("rtde_receive", "hardware", "hardware draw")
    inputs = [args.scenario, args.plan, args.reference, args.camera]
    with Outputs(inputs=inputs, overwrite=args.overwrite) as outputs:
        staged = outputs.directory(args.out, RUN_KIND, "--out")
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
                f"--reference {args.reference}: {len(reference)} samples, "
                f"the plan {len(plan)}; give the reference the plan was "
                "made for."
            )
        H = lens = None
        if not args.dry_run:
            if args.camera is None:
                raise InputError(
                    "hardware draw needs --camera camera.yaml (make it with "
                    "`drawing-drake camera calibrate` on the marker sheet), "
                    "or --dry-run."
                )
            H, lens = read_camera_calibration(args.camera)
        run = draw_stroke(
            scenario,
            plan,
            reference,
            H_paper_from_image=H,
            lens=lens,
            dry_run=args.dry_run,
            check_predictions=True,
            keep_stopped=True,
        )
        if run.log is not None and not args.dry_run:
            write_run(run.log, staged)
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
        print(f"wrote run log {args.out}")
    if run.stopped:
        print(
            f"drawing-drake: the run stopped: {run.stopped}; the arm was "
            "stopped" + (" and the log kept" if run.log else ""),
            file=sys.stderr,
        )
        return RunStopped.exit_code
    return 0
