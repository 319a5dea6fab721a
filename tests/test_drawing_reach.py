"""The widths a wearing tip can reach: refused up front from the predicted
depth, drawn as the closest stroke (with the shortfall) when only the
camera's estimate puts a path out of reach."""

import math

import pytest
import yaml

from drawing_drake.cli import main
from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.drawing.plan import (
    fast_turn,
    plan_drawing,
    shortfall_words,
    width_shortfall,
)
from drawing_drake.drawing.svg import read_svg
from drawing_drake.errors import InputError
from drawing_drake.planning import ocp_problem
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.scenario import LoadScenario
from drawing_drake.stroke import arc_stroke, line_stroke, paper_stroke
from tests.helpers import FAST, SCENARIOS
from tests.helpers import svg_file as svg

GAMMA50 = SCENARIOS / "paper_gamma50.yaml"
#: The contact ellipse's axes per metre of depth at m = 5.45, gamma = 50
#: deg, in closed form (docs/model.md): alpha = 2 m sqrt(1 + a^2) /
#: (m^2 - a^2), beta = 2 / sqrt(m^2 - a^2), a = tan(gamma).
A2 = math.tan(math.radians(50)) ** 2
C_ALPHA = 2 * 5.45 * math.sqrt(1 + A2) / (5.45**2 - A2)
C_BETA = 2 / math.sqrt(5.45**2 - A2)


def line(x1, y1, x2, y2, width, name):
    return (
        f'<line id="{name}" x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" '
        f'stroke="black" stroke-width="{width}"/>'
    )


@pytest.fixture(scope="module")
def gamma50():
    return LoadScenario(filename=GAMMA50)


def test_the_shortfall_is_the_ellipse_axes_at_the_depth():
    # With no wear the tip draws from beta to alpha at d0 = 1.8 mm.
    model = PlanningModelConfig(K_d=0.0)
    config = ocp_problem.PlannerConfig(width_model="swept")
    for width, expected in (
        (0.6e-3, (C_BETA * 1.8e-3 - 0.6e-3, 0.0)),
        (1.2e-3, (0.0, 1.2e-3 - C_ALPHA * 1.8e-3)),
        (0.9e-3, (0.0, 0.0)),
    ):
        reference = line_stroke(width=width)
        problem = ocp_problem.make_problem(
            reference, ToolConfig(), model, SurfaceMap(), config
        )
        assert ocp_problem.width_shortfall(problem) == pytest.approx(
            expected, abs=1e-12
        )


def test_the_shortfall_in_words():
    assert shortfall_words((27.7e-6, 0.0)) == "too narrow by 27.7 um"
    assert shortfall_words((0.0, 3e-6)) == "too wide by 3.0 um"
    assert shortfall_words((0.5e-6, 0.0)) == "within reach"


def worn_then_thin(tmp_path, thin_first=False):
    """Three 50 mm lines at 1.0 mm, then a 10 mm line at 0.70 mm (first,
    with ``thin_first``): at the default 1.5 N nominal force and K_d =
    0.6e-3 1/N the three wear the tip 3 x 45 um, to 1.935 mm."""
    lines = [
        line(50, 50 + 10 * k, 100, 50 + 10 * k, 1.0, f"w{k}") for k in (0, 1, 2)
    ]
    thin = line(50, 80, 60, 80, 0.7, "thin")
    return svg(
        tmp_path, "".join([thin, *lines] if thin_first else [*lines, thin])
    )


def test_a_path_the_worn_tip_no_longer_draws_is_refused(tmp_path, gamma50):
    with pytest.raises(InputError) as info:
        plan_drawing(read_svg(worn_then_thin(tmp_path)), gamma50)
    message = str(info.value)
    d = 1.8e-3 + 3 * 0.6e-3 * 1.5 * 0.05
    # Narrowest at the line's end: worn 10 mm further at the 0.3 N floor.
    short = (C_BETA * (d + 0.6e-3 * 0.3 * 0.01) - 0.7e-3) * 1e6
    assert message.startswith(
        "line 'thin': widths 0.700-0.700 mm cannot be drawn with the tip as "
        f"worn by then, too narrow by {short:.1f} um (d = {d * 1e3:.3f} mm"
    )
    assert "Re-sharpen before it (--resharpen-every K)" in message
    assert "\n" not in message


def test_the_same_path_is_drawn_first_or_after_a_sharpening(tmp_path, gamma50):
    first = plan_drawing(read_svg(worn_then_thin(tmp_path, True)), gamma50)
    assert first.paths[0].id == "thin"
    sharpened = plan_drawing(
        read_svg(worn_then_thin(tmp_path)), gamma50, resharpen_every=3
    )
    assert sharpened.paths[3].id == "thin"
    assert sharpened.paths[3].depth[0] == 1.8e-3


