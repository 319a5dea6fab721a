"""A drawn drawing's directory: ``drawing.yaml``, ``paths/NNN_<id>/`` (one
run log per path), ``sheet.png``, ``widths.png``, ``widths.svg`` and
``summary.md``.

docs/design.md ("The drawn drawing") gives the format. Lengths and depths
in m, frame P; times in s; the summary and the figure show widths in um.
``drawing.yaml`` is rewritten after every path, so a drawing that stops
keeps, beside the finished paths' runs, what was learned about them.
"""

import math
from pathlib import Path

import cv2
import numpy as np
import yaml

from drawing_drake.drawing.draw import Drawing, DrawnPath, draw_drawing
from drawing_drake.drawing.plan import DrawingPlan, shortfall_words
from drawing_drake.drawing.result import PATHS, path_names, plan_document
from drawing_drake.drawing.widths_svg import (
    COLOR_MAP,
    error_limit,
    widths_svg,
)
from drawing_drake.files import (
    AtomicDirectory,
    atomic_write_bytes,
    atomic_write_text,
)
from drawing_drake.plots import new_figure, save_figure

KIND = "drawing"
FORMAT = "drawing-drake-drawing/1"
DRAWING_FILE = "drawing.yaml"
SHEET_FILE = "sheet.png"
WIDTHS_FIGURE = "widths.png"
WIDTHS_SVG = "widths.svg"
SUMMARY_FILE = "summary.md"


def write_drawing(
    plan: DrawingPlan,
    scenario,
    directory,
    *,
    scenario_name: str | None = None,
    correct_every: int = 1,
    resharpen_every: int = 0,
    resharpen_error: float | None = None,
    meshcat=None,
) -> Drawing:
    """Draw ``plan`` (``draw.draw_drawing``, with these options) into
    ``directory``, which appears whole, or, when a run fails or the robot
    stops one, as ``<directory>.incomplete`` holding the finished paths'
    runs, the stopped run's log and ``drawing.yaml`` as far as it got."""
    names = [f"{PATHS}/{name}" for name in path_names(plan)]
    with AtomicDirectory(directory, KIND, keep_incomplete=True) as staging:
        (staging / PATHS).mkdir()

        def progress(drawing):
            _write_document(staging, drawing, scenario_name, complete=False)

        drawing = draw_drawing(
            plan,
            scenario,
            staging,
            names,
            correct_every=correct_every,
            resharpen_every=resharpen_every,
            resharpen_error=resharpen_error,
            progress=progress,
            meshcat=meshcat,
        )
        ok, png = cv2.imencode(".png", drawing.sheet)
        if not ok:
            raise RuntimeError("the sheet's photograph: OpenCV cannot encode")
        atomic_write_bytes(staging / SHEET_FILE, png.tobytes())
        save_figure(widths_figure(drawing), staging / WIDTHS_FIGURE)
        atomic_write_text(
            staging / WIDTHS_SVG, widths_svg(drawing, drawing_error(drawing))
        )
        atomic_write_text(staging / SUMMARY_FILE, summary_text(drawing))
        _write_document(staging, drawing, scenario_name, complete=True)
    return drawing


def _write_document(staging, drawing, scenario_name, *, complete) -> None:
    document = drawing_document(drawing, scenario_name, complete=complete)
    atomic_write_text(
        Path(staging) / DRAWING_FILE,
        yaml.safe_dump(document, sort_keys=False, allow_unicode=True),
    )


def drawing_document(
    drawing: Drawing, scenario_name: str | None, *, complete: bool = True
) -> dict:
    """``drawing.yaml``'s content: the plan's (``result.plan_document``),
    each path's ``file`` replaced by its ``run`` directory and a ``drawn``
    entry (null for a path not drawn), and the drawn totals."""
    document = plan_document(drawing.plan, scenario_name)
    document["format"] = FORMAT
    for entry in document["paths"]:
        del entry["file"]
        entry["run"] = None
        entry["drawn"] = None
    for drawn in drawing.paths:
        entry = document["paths"][drawn.order - 1]
        entry["run"] = f"{drawn.run_dir}/"
        entry["drawn"] = _drawn_entry(drawn)
    document["drawn"] = {
        "complete": complete,
        "source": drawing.source,
        "correct_every": drawing.correct_every,
        "resharpen_every": drawing.resharpen_every,
        "resharpen_error": drawing.resharpen_error,
        "max_step": drawing.rules.max_step,
        "refit_wear": drawing.rules.refit_wear,
        "paths": len(drawing.paths),
        "resharpened_before": [p.order for p in drawing.paths if p.resharpened],
        "width_error": _none(drawing_error(drawing)),
        "planning_time": sum(p.planning_time for p in drawing.paths),
        "wall_time": sum(p.wall_time for p in drawing.paths),
        "simulated_time": sum(p.simulated_time for p in drawing.paths),
        "drawing_time": sum(p.path.reference.duration for p in drawing.paths),
    }
    return document


