"""Hatching a filled region: parallel strokes at the wearing tip's width.

Pure geometry and the tip's wear along the hatch; no planner, no robot.
Lengths in m, angles in rad, in the paper frame P.

The hatch frame H is P turned by ``angle``: u along the hatch lines, v
across them (``u = x cos a + y sin a``, ``v = -x sin a + y cos a``). The
region is a set of closed rings (polylines), filled by SVG's
``fill-rule``: ``nonzero`` (a point is inside when the rings wind round it
a non-zero number of times, counting direction) or ``evenodd`` (an odd
number of crossings); holes and self-intersections follow from either.

Scanlines (constant v) cross the region in intervals; each interval is a
hatch line, its centre line clipped to the region. The scanlines are
placed from the region's low edge (least v) upwards:

- the first at half a spacing above the low edge; each next one a spacing
  ``s_j = (1 - overlap) w(d_j)`` above it, w the tip's width at depth d
  (the ellipse's major axis, for the pencil drawn across it) and d_j a
  depth no line on scanline j or j + 1 is drawn below (below);
- the last where half a spacing reaches the high edge, moved down to half
  its spacing below the high edge (or half-way from the line before to
  the edge, if nearer): so both edges are within half a spacing of a line.
  A region no higher than one spacing gets one line across its middle.
  With no wear (w constant) a region h high gets ``ceil(h / s)``
  scanlines.

Drawing order (boustrophedon cells): consecutive scanlines' intervals that
overlap one to one (in u) form a cell; where the region splits or merges
(round a hole, at a fork) new cells start, those started on one scanline
a group. Groups are drawn in the order they start; in a group, the cell
with a first-line end nearest the pen next; each cell whole, line by
line from its first scanline, each line from the end nearer the pen, so
a cell's lines alternate direction. The pen-up travel is then the short
hop from line to line, and one move per cell.

The tip wears as it draws, ``d += wear_per_length L`` (the planning
model's ``K_d F``, per m of line), so later lines are wider and may lie
further apart. In the order above, every line on scanlines j and j + 1 is
drawn after the groups that ended before the earliest group still on
scanline j, and after its own cell's lines before j: that depth
(``_Walk.bound``, the least over that group's cells) bounds them all, so
spacing by its width leaves no gap (with the model's widths), and the
spacing follows the wear from what is known when scanline j is placed.

Intervals shorter than ``min_length`` (a chord at a sharp tip of the
region, shorter than one sample step) are dropped and counted.
"""

import dataclasses as dc
import math

import numpy as np

from drawing_drake.errors import InputError

#: Default overlap of neighbouring hatch lines, as a fraction of the
#: width: the spacing is (1 - overlap) widths. Two neighbours narrower
#: than planned by more than this fraction leave a gap; the camera-
#: corrected drawing's widths are within 3-7 % (docs/performance.md), so
#: 10 % covers them for 11 % more lines than touching bands.
DEFAULT_OVERLAP = 0.1
#: The overlap's valid range.
OVERLAP_RANGE = (0.0, 0.9)
#: A fill with more scanlines than this is refused.
MAX_SCANLINES = 20_000
FILL_RULES = ("nonzero", "evenodd")


@dc.dataclass(frozen=True)
class Hatch:
    """A region's hatch, in drawing order.

    Attributes:
      angle: the lines' direction from P's +x axis (rad).
      lines: (start, end) per line, each a (2,) point in P (m), in
        drawing order and drawing direction.
      cells: the cell (0, 1, ... in drawing order) of each line.
      spacings: the spacing (m) from each scanline to the next, in v order.
      scanlines: how many scanlines cross the region.
      dropped: intervals shorter than ``min_length`` left out.
      depth_after: the tip depth (m) after the hatch, by the wear.
    """

    angle: float
    lines: list[tuple[np.ndarray, np.ndarray]]
    cells: list[int]
    spacings: np.ndarray
    scanlines: int
    dropped: int
    depth_after: float

    @property
    def length(self) -> float:
        """Pen-down length (m) of all the lines."""
        return float(sum(np.hypot(*(b - a)) for a, b in self.lines))

    def pen_up(self) -> float:
        """Pen-up travel (m) from each line's end to the next one's start."""
        return float(
            sum(
                np.hypot(*(after[0] - before[1]))
                for before, after in zip(
                    self.lines, self.lines[1:], strict=False
                )
            )
        )


