"""``draw --resharpen-error E``: a path whose width error over the samples
the camera's correction trusts exceeds E re-sharpens the pencil before the
next path, and ``drawing.yaml`` records it."""

import math
import sys

import numpy as np
import pytest
import yaml

from drawing_drake.cli import main
from drawing_drake.drawing.correct import trusted_samples, trusted_width_error
from drawing_drake.drawing.draw import (
    EVERY,
    WIDTH_ERROR,
    ResharpenStop,
    check_resharpen_error,
    operator_resharpens,
    resharpen_reasons,
)
from drawing_drake.errors import InputError
from drawing_drake.stroke import line_stroke
from tests.helpers import FAST, GAMMA50, lines_svg


def draw(*args):
    return main(["draw", *map(str, args)])


class _Drawn:
    """What ``resharpen_reasons`` reads of the path before."""

    def __init__(self, order, trusted_error):
        self.order = order
        self.trusted_error = trusted_error


def test_the_error_re_sharpens_only_above_the_threshold():
    E = 50e-6
    assert resharpen_reasons(2, 0, E, _Drawn(1, 50.001e-6)) == (WIDTH_ERROR,)
    assert resharpen_reasons(2, 0, E, _Drawn(1, 50e-6)) == ()
    assert resharpen_reasons(2, 0, E, _Drawn(1, 10e-6)) == ()
    # Not measured: nothing to compare.
    assert resharpen_reasons(2, 0, E, _Drawn(1, None)) == ()
    # No threshold, and the first path (sharpened already).
    assert resharpen_reasons(2, 0, None, _Drawn(1, 1.0)) == ()
    assert resharpen_reasons(1, 0, E, None) == ()
    # With --resharpen-every 2: before path 3, 5, ...; both can hold.
    assert resharpen_reasons(3, 2, E, _Drawn(2, 10e-6)) == (EVERY,)
    assert resharpen_reasons(3, 2, E, _Drawn(2, 60e-6)) == (EVERY, WIDTH_ERROR)
    assert resharpen_reasons(4, 2, E, _Drawn(3, 10e-6)) == ()


