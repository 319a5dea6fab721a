"""``draw --hardware``: a drawing drawn through the hardware-interface
station's run diagram, against the loopback emulator's kinematic arm.
Loopback only; no robot.

Not the emulator's station-backed arm (``arm="station"``): its plant's
SAP solver stops converging once the arm has rested a second or two near
the paper, as it does between paths, and the emulator's control loop then
dies while its RTDE server keeps sending the last state."""

import cv2
import numpy as np
import pytest
import yaml

from drawing_drake.canvas import CoverageCanvas
from drawing_drake.cli import main
from drawing_drake.files import MANIFEST
from drawing_drake.hardware.emulator import EmulatorProcess
from drawing_drake.measurement.photograph import photograph
from drawing_drake.runlog import REQUIRED_FILES, read_run
from drawing_drake.scenario import LoadScenario
from tests.helpers import HARDWARE, HARDWARE_MOTION, lines_svg

pytest.importorskip("rtde_receive")

# Loopback against the emulator on its fixed ports, seconds a path.
pytestmark = [pytest.mark.emulator, pytest.mark.slow]

RUN_FILES = sorted([MANIFEST, *REQUIRED_FILES])


def _blank_sheet(path):
    """A photograph of the blank sheet, as the camera 'device'."""
    image = photograph(
        CoverageCanvas([0.0, 0.0, 0.2, 0.15], 2e-5),
        LoadScenario().camera,
        seed=0,
    )
    cv2.imwrite(str(path), image[:, :, ::-1])
    return path


def test_a_two_path_drawing_on_the_emulated_robot(tmp_path, capsys):
    camera = _blank_sheet(tmp_path / "sheet.png")
    driver = (
        "driver: !Ur5eRtdeDriver {robot_ip: 127.0.0.1, camera_settle: 0, "
        f"camera_device: '{camera}'}}"
    )
    drawing = lines_svg(
        tmp_path / "two.svg", [("a", 70, 75, 76, 75), ("b", 70, 81, 76, 81)]
    )
    out = tmp_path / "drawn"
    command = ["draw", str(drawing), "--hardware", "--scenario", HARDWARE]
    command += ["--scenario-text", HARDWARE_MOTION + "\n" + driver]
    with EmulatorProcess(HARDWARE_MOTION):
        code = main([*command, "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    document = yaml.safe_load((out / "drawing.yaml").read_text())
    assert document["drawn"]["complete"] is True
    assert document["drawn"]["source"] == "hardware"
    assert document["drawn"]["paths"] == 2
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [MANIFEST, "drawing.yaml", "paths", "sheet.png", "widths.png"]
        + ["widths.svg"]
        + ["summary.md"]
    )
    assert sorted(p.name for p in (out / "paths").iterdir()) == [
        "001_a",
        "002_b",
    ]
    for entry in document["paths"]:
        drawn = entry["drawn"]
        run_dir = out / entry["run"]
        assert sorted(p.name for p in run_dir.iterdir()) == RUN_FILES
        run = read_run(run_dir)
        assert run.info.source == "hardware"
        assert run.info.iteration == entry["order"]
        assert len(run.measured["t"]) == drawn["widths_found"][1]
        # The emulated arm followed the path and pressed.
        assert np.max(np.abs(run.measured["x"] - run.plan.x)) < 2e-3
        assert np.median(run.measured["force"]) > 0.5
        # Planned from the estimate the drawing carried.
        assert run.info.tool.d0 == drawn["tip_depth"]["predicted"][0]
        # On a robot: no world's truth; and this camera sees a blank
        # sheet, so no widths and no correction.
        assert drawn["tip_depth"]["world"] is None
        assert drawn["width_error"] is None and drawn["correction"] is None
    first, second = (p["drawn"] for p in document["paths"])
    # One pencil: path 2 planned from where path 1's estimate ended.
    assert (
        second["tip_depth"]["predicted"][0]
        == first["tip_depth"]["estimated"][1]
    )
    assert second["tip_depth"]["predicted"][0] > 1.8e-3