def check_overlap(overlap, option: str = "--hatch-overlap") -> float:
    """``overlap`` as a float in ``OVERLAP_RANGE``, else InputError."""
    low, high = OVERLAP_RANGE
    if not (isinstance(overlap, (int, float)) and low <= overlap <= high):
        raise InputError(
            f"{option} {overlap!r}: the hatch lines' overlap must be a "
            f"fraction of the width in [{low:g}, {high:g}] (default "
            f"{DEFAULT_OVERLAP:g})."
        )
    return float(overlap)


def to_hatch_frame(points, angle):
    """(u, v) arrays of (..., 2) P points in the hatch frame at ``angle``."""
    points = np.asarray(points, dtype=float)
    c, s = math.cos(angle), math.sin(angle)
    x, y = points[..., 0], points[..., 1]
    return x * c + y * s, -x * s + y * c


def from_hatch_frame(u, v, angle) -> np.ndarray:
    """(..., 2) points in P from hatch-frame coordinates."""
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([u * c - v * s, u * s + v * c], axis=-1)


def _edges(rings, angle):
    """(u0, v0, u1, v1) of every ring's edges, closing each ring."""
    parts = []
    for ring in rings:
        ring = np.asarray(ring, dtype=float)
        if np.allclose(ring[0], ring[-1]):
            ring = ring[:-1]
        u, v = to_hatch_frame(ring, angle)
        parts.append(np.column_stack([u, v, np.roll(u, -1), np.roll(v, -1)]))
    return np.vstack(parts)


def intervals(edges, v: float, rule: str) -> list[tuple[float, float]]:
    """The [u0, u1] intervals (m) where the scanline at ``v`` is inside the
    region of ``edges`` (``_edges``) by ``rule``, sorted by u."""
    u0, v0, u1, v1 = edges.T
    up = (v0 <= v) & (v < v1)
    down = (v1 <= v) & (v < v0)
    hit = up | down
    t = (v - v0[hit]) / (v1[hit] - v0[hit])
    u = u0[hit] + t * (u1[hit] - u0[hit])
    winding = np.where(up[hit], 1, -1)
    order = np.argsort(u, kind="stable")
    u, winding = u[order], winding[order]
    if rule == "evenodd":
        inside = np.arange(len(u)) % 2 == 0
    else:
        inside = np.cumsum(winding) != 0
    found: list[tuple[float, float]] = []
    for k in np.flatnonzero(inside[:-1]):
        a, b = float(u[k]), float(u[k + 1])
        if b <= a:
            continue
        if found and found[-1][1] == a:
            found[-1] = (found[-1][0], b)
        else:
            found.append((a, b))
    return found


def passes_at(rings, angle: float, spacing: float) -> int:
    """Scanlines (``ceil(h / spacing)``, h the region's extent across the
    lines) at a constant ``spacing`` (m)."""
    _, v = to_hatch_frame(np.vstack(rings), angle)
    height = float(np.max(v) - np.min(v))
    return max(1, math.ceil(height / spacing - 1e-9))


def fewest_passes_angle(rings, spacing: float) -> float:
    """The lines' direction (rad, in (-pi/2, pi/2]) that crosses the
    region in the fewest scanlines at ``spacing`` (m): along one of its
    convex hull's edges (the narrowest extent is across one), or along
    P's x axis; ties go to the direction nearest x."""
    hull = _convex_hull(np.vstack(rings))
    candidates = [0.0]
    if len(hull) >= 2:
        steps = np.roll(hull, -1, axis=0) - hull
        angles = np.arctan2(steps[:, 1], steps[:, 0])
        candidates.extend(float(half_turn(a)) for a in angles)
    best = None
    for angle in candidates:
        key = (passes_at([hull], angle, spacing), abs(angle))
        if best is None or key < best[0]:
            best = (key, angle)
    return best[1]


def half_turn(angle) -> float:
    """``angle`` (rad) modulo a half turn, in (-pi/2, pi/2]."""
    wrapped = (angle + math.pi / 2) % math.pi - math.pi / 2
    return float(math.pi / 2 if wrapped == -math.pi / 2 else wrapped)


