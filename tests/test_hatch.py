"""Fills: hatch lines across the ellipse's major axis, their count against
a round tip's, the refusals, and widths.svg."""

import copy
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from drawing_drake.cli import main
from drawing_drake.drawing import hatch
from drawing_drake.drawing.plan import plan_drawing
from drawing_drake.drawing.svg import read_svg
from drawing_drake.errors import InputError
from drawing_drake.scenario import LoadScenario
from tests.helpers import SCENARIOS
from tests.helpers import svg_file as svg

GAMMA50 = SCENARIOS / "paper_gamma50.yaml"
GAMMA0 = SCENARIOS / "paper_gamma0.yaml"
MM = 1e-3
M, GAMMA, D0 = 5.45, math.radians(50.0), 1.8e-3


def alpha_by_hand(d, gamma=GAMMA):
    """The contact ellipse's major axis (docs/model.md), written out."""
    a = math.tan(gamma)
    return 2 * M * math.sqrt(1 + a * a) * d / (M * M - a * a)


@pytest.fixture(scope="module")
def unworn():
    """paper_gamma50.yaml with no wear: every line at d0's width."""
    scenario = LoadScenario(filename=GAMMA50)
    scenario.planning_model.K_d = 0.0
    return scenario


def rectangle(x0, y0, width, height):
    return np.array(
        [
            [x0, y0],
            [x0 + width, y0],
            [x0 + width, y0 + height],
            [x0, y0 + height],
            [x0, y0],
        ]
    )


def major(d):
    return alpha_by_hand(d)


# --- The geometry ------------------------------------------------------------


def test_a_rectangle_takes_ceil_height_over_spacing_lines():
    # 30 x 10 mm: the fewest lines run along its 30 mm, 10 mm / s of them.
    ring = rectangle(0.05, 0.04, 0.030, 0.010)
    spacing = 0.9 * alpha_by_hand(D0)  # 0.9716 mm
    angle = hatch.fewest_passes_angle([ring], spacing)
    assert angle == 0.0
    drawn = hatch.hatch_region(
        [ring],
        "nonzero",
        angle=angle,
        depth=D0,
        width_of_depth=major,
        wear_per_length=0.0,
        overlap=0.1,
    )
    count = math.ceil(10 * MM / spacing)
    assert count == 11
    assert len(drawn.lines) == drawn.scanlines == count
    y = np.array([start[1] for start, _ in drawn.lines])
    # The first half a spacing up, each next a spacing on, the last half
    # a spacing under the top or half-way there from the one before.
    expected = 0.04 + spacing / 2 + spacing * np.arange(count - 1)
    last = max(0.05 - spacing / 2, (expected[-1] + 0.05) / 2)
    np.testing.assert_allclose(y, [*expected, last], rtol=0, atol=1e-12)
    for k, (start, end) in enumerate(drawn.lines):
        assert start[1] == pytest.approx(end[1], abs=1e-15)  # along x
        # Boustrophedon: right, left, right, ... the whole 30 mm.
        xs = (0.05, 0.08) if k % 2 == 0 else (0.08, 0.05)
        assert (start[0], end[0]) == pytest.approx(xs, abs=1e-12)
    # Pen-up: each hop is the step up to the next line.
    assert drawn.pen_up() == pytest.approx(last - expected[0], abs=1e-12)
    # Stood on end, the lines turn along its 30 mm too.
    tall = rectangle(0.05, 0.04, 0.010, 0.030)
    assert hatch.fewest_passes_angle([tall], spacing) == math.pi / 2


def test_the_spacing_follows_the_wear():
    # Each line of 30 mm wears the tip by K_d F L, so line j starts at
    # d0 + j K_d F L and the step from it is 0.9 alpha there.
    ring = rectangle(0.05, 0.04, 0.030, 0.010)
    rate = 0.6e-3 * 1.5
    drawn = hatch.hatch_region(
        [ring],
        "evenodd",
        angle=0.0,
        depth=D0,
        width_of_depth=major,
        wear_per_length=rate,
    )
    steps = np.diff([start[1] for start, _ in drawn.lines])
    by_hand = [
        0.9 * alpha_by_hand(D0 + j * rate * 0.030) for j in range(len(steps))
    ]
    np.testing.assert_allclose(steps[:-1], by_hand[:-1], rtol=1e-12)
    assert steps[-1] <= by_hand[-1]
    assert drawn.depth_after == pytest.approx(
        D0 + rate * 0.030 * len(drawn.lines)
    )


