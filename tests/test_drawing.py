"""Drawings: an SVG read, placed, refused, ordered, the dry run, and drawn."""

import json
import math

import numpy as np
import pytest
import yaml

from drawing_drake.cli import main
from drawing_drake.drawing.order import order_paths, pen_up_distance, svg_order
from drawing_drake.drawing.place import place, placement, sample
from drawing_drake.drawing.plan import plan_drawing
from drawing_drake.drawing.svg import read_svg
from drawing_drake.errors import InputError
from drawing_drake.scenario import LoadScenario
from drawing_drake.stroke import read_reference
from tests.helpers import FAST, SCENARIOS
from tests.helpers import svg_file as svg

GAMMA50 = SCENARIOS / "paper_gamma50.yaml"
GAMMA0 = SCENARIOS / "paper_gamma0.yaml"
MM = 1e-3
#: svgelements takes 1 mm as 3.7795296 px (96 / 25.4 = 3.7795276): lengths
#: in mm come out 0.54 ppm long.
SVG_MM = 6e-7


def line(x1, y1, x2, y2, width=0.9, **attributes):
    extra = " ".join(
        f'{k.replace("_", "-")}="{v}"' for k, v in attributes.items()
    )
    return (
        f'<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" stroke="black" '
        f'stroke-width="{width}" {extra}/>'
    )


def spiral(cx, cy, r0, r1, turns, width=0.9, points=2000):
    a = np.linspace(0, 2 * math.pi * turns, points)
    r = r0 + (r1 - r0) * a / a[-1]
    xy = " ".join(
        f"{cx + ri * math.cos(ai):.5f},{cy + ri * math.sin(ai):.5f}"
        for ri, ai in zip(r, a, strict=True)
    )
    return (
        f'<polyline id="spiral" points="{xy}" fill="none" stroke="black" '
        f'stroke-width="{width}"/>'
    )


@pytest.fixture(scope="module")
def gamma50():
    return LoadScenario(filename=GAMMA50)


# --- Reading -----------------------------------------------------------------


def test_a_10_mm_line_in_mm_units_with_y_up(tmp_path):
    drawing = read_svg(svg(tmp_path, line(10, 10, 20, 10, width=0.8)))
    (path,) = drawing.paths
    assert path.id == "line1" and not path.closed
    assert drawing.size == pytest.approx((0.2, 0.15), rel=SVG_MM)
    # SVG y = 10 mm down from the top of a 150 mm drawing: 140 mm up.
    np.testing.assert_allclose(
        path.points, [[10 * MM, 140 * MM], [20 * MM, 140 * MM]], rtol=SVG_MM
    )
    assert path.length() == pytest.approx(10 * MM, rel=SVG_MM)
    np.testing.assert_allclose(path.widths, 0.8 * MM, rtol=SVG_MM)


def test_px_and_inch_units(tmp_path):
    # 96 px is an inch: the 96-unit line in a 2 in drawing is 25.4 mm.
    body = line(0, 96, 96, 96, width=1.92)
    drawing = read_svg(
        svg(tmp_path, body, width="2in", height="2in", box="0 0 192 192")
    )
    (path,) = drawing.paths
    assert path.length() == pytest.approx(25.4 * MM, rel=1e-12)
    assert path.widths[0] == pytest.approx(0.508 * MM, rel=1e-12)
    assert path.points[0, 1] == pytest.approx(25.4 * MM, rel=1e-12)


def test_a_group_with_translate_and_scale(tmp_path):
    body = (
        '<g transform="translate(5 5) scale(2)">'
        + line(0, 0, 10, 0, width=0.3, id="scaled")
        + "</g>"
    )
    (path,) = read_svg(svg(tmp_path, body)).paths
    assert path.id == "scaled"
    # (0, 0) -> (5, 5) mm; (10, 0) -> (25, 5) mm; 5 mm down is 145 mm up.
    np.testing.assert_allclose(
        path.points, [[5 * MM, 145 * MM], [25 * MM, 145 * MM]], rtol=SVG_MM
    )
    np.testing.assert_allclose(path.widths, 0.6 * MM, rtol=SVG_MM)


