#!/usr/bin/env python3
"""A drawing of many paths drawn three ways in simulation, one pencil each.

The drawing (made here, as SVG): short lines, circles (r = 3 mm) and letters as
polylines, in three widths, 60 paths. The world wears 30 % faster
than the planning model believes (``world.K_d`` 0.78e-3 against 0.6e-3
1/N) and presses 25 % harder (paper_gamma50.yaml's theta). Three ways:

- ``corrected``: wear-aware (each path planned from the estimated tip by
  the OCP), the estimate corrected by the camera after every path;
- ``open loop``: wear-aware, the estimate the model's prediction alone;
- ``plotter``: no wear model: the OCP with K_d = 0 and the tip at its
  sharpened depth for every path, the force held at the nominal force
  (``planner.nominal_force``, its tolerance 100x tighter), so psi is set
  from the widths and the sharp tip's geometry alone. (A pencil held at a
  fixed psi, as ``nominal_plan`` does, cannot follow a small circle at
  gamma = 50 deg: its wrist would turn at v / r.)

Printed per way: the mean absolute width error (um) over the drawing, the
drift (the last ten paths' mean error over the first ten's), the pen-up
travel (mm), the wall time, and the planning time against the simulated
pen-down time. Goal: ``corrected``'s last ten within 1.5x its first ten,
while the plotter's drift.

    .venv/bin/python scripts/bench_drawing.py [--lines 36] [--ways ...]
"""

import argparse
import copy
import logging
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from drawing_drake.drawing.draw import draw_drawing, plan_path  # noqa: E402
from drawing_drake.drawing.drawn import drawing_error  # noqa: E402
from drawing_drake.drawing.plan import plan_drawing  # noqa: E402
from drawing_drake.drawing.result import path_names  # noqa: E402
from drawing_drake.drawing.svg import read_svg  # noqa: E402
from drawing_drake.scenario import LoadScenario  # noqa: E402

WORLD = (
    "{world: {K_d: 0.78e-3}, motion: {approach_time: 0.5, "
    "touch_down_time: 0.3, lift_off_time: 0.2}}"
)
WIDTHS = (0.95, 1.0, 1.05)  # mm
#: Letters as polylines in a 4 x 6 mm box (x right, y down, SVG units mm).
LETTERS = {
    "L": [(0, 0), (0, 6), (4, 6)],
    "V": [(0, 0), (2, 6), (4, 0)],
    "N": [(0, 6), (0, 0), (4, 6), (4, 0)],
    "Z": [(0, 0), (4, 0), (0, 6), (4, 6)],
}


