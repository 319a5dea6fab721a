"""The drawing plan's directory: ``drawing.yaml`` and ``paths/``.

docs/design.md ("drawing.yaml") gives the format. Lengths in m, frame P;
times in s; widths and depths in m.
"""

import re
from pathlib import Path

import yaml

from drawing_drake.drawing.fill import FillPlan
from drawing_drake.drawing.plan import DrawingPlan
from drawing_drake.files import AtomicDirectory, atomic_write_text
from drawing_drake.stroke import write_reference

KIND = "drawing plan"
FORMAT = "drawing-drake-drawing-plan/1"
PLAN_FILE = "drawing.yaml"
PATHS = "paths"


def path_names(plan: DrawingPlan) -> list[str]:
    """``NNN_<id>`` per path, in drawing order (NNN from 001; the id's
    characters other than letters, digits, ``-``, ``_`` and ``.`` become
    ``_``)."""
    digits = max(3, len(str(len(plan.paths))))
    return [
        f"{k:0{digits}d}_{re.sub(r'[^A-Za-z0-9_.-]', '_', p.id)}"
        for k, p in enumerate(plan.paths, start=1)
    ]


def path_file_names(plan: DrawingPlan) -> list[str]:
    """``NNN_<id>.csv`` per path, in drawing order (``path_names``)."""
    return [f"{name}.csv" for name in path_names(plan)]


def plan_document(plan: DrawingPlan, scenario_name: str | None) -> dict:
    """``drawing.yaml``'s content."""
    names = path_file_names(plan)
    paths = []
    for k, (path, name) in enumerate(zip(plan.paths, names, strict=True), 1):
        reference = path.reference
        paths.append(
            {
                "order": k,
                "id": path.id,
                "label": path.label,
                "element": path.element,
                "file": f"{PATHS}/{name}",
                "closed": path.closed,
                "reversed": path.reversed,
                "start": _point(reference.positions()[0]),
                "end": _point(reference.positions()[-1]),
                "length": float(reference.length()),
                "samples": len(reference),
                "width": [
                    float(reference.width.min()),
                    float(reference.width.max()),
                ],
                "drawable_width": [float(v) for v in path.drawable],
                "tip_depth": [float(v) for v in path.depth],
                "pen_up_before": float(path.pen_up_before),
                "fill": path.fill,
                "hatch": path.hatch,
                "fast_turn": float(path.fast_turn),
            }
        )
    where = plan.placement
    return {
        "format": FORMAT,
        "source": Path(plan.source).name,
        "scenario": scenario_name,
        "placement": {
            "how": where.how,
            "scale": float(where.scale),
            "offset": [float(v) for v in where.offset],
        },
        "sheet": [float(v) for v in plan.sheet],
        "speed": float(plan.speed),
        "dt": float(plan.dt),
        "force": float(plan.force),
        "skipped": dict(sorted(plan.skipped.items())),
        "fills": [fill_entry(f) for f in plan.fills],
        "paths": paths,
        "totals": {
            "paths": len(plan.paths),
            "length": float(plan.length),
            "pen_up": float(plan.pen_up),
            "pen_up_svg_order": float(plan.pen_up_svg_order),
            "drawing_time": float(plan.drawing_time),
            "hatch_lines": sum(f.lines for f in plan.fills),
            "tip_depth": [
                float(plan.paths[0].depth[0]),
                float(plan.paths[-1].depth[1]),
            ],
        },
    }


def fill_entry(fill: FillPlan) -> dict:
    """One fill's entry in ``drawing.yaml``'s ``fills``."""
    return {
        "id": fill.id,
        "label": fill.label,
        "element": fill.element,
        "color": fill.color,
        "rule": fill.rule,
        "angle": float(fill.angle),
        "overlap": float(fill.overlap),
        "lines": fill.lines,
        "orders": [int(v) for v in fill.orders],
        "scanlines": fill.scanlines,
        "spacing": [float(v) for v in fill.spacing],
        "width": float(fill.width),
        "length": float(fill.length),
        "pen_up": float(fill.pen_up),
        "tip_depth": [float(v) for v in fill.depth],
        "dropped": fill.dropped,
        "round_tip": {
            "width": float(fill.round_width),
            "lines": fill.round_lines,
            "length": float(fill.round_length),
        },
        "ratio": float(fill.ratio),
    }


def _point(p) -> list[float]:
    return [float(p[0]), float(p[1])]


def write_drawing_plan(
    plan: DrawingPlan, directory, scenario_name: str | None = None
) -> Path:
    """Write ``plan`` to ``directory`` atomically (kind ``drawing plan``)."""
    document = plan_document(plan, scenario_name)
    with AtomicDirectory(directory, KIND) as staging:
        (staging / PATHS).mkdir()
        for path, entry in zip(plan.paths, document["paths"], strict=True):
            write_reference(path.reference, staging / entry["file"])
        atomic_write_text(
            staging / PLAN_FILE,
            yaml.safe_dump(document, sort_keys=False, allow_unicode=True),
        )
    return Path(directory)
