#!/usr/bin/env python3
"""A drawing of many paths drawn three ways in simulation, one pencil each.

The drawing (made here, as SVG) is one a 1 mm pencil can draw as the
width law assumes, and one pencil can draw to its end: 20 tiles of 36 x
30 mm, each a letter 15 mm tall (L, Z, V, N: corners of 90, 51, 44 and
39 deg; 25-50 mm of path) or, in four tiles, a circle of radius 14 mm
(its tangent turns at 1.79 rad/s at 25 mm/s, within the pencil's heading
rate), beside (or, in a circle, inside) a 9-11 mm horizontal line and
beside a 12-14 mm vertical one: 60 paths (16 letters, 4 circles, 40
lines), three widths (0.95, 1.0, 1.05 mm, cycling by tile and by path,
so every kind is asked each), 1.41 m pen-down (1.49 m with the hatch).
One filled region, a 9 mm square inside a circle, is hatched: 9 more
paths (hatch lines along the ellipse's major axis, each asked the major
width at its predicted depth; the fill's passes against a round tip's
are printed). Every tile mixes
kinds and the drawing's order (by pen-up travel) visits a tile's paths
together, so any ten consecutive paths mix letters and lines, except the
fill's run of hatch lines; the drift is also printed per kind (its first
third of paths against its last third).

The world wears 30 % faster than the planning model believes (``world.K_d``
0.78e-3 against 0.6e-3 1/N) and presses 25 % harder (paper_gamma50.yaml's
theta). The planner presses lightly (``planner.nominal_force`` 0.35 N,
``max_force`` 1.0 N; ``--force``, ``--max-force``) so that one sharpening
lasts the drawing. Three ways:

- ``corrected``: wear-aware (each path planned from the estimated tip by
  the OCP), the estimate corrected by the camera after every path, K_d
  re-fitted from the corrected depths (``--no-refit``: not), each
  correction's step limited by ``--max-step`` (default none);
- ``open loop``: wear-aware, the estimate the model's prediction alone;
- ``plotter``: no wear model: the OCP with K_d = 0 and the tip at its
  sharpened depth for every path, the force held at the nominal force
  (its tolerance 100x tighter), so psi is set from the widths and the
  sharp tip's geometry alone; the hatch lines, asked a worn tip's major
  width, are wider than the sharp tip, which draws its widest. (A pencil
  held at a fixed psi, as ``nominal_plan`` does, cannot follow a circle
  at gamma = 50 deg: its wrist would turn at v / r.)

Printed per way: the mean absolute width error (um) over the drawing, the
drift (the last ten paths' mean error over the first ten's), the pen-up
travel (mm), the wall time, the planning time against the simulated
pen-down time, and a figure (PNG, ``--figure``): the error per path in
drawing order, one line per way. Goal: ``corrected``'s last ten within
1.5x its first ten, while the plotter's drift.

    .venv/bin/python scripts/bench_drawing.py [--tiles 20] [--ways ...]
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

from drawing_drake.cli.draw import fill_summary  # noqa: E402
from drawing_drake.drawing.correct import CorrectionRules  # noqa: E402
from drawing_drake.drawing.draw import draw_drawing, plan_path  # noqa: E402
from drawing_drake.drawing.drawn import drawing_error  # noqa: E402
from drawing_drake.drawing.plan import plan_drawing  # noqa: E402
from drawing_drake.drawing.result import path_names  # noqa: E402
from drawing_drake.drawing.svg import read_svg  # noqa: E402
from drawing_drake.errors import InputError  # noqa: E402
from drawing_drake.scenario import LoadScenario  # noqa: E402

WORLD = (
    "{{world: {{K_d: 0.78e-3}}, planner: {{nominal_force: {force}, "
    "max_force: {max_force}}}, "
    "motion: {{approach_time: 0.5, touch_down_time: 0.3, "
    "lift_off_time: 0.2}}}}"
)
WIDTHS = (0.95, 1.0, 1.05)  # mm
#: Letters as polylines in a 12 x 15 mm box (x right, y down, SVG mm):
#: corners of 90 deg (L), 51 deg (Z), 44 deg (V) and 39 deg (N).
LETTERS = {
    "L": [(0, 0), (0, 15), (10, 15)],
    "Z": [(0, 0), (12, 0), (0, 15), (12, 15)],
    "V": [(0, 0), (6, 15), (12, 0)],
    "N": [(0, 15), (0, 0), (12, 15), (12, 0)],
}
#: Tile size (mm) and grid; circles in these tiles, letters in the others.
TILE = (36.0, 30.0)
COLUMNS = 5
CIRCLE_TILES = (2, 6, 13, 17)
#: A circle's radius (mm): at the drawing's 25 mm/s its tangent turns at
#: 1.79 rad/s, within the 0.9 x planner.max_psi_rate (2 rad/s) the
#: heading guess turns at, so psi can hold the width all the way round
#: (a 10 mm circle turns at 2.5 rad/s: psi drifts 72 deg per turn, and
#: keeping it would need wrist_3 at the UR5e's 0.9 x pi rad/s).
CIRCLE_RADIUS = 14.0
#: The filled region: a square (its side, mm) inside this tile's circle,
#: hatched only (no outline).
FILLED_TILE = 13
FILLED_SIDE = 9.0


def drawing_svg(tiles: int) -> str:
    """The benchmark's SVG: ``tiles`` tiles of 36 x 30 mm, five to a row,
    each a letter 15 mm tall (or a circle of radius 14 mm, the tile's
    horizontal line inside it) beside a horizontal and a vertical line
    (10-12 mm), so that every tile mixes kinds and the drawing's order
    (by pen-up travel) visits a tile's paths together. The widths cycle
    through ``WIDTHS`` by tile and by path in the tile, so that every
    kind is asked all three. One circle tile holds the filled square."""
    items = []
    names = list(LETTERS)
    letter = 0
    for i in range(tiles):
        x = 12 + TILE[0] * (i % COLUMNS)
        y = 12 + TILE[1] * (i // COLUMNS)

        def width(j, i=i):
            return WIDTHS[(i + j) % len(WIDTHS)]

        length = 10 + i % 3  # mm
        if i in CIRCLE_TILES:
            items.append(
                f'<circle id="c{i}" cx="{x + 15}" cy="{y + 15}" '
                f'r="{CIRCLE_RADIUS:g}" fill="none" stroke="black" '
                f'stroke-width="{width(0)}"/>'
            )
            h = (x + 10, y + 19)  # Inside the circle.
            v = (x + 33, y + 8)
            if i == FILLED_TILE:
                side = FILLED_SIDE
                items.append(
                    f'<rect id="f{i}" x="{x + 15 - side / 2:g}" '
                    f'y="{y + 5}" width="{side:g}" height="{side:g}" '
                    'fill="#808080" stroke="none"/>'
                )
        else:
            shape = LETTERS[names[letter % len(names)]]
            letter += 1
            points = " ".join(f"{x + 2 + px},{y + 3 + py}" for px, py in shape)
            items.append(
                f'<polyline id="t{i}" points="{points}" fill="none" '
                f'stroke="black" stroke-width="{width(0)}"/>'
            )
            h, v = (x + 22, y + 4), (x + 28, y + 9)
        items.append(
            f'<line id="h{i}" x1="{h[0]}" y1="{h[1]}" '
            f'x2="{h[0] + length * 0.9:g}" y2="{h[1]}" '
            f'stroke="black" stroke-width="{width(1)}"/>'
        )
        items.append(
            f'<line id="v{i}" x1="{v[0]}" y1="{v[1]}" x2="{v[0]}" '
            f'y2="{v[1] + length * 1.2:g}" stroke="black" '
            f'stroke-width="{width(2)}"/>'
        )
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


KINDS = {"t": "letter", "c": "circle", "h": "line", "v": "line"}


def kind(path) -> str:
    """A planned path's kind: ``KINDS`` by its id, or a hatch line."""
    return "hatch" if path.hatch else KINDS[path.id[0]]