def test_a_circle_is_closed_and_its_circumference_is_2_pi_r(tmp_path):
    body = '<circle cx="100" cy="75" r="10" stroke="black" stroke-width=".9"/>'
    (path,) = read_svg(svg(tmp_path, body)).paths
    assert path.closed and path.element == "circle"
    assert path.fill == "#000000"  # SVG's default fill, recorded.
    assert path.length() == pytest.approx(2 * math.pi * 10 * MM, rel=1e-6)
    reference = sample(path, 0.025, 0.008)
    # 314 steps of 0.2 mm, nearly: a regular 314-gon in the circle.
    assert len(reference) == 315
    polygon = 2 * 314 * 10 * MM * math.sin(math.pi / 314)
    assert reference.length() == pytest.approx(polygon, rel=1e-6)
    assert reference.positions()[0] == pytest.approx(reference.positions()[-1])
    steps = np.hypot(np.diff(reference.x), np.diff(reference.y))
    assert steps == pytest.approx(0.025 * 0.008, rel=2e-3)


def test_widths_varying_along_a_path(tmp_path):
    body = line(10, 10, 30, 10, width=1, data_widths="0.5 1.5")
    (path,) = read_svg(svg(tmp_path, body)).paths
    reference = sample(path, 0.025, 0.008)
    assert reference.width[0] == pytest.approx(0.5 * MM, rel=1e-6)
    assert reference.width[-1] == pytest.approx(1.5 * MM, rel=1e-6)
    middle = len(reference) // 2  # 100 steps of 0.2 mm: sample 50 at 10 mm.
    assert reference.width[middle] == pytest.approx(1.0 * MM, rel=1e-6)


def test_skipped_elements_are_counted(tmp_path):
    body = (
        line(10, 10, 20, 10)
        + '<rect x="1" y="1" width="5" height="5" stroke="none" fill="none"/>'
        + '<rect x="1" y="1" width="5" height="5" fill="red"/>'
        + '<path d="M 50 50 L 60 50" stroke="none"/>'
        + '<text x="5" y="5">hi</text>'
    )
    drawing = read_svg(svg(tmp_path, body))
    assert len(drawing.paths) == 1
    assert [f.color for f in drawing.fills] == ["#ff0000"]  # Hatched.
    assert drawing.skipped == {
        "no stroke and no fill": 1,
        "fills of open subpaths (not hatched; close them: Z)": 1,
        "text or image (not drawn; convert text to paths)": 1,
    }


def test_a_path_with_two_moves_is_two_paths(tmp_path):
    body = '<path id="p" d="M 10 10 L 20 10 M 30 30 h 5 v 5 z" stroke="k"/>'
    first, second = read_svg(svg(tmp_path, body)).paths
    assert (first.id, second.id) == ("p:1", "p:2")
    assert not first.closed and second.closed
    assert second.length() == pytest.approx(5 * (2 + math.sqrt(2)) * MM)


# --- Placement ---------------------------------------------------------------


def test_fit_scales_and_centres_but_keeps_widths(tmp_path):
    body = line(0, 0, 40, 0, width=0.8) + line(0, 20, 40, 20, width=0.8)
    drawing = read_svg(svg(tmp_path, body))
    where = placement(drawing, [0.2, 0.15], fit=0.01)
    # Room 180 x 130 mm for a 40 x 20 mm extent: scale min(4.5, 6.5).
    assert where.scale == pytest.approx(4.5, rel=SVG_MM)
    placed = [place(p, where) for p in drawing.paths]
    points = np.vstack([p.points for p in placed])
    # 180 x 90 mm centred on the sheet's (100, 75) mm.
    np.testing.assert_allclose(points.min(axis=0), [0.010, 0.030], atol=1e-12)
    np.testing.assert_allclose(points.max(axis=0), [0.190, 0.120], atol=1e-12)
    np.testing.assert_allclose(placed[0].widths, 0.8 * MM, rtol=SVG_MM)