RING_BODY = (
    '<path id="ring" fill="gray" fill-rule="{rule}" d="M 100 55 '
    "A 20 20 0 1 0 100 95 A 20 20 0 1 0 100 55 Z "
    'M 100 67 A 8 8 0 1 {sweep} 100 83 A 8 8 0 1 {sweep} 100 67 Z"/>'
)


@pytest.mark.parametrize(
    "rule, sweep", [("evenodd", 0), ("nonzero", 1)], ids=["evenodd", "wound"]
)
def test_a_circle_with_a_hole(tmp_path, unworn, rule, sweep):
    # R = 20 mm about (100, 75) mm (SVG y down: P's y = 75 mm too), a hole
    # of r = 8 mm: evenodd, or nonzero with the hole wound the other way.
    body = RING_BODY.format(rule=rule, sweep=sweep)
    plan = plan_drawing(read_svg(svg(tmp_path, body)), unworn)
    (fill,) = plan.fills
    spacing = 0.9 * alpha_by_hand(D0)
    scanlines = math.ceil(40 * MM / spacing)
    assert fill.scanlines == scanlines
    # The scanlines by the rule, and those crossing the hole (twice).
    low, high = 0.075 - 0.020, 0.075 + 0.020
    v = low + spacing / 2 + spacing * np.arange(scanlines - 1)
    v = np.append(v, max(high - spacing / 2, (v[-1] + high) / 2))
    through = int(np.sum(np.abs(v - 0.075) < 0.008))
    assert fill.lines == scanlines + through
    lines = [p for p in plan.paths if p.hatch == "ring"]
    assert len(lines) == fill.lines
    assert [p.id for p in lines[:2]] == ["ring.hatch001", "ring.hatch002"]
    for path in lines:
        reference = path.reference
        r = np.hypot(reference.x - 0.100, reference.y - 0.075)
        # Inside the ring, to its polygon (svgelements' arcs are within
        # 0.08 um of the circles; chords cut 0.04 um more).
        assert np.all(r <= 0.020 + 2e-7) and np.all(r >= 0.008 - 2e-7)
        # Along x: one scanline each.
        assert np.ptp(reference.y) < 1e-12
        assert reference.width == pytest.approx(alpha_by_hand(D0), rel=1e-6)
    # The cells: the bottom, the hole's nearer side, then one long move to
    # its other side, the top; every other move a hop to the next line.
    hops = [p.pen_up_before for p in lines[1:]]
    assert sum(h > 4 * spacing for h in hops) == 1


def test_a_hatch_line_is_drawn_across_the_major_axis(tmp_path):
    # The planner draws a hatch line's width with psi = 0: the major axis
    # (tangent + psi + pi/2) across the line, the width alpha.
    from drawing_drake import tool
    from drawing_drake.planning.ocp import plan_stroke

    scenario = LoadScenario(filename=GAMMA50)
    body = '<rect id="box" x="80" y="70" width="20" height="3" fill="gray"/>'
    plan = plan_drawing(read_svg(svg(tmp_path, body)), scenario)
    path = plan.paths[1]
    this = copy.deepcopy(scenario.tool)
    this.d0 = path.depth[0]
    planned = plan_stroke(
        path.reference,
        this,
        scenario.planning_model,
        config=scenario.planner,
    ).plan
    tangent = np.arctan2(*np.diff(path.reference.positions(), axis=0)[0][::-1])
    heading = tool.major_axis_heading(tangent, planned.psi)
    across = np.abs(np.cos(heading - tangent))
    assert np.max(across[1:-1]) < 0.05
    widths = alpha_by_hand(planned.d)
    np.testing.assert_allclose(planned.width, widths, rtol=0.01)
    np.testing.assert_allclose(path.reference.width, widths, rtol=0.01)


# --- The passes against a round tip ------------------------------------------


