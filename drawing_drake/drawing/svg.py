"""Read an SVG drawing into paths: dense polylines with their widths.

Frames and units. SVG's user units become CSS px (1/96 in) through the
root's ``viewBox`` and its ``width``/``height`` (px, mm, cm, in, pt, pc;
unitless is px); every element's ``transform`` (and its groups') is
applied. The paths come out in the drawing's frame D: metres, x right, y
**up**, origin at the drawing's lower-left corner (SVG's y points down,
so ``y_D = height - y_svg``). ``place`` puts D on the sheet (frame P).

What is read:

- ``line``, ``polyline``, ``polygon``, ``rect``, ``circle``, ``ellipse``
  and ``path`` (lines, quadratic and cubic Béziers, elliptical arcs),
  also inside groups and through ``use``. A ``path`` with several ``M``
  moves gives one drawing path per subpath (each a pen-down stroke).
- The reference width is the element's ``stroke-width``, in the same
  transformed units (scaled by sqrt|det| of its transform, as SVG
  renderers do; 1 user unit when not given, the SVG default).
- A width that varies along a path: ``data-widths="w0 w1 ... wn"``, in
  user units like a unitless ``stroke-width``, spaced evenly by arc
  length from the element's start (over all its subpaths, in order) to its
  end and interpolated linearly between; one value is a constant width.
  It replaces ``stroke-width`` for that element.
- ``fill`` (SVG's default is black, so a shape without ``fill="none"``
  has one) on an element's closed subpaths makes one ``SvgFill``: the
  region its rings enclose by ``fill-rule`` (``nonzero``, SVG's default,
  or ``evenodd``), hatched by ``hatch``. A ``line`` is never filled (as
  in SVG). A stroked, filled element gives both its outline paths and
  its fill.

Skipped, with a count: elements with no stroke (``stroke="none"`` or
none given; SVG's default) and no fill, the fill of an open subpath (SVG
would close it; here it is not hatched: close it with ``Z``), text and
images, and subpaths of zero length. Refused: a fill by a gradient or a
pattern (``url(...)``: one pencil lays one tone) and a fill-rule other
than SVG's two.
"""

import dataclasses as dc
import io
import math
import re
from collections import Counter
from pathlib import Path

import numpy as np

from drawing_drake.errors import InputError
from drawing_drake.files import read_input_bytes

#: One CSS px (m): 1/96 in.
PX = 0.0254 / 96
#: Spacing (m) of the dense polyline curves are sampled into before the
#: reference is sampled from it: a 1 mm radius loses 0.3 um to chords.
DENSE_SPACING = 5e-5
#: The most dense points a curve segment is sampled into.
MAX_SEGMENT_POINTS = 200_000
#: Subpaths shorter than this (m) are dots: skipped.
MIN_LENGTH = 1e-9

_TAGS = {
    "SimpleLine": "line",
    "Polyline": "polyline",
    "Polygon": "polygon",
    "Rect": "rect",
    "Circle": "circle",
    "Ellipse": "ellipse",
    "Path": "path",
}
WIDTHS_ATTRIBUTE = "data-widths"


@dc.dataclass(frozen=True)
class SvgPath:
    """One pen-down path of a drawing.

    Attributes:
      id: unique key: the element's ``id`` (``id:K`` for subpath K of a
        path with several), else ``<tag>K`` by document order.
      label: how messages name it, e.g. ``path 'outline'`` or
        ``element 3 (circle)``.
      element: the SVG element's tag.
      points: (M, 2) dense polyline (m), frame D or, once placed, P.
      widths: (M,) reference width at each point (m).
      closed: whether the path ends where it starts (``Z``, or a closed
        shape).
      fill: the element's fill colour as ``#rrggbb`` when closed and
        filled, else None.
    """

    id: str
    label: str
    element: str
    points: np.ndarray
    widths: np.ndarray
    closed: bool
    fill: str | None

    def length(self) -> float:
        """Polyline length (m)."""
        return float(np.sum(np.hypot(*np.diff(self.points, axis=0).T)))


@dc.dataclass(frozen=True)
class SvgFill:
    """One filled region of a drawing: an element's closed subpaths.

    Attributes:
      id: the element's ``id``, else ``<tag>K`` by document order (as its
        outline's, without ``:K``).
      label: how messages name it, e.g. ``path 'shade'``.
      element: the SVG element's tag.
      rings: the closed subpaths, each an (M, 2) polyline (m), its last
        point its first, frame D or, once placed, P.
      rule: SVG's ``fill-rule``: ``nonzero`` or ``evenodd``.
      color: the fill colour, ``#rrggbb``.
      after_paths: how many of the drawing's paths come before it in
        document order (SVG paints a fill before its own outline).
    """

    id: str
    label: str
    element: str
    rings: list[np.ndarray]
    rule: str
    color: str
    after_paths: int

    @property
    def points(self) -> np.ndarray:
        """Every ring's points, (M, 2) (m)."""
        return np.vstack(self.rings)