def test_offset_shifts_at_physical_size(tmp_path):
    drawing = read_svg(svg(tmp_path, line(10, 140, 20, 140)))
    where = placement(drawing, [0.2, 0.15], offset=(0.03, 0.02))
    (path,) = [place(p, where) for p in drawing.paths]
    np.testing.assert_allclose(
        path.points, [[0.040, 0.030], [0.050, 0.030]], rtol=1e-6
    )
    with pytest.raises(InputError, match="--fit 0.08 m: the margin"):
        placement(drawing, [0.2, 0.15], fit=0.08)


# --- Refusals ----------------------------------------------------------------


def test_a_stroke_too_wide_for_the_tip_is_refused(tmp_path, gamma50):
    body = line(50, 50, 60, 50, width=0.9) + line(50, 60, 90, 60, width=2.5)
    drawing = read_svg(svg(tmp_path, body))
    with pytest.raises(InputError) as info:
        plan_drawing(drawing, gamma50)
    message = str(info.value)
    assert message.startswith("element 2 (line, in document order): widths")
    assert "2.500-2.500 mm cannot be drawn" in message
    assert "\n" not in message


def test_a_stroke_too_narrow_for_the_tip_is_refused(tmp_path, gamma50):
    drawing = read_svg(svg(tmp_path, line(50, 50, 60, 50, 0.3, id="hair")))
    with pytest.raises(InputError, match=r"^line 'hair': widths 0.300"):
        plan_drawing(drawing, gamma50)


def test_a_path_off_the_sheet_is_refused(tmp_path, gamma50):
    body = line(150, 50, 250, 50, id="long")
    drawing = read_svg(
        svg(tmp_path, body, width="300mm", height="150mm", box="0 0 300 150")
    )
    with pytest.raises(InputError) as info:
        plan_drawing(drawing, gamma50)
    assert str(info.value).startswith(
        "line 'long': leaves the sheet at (250.00, 100.00) mm in P; the sheet "
        "is [0, 200] x [0, 150] mm."
    )


def test_a_three_turn_spiral_is_refused_at_gamma_50(tmp_path, gamma50):
    drawing = read_svg(svg(tmp_path, spiral(100, 75, 8, 20, 3)))
    with pytest.raises(InputError) as info:
        plan_drawing(drawing, gamma50)
    message = str(info.value)
    assert message.startswith("polyline 'spiral': its pencil's lean turns")
    assert "wrist_3_joint" in message and "split the path" in message


def test_a_closed_circle_is_fine_at_gamma_50(tmp_path, gamma50):
    body = (
        '<circle cx="100" cy="75" r="15" stroke="black" stroke-width=".9" '
        'fill="none"/>'
    )
    plan = plan_drawing(read_svg(svg(tmp_path, body)), gamma50)
    assert len(plan.paths) == 1


def test_the_spiral_is_fine_at_gamma_0(tmp_path):
    # A round tip has no heading to turn: only its one width matters, and
    # that grows as the tip wears: 2 d / m, with d growing by K_d F per m.
    scenario = LoadScenario(filename=GAMMA0)
    length = 2 * math.pi * 3 * 14 * MM  # 3 turns at the mean radius, nearly.
    d0, m = 1.8e-3, 5.45
    d1 = d0 + 0.6e-3 * 1.5 * length
    widths = f"{2 * d0 / m / MM:.6f} {2 * d1 / m / MM:.6f}"
    body = spiral(100, 75, 8, 20, 3).replace("/>", f' data-widths="{widths}"/>')
    plan = plan_drawing(read_svg(svg(tmp_path, body)), scenario)
    (path,) = plan.paths
    assert path.reference.length() == pytest.approx(length, rel=2e-3)
    assert path.depth[1] == pytest.approx(d1, rel=2e-3)


def test_a_file_that_is_not_svg_is_refused(tmp_path):
    path = tmp_path / "notes.svg"
    path.write_text("these are not the paths you are looking for\n")
    with pytest.raises(InputError) as info:
        read_svg(path)
    assert str(info.value).startswith(f"{path}: is not an SVG drawing")
    assert "\n" not in str(info.value)