def test_the_passes_against_a_round_tip_of_the_same_wear(tmp_path, unworn):
    body = (
        '<rect id="box" x="50" y="50" width="30" height="10" fill="gray" '
        'stroke="black" stroke-width="1"/>'
    )
    plan = plan_drawing(read_svg(svg(tmp_path, body)), unworn)
    (fill,) = plan.fills
    ellipse = math.ceil(10 * MM / (0.9 * alpha_by_hand(D0)))
    round_width = 2 * D0 / M  # The same cone upright.
    round_tip = math.ceil(10 * MM / (0.9 * round_width))
    # 10 mm at 0.972 mm and at 0.595 mm.
    assert (fill.lines, fill.round_lines) == (ellipse, round_tip) == (11, 17)
    assert fill.width == pytest.approx(alpha_by_hand(D0))
    assert fill.round_width == pytest.approx(round_width)
    assert fill.ratio == pytest.approx(17 / 11)
    assert fill.orders[1] - fill.orders[0] + 1 == fill.lines


def test_a_pencil_re_sharpened_part_way_spaces_for_the_sharp_tip(tmp_path):
    # Every other path re-sharpens, so any line may be drawn by the sharp
    # tip: the spacing is its width throughout, while the widths asked
    # follow each line's depth.
    scenario = LoadScenario(filename=GAMMA50)
    body = '<rect id="box" x="50" y="50" width="30" height="6" fill="red"/>'
    drawing = read_svg(svg(tmp_path, body))
    worn = plan_drawing(drawing, scenario).fills[0]
    assert worn.spacing[1] > worn.spacing[0] * 1.01
    plan = plan_drawing(drawing, scenario, resharpen_every=2)
    (fill,) = plan.fills
    assert fill.spacing == pytest.approx((0.9 * alpha_by_hand(D0),) * 2)
    assert fill.lines == math.ceil(6 * MM / (0.9 * alpha_by_hand(D0)))
    for path in plan.paths:
        assert path.reference.width[0] == pytest.approx(
            alpha_by_hand(path.depth[0]), rel=1e-6
        )
    assert plan.paths[2].depth[0] == D0


def test_a_round_tip_needs_as_many_passes_as_itself(tmp_path):
    scenario = LoadScenario(filename=GAMMA0)
    body = '<rect id="box" x="50" y="50" width="30" height="4" fill="gray"/>'
    (fill,) = plan_drawing(read_svg(svg(tmp_path, body)), scenario).fills
    assert fill.round_lines == fill.lines and fill.ratio == 1.0