def _drawn_entry(drawn: DrawnPath) -> dict:
    correction = drawn.correction
    metric = drawn.metric
    return {
        "resharpened": drawn.resharpened,
        "resharpened_because": list(drawn.resharpened_because),
        "tip_depth": {
            "predicted": [float(v) for v in drawn.predicted],
            "estimated": [float(v) for v in drawn.estimated],
            "world": None
            if drawn.world is None
            else [float(v) for v in drawn.world],
        },
        "correction": None
        if correction is None
        else {
            "offset": correction.offset,
            "applied": correction.applied,
            "samples": correction.samples,
        },
        "wear_rate": float(drawn.wear_rate),
        "width_error": _none(metric["mae_m"]),
        "width_error_trusted": _none(drawn.trusted_error),
        "widths_found": [metric["samples_measured"], metric["samples"]],
        "planning_time": float(drawn.planning_time),
        "wall_time": float(drawn.wall_time),
        "simulated_time": float(drawn.simulated_time),
        "draw_wall_time": float(drawn.draw_wall_time),
        "unreachable": list(drawn.unreachable),
        "shortfall": [float(v) for v in drawn.shortfall],
    }


def _none(value):
    return None if value is None or math.isnan(value) else float(value)


def drawing_error(drawing: Drawing) -> float:
    """Mean absolute width error (m) over every measured sample of every
    drawn path; NaN when none was measured."""
    errors = [
        np.abs(p.widths - p.path.reference.width)[np.isfinite(p.widths)]
        for p in drawing.paths
    ]
    found = np.concatenate(errors) if errors else np.zeros(0)
    return float(np.mean(found)) if found.size else math.nan


