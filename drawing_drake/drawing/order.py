"""The drawing order: which path next, and which way, to cut pen-up travel.

Pen-up travel is the straight distance (m, in P) from each path's end to
the next path's start, summed over the drawing; the move to the first path
is not counted (where the arm starts is the station's business).

An open path may be drawn either way; a closed one may start at any of
``CLOSED_STARTS`` points spread along it. The order is a nearest-neighbour
tour from the drawing's first path, improved by 2-opt (reversing a run of
paths reverses each of them) and by moving each closed path's start to
the point nearest its neighbours; the SVG's own order, improved the same
way, is tried too, and the shorter kept, so the order never travels more
than the SVG's.
"""

import dataclasses as dc

import numpy as np

from drawing_drake.drawing.svg import SvgPath

#: How many start points a closed path offers.
CLOSED_STARTS = 64
#: Above this many paths, 2-opt is skipped (nearest neighbour only).
MAX_TWO_OPT = 3000


@dc.dataclass(frozen=True)
class Visit:
    """How one path is drawn: ``reversed`` (an open path drawn end to
    start, or a closed one the other way round) and ``start`` (the index
    of the point a closed path starts at, 0 for an open one)."""

    index: int
    reversed: bool = False
    start: int = 0


def oriented(path: SvgPath, visit: Visit) -> SvgPath:
    """``path`` as ``visit`` draws it: from its start point, its way."""
    points, widths = path.points, path.widths
    if path.closed and visit.start:
        k = visit.start
        points = np.vstack([points[k:], points[1 : k + 1]])
        widths = np.concatenate([widths[k:], widths[1 : k + 1]])
    if visit.reversed:
        points, widths = points[::-1], widths[::-1]
    return dc.replace(path, points=points.copy(), widths=widths.copy())


def ends(path: SvgPath, visit: Visit) -> tuple[np.ndarray, np.ndarray]:
    """The (start, end) points of ``path`` as ``visit`` draws it."""
    if path.closed:
        point = path.points[visit.start]
        return point, point
    first, last = path.points[0], path.points[-1]
    return (last, first) if visit.reversed else (first, last)


def pen_up_distance(paths: list[SvgPath], visits: list[Visit]) -> float:
    """Pen-up travel (m) of drawing ``paths`` as ``visits`` order them."""
    total = 0.0
    for before, after in zip(visits, visits[1:], strict=False):
        _, exit_ = ends(paths[before.index], before)
        entry, _ = ends(paths[after.index], after)
        total += float(np.hypot(*(entry - exit_)))
    return total


def svg_order(paths: list[SvgPath]) -> list[Visit]:
    """The SVG's own order, each path as written."""
    return [Visit(i) for i in range(len(paths))]


def order_paths(paths: list[SvgPath]) -> list[Visit]:
    """The order to draw ``paths`` in; see the module's docstring."""
    if not paths:
        return []
    candidates = [_starts(p) for p in paths]
    tours = [_nearest_neighbour(paths, candidates), svg_order(paths)]
    best = None
    for tour in tours:
        if len(paths) <= MAX_TWO_OPT:
            tour = _improve(paths, candidates, tour)
        cost = pen_up_distance(paths, tour)
        if best is None or cost < best[0] - 1e-12:
            best = (cost, tour)
    return best[1]


def _starts(path: SvgPath) -> np.ndarray:
    """Indices of the points a path may start at."""
    if not path.closed:
        return np.array([0])
    count = len(path.points) - 1  # The last point repeats the first.
    return np.unique(np.linspace(0, count - 1, CLOSED_STARTS).astype(int))


def _nearest_neighbour(paths, candidates) -> list[Visit]:
    tour = [Visit(0)]
    left = set(range(1, len(paths)))
    while left:
        _, here = ends(paths[tour[-1].index], tour[-1])
        best = None
        for i in sorted(left):
            path = paths[i]
            if path.closed:
                points = path.points[candidates[i]]
                gaps = np.hypot(*(points - here).T)
                k = int(np.argmin(gaps))
                option = (
                    float(gaps[k]),
                    Visit(i, False, int(candidates[i][k])),
                )
            else:
                to_start = float(np.hypot(*(path.points[0] - here)))
                to_end = float(np.hypot(*(path.points[-1] - here)))
                option = (
                    (to_start, Visit(i))
                    if to_start <= to_end
                    else (to_end, Visit(i, True))
                )
            if best is None or option[0] < best[0]:
                best = option
        tour.append(best[1])
        left.remove(best[1].index)
    return tour


def _improve(paths, candidates, tour) -> list[Visit]:
    """2-opt and closed-path starts, until neither shortens the tour."""
    for _ in range(20):
        before = pen_up_distance(paths, tour)
        tour = _two_opt(paths, tour)
        tour = _closed_starts(paths, candidates, tour)
        if pen_up_distance(paths, tour) >= before - 1e-12:
            break
    return tour


def _ends_arrays(paths, tour):
    pairs = [ends(paths[v.index], v) for v in tour]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def _two_opt(paths, tour) -> list[Visit]:
    tour = list(tour)
    n = len(tour)
    for _ in range(100):
        improved = False
        for i in range(-1, n - 1):
            S, E = _ends_arrays(paths, tour)
            j = np.arange(i + 1, n)
            last = j == n - 1
            nxt = np.minimum(j + 1, n - 1)
            old_j = np.where(last, 0.0, np.hypot(*(E[j] - S[nxt]).T))
            new_j = np.where(last, 0.0, np.hypot(*(S[i + 1] - S[nxt]).T))
            if i >= 0:
                old_i = float(np.hypot(*(E[i] - S[i + 1])))
                new_i = np.hypot(*(E[i] - E[j]).T)
            else:
                old_i, new_i = 0.0, np.zeros(len(j))
            delta = new_i + new_j - old_i - old_j
            k = int(np.argmin(delta))
            if delta[k] < -1e-12:
                end = int(j[k])
                segment = [
                    dc.replace(v, reversed=not v.reversed)
                    for v in reversed(tour[i + 1 : end + 1])
                ]
                tour[i + 1 : end + 1] = segment
                improved = True
        if not improved:
            break
    return tour


def _closed_starts(paths, candidates, tour) -> list[Visit]:
    """Each closed path starts at the point nearest both neighbours."""
    tour = list(tour)
    for k, visit in enumerate(tour):
        path = paths[visit.index]
        if not path.closed:
            continue
        points = path.points[candidates[visit.index]]
        cost = np.zeros(len(points))
        if k > 0:
            _, exit_ = ends(paths[tour[k - 1].index], tour[k - 1])
            cost += np.hypot(*(points - exit_).T)
        if k + 1 < len(tour):
            entry, _ = ends(paths[tour[k + 1].index], tour[k + 1])
            cost += np.hypot(*(points - entry).T)
        best = int(candidates[visit.index][int(np.argmin(cost))])
        tour[k] = dc.replace(visit, start=best)
    return tour