def test_an_empty_drawing_is_refused(tmp_path):
    body = '<rect x="1" y="1" width="5" height="5" stroke="none" fill="none"/>'
    with pytest.raises(InputError, match=r"the drawing is empty: .*1 no str"):
        read_svg(svg(tmp_path, body))


# --- Order -------------------------------------------------------------------


def test_the_order_cuts_pen_up_travel_on_a_shuffled_grid(tmp_path, gamma50):
    # A 5 x 5 grid of 5 mm lines 10 mm apart, in a shuffled order, half of
    # them written backwards.
    rng = np.random.default_rng(7)
    lines = []
    for row in range(5):
        for column in range(5):
            x, y = 50 + 10 * column, 50 + 10 * row
            ends = [(x, y), (x + 5, y)]
            if rng.random() < 0.5:
                ends.reverse()
            lines.append(line(*ends[0], *ends[1]))
    body = "".join(lines[k] for k in rng.permutation(len(lines)))
    drawing = read_svg(svg(tmp_path, body))
    visits = order_paths(drawing.paths)
    assert sorted(v.index for v in visits) == list(range(25))
    ordered = pen_up_distance(drawing.paths, visits)
    shuffled = pen_up_distance(drawing.paths, svg_order(drawing.paths))
    # The best is a boustrophedon: 20 gaps of 5 mm in the rows and 4
    # steps of 10 mm up, 140 mm.
    # Nearest neighbour and 2-opt come within 5 % of it (measured: 146.2
    # mm), a quarter of the shuffled order's 591 mm (measured: 0.247).
    assert 140 * MM <= ordered <= 1.05 * 140 * MM
    assert ordered / shuffled < 0.26
    plan = plan_drawing(drawing, gamma50)
    assert plan.pen_up == pytest.approx(ordered)
    assert plan.pen_up_svg_order == pytest.approx(shuffled)
    assert sum(p.pen_up_before for p in plan.paths) == pytest.approx(ordered)


def test_the_tip_wears_path_after_path(tmp_path, gamma50):
    body = line(50, 50, 100, 50) + line(50, 60, 100, 60)
    plan = plan_drawing(read_svg(svg(tmp_path, body)), gamma50)
    first, second = plan.paths
    # d grows by K_d F L = 0.6e-3 1/N x 1.5 N x 50 mm per line.
    wear = 0.6e-3 * 1.5 * 0.05
    assert first.depth == pytest.approx((1.8e-3, 1.8e-3 + wear))
    assert second.depth == pytest.approx((1.8e-3 + wear, 1.8e-3 + 2 * wear))
    assert second.drawable[1] > first.drawable[1]


def test_the_plan_re_sharpens_where_the_drawing_will(tmp_path, gamma50):
    body = "".join(line(50, 50 + 10 * k, 100, 50 + 10 * k) for k in range(3))
    plan = plan_drawing(
        read_svg(svg(tmp_path, body)), gamma50, resharpen_every=2
    )
    wear = 0.6e-3 * 1.5 * 0.05
    depths = [d for p in plan.paths for d in p.depth]
    d0 = 1.8e-3
    assert depths == pytest.approx(
        [d0, d0 + wear, d0 + wear, d0 + 2 * wear, d0, d0 + wear]
    )


# --- The command -------------------------------------------------------------


def draw(*args):
    return main(["draw", *map(str, args)])


