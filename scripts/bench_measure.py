#!/usr/bin/env python3
"""Width measurement accuracy and speed on synthetic photographs.

Strokes are drawn into the coverage raster (their true widths are read off
the raster itself), photographed by the simulated 4K camera (0.079 mm per
pixel at the defaults), calibrated from the rendered markers, and measured
with both methods. Printed per case and method: mean absolute error in mm
and in pixels over the samples more than three half-widths from the
stroke's ends and corners (there a cross-section cuts an end cap or the
other leg, so no width is defined; those samples are excluded and counted).

Goals: at most 0.1 px on clean images and 0.3 px on hard ones (subpixel);
measuring a 4K photograph of the paper's stroke in under 0.1 s.

    .venv/bin/python scripts/bench_measure.py
"""

import math
import os
import platform
import time

import numpy as np

from drawing_drake.canvas import CoverageCanvas
from drawing_drake.measurement.markers import MarkerLayout, detect_homography
from drawing_drake.measurement.photograph import CameraConfig, photograph
from drawing_drake.measurement.raster import raster_widths
from drawing_drake.measurement.widths import measure_widths
from drawing_drake.stroke import arc_stroke, line_stroke, paper_stroke

PIXEL = 0.22 / 2800


def draw(reference, widths, ragged=0.0, seed=0):
    """The reference as a band of the given widths (and ragged edges)."""
    canvas = CoverageCanvas([0.0, 0.0, 0.20, 0.15], 2e-5)
    rng = np.random.default_rng(seed)
    headings = reference.tangent_headings()
    for k in range(len(reference) - 1):
        w = widths[k] * (1.0 + ragged * rng.standard_normal())
        canvas.deposit_capsule(
            (reference.x[k], reference.y[k]),
            (reference.x[k + 1], reference.y[k + 1]),
            w,
            w,
            headings[k] + math.pi / 2,
        )
    return canvas


def cases():
    line = line_stroke(length=0.08, start=(0.06, 0.07), width=0.8e-3)
    lshape = paper_stroke()
    ramp = arc_stroke(
        radius=0.04, center=(0.10, 0.03), start_angle=0.3, sweep=2.4,
        width=0.4e-3, width_end=1.2e-3,
    )  # fmt: skip
    fine = line_stroke(length=0.08, start=(0.06, 0.07), width=0.2e-3)
    clean = CameraConfig(blur=0.5, noise=1.0, grain=1.0, vignetting=0.05)
    tilted = CameraConfig(position=[0.16, -0.02, 0.20], blur=0.8)
    yield "clean line", line, clean, 0.0, "clean"
    yield "clean paper L", lshape, clean, 0.0, "clean"
    yield "clean width ramp (arc)", ramp, clean, 0.0, "clean"
    yield "fine line 2.5 px", fine, clean, 0.0, "hard"
    yield "perspective", lshape, tilted, 0.0, "hard"
    yield "blur 2 px", lshape, CameraConfig(blur=2.0), 0.0, "hard"
    yield "noise 6", lshape, CameraConfig(noise=6.0), 0.0, "hard"
    yield (
        "uneven light",
        lshape,
        CameraConfig(light_slope=[3.0, -2.0], vignetting=0.35),
        0.0,
        "hard",
    )
    yield (
        "faint graphite",
        lshape,
        CameraConfig(graphite_level=170.0),
        0.0,
        "hard",
    )
    yield "ragged graphite", line, CameraConfig(), 0.08, "hard"


def main() -> int:
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}"
    )
    print(
        f"{'case':<26} {'kind':<6} {'method':<9} {'MAE mm':>9} {'MAE px':>7} "
        f"{'goal px':>7} {'used':>5} {'excl':>5}"
    )
    layout = MarkerLayout()
    for name, reference, config, ragged, kind in cases():
        canvas = draw(reference, reference.width, ragged)
        truth = raster_widths(canvas, reference, 1.3e-3)
        image = photograph(canvas, config, layout)
        H = detect_homography(image, layout)
        for method in ("subpixel", "contour"):
            widths, _ = measure_widths(image, H, reference, method=method)
            used = np.isfinite(truth) & np.isfinite(widths)
            error = np.abs(widths[used] - truth[used])
            goal = (
                (0.1 if kind == "clean" else 0.3)
                if method == "subpixel"
                else float("nan")
            )
            print(
                f"{name:<26} {kind:<6} {method:<9} {error.mean() * 1e3:9.5f} "
                f"{error.mean() / PIXEL:7.3f} {goal:7.1f} {used.sum():5d} "
                f"{(~np.isfinite(truth)).sum():5d}"
            )
    # Speed: the paper's stroke in a 4K photograph.
    reference = paper_stroke()
    image = photograph(draw(reference, reference.width), CameraConfig(), layout)
    H = detect_homography(image, layout)
    times = []
    for _ in range(7):
        start = time.perf_counter()
        measure_widths(image, H, reference)
        times.append(time.perf_counter() - start)
    best, median = min(times) * 1e3, float(np.median(times)) * 1e3
    print(
        f"4K photograph ({image.shape[1]}x{image.shape[0]}), paper's stroke, "
        f"{len(reference)} samples, subpixel: {best:.1f} ms best of 7, "
        f"median {median:.1f} ms (goal 100 ms)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