def letter(path) -> str:
    """One letter per path for the order's line: t, c, h, v or f."""
    return "f" if path.hatch else path.id[0]


def path_errors(drawn) -> np.ndarray:
    return np.array([p.metric["mae_m"] for p in drawn.paths])


def kind_drift(plan, errors) -> dict:
    """Per kind: (mean error of its first third, of its last third) (m),
    its paths in drawing order."""
    drift = {}
    for name in sorted({kind(p) for p in plan.paths}):
        mine = errors[[kind(p) == name for p in plan.paths]]
        third = max(1, len(mine) // 3)
        drift[name] = (np.nanmean(mine[:third]), np.nanmean(mine[-third:]))
    return drift


def figure(plan, results, path: Path) -> None:
    """Error per path in drawing order, one line per way (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    order = np.arange(1, len(plan.paths) + 1)
    for way, errors in results.items():
        ax.plot(order, errors * 1e6, marker=".", label=way)
    for k, p in enumerate(plan.paths, 1):
        ax.annotate(letter(p), (k, 0), fontsize=5, ha="center", va="bottom")
    ax.set_xlabel(
        "path, in drawing order (t letter, c circle, h/v line, f hatch)"
    )
    ax.set_ylabel("mean abs. width error (um)")
    ax.set_title("scripts/bench_drawing.py: width error per path")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--tiles", type=int, default=20, help="tiles of 3 paths (20: 60)"
    )
    parser.add_argument(
        "--ways",
        nargs="+",
        default=["corrected", "open loop", "plotter"],
        choices=["corrected", "open loop", "plotter"],
    )
    parser.add_argument(
        "--force", type=float, default=0.35, help="planner.nominal_force (N)"
    )
    parser.add_argument(
        "--max-force",
        type=float,
        default=1.0,
        help="planner.max_force (N): the most the planner presses",
    )
    parser.add_argument(
        "--max-step",
        type=float,
        default=None,
        help="the corrected way's step limit (um; default none)",
    )
    parser.add_argument(
        "--no-refit",
        action="store_true",
        help="the corrected way keeps the planning model's K_d",
    )
    parser.add_argument("--figure", type=Path, default=None, help="PNG path")
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    try:
        return run(args)
    except InputError as error:
        print(f"bench_drawing: {error}", file=sys.stderr)
        return 2


def run(args) -> int:
    global SHARPENED
    if not 1 <= args.tiles <= 20:
        raise InputError(f"--tiles {args.tiles}: must be in [1, 20].")
    if args.max_step is not None and not args.max_step > 0:
        raise InputError(f"--max-step {args.max_step} um: must be > 0.")
    scenario = LoadScenario(
        filename=ROOT / "models/scenarios/paper_gamma50.yaml",
        scenario_text=WORLD.format(force=args.force, max_force=args.max_force),
    )
    SHARPENED = float(scenario.tool.d0)
    work = Path(tempfile.mkdtemp(prefix="bench_drawing."))
    svg = work / "bench.svg"
    svg.write_text(drawing_svg(args.tiles))
    drawing = read_svg(svg)
    plan = plan_drawing(drawing, scenario)
    kinds = "".join(letter(p) for p in plan.paths)
    print(
        f"{len(plan.paths)} paths ({kinds.count('t')} letters, "
        f"{kinds.count('c')} circles, "
        f"{kinds.count('h') + kinds.count('v')} lines, {kinds.count('f')} "
        f"hatch lines of {len(plan.fills)} fill), {plan.length * 1e3:.0f} mm "
        "pen-down, "
        f"{plan.drawing_time:.1f} s; pen-up {plan.pen_up * 1e3:.0f} mm "
        f"(SVG order {plan.pen_up_svg_order * 1e3:.0f} mm); widths "
        f"{', '.join(f'{w:g}' for w in WIDTHS)} mm; nominal force "
        f"{args.force:g} N\norder: {kinds}"
    )
    for fill in plan.fills:
        print(fill_summary(fill))
    names = [f"paths/{n}" for n in path_names(plan)]
    rules = CorrectionRules(
        max_step=None if args.max_step is None else args.max_step * 1e-6,
        refit_wear=not args.no_refit,
    )
    ways = {
        "corrected": {"correct_every": 1, "rules": rules},
        "open loop": {"correct_every": 0},
        "plotter": {"correct_every": 0, "planner": plotter},
    }
    rows, results, drifts = [], {}, {}
    for way in args.ways:
        out = work / way.replace(" ", "_")
        (out / "paths").mkdir(parents=True)
        start = time.perf_counter()
        drawn = draw_drawing(plan, scenario, out, names, **ways[way])
        wall = time.perf_counter() - start
        errors = path_errors(drawn)
        results[way], drifts[way] = errors, kind_drift(plan, errors)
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
                (world - SHARPENED) * 1e3,
                drawn.paths[-1].wear_rate,
            )
        )
        print(
            f"{way}: MAE {rows[-1][1]:.1f} um, first ten {rows[-1][2]:.1f}, "
            f"last ten {rows[-1][3]:.1f} um (x{rows[-1][4]:.2f}); wall "
            f"{wall:.0f} s, planning {planning:.2f} s for "
            f"{plan.drawing_time:.1f} s pen-down; final estimate - world "
            f"{rows[-1][9]:+.1f} um; world worn {rows[-1][10]:.3f} mm; "
            f"K_d planned {rows[-1][11]:.3g} 1/N",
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
            f"{row[4]:.2f}x | {row[5]:.0f} | {row[6]:.0f} | {row[7]:.2f} | "
            f"{row[8]:.1f} | {row[9]:+.1f} |"
        )
    print()
    print("Per kind, mean error (um) of its first third -> its last third:")
    print("| way | " + " | ".join(next(iter(drifts.values()))) + " |")
    print("|---|" + "---|" * len(next(iter(drifts.values()))))
    for way, drift in drifts.items():
        cells = [
            f"{a * 1e6:.1f} -> {b * 1e6:.1f} ({b / a:.2f}x)"
            for a, b in drift.values()
        ]
        print(f"| {way} | " + " | ".join(cells) + " |")
    picture = args.figure or work / "bench_drawing.png"
    figure(plan, results, picture)
    print(f"(figure {picture}; runs in {work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
