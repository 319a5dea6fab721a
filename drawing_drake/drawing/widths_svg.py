"""``widths.svg``: the drawn drawing coloured by width error, as SVG.

The sheet at its size in mm (x right, y up in P, so ``y_svg = height -
y``), one ``<g class="path">`` per drawn path in drawing order, each
sample's stretch of the path (to the next sample) drawn at the width
asked there and coloured by its width error, measured less asked: the
colour scale of ``widths.png`` (matplotlib's ``coolwarm`` from -L to +L
um, L the largest error over the drawing, at least 1 um), in
``LEVELS`` steps; grey where the camera found no width. A legend under
the sheet shows the scale. Lengths in mm in the file.
"""

import math
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from drawing_drake.drawing.draw import Drawing

#: Colour steps over the scale.
LEVELS = 64
#: Where no width was found.
NOT_FOUND = "#cccccc"
#: The colour map, shared with ``widths.png``.
COLOR_MAP = "coolwarm"
#: Height (mm) of the legend band under the sheet.
LEGEND = 22.0


def error_limit(drawing: Drawing) -> float:
    """L (um): the largest absolute width error over the drawing's
    measured samples, at least 1 um; the colour scale is [-L, L]."""
    errors = [(p.widths - p.path.reference.width) * 1e6 for p in drawing.paths]
    finite = np.concatenate([e[np.isfinite(e)] for e in errors] or [[0.0]])
    largest = float(np.max(np.abs(finite))) if finite.size else 0.0
    return max(largest, 1.0)


def colors(errors_um, limit: float) -> list[str]:
    """``#rrggbb`` per error (um) on the scale [-limit, limit]; grey for
    NaN."""
    import matplotlib

    color_map = matplotlib.colormaps[COLOR_MAP]
    found = []
    for error in np.asarray(errors_um, dtype=float):
        if not math.isfinite(error):
            found.append(NOT_FOUND)
            continue
        level = round((error + limit) / (2 * limit) * (LEVELS - 1))
        level = min(max(level, 0), LEVELS - 1)
        found.append(_hex(color_map(level / (LEVELS - 1))))
    return found


def _hex(rgba) -> str:
    return "#" + "".join(f"{round(255 * c):02x}" for c in rgba[:3])


def widths_svg(drawing: Drawing, mean_error: float) -> str:
    """The SVG document (text); ``mean_error`` (m) goes in its title."""
    width, height = (v * 1e3 for v in drawing.plan.sheet)
    limit = error_limit(drawing)
    shown = (
        "not measured"
        if math.isnan(mean_error)
        else f"{mean_error * 1e6:.1f} um"
    )
    title = (
        f"{Path(drawing.plan.source).name}: width error, mean absolute {shown}"
    )
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:g}mm" '
        f'height="{height + LEGEND:g}mm" '
        f'viewBox="0 0 {width:g} {height + LEGEND:g}">',
        f"<title>{escape(title)}</title>",
        f'<rect x="0" y="0" width="{width:g}" height="{height:g}" '
        'fill="white" stroke="#999999" stroke-width="0.2"/>',
    ]
    for p in drawing.paths:
        lines.extend(_path_group(p, limit, height))
    lines.extend(_legend(limit, width, height, title))
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def _path_group(p, limit, height) -> list[str]:
    """One drawn path: a group of polylines, one per run of samples of
    one colour."""
    reference = p.path.reference
    error = (p.widths - reference.width) * 1e6
    x, y = reference.x * 1e3, height - reference.y * 1e3
    paint = colors(error, limit)
    mae = p.metric["mae_m"]
    mean = "nan" if mae is None or math.isnan(mae) else f"{mae:.6g}"
    label = f"{p.path.id}: mean absolute width error " + (
        "not measured" if mean == "nan" else f"{mae * 1e6:.1f} um"
    )
    group = [
        f'<g class="path" id={quoteattr(f"path{p.order:03d}")} '
        f'data-id={quoteattr(p.path.id)} data-order="{p.order}" '
        f'data-width-error="{mean}" fill="none" stroke-linecap="round">',
        f"<title>{escape(label)}</title>",
    ]
    start = 0
    count = len(reference)
    for k in range(1, count + 1):
        if k < count - 1 and paint[k] == paint[start]:
            continue
        end = min(k, count - 1)
        points = " ".join(
            f"{x[i]:.3f},{y[i]:.3f}" for i in range(start, end + 1)
        )
        stroke = float(np.mean(reference.width[start : end + 1])) * 1e3
        group.append(
            f'<polyline points="{points}" stroke="{paint[start]}" '
            f'stroke-width="{stroke:.4g}"/>'
        )
        start = end
        if end == count - 1:
            break
    group.append("</g>")
    return group


def _legend(limit, width, height, title) -> list[str]:
    """The colour bar from -L to +L um, its labels, the grey swatch."""
    top = height + 6.0
    left, bar = 10.0, min(100.0, width - 60.0)
    stops = [
        f'<stop offset="{k / (LEVELS - 1):.4f}" stop-color="{c}"/>'
        for k, c in enumerate(colors(np.linspace(-limit, limit, LEVELS), limit))
    ]
    text = 'font-family="sans-serif" font-size="3"'
    return [
        '<g class="legend">',
        '<defs><linearGradient id="width-error-scale">',
        *stops,
        "</linearGradient></defs>",
        f'<text x="{left}" y="{top - 1.5:g}" {text}>{escape(title)} '
        "(measured - asked, um)</text>",
        f'<rect x="{left}" y="{top:g}" width="{bar:g}" height="5" '
        'fill="url(#width-error-scale)" stroke="#999999" '
        'stroke-width="0.2"/>',
        f'<text x="{left}" y="{top + 9:g}" {text}>{-limit:.0f}</text>',
        f'<text x="{left + bar / 2:g}" y="{top + 9:g}" {text} '
        'text-anchor="middle">0</text>',
        f'<text x="{left + bar:g}" y="{top + 9:g}" {text} '
        f'text-anchor="end">+{limit:.0f} um</text>',
        f'<rect x="{left + bar + 8:g}" y="{top:g}" width="5" height="5" '
        f'fill="{NOT_FOUND}"/>',
        f'<text x="{left + bar + 15:g}" y="{top + 4:g}" {text}>no width '
        "found</text>",
        "</g>",
    ]