def test_the_dry_run_writes_the_plan_and_the_paths(tmp_path, capsys):
    body = (
        line(10, 10, 40, 10, id="top")
        + '<circle id="ring" cx="100" cy="75" r="10" stroke="black" '
        'stroke-width="0.9" fill="none"/>'
    )
    drawing = svg(tmp_path, body)
    out = tmp_path / "plan"
    assert draw(drawing, "--scenario", GAMMA50, "--out", out, "--dry-run") == 0
    assert "2 paths" in capsys.readouterr().out
    document = yaml.safe_load((out / "drawing.yaml").read_text())
    assert next(iter(document)) == "format"
    assert document["format"] == "drawing-drake-drawing-plan/1"
    assert [p["id"] for p in document["paths"]] == ["top", "ring"]
    manifest = json.loads((out / ".drawing-drake-manifest.json").read_text())
    assert manifest == {
        "kind": "drawing plan",
        "files": ["drawing.yaml", "paths/001_top.csv", "paths/002_ring.csv"],
    }
    totals = document["totals"]
    # The line, and a regular 314-gon in the ring (314 steps of 0.2 mm).
    length = 30 * MM + 2 * 314 * 10 * MM * math.sin(math.pi / 314)
    assert totals["length"] == pytest.approx(length, rel=1e-6)
    assert totals["drawing_time"] == pytest.approx(length / 0.025, abs=0.01)
    for entry in document["paths"]:
        reference = read_reference(out / entry["file"])
        assert reference.dt == pytest.approx(0.008)
        assert list(reference.positions()[0]) == entry["start"]
        assert list(reference.positions()[-1]) == entry["end"]
        assert len(reference) == entry["samples"]
    top = document["paths"][0]
    assert top["start"] == pytest.approx([0.010, 0.140], rel=1e-6)
    assert top["end"] == pytest.approx([0.040, 0.140], rel=1e-6)
    assert top["reversed"] is False and top["pen_up_before"] == 0.0
    assert top["width"] == pytest.approx([0.9 * MM, 0.9 * MM])
    assert top["tip_depth"][0] == 1.8e-3
    ring = document["paths"][1]
    assert ring["tip_depth"][0] == top["tip_depth"][1]
    assert ring["closed"] is True and ring["fill"] is None


def test_a_refusal_writes_nothing(tmp_path, capsys):
    drawing = svg(tmp_path, line(10, 10, 40, 10, width=3, id="thick"))
    out = tmp_path / "plan"
    assert draw(drawing, "--scenario", GAMMA50, "--out", out, "--dry-run") == 2
    error = capsys.readouterr().err
    assert error.startswith("drawing-drake: error: line 'thick': widths")
    assert error.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drawing.svg"]


def test_bad_counts_of_paths_are_refused(tmp_path, capsys):
    drawing = svg(tmp_path, line(10, 10, 40, 10))
    out = tmp_path / "drawn"
    assert draw(drawing, "--out", out, "--correct-every", "-1") == 2
    error = capsys.readouterr().err
    assert "--correct-every -1: must be a whole number of paths >= 0" in error
    assert draw(drawing, "--out", out, "--resharpen-every", "-2") == 2
    assert "--resharpen-every -2: must be" in capsys.readouterr().err
    assert not out.exists()


def test_hardware_needs_a_robot_scenario(tmp_path, capsys):
    drawing = svg(tmp_path, line(10, 10, 40, 10))
    out = tmp_path / "drawn"
    assert draw(drawing, "--scenario", GAMMA50, "--out", out, "--hardware") == 2
    error = capsys.readouterr().err
    assert "--hardware: the scenario's driver is Ur5eSimDriver" in error
    assert "!Ur5eRtdeDriver" in error and not out.exists()


# --- Drawing: the camera's correction ----------------------------------------


def test_the_depth_the_camera_saw_is_recovered_from_widths(gamma50):
    # Widths drawn by a tip 40 um deeper than planned, at the planned psi:
    # the correction's offset is the 40 um, whatever the samples lost at
    # the ends; too few widths correct nothing.
    from drawing_drake.drawing.correct import depth_from_widths
    from drawing_drake.planning.ocp import plan_stroke
    from drawing_drake.stroke import line_stroke
    from drawing_drake.tool import ellipse_axes, swept_width

    reference = line_stroke(length=0.02, start=(0.06, 0.05), width=0.9e-3)
    plan = plan_stroke(
        reference,
        gamma50.tool,
        gamma50.planning_model,
        config=gamma50.planner,
    ).plan
    alpha, beta = ellipse_axes(plan.d + 40e-6, 5.45, gamma50.tool.gamma)
    widths = swept_width(alpha, beta, plan.psi)
    widths[:5] = np.nan
    widths[-3:] = 5e-3  # The end cap, read wrong: left out.
    correction = depth_from_widths(widths, plan, reference, gamma50)
    assert correction.offset == pytest.approx(40e-6, rel=1e-9)
    span = 1.5 * 0.9e-3 / (0.025 * 0.008)  # Samples within 1.5 widths.
    assert correction.samples == len(plan) - 2 * math.ceil(span)
    widths[10:] = np.nan
    assert depth_from_widths(widths, plan, reference, gamma50) is None


