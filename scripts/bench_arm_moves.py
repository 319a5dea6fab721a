#!/usr/bin/env python3
"""The arm's moves between a drawing's paths on a robot: chained as
``draw`` chains them, or each from home, with and without the tip's
symmetry.

``draw`` chains a drawing's runs (``drawing.draw.chain_run``): each path
starts where the last one's run ended, at the hover over its last sample,
and on a robot only the last path (and one a re-sharpening may follow)
returns home. Each run leans the way that moves the arm least
(``motion.lean_offset``: the tilted pencil's ellipse is the same turned
by a half turn). For the drawing of ``scripts/bench_drawing.py`` (its
nominal plans at 0.35 N), on the hardware scenario
(``ur5e_hardware.yaml``'s motion and ``driver.max_joint_speed``), three
ways: chained; every run from home and back (as before the chaining),
with the symmetry; and the same without it (``ArmLayout.lean_symmetry``).
Printed: the joint travel of the moves (rad, the largest joint's move of
each approach and return, summed; and wrist_3's), their time (s), and how
many paths lean the other way.

    .venv/bin/python scripts/bench_arm_moves.py [--tiles 20] \\
        [--approach-time S]
"""

import argparse
import copy
import dataclasses as dc
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(ROOT))

from bench_drawing import drawing_svg  # noqa: E402

from drawing_drake.drawing.draw import chain_run  # noqa: E402
from drawing_drake.drawing.plan import plan_drawing  # noqa: E402
from drawing_drake.drawing.svg import read_svg  # noqa: E402
from drawing_drake.planning.motion import (  # noqa: E402
    arm_layout,
    plan_to_joint_trajectory,
)
from drawing_drake.planning.nominal import nominal_plan  # noqa: E402
from drawing_drake.scenario import LoadScenario  # noqa: E402

HARDWARE = ROOT / "models/scenarios/ur5e_hardware.yaml"
TILT = "{tool: {gamma: 0.8727}, planner: {nominal_force: 0.35}}"


def moves(trajectory) -> tuple[float, float, float]:
    """(largest joint's travel, wrist_3's travel, time) of the approach
    and the return (rad, rad, s)."""
    q = trajectory.q
    approach = q[trajectory.touch_down_start] - q[0]
    back = q[-1] - q[trajectory.return_start - 1]
    largest = float(np.max(np.abs(approach)) + np.max(np.abs(back)))
    wrist = float(abs(approach[5]) + abs(back[5]))
    samples = trajectory.touch_down_start + len(q) - trajectory.return_start
    return largest, wrist, samples * trajectory.dt


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiles", type=int, default=20)
    parser.add_argument(
        "--approach-time",
        type=float,
        default=None,
        help="motion.approach_time (s) instead of the scenario's 4 s",
    )
    args = parser.parse_args()
    if not 1 <= args.tiles <= 20:
        print(f"--tiles {args.tiles}: must be in [1, 20]", file=sys.stderr)
        return 2
    if args.approach_time is not None and not args.approach_time > 0:
        print(
            f"--approach-time {args.approach_time}: must be > 0 s",
            file=sys.stderr,
        )
        return 2
    scenario = LoadScenario(filename=HARDWARE, scenario_text=TILT)
    if args.approach_time is not None:
        scenario.motion.approach_time = args.approach_time
    svg = Path(tempfile.mkdtemp(prefix="bench_arm_moves.")) / "bench.svg"
    svg.write_text(drawing_svg(args.tiles))
    drawing = plan_drawing(read_svg(svg), scenario)
    ways = ("chained", "from home", "from home, no symmetry")
    totals = {way: np.zeros(3) for way in ways}
    turned = dict.fromkeys(ways, 0)
    started = time.perf_counter()
    start = None
    count = len(drawing.paths)
    for order, path in enumerate(drawing.paths, 1):
        plan = nominal_plan(
            path.reference,
            scenario.tool,
            scenario.planning_model,
            force=scenario.planner.nominal_force,
        )
        chained = copy.deepcopy(scenario)
        chain_run(chained, scenario, start, order, count, 0, None)
        layouts = {
            "chained": arm_layout(chained),
            "from home": arm_layout(scenario),
            "from home, no symmetry": dc.replace(
                arm_layout(scenario), lean_symmetry=False
            ),
        }
        for way, layout in layouts.items():
            trajectory = plan_to_joint_trajectory(plan, layout)
            totals[way] += moves(trajectory)
            turned[way] += trajectory.lean_offset != 0
            if way == "chained":
                start = trajectory.q[-1]
    print(
        f"{len(drawing.paths)} paths at gamma = "
        f"{math.degrees(scenario.tool.gamma):.0f} deg on {HARDWARE.name} "
        f"(max_joint_speed {scenario.driver.max_joint_speed:g} rad/s, "
        f"approach_time {scenario.motion.approach_time:g} s; "
        f"{time.perf_counter() - started:.0f} s)"
    )
    print(
        "| way | joint travel (rad) | wrist_3 (rad) | moves (s) | "
        "leaning the other way |"
    )
    print("|---|---|---|---|---|")
    for way, (largest, wrist, seconds) in totals.items():
        print(
            f"| {way} | {largest:.1f} | {wrist:.1f} | {seconds:.1f} | "
            f"{turned[way]} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
