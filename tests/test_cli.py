"""The drawing-drake command: help, version, exit codes, no half files."""

import argparse
import subprocess
import sys

import pytest

from drawing_drake import __version__
from drawing_drake.cli import build_parser, main
from drawing_drake.stroke import read_reference


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "drawing_drake.cli", *args],
        capture_output=True,
        text=True,
        check=False,
    )


def every_command(parser, words=()):
    """The words of every command and subcommand, walking the parser."""
    yield list(words)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, subparser in action.choices.items():
                yield from every_command(subparser, (*words, name))


COMMANDS = list(every_command(build_parser()))


def test_the_walk_finds_every_command():
    found = {" ".join(words) for words in COMMANDS}
    assert {"stroke make arc", "calibrate wear", "hardware draw"} <= found
    assert len(found) == 27


@pytest.mark.parametrize("words", COMMANDS, ids=" ".join)
def test_every_command_has_help(words, capsys):
    with pytest.raises(SystemExit) as info:
        main([*words, "--help"])
    assert info.value.code == 0
    assert "usage: drawing-drake" in capsys.readouterr().out


def test_every_command_that_writes_has_overwrite():
    for words in COMMANDS:
        parser = build_parser()
        for word in words:
            parser = next(
                a.choices[word]
                for a in parser._actions
                if isinstance(a, argparse._SubParsersAction)
            )
        options = {o for a in parser._actions for o in a.option_strings}
        if "--out" in options:
            assert "--overwrite" in options, words


def test_version(capsys):
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"drawing-drake {__version__}"


def test_make_then_validate(tmp_path, capsys):
    out = tmp_path / "reference.csv"
    code = main(
        [
            "stroke",
            "make",
            "paper-l",
            "--speed",
            "0.025",
            "--dt",
            "0.008",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    assert len(read_reference(out)) == 501
    assert main(["stroke", "validate", str(out)]) == 0
    assert "501 samples" in capsys.readouterr().out


def test_bad_file_exits_2_with_one_line_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,width\n0,0,0,0.001\n0.008,0,0,-1\n")
    result = run("stroke", "validate", str(bad))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert result.stderr.strip() == (
        f"drawing-drake: error: {bad}: line 3, column 'width': -1.0 is "
        "negative; widths must be >= 0 m."
    )


def test_bad_option_writes_nothing(tmp_path):
    out = tmp_path / "reference.csv"
    result = run("stroke", "make", "arc", "--speed", "-1", "--out", str(out))
    assert result.returncode == 2
    assert "speed = -1.0 m/s" in result.stderr
    assert "Traceback" not in result.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_non_numeric_option_is_an_argparse_error():
    result = run("stroke", "make", "line", "--length", "long", "--out", "x.csv")
    assert result.returncode == 2
    assert "'long' is not a number" in result.stderr


def test_corners_outside_the_image_are_refused(tmp_path, capsys):
    import cv2
    import numpy as np

    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), np.full((100, 200, 3), 230, np.uint8))
    corners = ["10", "90", "190", "90", "190", "10", "250", "10"]
    out = tmp_path / "camera.yaml"
    code = main(
        ["camera", "calibrate", "--image", str(photo), "--out", str(out)]
        + ["--corners", *corners]
    )
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "250" in err
    assert not out.exists()


def test_a_stroke_mostly_missing_reports_v_as_not_measured(tmp_path, capsys):
    import cv2
    import numpy as np

    from drawing_drake.runlog import write_camera_yaml

    # The default line runs from x = 50 to 100 mm at y = 75 mm, 0.7 mm
    # wide: at 0.1 mm a pixel, u 500-1000 and v 746.5-753.5. Only its
    # first 38 % is drawn.
    image = np.full((1500, 2000, 3), 230, np.uint8)
    image[747:754, 500:690] = 40
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), image)
    camera = tmp_path / "camera.yaml"
    write_camera_yaml(camera, np.diag([1e-4, 1e-4, 1.0]))
    reference = tmp_path / "reference.csv"
    assert main(["stroke", "make", "line", "--out", str(reference)]) == 0
    out = tmp_path / "widths.csv"
    code = main(
        ["measure", "--image", str(photo), "--camera", str(camera)]
        + ["--reference", str(reference), "--out", str(out)]
    )
    assert code == 0
    printed = capsys.readouterr().out
    samples = len(read_reference(reference))
    found = int(printed.split("V not measured (")[1].split(" of ")[0])
    assert 0.3 * samples < found < 0.45 * samples
    assert f"V not measured ({found} of {samples} widths found)" in printed
    assert "V 0" not in printed