def test_a_tight_curve_corrects_nothing(gamma50):
    # A 3 mm radius is under 10 widths of 1 mm: the width law (a straight
    # path's) is not trusted there; a 12 mm one is.
    from drawing_drake.drawing.correct import depth_from_widths
    from drawing_drake.planning.ocp import plan_stroke
    from drawing_drake.stroke import arc_stroke

    for radius, corrects in ((3e-3, False), (12e-3, True)):
        reference = arc_stroke(radius=radius, sweep=math.pi, width=1.0e-3)
        plan = plan_stroke(
            reference,
            gamma50.tool,
            gamma50.planning_model,
            config=gamma50.planner,
        ).plan
        found = depth_from_widths(plan.width, plan, reference, gamma50)
        assert (found is not None) == corrects
        if corrects:
            assert found.offset == pytest.approx(0.0, abs=1e-12)


# --- Drawing on the simulated station ----------------------------------------

#: The world wears 30 % faster than the planning model believes (0.78e-3
#: against 0.6e-3 1/N), and presses 25 % harder (theta -2000 against
#: -1600 N/m, as paper_gamma50.yaml states).
WORLD_WEARS_FASTER = "{world: {K_d: 0.78e-3}, " + FAST + "}"


def three_lines(tmp_path):
    body = "".join(
        line(60, y, 72, y, id=name)
        for name, y in (("a", 70), ("b", 80), ("c", 90))
    )
    return svg(tmp_path, body)


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """Three 12 mm lines drawn at gamma = 50 deg, corrected after each,
    the pencil re-sharpened after the second."""
    tmp_path = tmp_path_factory.mktemp("drawn")
    out = tmp_path / "drawn"
    code = draw(
        three_lines(tmp_path),
        "--scenario",
        GAMMA50,
        "--scenario-text",
        WORLD_WEARS_FASTER,
        "--resharpen-every",
        "2",
        "--out",
        out,
    )
    assert code == 0
    return out, yaml.safe_load((out / "drawing.yaml").read_text())


