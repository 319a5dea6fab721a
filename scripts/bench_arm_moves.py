#!/usr/bin/env python3
"""The arm's moves between a drawing's paths on a robot, with and without
the tip's symmetry.

On a real UR5e every path's run moves in joint space from
``robot.initial_position`` to the hover over its first sample and, after
its lift-off, back (a run starts where the last one left the arm). The
tilted pencil's ellipse is the same turned by a half turn, so a run may
lean either way (``motion.lean_offset``): the hatch lines drawn to and fro
and paths drawn against the start's lean then need no half turn of the
arm. For the drawing of ``scripts/bench_drawing.py`` (its nominal plans at
0.35 N), on the hardware scenario (``ur5e_hardware.yaml``'s motion and
``driver.max_joint_speed``), printed with the symmetry and without
(``ArmLayout.lean_symmetry``): the joint travel of the approaches and
returns (rad, the largest joint's move of each, summed; and wrist_3's),
the time those moves take (s), and how many paths lean the other way.

    .venv/bin/python scripts/bench_arm_moves.py [--tiles 20]
"""

import argparse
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
    args = parser.parse_args()
    if not 1 <= args.tiles <= 20:
        print(f"--tiles {args.tiles}: must be in [1, 20]", file=sys.stderr)
        return 2
    scenario = LoadScenario(filename=HARDWARE, scenario_text=TILT)
    svg = Path(tempfile.mkdtemp(prefix="bench_arm_moves.")) / "bench.svg"
    svg.write_text(drawing_svg(args.tiles))
    drawing = plan_drawing(read_svg(svg), scenario)
    layout = arm_layout(scenario)
    ways = {
        "with the symmetry": layout,
        "without": dc.replace(layout, lean_symmetry=False),
    }
    totals = {way: np.zeros(3) for way in ways}
    turned = 0
    started = time.perf_counter()
    for path in drawing.paths:
        plan = nominal_plan(
            path.reference,
            scenario.tool,
            scenario.planning_model,
            force=scenario.planner.nominal_force,
        )
        for way, way_layout in ways.items():
            trajectory = plan_to_joint_trajectory(plan, way_layout)
            totals[way] += moves(trajectory)
            if way_layout.lean_symmetry and trajectory.lean_offset != 0:
                turned += 1
    print(
        f"{len(drawing.paths)} paths at gamma = "
        f"{math.degrees(scenario.tool.gamma):.0f} deg on {HARDWARE.name} "
        f"(max_joint_speed {scenario.driver.max_joint_speed:g} rad/s); "
        f"{turned} lean the other way ({time.perf_counter() - started:.0f} s)"
    )
    print("| way | joint travel (rad) | wrist_3 (rad) | moves (s) |")
    print("|---|---|---|---|")
    for way, (largest, wrist, seconds) in totals.items():
        print(f"| {way} | {largest:.1f} | {wrist:.1f} | {seconds:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