def summary_text(drawing: Drawing) -> str:
    """``summary.md``: the width error per path and over the drawing."""
    plan = drawing.plan
    error = drawing_error(drawing)
    loop = (
        f"corrected by the camera every {drawing.correct_every} path(s)"
        if drawing.correct_every
        else "open loop (no camera correction)"
    )
    lines = [
        f"# Drawing: {Path(plan.source).name}",
        "",
        f"{len(drawing.paths)} paths on the {drawing.source} station, "
        f"{plan.length * 1e3:.1f} mm pen-down, tip depth {loop}.",
        "",
        f"Width error over the drawing (mean absolute, every measured "
        f"sample): **{_um(error)} um**.",
        "",
        *_resharpening(drawing),
        *_closest(drawing),
        "| path | id | length (mm) | width asked (um) | width error (um) | "
        "found | d before (mm) | d after: predicted / estimated / world "
        "(mm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in drawing.paths:
        reference = p.path.reference
        asked = f"{reference.width.min() * 1e6:.0f}"
        if reference.width.max() > reference.width.min():
            asked += f"-{reference.width.max() * 1e6:.0f}"
        world = "-" if p.world is None else f"{p.world[1] * 1e3:.4f}"
        sharpened = (
            f" (re-sharpened: {', '.join(p.resharpened_because)})"
            if p.resharpened
            else ""
        )
        lines.append(
            f"| {p.order} | {p.path.id}{sharpened} | "
            f"{reference.length() * 1e3:.1f} | {asked} | "
            f"{_um(p.metric['mae_m'])} | {p.metric['samples_measured']}/"
            f"{p.metric['samples']} | {p.estimated[0] * 1e3:.4f} | "
            f"{p.predicted[1] * 1e3:.4f} / {p.estimated[1] * 1e3:.4f} / "
            f"{world} |"
        )
    lines.extend(_fills_section(drawing))
    return "\n".join(lines) + "\n"


def _fills_section(drawing: Drawing) -> list[str]:
    """summary.md's fills: passes against a round tip's, and the error."""
    if not drawing.plan.fills:
        return []
    lines = [
        "",
        "## Fills",
        "",
        "Each fill is hatched along the ellipse's major axis, each line "
        "asked the major width at the depth predicted along it; a round "
        "tip of the same wear (the same cone at gamma = 0, at the fill's "
        "first depth) needs the passes shown.",
        "",
        "| fill | lines | spacing (mm) | major width (mm) | round tip "
        "(mm) | round tip's lines | ratio | width error (um) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for fill in drawing.plan.fills:
        mine = [p for p in drawing.paths if p.path.hatch == fill.id]
        errors = [
            np.abs(p.widths - p.path.reference.width)[np.isfinite(p.widths)]
            for p in mine
        ]
        found = np.concatenate(errors) if errors else np.zeros(0)
        error = float(np.mean(found)) if found.size else math.nan
        drawn = f"{len(mine)}/{fill.lines}" if len(mine) < fill.lines else ""
        lines.append(
            f"| {fill.id} | {fill.lines} | {fill.spacing[0] * 1e3:.3f}-"
            f"{fill.spacing[1] * 1e3:.3f} | {fill.width * 1e3:.3f} | "
            f"{fill.round_width * 1e3:.3f} | {fill.round_lines} | "
            f"{fill.ratio:.2f}x | {_um(error)}"
            + (f" ({drawn} drawn)" if drawn else "")
            + " |"
        )
    return lines


def _resharpening(drawing: Drawing) -> list[str]:
    """The summary's sentence on re-sharpening, and a blank line; none
    when the drawing was never to be re-sharpened."""
    rules = []
    if drawing.resharpen_every:
        rules.append(f"every {drawing.resharpen_every} path(s)")
    if drawing.resharpen_error is not None:
        rules.append(
            "after a path whose width error over the samples the "
            f"correction trusts exceeded {drawing.resharpen_error * 1e6:.1f}"
            " um"
        )
    if not rules:
        return []
    before = [p.order for p in drawing.paths if p.resharpened]
    done = ", ".join(str(k) for k in before) if before else "none"
    return [
        f"Re-sharpened {' or '.join(rules)}: before paths {done}.",
        "",
    ]


def _closest(drawing: Drawing) -> list[str]:
    """The summary's sentence on the paths drawn as the closest stroke
    (out of the estimated tip's reach), and a blank line; none when
    every path was within reach."""
    out = [
        f"{p.order} ({p.path.id}: {shortfall_words(p.shortfall)})"
        for p in drawing.paths
        if p.unreachable
    ]
    if not out:
        return []
    return [
        "Out of reach of the tip as estimated, drawn as the closest "
        f"stroke: paths {', '.join(out)}.",
        "",
    ]


def _um(value: float) -> str:
    return "not measured" if math.isnan(value) else f"{value * 1e6:.1f}"


def widths_figure(drawing: Drawing):
    """The drawing in P (mm), each sample coloured by its width error
    (measured - asked, um); grey where the camera found no width."""
    figure = new_figure(figsize=(8, 6))
    axes = figure.add_subplot(1, 1, 1)
    errors = [(p.widths - p.path.reference.width) * 1e6 for p in drawing.paths]
    limit = error_limit(drawing)
    scatter = None
    for p, error in zip(drawing.paths, errors, strict=True):
        reference = p.path.reference
        x, y = reference.x * 1e3, reference.y * 1e3
        found = np.isfinite(error)
        axes.plot(x[~found], y[~found], ".", color="0.8", markersize=2)
        scatter = axes.scatter(
            x[found],
            y[found],
            c=error[found],
            s=4,
            cmap=COLOR_MAP,
            vmin=-limit,
            vmax=limit,
        )
    if scatter is not None:
        figure.colorbar(scatter, ax=axes, label="width error (um)")
    axes.set_aspect("equal")
    axes.set_xlabel("x in P (mm)")
    axes.set_ylabel("y in P (mm)")
    axes.set_title(
        f"{Path(drawing.plan.source).name}: width error, mean absolute "
        f"{_um(drawing_error(drawing))} um"
    )
    return figure
