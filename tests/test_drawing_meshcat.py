"""``draw --meshcat``: one Meshcat for the whole drawing, every finished
path's deposited stroke kept on the sheet. Headless: no browser, the
scene is read back from Meshcat itself."""

import pydrake.geometry
import pytest
import yaml
from pydrake.geometry import Meshcat

from drawing_drake import station
from drawing_drake.cli import main
from tests.helpers import FAST, GAMMA50, HARDWARE, lines_svg


def draw(*args):
    return main(["draw", *map(str, args)])


@pytest.mark.slow
def test_the_drawing_builds_up_path_after_path(tmp_path, monkeypatch, capsys):
    created = []

    def recording_meshcat(*args, **kwargs):
        meshcat = Meshcat(*args, **kwargs)
        created.append(meshcat)
        return meshcat

    monkeypatch.setattr(pydrake.geometry, "Meshcat", recording_meshcat)
    aimed = []
    look_at_paper = station._look_at_paper
    monkeypatch.setattr(
        station,
        "_look_at_paper",
        lambda *args: aimed.append(args) or look_at_paper(*args),
    )
    drawing = lines_svg(
        tmp_path / "two.svg",
        [("a", 60, 70, 65, 70), ("b", 60, 76, 65, 76)],
    )
    out = tmp_path / "drawn"
    code = draw(
        drawing,
        "--scenario",
        GAMMA50,
        "--scenario-text",
        FAST,
        "--meshcat",
        "--out",
        out,
    )
    printed = capsys.readouterr().out
    assert code == 0
    (meshcat,) = created  # One Meshcat across the whole drawing.
    assert f"Meshcat: {meshcat.web_url()}" in printed
    document = yaml.safe_load((out / "drawing.yaml").read_text())
    runs = [entry["run"].rstrip("/") for entry in document["paths"]]
    assert runs == ["paths/001_a", "paths/002_b"]
    for run in runs:
        # Each path's ribbon, at its own path, still there after the
        # paths drawn after it: one touch-down, one stroke.
        assert meshcat.HasPath(f"/drawing/{run}/0"), run
        assert not meshcat.HasPath(f"/drawing/{run}/1"), run
    # The arm (MeshcatVisualizer's scene), and nothing at the single
    # stroke's path, which each path would overwrite.
    assert meshcat.HasPath("/drake/visualizer")
    assert not meshcat.HasPath("/drawing/strokes")
    # The camera is aimed at the sheet once: what the user turns it to
    # after the first path stays.
    assert len(aimed) == 1


def test_meshcat_options_are_refused_where_they_cannot_act(tmp_path, capsys):
    drawing = lines_svg(tmp_path / "one.svg", [("a", 60, 70, 65, 70)])
    out = tmp_path / "drawn"
    assert draw(drawing, "--out", out, "--hold") == 2
    assert "--hold keeps Meshcat serving; it needs --meshcat" in (
        capsys.readouterr().err
    )
    assert draw(drawing, "--out", out, "--meshcat", "--dry-run") == 2
    assert "--dry-run draws nothing" in capsys.readouterr().err
    assert draw(drawing, "--scenario", HARDWARE, "--out", out, "--meshcat") == 2
    error = capsys.readouterr().err
    assert "--meshcat shows the simulated station" in error
    assert "!Ur5eRtdeDriver" in error
    assert not out.exists()
