"""Put a drawing on the sheet, and sample its paths into reference strokes.

The drawing's frame D (``svg``: m, x right, y up, origin at its lower-left
corner) goes onto the paper frame P (origin at the sheet's lower-left
corner, x along its lower edge, y along its left edge) in one of three
ways:

- at its physical size with D's origin at P's origin (the default);
- at its physical size, shifted by ``offset`` (m, in P);
- ``fit``: scaled uniformly and centred so that its paths' extent fills
  the sheet less ``margin`` (m) on every side. Widths are **not** scaled:
  a stroke-width is the pencil's line on paper, whatever the size of the
  drawing.

Each path is then sampled at one point per step of ``dt`` at the drawing
speed: sample k lies at arc length ``k L / n``, with n the whole number of
steps nearest ``L / (speed dt)``, so that the stroke starts and ends at the
path's ends (a closed path closes) and moves at the speed to within half
a step over the path.
"""

import dataclasses as dc
import math

import numpy as np

from drawing_drake.drawing.svg import SvgDrawing, SvgFill, SvgPath
from drawing_drake.errors import InputError
from drawing_drake.stroke import ReferenceStroke


@dc.dataclass(frozen=True)
class Placement:
    """How D goes onto P: ``p_P = scale p_D + offset`` (m).

    Attributes:
      scale: the uniform scale of positions (widths keep theirs).
      offset: [x, y] (m) in P of D's origin.
      how: ``physical``, ``offset`` or ``fit`` with the margin, in words.
    """

    scale: float
    offset: tuple[float, float]
    how: str


def extent(paths) -> tuple[np.ndarray, np.ndarray]:
    """The (lower-left, upper-right) corners (m) of the points of
    ``paths`` (anything with ``points``: paths, fills)."""
    points = np.vstack([p.points for p in paths])
    return points.min(axis=0), points.max(axis=0)


def placement(
    drawing: SvgDrawing,
    sheet,
    *,
    offset=None,
    fit: float | None = None,
) -> Placement:
    """The placement of ``drawing`` on a ``sheet`` [along x, along y] (m).

    At most one of ``offset`` ([x, y], m) and ``fit`` (a margin, m) is
    given; neither is the physical size at P's origin.

    Raises:
      InputError: both given, or a margin that leaves no room.
    """
    if offset is not None and fit is not None:
        raise InputError(
            "--offset and --fit: give one of them (--fit centres the "
            "drawing itself)."
        )
    if fit is None:
        if offset is None:
            return Placement(1.0, (0.0, 0.0), "physical size at P's origin")
        x, y = (float(v) for v in offset)
        return Placement(1.0, (x, y), f"physical size, offset ({x:g}, {y:g}) m")
    width, height = (float(v) for v in sheet)
    room = np.array([width - 2 * fit, height - 2 * fit])
    if not (math.isfinite(fit) and fit >= 0 and np.all(room > 0)):
        raise InputError(
            f"--fit {fit!r} m: the margin must be >= 0 and leave room on the "
            f"{width:g} x {height:g} m sheet (paper.size): at most "
            f"{min(width, height) / 2:g} m."
        )
    low, high = extent([*drawing.paths, *drawing.fills])
    span = high - low
    scales = [room[i] / span[i] for i in range(2) if span[i] > 1e-12]
    scale = min(scales) if scales else 1.0
    centre = np.array([width, height]) / 2
    shift = centre - scale * (low + high) / 2
    return Placement(
        scale,
        (float(shift[0]), float(shift[1])),
        f"fit to the sheet less a {fit:g} m margin, scale {scale:.6g}",
    )


def place(path: SvgPath, where: Placement) -> SvgPath:
    """``path`` in P; its widths unchanged."""
    points = where.scale * path.points + np.asarray(where.offset)
    return dc.replace(path, points=points)


def place_fill(fill: SvgFill, where: Placement) -> SvgFill:
    """``fill``'s region in P."""
    offset = np.asarray(where.offset)
    rings = [where.scale * ring + offset for ring in fill.rings]
    return dc.replace(fill, rings=rings)


def sample(path: SvgPath, speed: float, dt: float) -> ReferenceStroke:
    """The reference stroke along ``path`` (see the module's docstring).

    Raises:
      InputError: a path shorter than one step.
    """
    points = path.points
    arc = np.concatenate(
        [[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))]
    )
    length = float(arc[-1])
    step = speed * dt
    steps = round(length / step)
    if steps < 1:
        raise InputError(
            f"{path.label}: {length * 1e3:.4g} mm long, shorter than one "
            f"sample step ({step * 1e3:.4g} mm at {speed * 1e3:g} mm/s and "
            f"dt {dt * 1e3:g} ms); lower --speed or remove the dot."
        )
    s = np.linspace(0.0, length, steps + 1)
    return ReferenceStroke(
        t=np.arange(steps + 1) * dt,
        x=np.interp(s, arc, points[:, 0]),
        y=np.interp(s, arc, points[:, 1]),
        width=np.interp(s, arc, path.widths),
    )