def _convex_hull(points) -> np.ndarray:
    """The convex hull's vertices (counter-clockwise), monotone chain."""
    points = np.unique(np.asarray(points, dtype=float), axis=0)
    if len(points) < 3:
        return points

    def chain(sequence):
        kept: list = []
        for p in sequence:
            while len(kept) >= 2:
                a, b = kept[-2], kept[-1]
                cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (
                    p[0] - a[0]
                )
                if cross > 0:
                    break
                kept.pop()
            kept.append(p)
        return kept

    lower = chain(points)
    upper = chain(points[::-1])
    return np.array(lower[:-1] + upper[:-1])


def hatch_region(
    rings,
    rule: str,
    *,
    angle: float,
    depth: float,
    width_of_depth,
    wear_per_length: float,
    overlap: float = DEFAULT_OVERLAP,
    min_length: float = 0.0,
    floor_depth: float | None = None,
    entry=None,
    label: str = "the fill",
) -> Hatch:
    """Hatch the region of ``rings`` (closed (M, 2) polylines in P, m) by
    ``rule``; see the module's docstring.

    Args:
      angle: the lines' direction from P's +x axis (rad); ``angle + pi``
        sweeps the same lines from the other side.
      depth: the tip depth (m) before the first line.
      width_of_depth: the tip's width (m) across a line at a depth (m).
      wear_per_length: depth (m) the tip wears per m of line (K_d F).
      overlap: neighbouring lines' overlap, a fraction of the width.
      min_length: shorter intervals are dropped (m).
      floor_depth: when given, no spacing is set from a depth above it
        (a pencil that may be re-sharpened part-way: its sharpened depth).
      entry: the pen's position (2,) before the hatch, or None.
      label: names the fill in errors.

    Raises:
      InputError: a tip with no width, a bad fill rule, or a region that
        needs more than ``MAX_SCANLINES`` scanlines.
    """
    if rule not in FILL_RULES:
        raise InputError(
            f"{label}: fill-rule = {rule!r}; valid are {', '.join(FILL_RULES)}."
        )
    edges = _edges(rings, angle)
    v_low = float(np.min(edges[:, 1]))
    v_high = float(np.max(edges[:, 1]))
    walk = _Walk(depth, wear_per_length)

    def spacing(present) -> float:
        d = walk.bound(present)
        if floor_depth is not None:
            d = min(d, floor_depth)
        width = float(width_of_depth(d))
        if not (math.isfinite(width) and width > 0):
            raise InputError(
                f"{label}: the tip draws a width of {width!r} m at depth "
                f"{d!r} m, so it cannot be hatched; sharpen it to a depth "
                "> 0 (tool.d0)."
            )
        return (1.0 - overlap) * width

    first = spacing([])
    v = v_low + first / 2
    if v_high - v_low <= first:
        v = 0.5 * (v_low + v_high)
    spacings: list[float] = []
    dropped = 0
    previous = None
    while True:
        found, short = _clip(edges, v, rule, min_length)
        links = walk.link(found)
        step = spacing(links)
        last = v + step / 2 >= v_high or v_high - v_low <= first
        if last and previous is not None:
            moved = min(v, max(v_high - step / 2, 0.5 * (previous + v_high)))
            if moved != v:
                v = moved
                found, short = _clip(edges, v, rule, min_length)
                links = walk.link(found)
        walk.commit(found, links, v)
        dropped += short
        if last:
            break
        spacings.append(step)
        previous, v = v, v + step
        if len(spacings) >= MAX_SCANLINES:
            raise InputError(
                f"{label}: {v_high - v_low:.4g} m across at a "
                f"{step:.4g} m spacing needs more than {MAX_SCANLINES} "
                "hatch scanlines; make the region smaller."
            )
    lines, cells = walk.ordered(angle, entry)
    return Hatch(
        angle=float(angle),
        lines=lines,
        cells=cells,
        spacings=np.asarray(spacings),
        scanlines=len(spacings) + 1,
        dropped=dropped,
        depth_after=walk.depth_after(),
    )