def test_not_even_a_sharpened_tip_draws_a_hairline(tmp_path, gamma50):
    body = line(50, 50, 60, 50, 0.3, "hair")
    with pytest.raises(InputError, match="Not even the sharpened tip"):
        plan_drawing(read_svg(svg(tmp_path, body)), gamma50)


def test_a_plan_path_is_within_reach_of_its_predicted_depth(tmp_path, gamma50):
    plan = plan_drawing(read_svg(worn_then_thin(tmp_path, True)), gamma50)
    for path in plan.paths:
        shortfall = width_shortfall(path.reference, path.depth[0], gamma50)
        assert shortfall == (0.0, 0.0)


@pytest.mark.slow
def test_a_path_the_estimate_puts_out_of_reach_is_drawn_closest(
    tmp_path, caplog
):
    # The world wears 20x faster than the planning model: the plan's
    # prediction reaches the second line's 0.75 mm, the camera's estimate
    # after the first line does not. The second is drawn as the closest
    # stroke, its shortfall warned and recorded.
    body = line(60, 70, 90, 70, 1.0, "a") + line(60, 80, 70, 80, 0.75, "b")
    out = tmp_path / "drawn"
    world = "{world: {K_d: 12.0e-3}, " + FAST + "}"
    code = main(
        [
            "draw",
            str(svg(tmp_path, body)),
            "--scenario",
            str(GAMMA50),
            "--scenario-text",
            world,
            "--out",
            str(out),
        ]
    )
    assert code == 0
    document = yaml.safe_load((out / "drawing.yaml").read_text())
    first, second = (p["drawn"] for p in document["paths"])
    assert first["unreachable"] == [] and first["shortfall"] == [0.0, 0.0]
    estimate = second["tip_depth"]["estimated"][0]
    narrow, wide = second["shortfall"]
    # Narrowest at the line's end: worn 10 mm at the 0.3 N force floor.
    end = estimate + second["wear_rate"] * 0.3 * 0.01
    assert narrow == pytest.approx(C_BETA * end - 0.75e-3, abs=1e-9)
    assert narrow > 10e-6 and wide == 0.0
    assert second["unreachable"]
    words = shortfall_words((narrow, wide))
    assert any(
        f"line 'b': {words} for the tip as estimated" in r.getMessage()
        for r in caplog.records
    )
    summary = (out / "summary.md").read_text()
    assert f"closest stroke: paths 2 (b: {words})." in summary


def test_fast_turn_times_a_tight_arc_and_not_a_corner():
    # A circle of radius r at speed v turns its tangent at v / r: 2.5 rad/s
    # for 10 mm at 25 mm/s, over the 2 rad/s the pencil may turn, for the
    # whole circle; 14 mm turns at 1.79 rad/s. An L's corner turns once.
    tight = arc_stroke(radius=0.010, sweep=2 * math.pi, width=0.9e-3)
    seconds, peak = fast_turn(tight, 2.0)
    assert peak == pytest.approx(2.5, rel=0.01)
    assert seconds == pytest.approx(tight.duration, abs=0.05)
    assert fast_turn(
        arc_stroke(radius=0.014, sweep=2 * math.pi, width=0.9e-3), 2.0
    ) == (0.0, pytest.approx(0.025 / 0.014, rel=0.01))
    corner = paper_stroke()
    seconds, peak = fast_turn(corner, 2.0)
    assert peak > 100 and seconds <= 0.008


def test_a_circle_the_pencil_cannot_follow_is_warned_and_recorded(
    tmp_path, caplog
):
    circles = (
        '<circle id="tight" cx="50" cy="50" r="10" fill="none" '
        'stroke="black" stroke-width="0.9"/>'
        '<circle id="easy" cx="120" cy="50" r="14" fill="none" '
        'stroke="black" stroke-width="0.9"/>'
    )
    scenario = LoadScenario(filename=GAMMA50, scenario_text=FAST)
    plan = plan_drawing(read_svg(svg(tmp_path, circles)), scenario)
    by_id = {p.id: p for p in plan.paths}
    assert by_id["tight"].fast_turn > 2.0
    assert by_id["easy"].fast_turn == 0.0
    warned = [r.getMessage() for r in caplog.records]
    assert sum("faster than planner.max_psi_rate" in m for m in warned) == 1
    assert any("tight" in m and "2.50 rad/s" in m for m in warned)
