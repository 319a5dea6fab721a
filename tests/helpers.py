"""What several test modules share: the repository's paths, the short
motions, the sheet and a press sweep on the simulated station.

Test modules import from here and never from one another."""

import math
from pathlib import Path

import numpy as np

from drawing_drake import tool
from drawing_drake.planning.plan import plan_from_states
from drawing_drake.run import draw_stroke
from drawing_drake.stroke import ReferenceStroke

# Paths are built from the repository, not the working directory, so the
# tests run from anywhere.
ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "models" / "scenarios"
# Scenario files as the strings LoadScenario and the command line take.
GAMMA0 = str(SCENARIOS / "paper_gamma0.yaml")
GAMMA50 = str(SCENARIOS / "paper_gamma50.yaml")
HARDWARE = str(SCENARIOS / "ur5e_hardware.yaml")

# Short approach moves, for quick simulated runs.
FAST = "motion: {approach_time: 0.5, touch_down_time: 0.3, lift_off_time: 0.2}"
# The hardware scenario's approach: it stretches to what
# driver.max_joint_speed (1 rad/s) allows; 3 s keeps the emulated runs
# as they were measured.
HARDWARE_MOTION = (
    "motion: {approach_time: 3.0, touch_down_time: 0.3, lift_off_time: 0.2}"
)

# The quiet wrist sensor of sensors/ideal.yaml, as a flow mapping for a
# scenario's world.force_sensor: for tests of what a sensor's noise would
# hide (a stop's timing, a fit's precision), not of the default world.
IDEAL_SENSOR = (
    "{force_noise: 0.03, torque_noise: 0.003, bias: [0, 0, 0, 0, 0, 0], "
    "force_drift: 0.0, torque_drift: 0.0, bandwidth: null, delay: 0.0}"
)

# The pinhole camera of the project's first figures (a 4K webcam 22 cm up,
# no distortion), as a flow mapping for a scenario's camera.
PINHOLE_CAMERA = (
    "{focal_length: 2800.0, position: [0.10, 0.075, 0.22], k1: 0.0, "
    "k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0}"
)


def quiet_sensor(**kwargs):
    """A ForceSensorConfig with no noise, bias, drift, filter or delay
    but what ``kwargs`` set: for tests of exact readings."""
    from drawing_drake.world import ForceSensorConfig

    fields = dict(force_noise=0.0, torque_noise=0.0, bias=[0.0] * 6)
    fields.update(force_drift=0.0, torque_drift=0.0, delay=0.0)
    fields.update(bandwidth=None)
    return ForceSensorConfig(**{**fields, **kwargs})


def pinhole_camera(**kwargs):
    """PINHOLE_CAMERA as a CameraConfig, ``kwargs`` over it: for tests of a
    width method's own accuracy, which a lens would only blur."""
    from drawing_drake.measurement.photograph import CameraConfig

    fields = dict(focal_length=2800.0, position=[0.10, 0.075, 0.22])
    fields.update(k1=0.0, k2=0.0, k3=0.0, p1=0.0, p2=0.0)
    return CameraConfig(**{**fields, **kwargs})


# The paper's extent on the canvas (m) and the plans' step (s).
SHEET = [0.0, 0.0, 0.20, 0.15]
DT = 0.008
# The default pencil's contact ellipse: d0 = 1.8 mm, m = 5.45, gamma = 50 deg.
ALPHA, BETA = tool.ellipse_axes(1.8e-3, 5.45, math.radians(50.0))


def press_sweep(scenario, depths=(0.2e-3, 1.2e-3), seconds=4.0):
    """A plan holding (0.1, 0.075) and sweeping the depth slowly, drawn on
    the simulated station."""
    t = np.arange(int(seconds / DT) + 1) * DT
    low, high = depths
    depth = low + (high - low) * 0.5 * (1 - np.cos(2 * math.pi * t / seconds))
    count = len(t)
    x, y = np.full(count, 0.1), np.full(count, 0.075)
    zeros = np.zeros(count)
    plan = plan_from_states(t, x, y, -depth, zeros, zeros, zeros + 1e-3, zeros)
    reference = ReferenceStroke(t, x, y, zeros)
    return draw_stroke(scenario, plan, reference)


def dry_run(plan_path, out, *extra) -> int:
    """``hardware draw --dry-run`` of ``plan_path`` on the hardware
    scenario with its approach; returns the exit code."""
    from drawing_drake.cli import main

    return main(
        ["hardware", "draw", "--scenario", HARDWARE]
        + ["--scenario-text", HARDWARE_MOTION]
        + ["--plan", str(plan_path), "--out", str(out), *extra, "--dry-run"]
    )


def svg_file(
    tmp_path, body, *, width="200mm", height="150mm", box="0 0 200 150"
):
    """``tmp_path / "drawing.svg"``: an SVG of ``body`` (elements, text),
    200 x 150 mm with 1 unit = 1 mm unless given; returns its path."""
    path = tmp_path / "drawing.svg"
    path.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" '
        f'width="{width}" height="{height}" viewBox="{box}">\n{body}\n</svg>\n'
    )
    return path


def lines_svg(path, lines, width_mm=0.9):
    """An SVG file at ``path`` (200 x 150 mm, y down, 1 unit = 1 mm) of
    straight ``lines``, each ``(id, x1, y1, x2, y2)`` in mm, stroked
    ``width_mm`` wide; returns ``path``."""
    body = "".join(
        f'<line id="{name}" x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" '
        f'stroke="black" stroke-width="{width_mm}"/>'
        for name, x1, y1, x2, y2 in lines
    )
    path.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="200mm" '
        f'height="150mm" viewBox="0 0 200 150">{body}</svg>\n'
    )
    return path