def _clip(edges, v, rule, min_length):
    """The scanline's intervals at least ``min_length`` long, and how many
    shorter ones were dropped."""
    found = intervals(edges, v, rule)
    kept = [(a, b) for a, b in found if b - a >= min_length]
    return kept, len(found) - len(kept)


class _Walk:
    """The cells and the wear of a hatch as its scanlines are placed.

    A cell is a list of (v, u0, u1) intervals, one per scanline, drawn in
    that order. Cells started on the same scanline form a group; groups
    are drawn in the order they started, a group's cells in any order
    (``ordered``: the nearest to the pen next).
    """

    def __init__(self, depth: float, wear_per_length: float):
        self._depth = depth
        self._rate = wear_per_length
        self._cells: list[list[tuple[float, float, float]]] = []
        self._groups: list[int] = []  # each cell's group
        self._lengths: list[float] = []
        self._open: list[tuple[int, float, float]] = []  # (cell, u0, u1)

    def link(self, found) -> list[int | None]:
        """Each interval's cell (continued one to one from the previous
        scanline's), or None for a new cell."""
        before = self._open

        def overlaps(a, b):
            return a[0] < b[1] and b[0] < a[1]

        ahead = [
            [i for i, b in enumerate(before) if overlaps(a, b[1:])]
            for a in found
        ]
        behind = [
            [k for k, a in enumerate(found) if overlaps(a, b[1:])]
            for b in before
        ]
        links: list[int | None] = []
        for k in range(len(found)):
            one = len(ahead[k]) == 1 and len(behind[ahead[k][0]]) == 1
            links.append(before[ahead[k][0]][0] if one else None)
        return links

    def bound(self, links) -> float:
        """A depth (m) no line on this scanline or the next is drawn
        below: the earliest group with a cell continuing here has only
        ended groups before it, and its cells' lines here are drawn at
        least after those groups and their own lines so far; new cells
        come after everything drawn so far."""
        continuing = [c for c in links if c is not None]
        if not continuing:
            return self.depth_after()
        group = min(self._groups[c] for c in continuing)
        before = sum(
            length
            for length, g in zip(self._lengths, self._groups, strict=True)
            if g < group
        )
        own = min(
            self._lengths[c] for c in continuing if self._groups[c] == group
        )
        return self._depth + self._rate * (before + own)

    def commit(self, found, links, v) -> None:
        opened = []
        group = len(set(self._groups))
        for (a, b), cell in zip(found, links, strict=True):
            if cell is None:
                cell = len(self._cells)
                self._cells.append([])
                self._groups.append(group)
                self._lengths.append(0.0)
            self._cells[cell].append((v, a, b))
            self._lengths[cell] += b - a
            opened.append((cell, a, b))
        self._open = opened

    def depth_after(self) -> float:
        return self._depth + self._rate * sum(self._lengths)

    def ordered(self, angle, entry):
        """(lines, cells) in drawing order: group by group, in a group the
        cell whose first line has an end nearest the pen next; each line
        from its end nearer the pen."""
        pen = None if entry is None else np.asarray(entry, dtype=float)
        lines, cells = [], []
        for group in sorted(set(self._groups)):
            left = [k for k, g in enumerate(self._groups) if g == group]
            while left:
                k = left[0]
                if pen is not None:
                    k = min(left, key=lambda c: self._reach(c, angle, pen))
                left.remove(k)
                for v, a, b in self._cells[k]:
                    start, end = from_hatch_frame(
                        np.array([a, b]), np.array([v, v]), angle
                    )
                    if pen is not None and _gap(end, pen) < _gap(start, pen):
                        start, end = end, start
                    lines.append((start, end))
                    cells.append(k)
                    pen = end
        return lines, _renumbered(cells)

    def _reach(self, cell, angle, pen) -> float:
        v, a, b = self._cells[cell][0]
        ends = from_hatch_frame(np.array([a, b]), np.array([v, v]), angle)
        return min(_gap(ends[0], pen), _gap(ends[1], pen))


def _gap(a, b) -> float:
    return float(np.hypot(*(a - b)))


def _renumbered(cells) -> list[int]:
    """Cell labels 0, 1, ... in the order they are first drawn."""
    seen: dict = {}
    return [seen.setdefault(c, len(seen)) for c in cells]