def drawing_svg(lines: int, circles: int, letters: int) -> str:
    """The benchmark's SVG: rows of 5 mm lines, circles of radius 3 mm
    and letters, the widths cycling through ``WIDTHS``."""
    items = []
    k = 0
    for i in range(lines):
        x, y = 30 + 8 * (i % 12), 30 + 6 * (i // 12)
        w = WIDTHS[k % 3]
        items.append(
            f'<line id="l{i}" x1="{x}" y1="{y}" x2="{x + 5}" y2="{y}" '
            f'stroke="black" stroke-width="{w}"/>'
        )
        k += 1
    for i in range(circles):
        x, y = 33 + 10 * (i % 10), 62 + 10 * (i // 10)
        w = WIDTHS[k % 3]
        items.append(
            f'<circle id="c{i}" cx="{x}" cy="{y}" r="3" fill="none" '
            f'stroke="black" stroke-width="{w}"/>'
        )
        k += 1
    names = list(LETTERS)
    for i in range(letters):
        x, y = 30 + 8 * (i % 12), 80 + 10 * (i // 12)
        points = " ".join(
            f"{x + px},{y + py}" for px, py in LETTERS[names[i % len(names)]]
        )
        w = WIDTHS[k % 3]
        items.append(
            f'<polyline id="t{i}" points="{points}" fill="none" '
            f'stroke="black" stroke-width="{w}"/>'
        )
        k += 1
    return (
        '<svg xmlns="http://www.w3.org/2000/svg" width="200mm" '
        'height="150mm" viewBox="0 0 200 150">\n'
        + "\n".join(items)
        + "\n</svg>\n"
    )


def plotter(reference, scenario):
    """Constant force, psi from the geometry at the sharpened tip, no
    wear model: the OCP with K_d = 0, the tip always at its sharpened
    depth, and the force held at the nominal force (its tolerance 100x
    tighter), so psi alone sets each width from the tip's ellipse."""
    model = copy.deepcopy(scenario.planning_model)
    model.K_d = 0.0
    this = copy.deepcopy(scenario)
    this.tool.d0 = SHARPENED
    this.planning_model = model
    this.planner.force_tolerance = scenario.planner.force_tolerance / 100
    return plan_path(reference, this)


SHARPENED = math.nan  # Set in main: the stated tool.d0.


def path_errors(drawn) -> np.ndarray:
    return np.array([p.metric["mae_m"] for p in drawn.paths])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lines", type=int, default=36)
    parser.add_argument("--circles", type=int, default=8)
    parser.add_argument("--letters", type=int, default=16)
    parser.add_argument(
        "--ways",
        nargs="+",
        default=["corrected", "open loop", "plotter"],
        choices=["corrected", "open loop", "plotter"],
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    global SHARPENED
    scenario = LoadScenario(
        filename=ROOT / "models/scenarios/paper_gamma50.yaml",
        scenario_text=WORLD,
    )
    SHARPENED = float(scenario.tool.d0)
    work = Path(tempfile.mkdtemp(prefix="bench_drawing."))
    svg = work / "bench.svg"
    svg.write_text(drawing_svg(args.lines, args.circles, args.letters))
    plan = plan_drawing(read_svg(svg), scenario)
    print(
        f"{len(plan.paths)} paths, {plan.length * 1e3:.0f} mm pen-down, "
        f"{plan.drawing_time:.1f} s; pen-up {plan.pen_up * 1e3:.0f} mm "
        f"(SVG order {plan.pen_up_svg_order * 1e3:.0f} mm); widths "
        f"{', '.join(f'{w:g}' for w in WIDTHS)} mm"
    )
    names = [f"paths/{n}" for n in path_names(plan)]
    ways = {
        "corrected": {"correct_every": 1},
        "open loop": {"correct_every": 0},
        "plotter": {"correct_every": 0, "planner": plotter},
    }
    rows = []
    for way in args.ways:
        out = work / way.replace(" ", "_")
        (out / "paths").mkdir(parents=True)
        start = time.perf_counter()
        drawn = draw_drawing(plan, scenario, out, names, **ways[way])
        wall = time.perf_counter() - start
        errors = path_errors(drawn)
        first, last = np.nanmean(errors[:10]), np.nanmean(errors[-10:])
        planning = sum(p.planning_time for p in drawn.paths)
        world = drawn.paths[-1].world[1]
        estimate = drawn.paths[-1].estimated[1]
        rows.append(
            (
                way,
                drawing_error(drawn) * 1e6,
                first * 1e6,
                last * 1e6,
                last / first,
                plan.pen_up * 1e3,
                wall,
                planning,
                plan.drawing_time,
                (estimate - world) * 1e6,
            )
        )
        print(
            f"{way}: MAE {rows[-1][1]:.1f} um, first ten {rows[-1][2]:.1f}, "
            f"last ten {rows[-1][3]:.1f} um (x{rows[-1][4]:.2f}); wall "
            f"{wall:.0f} s, planning {planning:.2f} s for "
            f"{plan.drawing_time:.1f} s pen-down; final estimate - world "
            f"{rows[-1][9]:+.1f} um",
            flush=True,
        )
    print()
    print(
        "| way | MAE (um) | first ten (um) | last ten (um) | drift | pen-up "
        "(mm) | wall (s) | planning (s) | pen-down (s) | final d error (um) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(
            f"| {row[0]} | {row[1]:.1f} | {row[2]:.1f} | {row[3]:.1f} | "
            f"{row[4]:.2f} | {row[5]:.0f} | {row[6]:.0f} | {row[7]:.2f} | "
            f"{row[8]:.1f} | {row[9]:+.1f} |"
        )
    print(f"(runs in {work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
