"""The drawing-drake command: help, version, exit codes, no half files."""

import subprocess
import sys

import pytest

from drawing_drake import __version__
from drawing_drake.cli import main
from drawing_drake.stroke import read_reference


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "drawing_drake.cli", *args],
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.mark.parametrize(
    "words",
    [
        [],
        ["stroke"],
        ["stroke", "make"],
        ["stroke", "make", "paper-l"],
        ["stroke", "make", "line"],
        ["stroke", "make", "arc"],
        ["stroke", "make", "s-curve"],
        ["stroke", "validate"],
        ["demo"],
    ],
)
def test_every_command_has_help(words, capsys):
    with pytest.raises(SystemExit) as info:
        main([*words, "--help"])
    assert info.value.code == 0
    assert "usage: drawing-drake" in capsys.readouterr().out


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