def test_the_dry_run_reports_the_fill(tmp_path, capsys):
    body = (
        '<rect id="box" x="50" y="50" width="30" height="6" fill="#808080"/>'
        '<line x1="10" y1="10" x2="30" y2="10" stroke="black" '
        'stroke-width="1"/>'
    )
    out = tmp_path / "plan"
    code = main(
        [
            "draw",
            str(svg(tmp_path, body)),
            "--scenario",
            str(GAMMA50),
            "--out",
            str(out),
            "--dry-run",
            "--hatch-overlap",
            "0.2",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    document = yaml.safe_load((out / "drawing.yaml").read_text())
    (fill,) = document["fills"]
    assert fill["overlap"] == 0.2 and fill["rule"] == "nonzero"
    lines = [p for p in document["paths"] if p["hatch"] == "box"]
    assert len(lines) == fill["lines"] == document["totals"]["hatch_lines"]
    assert lines[0]["file"] == "paths/002_box.hatch001.csv"
    assert fill["orders"] == [lines[0]["order"], lines[-1]["order"]]
    assert fill["ratio"] == fill["round_tip"]["lines"] / fill["lines"]
    assert (
        f"fill rect 'box': {fill['lines']} hatch lines" in printed
        and f"needs {fill['round_tip']['lines']}: {fill['ratio']:.2f}x"
        in printed
    )
    # Widths: the major axis at each line's depth, 20 % apart less.
    first = lines[0]
    assert first["width"][0] == pytest.approx(
        alpha_by_hand(first["tip_depth"][0]), rel=1e-6
    )
    assert fill["spacing"][0] == pytest.approx(
        0.8 * alpha_by_hand(fill["tip_depth"][0]), rel=1e-9
    )


# --- Refusals ----------------------------------------------------------------


def test_a_gradient_fill_is_refused(tmp_path):
    body = '<rect id="g" x="50" y="50" width="5" height="5" fill="url(#x)"/>'
    with pytest.raises(InputError, match=r"rect 'g': fill='url\(#x\)' is a "):
        read_svg(svg(tmp_path, body))


def test_an_unknown_fill_rule_is_refused(tmp_path):
    body = (
        '<rect id="w" x="50" y="50" width="5" height="5" fill="red" '
        'fill-rule="winding"/>'
    )
    with pytest.raises(InputError, match="fill-rule='winding'; valid are"):
        read_svg(svg(tmp_path, body))


def test_an_open_fill_is_not_hatched_and_says_so(tmp_path):
    body = (
        '<polyline points="50,50 60,50 60,60" fill="red" stroke="black" '
        'stroke-width="1"/>'
    )
    drawing = read_svg(svg(tmp_path, body))
    assert drawing.fills == [] and len(drawing.paths) == 1
    assert drawing.skipped == {
        "fills of open subpaths (not hatched; close them: Z)": 1
    }


def test_bad_overlaps_and_a_tip_with_no_width_are_refused(tmp_path, unworn):
    body = '<rect id="box" x="50" y="50" width="30" height="6" fill="red"/>'
    drawing = read_svg(svg(tmp_path, body))
    for overlap in (-0.1, 0.95):
        with pytest.raises(InputError, match=r"--hatch-overlap .*\[0, 0.9\]"):
            plan_drawing(drawing, unworn, hatch_overlap=overlap)
    sharp = copy.deepcopy(unworn)
    sharp.tool.d0 = 0.0
    with pytest.raises(InputError, match="rect 'box': the tip draws a width"):
        plan_drawing(drawing, sharp)


# --- widths.svg --------------------------------------------------------------


def test_widths_svg_has_one_group_per_path_in_the_colour_scale(tmp_path):
    import matplotlib

    from drawing_drake.drawing.draw import Drawing, DrawnPath
    from drawing_drake.drawing.widths_svg import NOT_FOUND, widths_svg
    from drawing_drake.measurement.raster import error_metric

    scenario = LoadScenario(filename=GAMMA50)
    body = (
        '<rect id="box" x="50" y="50" width="10" height="3" fill="gray"/>'
        '<line id="top" x1="10" y1="10" x2="30" y2="10" stroke="black" '
        'stroke-width="1"/>'
    )
    plan = plan_drawing(read_svg(svg(tmp_path, body)), scenario)
    paths = []
    for k, path in enumerate(plan.paths, 1):
        asked = path.reference.width
        # The first path reads 40 um wide, the others 20 um narrow, and
        # the last has no width found past its middle.
        widths = asked + (40e-6 if k == 1 else -20e-6)
        if k == len(plan.paths):
            widths[len(widths) // 2 :] = np.nan
        paths.append(
            DrawnPath(
                order=k,
                path=path,
                run_dir=f"paths/{k:03d}",
                resharpened=False,
                predicted=path.depth,
                estimated=path.depth,
                world=None,
                correction=None,
                wear_rate=0.0,
                metric=error_metric(widths, asked),
                widths=widths,
                planning_time=0.0,
                wall_time=0.0,
                simulated_time=0.0,
                draw_wall_time=0.0,
                unreachable=[],
            )
        )
    drawing = Drawing(
        plan=plan,
        paths=paths,
        sheet=None,
        correct_every=1,
        resharpen_every=0,
        source="sim",
    )
    root = ET.fromstring(widths_svg(drawing, 30e-6))
    ns = {"svg": "http://www.w3.org/2000/svg"}
    groups = root.findall("svg:g[@class='path']", ns)
    assert len(groups) == len(plan.paths) >= 3
    assert [g.get("data-id") for g in groups] == [p.id for p in plan.paths]
    sheet = root.find("svg:rect", ns)
    assert (sheet.get("width"), sheet.get("height")) == ("200", "150")
    # 40 um is the largest error: the top of the scale; -20 um a quarter.
    color_map = matplotlib.colormaps["coolwarm"]

    def hexed(value):
        return "#" + "".join(f"{round(255 * c):02x}" for c in value[:3])

    strokes = [
        {line.get("stroke") for line in g.findall("svg:polyline", ns)}
        for g in groups
    ]
    assert strokes[0] == {hexed(color_map(1.0))}
    assert strokes[1] == {hexed(color_map(16 / 63))}
    assert strokes[-1] == {hexed(color_map(16 / 63)), NOT_FOUND}
    # Drawn at the width asked (mm).
    first = groups[0].find("svg:polyline", ns)
    assert float(first.get("stroke-width")) == pytest.approx(
        plan.paths[0].reference.width[0] * 1e3, rel=1e-3
    )
    assert root.find("svg:g[@class='legend']", ns) is not None
