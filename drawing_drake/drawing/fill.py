"""A drawing's filled regions as hatch lines: the plan's side of ``hatch``.

Each filled region (``svg.SvgFill``, placed in P) is hatched across the
tilted pencil's contact ellipse: the lines run so that the ellipse's major
axis lies across them (psi = 0: ``tool.major_axis_heading`` is the line's
heading plus pi / 2), and each line's reference width is the major axis
``alpha`` (``tool.ellipse_axes``) at the tip depth the plan predicts along
it: the widest the tip draws there at the nominal force, linear in the
depth and so along the line. The lines are spaced by that width at the
depth the fill reaches them, less the overlap (``hatch``).

Lengths in m, depths in m, angles in rad, frame P.

A fill is one unit of the drawing order: its lines in their boustrophedon
order, drawn forwards or, reversed, hatched from the other side (the
lines' angle plus pi). It is ordered by a first hatch at the sharpened
tip, then hatched again at the depth the drawing reaches it, with the
lines starting nearest the pen; the line count is compared with the
passes a round tip (gamma = 0) of the same depth needs:
``ellipse_axes(d, m, 0)``, ``2 d / m``, which wears along its own, more
numerous, lines.
"""

import dataclasses as dc

import numpy as np

from drawing_drake import tool
from drawing_drake.drawing import hatch
from drawing_drake.drawing.svg import SvgFill, SvgPath


@dc.dataclass(frozen=True)
class FillPlan:
    """How one filled region is hatched.

    Attributes:
      id, label, element, color, rule: as ``svg.SvgFill``.
      angle: the lines' direction from P's +x axis (rad, in (-pi/2,
        pi/2]); the pencil's major axis lies across them.
      overlap: neighbouring lines' overlap (a fraction of the width).
      lines: hatch lines (passes) drawn; their ids ``<id>.hatchNNN``.
      scanlines: scanlines across the region (lines, less the extra
        intervals of a scanline that crosses it more than once).
      spacing: [least, most] spacing (m) between scanlines.
      length: pen-down length (m) of the lines.
      pen_up: travel (m) between the lines.
      depth: [before, after] predicted tip depth (m).
      width: the ellipse's major axis (m) at the depth before.
      round_width: a round tip's width (m) at that depth.
      round_lines, round_length: the passes and length (m) the round tip
        needs for the region at the same overlap, wearing along them.
      dropped: intervals shorter than one sample step, left out.
      orders: [first, last] of the lines' places in the drawing order.
    """

    id: str
    label: str
    element: str
    color: str
    rule: str
    angle: float
    overlap: float
    lines: int
    scanlines: int
    spacing: tuple[float, float]
    length: float
    pen_up: float
    depth: tuple[float, float]
    width: float
    round_width: float
    round_lines: int
    round_length: float
    dropped: int
    orders: tuple[int, int]

    @property
    def ratio(self) -> float:
        """The round tip's passes over the ellipse's."""
        return self.round_lines / self.lines


def major_width(d, tool_config) -> float:
    """The ellipse's major axis (m) at depth ``d`` (m)."""
    alpha, _ = tool.ellipse_axes(d, tool_config.m, tool_config.gamma)
    return alpha


def round_width(d, tool_config) -> float:
    """A round tip's width (m) at depth ``d``: the same cone at gamma = 0."""
    width, _ = tool.ellipse_axes(d, tool_config.m, 0.0)
    return width


def hatch_at(
    region: SvgFill,
    scenario,
    *,
    angle: float,
    depth: float,
    overlap: float,
    min_length: float,
    floor_depth: float | None = None,
    entry=None,
    width=major_width,
) -> hatch.Hatch:
    """``region`` hatched from ``depth`` (m) by the tip's ``width``
    (``major_width``, or ``round_width``), wearing at the planning model's
    ``K_d`` and the planner's nominal force."""
    wear = float(scenario.planning_model.K_d) * float(
        scenario.planner.nominal_force
    )
    return hatch.hatch_region(
        region.rings,
        region.rule,
        angle=angle,
        depth=depth,
        width_of_depth=lambda d: width(d, scenario.tool),
        wear_per_length=wear,
        overlap=overlap,
        min_length=min_length,
        floor_depth=floor_depth,
        entry=entry,
        label=region.label,
    )


def lines_angle(region: SvgFill, scenario, overlap: float, angle) -> float:
    """``angle`` (rad) when given, else the direction of fewest passes at
    the sharpened tip's spacing (``hatch.fewest_passes_angle``)."""
    if angle is not None:
        return float(angle)
    spacing = (1 - overlap) * major_width(scenario.tool.d0, scenario.tool)
    if not spacing > 0:
        return 0.0  # hatch_at refuses the tip with no width.
    return hatch.fewest_passes_angle(region.rings, spacing)


def order_unit(region: SvgFill, lines) -> SvgPath:
    """The fill as one open path for ``order.order_paths``: its lines'
    ends in drawing order, so that its ends are the first line's start
    and the last line's end."""
    points = np.array([p for line in lines for p in line])
    return SvgPath(
        id=region.id,
        label=region.label,
        element=region.element,
        points=points,
        widths=np.zeros(len(points)),
        closed=False,
        fill=region.color,
    )


def line_id(region: SvgFill, k: int, count: int) -> str:
    """``<id>.hatchNNN``, k from 1, NNN at least three digits."""
    digits = max(3, len(str(count)))
    return f"{region.id}.hatch{k:0{digits}d}"


def line_path(region, k, count, line, d_start, scenario) -> SvgPath:
    """Hatch line ``k`` of ``count`` as a path: from ``line``'s start to
    its end, its width the major axis at the depth along it, from
    ``d_start`` (m) wearing at ``K_d`` times the nominal force."""
    start, end = line
    length = float(np.hypot(*(end - start)))
    wear = float(scenario.planning_model.K_d) * float(
        scenario.planner.nominal_force
    )
    depths = np.array([d_start, d_start + wear * length])
    return SvgPath(
        id=line_id(region, k, count),
        label=f"{region.label}, hatch line {k} of {count}",
        element=region.element,
        points=np.array([start, end], dtype=float),
        widths=np.asarray(major_width(depths, scenario.tool), dtype=float),
        closed=False,
        fill=region.color,
    )


def fill_plan(
    region, drawn, round_hatch, *, overlap, depth, orders, tool_config
) -> FillPlan:
    """The ``FillPlan`` of ``region`` hatched as ``drawn`` (a
    ``hatch.Hatch``), against the round tip's ``round_hatch``; ``depth``
    [before, after] (m), ``orders`` [first, last] of its lines."""
    spacings = drawn.spacings if drawn.spacings.size else np.array([np.nan])
    return FillPlan(
        id=region.id,
        label=region.label,
        element=region.element,
        color=region.color,
        rule=region.rule,
        angle=hatch.half_turn(drawn.angle),
        overlap=float(overlap),
        lines=len(drawn.lines),
        scanlines=drawn.scanlines,
        spacing=(float(np.min(spacings)), float(np.max(spacings))),
        length=drawn.length,
        pen_up=drawn.pen_up(),
        depth=(float(depth[0]), float(depth[1])),
        width=float(major_width(depth[0], tool_config)),
        round_width=float(round_width(depth[0], tool_config)),
        round_lines=len(round_hatch.lines),
        round_length=round_hatch.length,
        dropped=drawn.dropped,
        orders=(int(orders[0]), int(orders[1])),
    )