@dc.dataclass(frozen=True)
class SvgDrawing:
    """An SVG's paths and fills, in frame D.

    Attributes:
      source: the file's name, for messages.
      size: the drawing's physical [width, height] (m).
      paths: in document order.
      skipped: why elements or subpaths were left out, with how many.
      fills: the filled regions, in document order.
    """

    source: str
    size: tuple[float, float]
    paths: list[SvgPath]
    skipped: dict[str, int]
    fills: list[SvgFill] = dc.field(default_factory=list)


def read_svg(path) -> SvgDrawing:
    """Read the SVG file ``path``; see the module's docstring.

    Raises:
      InputError: a file that cannot be read, is not SVG, has no physical
        size, holds a bad ``data-widths``, or holds nothing to draw.
    """
    import svgelements

    path = Path(path)
    data = read_input_bytes(path, InputError, "SVG drawing")
    try:
        svg = svgelements.SVG.parse(io.BytesIO(data), reify=False, ppi=96.0)
        elements = list(svg.elements())
        size_px = (float(svg.width), float(svg.height))
    except Exception as error:  # svgelements raises many kinds.
        reason = str(error).splitlines()[0] if str(error) else ""
        raise InputError(
            f"{path}: is not an SVG drawing that can be read "
            f"({type(error).__name__}{': ' + reason if reason else ''}); "
            "give an SVG file (<svg ...> root)."
        ) from None
    _check_size(path, svg)
    height = size_px[1] * PX
    paths: list[SvgPath] = []
    fills: list[SvgFill] = []
    skipped: Counter = Counter()
    count = Counter()
    for element in elements:
        name = type(element).__name__
        if isinstance(element, (svgelements.Text, svgelements.SVGImage)):
            skipped["text or image (not drawn; convert text to paths)"] += 1
            continue
        if name not in _TAGS:
            continue
        tag = _TAGS[name]
        count[tag] += 1
        stroked = _has_paint(element.stroke)
        filled = tag != "line" and _has_paint(element.fill)
        if not (stroked or filled):
            skipped["no stroke and no fill"] += 1
            continue
        index = sum(count.values())
        base, label = _names(element, tag, index)
        subpaths = _kept_subpaths(element, skipped)
        if filled:
            found = _fill(element, tag, base, label, subpaths, height, path)
            if found is not None:
                fills.append(dc.replace(found, after_paths=len(paths)))
            open_subpaths = sum(not closed for _, closed in subpaths)
            if open_subpaths:
                why = "fills of open subpaths (not hatched; close them: Z)"
                skipped[why] += open_subpaths
        if stroked:
            paths.extend(
                _element_paths(
                    element, tag, base, label, subpaths, height, path
                )
            )
    if not paths and not fills:
        what = ", ".join(f"{n} {why}" for why, n in sorted(skipped.items()))
        raise InputError(
            f"{path}: the drawing is empty: no stroked path or filled shape "
            "to draw"
            + (f" ({what})" if what else "")
            + '; give lines, paths or shapes a stroke (stroke="black") or '
            "close a filled one."
        )
    return SvgDrawing(
        source=str(path),
        size=(size_px[0] * PX, height),
        paths=paths,
        skipped=dict(skipped),
        fills=fills,
    )


def _check_size(path, svg) -> None:
    """Refuse an SVG whose physical size is unknown."""
    width = svg.values.get("width")
    height = svg.values.get("height")
    absolute = all(
        v is not None and not str(v).strip().endswith("%")
        for v in (width, height)
    )
    if not absolute and svg.viewbox is None:
        raise InputError(
            f"{path}: the <svg> root has no width/height and no viewBox, so "
            "the drawing's size on paper is unknown; give it width and "
            'height in physical units (width="150mm" height="100mm").'
        )


def _has_paint(color) -> bool:
    return color is not None and color.value is not None and color.alpha > 0


def _names(element, tag, index) -> tuple[str, str]:
    """(id base, label) of an element: its ``id``, else ``<tag>K``."""
    element_id = element.values.get("id") or element.id
    base = str(element_id) if element_id else f"{tag}{index}"
    label = (
        f"{tag} '{element_id}'"
        if element_id
        else f"element {index} ({tag}, in document order)"
    )
    return base, label


def _kept_subpaths(element, skipped):
    """(points in px, closed) per subpath, dots counted and left out."""
    import svgelements

    kept = []
    for points, closed in _subpaths(svgelements.Path(element), svgelements):
        if len(points) < 2 or _length(points) < MIN_LENGTH:
            skipped["zero-length subpaths (dots)"] += 1
            continue
        kept.append((points, closed))
    return kept


def _to_drawing_frame(points, height) -> np.ndarray:
    """px points (SVG, y down) in frame D (m, y up)."""
    return np.column_stack([points[:, 0] * PX, height - points[:, 1] * PX])