@pytest.mark.slow
def test_a_drawing_writes_its_runs_sheet_and_errors(drawn):
    import cv2

    from drawing_drake.measurement.raster import error_metric
    from drawing_drake.runlog import read_run

    out, document = drawn
    assert document["format"] == "drawing-drake-drawing/1"
    assert document["drawn"]["complete"] is True
    assert document["drawn"]["paths"] == 3
    manifest = json.loads((out / ".drawing-drake-manifest.json").read_text())
    assert manifest["kind"] == "drawing"
    for name in ("sheet.png", "widths.png", "widths.svg", "summary.md"):
        assert name in manifest["files"]
    canvases, errors = [], []
    summary = (out / "summary.md").read_text()
    for entry in document["paths"]:
        run = read_run(out / entry["run"])
        assert run.info.iteration == entry["order"]
        canvases.append(run.canvas)
        # The width error, from the run's own files.
        widths = np.asarray(run.widths["width"], dtype=float)
        metric = error_metric(widths, run.reference.width)
        assert entry["drawn"]["width_error"] == pytest.approx(metric["mae_m"])
        assert f"| {metric['mae_m'] * 1e6:.1f} |" in summary
        errors.append(np.abs(widths - run.reference.width))
    overall = np.nanmean(np.concatenate(errors))
    assert document["drawn"]["width_error"] == pytest.approx(overall)
    assert f"**{overall * 1e6:.1f} um**" in summary
    # The sheet is the darkest pixel of the three photographs.
    sheet = cv2.imread(str(out / "sheet.png"), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(sheet, np.minimum.reduce(canvases))
    assert (out / "widths.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.slow
def test_the_pencil_carries_its_wear_and_is_re_sharpened(drawn):
    from drawing_drake.runlog import read_run

    out, document = drawn
    first, second, third = (p["drawn"] for p in document["paths"])
    depth = [p["tip_depth"] for p in (first, second, third)]
    # Carried: the world's tip starts path 2 where path 1 left it, as path
    # 2's own truth.yaml says (the stated d0 plus the world's tip offset);
    # by its first sample the touch-down has worn it by some 0.01 um.
    before, after = depth[1]["world"][0], depth[0]["world"][1]
    assert 0 <= before - after < 0.05e-6
    run = read_run(out / document["paths"][1]["run"], read_truth=True)
    truth = yaml.safe_load(run.truth)
    start = run.info.tool.d0 + truth["effects"]["tip_offset"]["offset"]
    assert start == pytest.approx(depth[0]["world"][1], rel=1e-12)
    assert depth[1]["predicted"][0] == depth[0]["estimated"][1]
    assert run.info.tool.d0 == depth[1]["predicted"][0]
    # Re-sharpened before path 3: the world and the estimate at d0 again.
    assert document["drawn"]["resharpened_before"] == [3]
    assert third["resharpened"] and not second["resharpened"]
    assert 0 <= depth[2]["world"][0] - 1.8e-3 < 0.05e-6
    assert depth[2]["predicted"][0] == 1.8e-3


@pytest.mark.slow
def test_the_camera_corrects_the_estimate_towards_the_world(drawn):
    # The world wears faster than the planning model: the corrected
    # estimates are nearer the world's depth than the prediction from the
    # paths' wear alone (the dry run's, at the nominal force), over the
    # drawing. One 12 mm path's correction moves by a few um with the
    # camera's noise, as much as the 5-10 um the world wears faster.
    _, document = drawn
    corrected, predicted = [], []
    for entry in document["paths"]:
        depth = entry["drawn"]["tip_depth"]
        world = depth["world"][1]
        open_loop = entry["tip_depth"][1]
        if entry["order"] == 3:
            # Re-sharpened: the dry run's prediction never sharpens.
            open_loop -= document["paths"][1]["tip_depth"][1] - 1.8e-3
        assert world > open_loop  # It does wear faster.
        corrected.append(abs(depth["estimated"][1] - world))
        predicted.append(abs(open_loop - world))
        assert entry["drawn"]["correction"]["samples"] > 40
    assert np.mean(corrected) < 0.8 * np.mean(predicted)


@pytest.mark.slow
def test_a_stopped_drawing_keeps_the_paths_drawn(tmp_path, monkeypatch, capsys):
    # The robot stops path 2: path 1's run, path 2's own log and
    # drawing.yaml as far as it got are kept in <out>.incomplete.
    from drawing_drake.drawing import draw as drawing_draw
    from drawing_drake.run import RunStopped, draw_stroke
    from drawing_drake.runlog import read_run

    def stopping(scenario, plan, reference, **kwargs):
        run = draw_stroke(scenario, plan, reference, **kwargs)
        if kwargs["iteration"] == 2:
            raise RunStopped("the robot stopped the run: force limit.", run)
        return run

    monkeypatch.setattr(drawing_draw, "draw_stroke", stopping)
    body = line(60, 70, 70, 70, id="a") + line(60, 80, 70, 80, id="b")
    out = tmp_path / "drawn"
    code = draw(
        svg(tmp_path, body),
        "--scenario",
        GAMMA50,
        "--scenario-text",
        FAST,
        "--out",
        out,
    )
    error = capsys.readouterr().err
    kept = tmp_path / "drawn.incomplete"
    assert code == 3
    assert "force limit" in error and f"kept in {kept}" in error
    assert not out.exists()
    assert sorted(p.name for p in (kept / "paths").iterdir()) == [
        "001_a",
        "002_b",
    ]
    assert read_run(kept / "paths" / "002_b").info.iteration == 2
    document = yaml.safe_load((kept / "drawing.yaml").read_text())
    assert document["drawn"]["complete"] is False
    assert document["drawn"]["paths"] == 1
    assert document["paths"][1]["drawn"] is None