def test_the_trusted_error_leaves_out_the_ends():
    reference = line_stroke(length=0.02, start=(0.05, 0.05), width=1e-3)
    trusted = trusted_samples(reference)
    assert 0 < trusted.sum() < len(reference)
    # 10 um wide where trusted, 300 um narrow at the ends (an end cap):
    # the ends do not count.
    widths = np.where(trusted, 10e-6, -300e-6) + reference.width
    assert trusted_width_error(widths, reference) == pytest.approx(10e-6)
    # Found at fewer than half the trusted samples: not measured.
    few = widths.copy()
    few[np.flatnonzero(trusted)[::2][: trusted.sum() // 2 + 1]] = math.nan
    assert trusted_width_error(few, reference) is None


@pytest.mark.parametrize(
    "value", [-1e-5, 0.0, 0.05, math.nan, math.inf, True, "5e-5"]
)
def test_bad_thresholds_are_refused(value):
    with pytest.raises(InputError, match=r"--resharpen-error .*: must be a "):
        check_resharpen_error(value)


def test_bad_thresholds_are_refused_on_the_command_line(tmp_path, capsys):
    drawing = lines_svg(tmp_path / "one.svg", [("a", 60, 70, 68, 70)])
    out = tmp_path / "drawn"
    for value in ("-1e-05", "0", "50", "nan"):
        assert draw(drawing, "--out", out, f"--resharpen-error={value}") == 2
        error = capsys.readouterr().err
        assert f"--resharpen-error {float(value)!r}: must be a width " in error
        assert "in metres in (0, 0.02]" in error
    assert not out.exists()


#: The world wears twice as fast as the planning model believes, and the
#: estimate is not corrected (--correct-every 0): each 8 mm path reads
#: wider than the last (trusted errors about 1.6, 5.5 and 11 um).
WEARS_FAST = "{world: {K_d: 1.2e-3}, " + FAST + "}"
#: Between the first path's error and the second's.
THRESHOLD = 3.5e-6


@pytest.mark.slow
def test_a_path_over_the_threshold_re_sharpens_before_the_next(tmp_path):
    from drawing_drake.runlog import read_run

    drawing = lines_svg(
        tmp_path / "three.svg",
        [(name, 60, y, 68, y) for name, y in (("a", 70), ("b", 75), ("c", 80))],
    )
    out = tmp_path / "drawn"
    code = draw(
        drawing,
        "--scenario",
        GAMMA50,
        "--scenario-text",
        WEARS_FAST,
        "--correct-every",
        "0",
        "--resharpen-error",
        THRESHOLD,
        "--out",
        out,
    )
    assert code == 0
    document = yaml.safe_load((out / "drawing.yaml").read_text())
    assert document["drawn"]["resharpen_error"] == THRESHOLD
    first, second, third = (p["drawn"] for p in document["paths"])
    errors = [p["width_error_trusted"] for p in (first, second)]
    # Path 1 below the threshold: path 2 drawn with the pencil as worn.
    assert errors[0] < THRESHOLD, errors
    assert not second["resharpened"] and second["resharpened_because"] == []
    assert second["tip_depth"]["predicted"][0] > 1.8e-3
    # Path 2 above it: path 3 after a sharpening, the world's tip and the
    # estimate at d0 again.
    assert errors[1] > THRESHOLD, errors
    assert third["resharpened"]
    assert third["resharpened_because"] == ["width_error"]
    assert document["drawn"]["resharpened_before"] == [3]
    assert third["tip_depth"]["predicted"][0] == 1.8e-3
    assert 0 <= third["tip_depth"]["world"][0] - 1.8e-3 < 0.05e-6
    # The errors recorded are those of the runs' own widths.
    for entry in document["paths"][:2]:
        run = read_run(out / entry["run"])
        expected = trusted_width_error(run.widths["width"], run.reference)
        assert entry["drawn"]["width_error_trusted"] == pytest.approx(expected)
    summary = (out / "summary.md").read_text()
    assert "c (re-sharpened: width_error)" in summary
    assert "before paths 3." in summary


def test_on_a_robot_the_operator_confirms_the_resharpening(monkeypatch):
    # A terminal: the prompt names the path and why, and Enter goes on.
    prompts = []
    monkeypatch.setattr(sys.stdin, "isatty", lambda: True, raising=False)
    monkeypatch.setattr("builtins.input", prompts.append)
    operator_resharpens(3, "path c", "every 2 path(s)")
    assert len(prompts) == 1
    assert "before path 3 (path c): every 2 path(s)" in prompts[0]
    assert "press Enter" in prompts[0]
    # No terminal (a script, CI): the drawing stops there, exit 3.
    monkeypatch.setattr(sys.stdin, "isatty", lambda: False, raising=False)
    with pytest.raises(ResharpenStop, match="no terminal") as stop:
        operator_resharpens(3, "path c", "every 2 path(s)")
    assert stop.value.exit_code == 3


def test_a_drawings_paths_start_where_the_last_ended():
    import copy

    from drawing_drake.drawing.draw import chain_run
    from drawing_drake.scenario import LoadScenario
    from tests.helpers import HARDWARE

    home = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
    end = [0.2, -1.2, 2.2, -2.6, -1.57, -0.6]
    for filename, hardware in ((GAMMA50, False), (HARDWARE, True)):
        scenario = LoadScenario(filename=filename)
        scenario.robot.initial_position = list(home)
        returns = []
        for order in (1, 2, 3, 4):
            this = copy.deepcopy(scenario)
            chain_run(
                this, scenario, None if order == 1 else end, order, 4, 2, None
            )
            assert this.robot.home_position == home
            assert this.robot.initial_position == (home if order == 1 else end)
            returns.append(this.motion.return_to_start)
        # On a robot the arm goes home before a re-sharpening (after path
        # 2 of every 2) and at the end; a simulated station never needs to.
        assert returns == (
            [False, True, False, True] if hardware else [None] * 4
        )
        this = copy.deepcopy(scenario)
        chain_run(this, scenario, end, 2, 4, 0, 20e-6)
        # A width-error threshold may call for a re-sharpening after any.
        assert this.motion.return_to_start is (True if hardware else None)