def _fill(element, tag, base, label, subpaths, height, source):
    """The element's filled region (its closed subpaths), or None."""
    text = str(element.values.get("fill", "")).strip()
    if text.startswith("url("):
        raise InputError(
            f"{source}: {label}: fill={text!r} is a gradient or a pattern; "
            'a pencil hatch lays one tone: give a colour (fill="gray") or '
            'fill="none".'
        )
    rule = str(element.values.get("fill-rule") or "nonzero").strip().lower()
    if rule not in ("nonzero", "evenodd"):
        raise InputError(
            f"{source}: {label}: fill-rule={rule!r}; valid are nonzero (the "
            "default) and evenodd."
        )
    rings = [
        _to_drawing_frame(points, height)
        for points, closed in subpaths
        if closed
    ]
    if not rings:
        return None
    for ring in rings:
        ring[-1] = ring[0]
    return SvgFill(
        id=base,
        label=label,
        element=tag,
        rings=rings,
        rule=rule,
        color="#{:02x}{:02x}{:02x}".format(*_rgb(element.fill)),
        after_paths=0,
    )


def _element_paths(element, tag, base, label, subpaths, height, source):
    """The element's subpaths as stroked SvgPaths in frame D."""
    if not subpaths:
        return []
    kept = subpaths
    lengths = [_length(p) for p, _ in kept]
    widths = _element_widths(element, label, source, sum(lengths))
    fill = None
    if tag != "line" and _has_paint(element.fill):
        fill = "#{:02x}{:02x}{:02x}".format(*_rgb(element.fill))
    found = []
    start = 0.0
    for k, (points, closed) in enumerate(kept, start=1):
        arc = start + _arc(points)
        start = arc[-1]
        several = len(kept) > 1
        found.append(
            SvgPath(
                id=f"{base}:{k}" if several else base,
                label=f"{label}, subpath {k}" if several else label,
                element=tag,
                points=_to_drawing_frame(points, height),
                widths=widths(arc),
                closed=closed,
                fill=fill if closed else None,
            )
        )
    return found


def _rgb(color):
    return color.red, color.green, color.blue


def _subpaths(path, svgelements):
    """(points in px, closed) per subpath of a svgelements Path."""
    result = []
    points: list = []
    closed = False

    def finish():
        if points:
            result.append((np.array(points, dtype=float), closed))

    for segment in path.segments(transformed=True):
        if isinstance(segment, svgelements.Move):
            finish()
            points, closed = [_xy(segment.end)], False
            continue
        if not points:
            points = [_xy(segment.start)]
        if isinstance(segment, svgelements.Close):
            if _xy(segment.end) != points[-1]:
                points.append(_xy(segment.end))
            closed = True
        elif isinstance(segment, svgelements.Line):
            points.append(_xy(segment.end))
        else:
            length = float(segment.length()) * PX
            n = int(min(MAX_SEGMENT_POINTS, max(8, length / DENSE_SPACING)))
            dense = np.asarray(segment.npoint(np.linspace(0, 1, n + 1)))
            points.extend(tuple(map(float, p)) for p in dense[1:])
    finish()
    for k, (points, closed) in enumerate(result):
        if not closed and len(points) > 2:
            gap = np.hypot(*(points[-1] - points[0])) * PX
            result[k] = (points, bool(gap < 1e-9))
    return result


def _xy(point):
    return (float(point[0]), float(point[1]))


def _length(points) -> float:
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T))) * PX


def _arc(points) -> np.ndarray:
    """Arc length (m) at each point of a px polyline, from 0."""
    steps = np.hypot(*np.diff(points, axis=0).T) * PX
    return np.concatenate([[0.0], np.cumsum(steps)])


def _element_widths(element, label, source, total):
    """A function from the element's arc length (m) to its width (m)."""
    text = element.values.get(WIDTHS_ATTRIBUTE)
    if text is None:
        width = float(element.implicit_stroke_width) * PX
        if not (math.isfinite(width) and width > 0):
            raise InputError(
                f"{source}: {label}: stroke-width = "
                f"{element.values.get('stroke-width')!r} gives a width of "
                f"{width!r} m; widths must be > 0."
            )
        return lambda s: np.full(len(s), width)
    try:
        values = [float(v) for v in re.split(r"[\s,]+", text.strip()) if v]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise InputError(
            f"{source}: {label}: {WIDTHS_ATTRIBUTE}={text!r}; give one or "
            "more widths > 0 in user units, separated by spaces or commas "
            '(data-widths="0.5 1.0 0.5").'
        )
    scale = math.sqrt(abs(float(element.transform.determinant))) * PX
    widths = np.asarray(values) * scale
    if len(widths) == 1:
        return lambda s: np.full(len(s), widths[0])
    stations = np.linspace(0.0, total, len(widths))
    return lambda s: np.interp(s, stations, widths)
