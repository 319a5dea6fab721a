"""The plan of a drawing: its paths in order, the tip's wear along them, and
every refusal made before anything is written.

All lengths in m, in the paper frame P; times in s. One pencil draws the
whole drawing without re-sharpening, so each path starts with the tip as
the paths before it left it. The tip depth d is predicted with the
planning model (``predict_tip_depth``: ``d += K_d F |dxy|``) at the
planner's nominal force (``planner.nominal_force``) while drawing, and
does not change pen-up. A path is refused when:

- it leaves the sheet: ``paper.size``, and no wider than the default sheet
  the reference format accepts (``stroke.check_drawable``); ``--fit``
  fits the drawing into that sheet too;
- it is shorter than one sample step, or longer than one plan may be
  (``ocp_problem.MAX_SAMPLES``);
- its widths are beyond what the planner can reach with the tip as worn
  by then (``ocp_problem.reachability_problems``, from the predicted d):
  at gamma > 0 from the contact ellipse's minor axis (``swept`` law; less
  with the paper's max() law) to its major axis, at gamma = 0 the one
  width of the round tip, each over the wear the force bounds allow;
- its pencil's lean (the nominal plan's heading, at gamma > 0) turns
  through more than the UR5e's wrist can follow (+-2 pi), even started
  whole turns away (``motion.turns_to_fit``), or a point is out of the
  arm's reach (IK at every ``IK_EVERY``-th sample).

A path the pencil can draw but not follow is warned about: at gamma > 0,
where its tangent turns faster than ``planner.max_psi_rate`` for
``FAST_TURN_TIME`` or longer (a tight arc; a polyline's corner turns at
one sample and is not counted), the ellipse's angle lags the curve and
its widths there are off (``PlannedPath.fast_turn``).

A filled region becomes hatch lines (``fill``, ``hatch``), each a path
like any other, checked as above; the region is one unit of the order,
its lines hatched at the depth the drawing reaches it.
"""

import dataclasses as dc
import logging
import math

import numpy as np

from drawing_drake.config import DEFAULT_SHEET
from drawing_drake.drawing import fill as filled
from drawing_drake.drawing.hatch import DEFAULT_OVERLAP, check_overlap
from drawing_drake.drawing.order import order_paths, oriented
from drawing_drake.drawing.place import (
    Placement,
    place,
    place_fill,
    placement,
    sample,
)
from drawing_drake.drawing.svg import SvgDrawing
from drawing_drake.errors import InputError
from drawing_drake.stroke import MAX_DT, MAX_SPEED, MIN_DT, ReferenceStroke

#: The IK check of the arm takes every this-many samples (and the last).
IK_EVERY = 5


_log = logging.getLogger(__name__)

#: How long (s) a path's tangent may turn faster than the pencil can
#: follow before the plan warns (``fast_turn``).
FAST_TURN_TIME = 0.2


@dc.dataclass(frozen=True)
class PlannedPath:
    """One path of the drawing plan, in drawing order.

    Attributes:
      id, label, element, closed, fill: as ``svg.SvgPath``.
      reversed: drawn from its SVG end to its SVG start (a closed path:
        the other way round).
      reference: the reference stroke, frame P.
      drawable: [narrowest, widest] width (m) the tip draws at its depth
        before the path.
      depth: [before, after] predicted tip depth (m).
      pen_up_before: travel (m) from the previous path's end (0 for the
        first).
      hatch: the id of the fill it hatches, None for a drawn path.
      fast_turn: the longest time (s) its tangent turns faster than
        ``planner.max_psi_rate`` (0 at gamma = 0, or where it never does).
    """

    id: str
    label: str
    element: str
    closed: bool
    fill: str | None
    reversed: bool
    reference: ReferenceStroke
    drawable: tuple[float, float]
    depth: tuple[float, float]
    pen_up_before: float
    hatch: str | None = None
    fast_turn: float = 0.0


@dc.dataclass(frozen=True)
class DrawingPlan:
    """A drawing, placed, checked and ordered.

    Attributes:
      source: the SVG's name.
      placement: how the drawing was put on the sheet.
      sheet: the sheet checked against, [x, y] (m).
      speed, dt: drawing speed (m/s) and sample step (s).
      force: the nominal force the wear is predicted at (N).
      paths: in drawing order.
      pen_up: pen-up travel (m) in this order.
      pen_up_svg_order: pen-up travel (m) in the SVG's order, each path
        as written, each fill's lines as hatched.
      skipped: elements left out, by why.
      fills: how each filled region is hatched, in drawing order.
    """

    source: str
    placement: Placement
    sheet: tuple[float, float]
    speed: float
    dt: float
    force: float
    paths: list[PlannedPath]
    pen_up: float
    pen_up_svg_order: float
    skipped: dict[str, int]
    fills: list[filled.FillPlan] = dc.field(default_factory=list)

    @property
    def length(self) -> float:
        """Pen-down length (m) of the whole drawing."""
        return sum(p.reference.length() for p in self.paths)

    @property
    def drawing_time(self) -> float:
        """Pen-down time (s): the references' durations, summed."""
        return sum(p.reference.duration for p in self.paths)


def plan_drawing(
    drawing: SvgDrawing,
    scenario,
    *,
    speed: float = 0.025,
    dt: float = 0.008,
    offset=None,
    fit: float | None = None,
    resharpen_every: int = 0,
    hatch_overlap: float = DEFAULT_OVERLAP,
    hatch_angle: float | None = None,
) -> DrawingPlan:
    """Place, order and check ``drawing`` for ``scenario``'s pencil.

    With ``resharpen_every`` K > 0 the pencil is re-sharpened after every
    K paths, as ``draw --resharpen-every`` draws it: the predicted depth
    returns to ``tool.d0`` before path K + 1, 2K + 1, ... (and the hatch
    lines are spaced for the sharpened tip, which may come part-way).
    Fills are hatched with lines overlapping by ``hatch_overlap`` (a
    fraction of the width), running at ``hatch_angle`` (rad from P's x
    axis; None: the direction of fewest passes).

    Raises:
      InputError: the first path refused (see the module's docstring),
        naming it and why, or a bad speed, step, overlap or placement.
    """
    if not (math.isfinite(speed) and 0 < speed <= MAX_SPEED):
        raise InputError(
            f"--speed {speed!r} m/s: must be in (0, {MAX_SPEED:g}] m/s (the "
            "paper draws at 0.025)."
        )
    if not (math.isfinite(dt) and MIN_DT <= dt <= MAX_DT):
        raise InputError(
            f"--dt {dt!r} s: must be in [{MIN_DT:g}, {MAX_DT:g}] s (the "
            "project's strokes use 0.008)."
        )
    overlap = check_overlap(hatch_overlap)
    if hatch_angle is not None and not math.isfinite(hatch_angle):
        raise InputError(
            f"--hatch-angle {hatch_angle!r} rad: must be finite (the hatch "
            "lines' direction from P's x axis)."
        )
    sheet = tuple(
        min(float(a), b)
        for a, b in zip(scenario.paper.size, DEFAULT_SHEET, strict=True)
    )
    where = placement(drawing, sheet, offset=offset, fit=fit)
    placed = [place(p, where) for p in drawing.paths]
    regions = [place_fill(f, where) for f in drawing.fills]
    for path in [*placed, *regions]:
        _check_on_sheet(path, sheet, scenario.paper.size)
    walk = _Walk(scenario, speed, dt, resharpen_every, overlap)
    units = walk.order_units(placed, regions, hatch_angle)
    for visit in order_paths(units):
        if visit.index < len(placed):
            path = oriented(placed[visit.index], visit)
            walk.path(path, reversed_=visit.reversed)
        else:
            k, region, angle = walk.units[visit.index - len(placed)]
            turn = math.pi if visit.reversed else 0.0
            walk.fill(k, region, angle + turn)
    return DrawingPlan(
        source=drawing.source,
        placement=where,
        sheet=sheet,
        speed=speed,
        dt=dt,
        force=walk.force,
        paths=walk.planned,
        pen_up=sum(p.pen_up_before for p in walk.planned),
        pen_up_svg_order=walk.svg_order_pen_up(placed, regions),
        skipped={**drawing.skipped, **walk.skipped},
        fills=walk.fills,
    )


class _Walk:
    """The drawing order walked path by path: each checked and worn from
    the depth before it; each fill hatched at the depth it is reached."""

    def __init__(self, scenario, speed, dt, resharpen_every, overlap):
        self.scenario = scenario
        self.speed, self.dt = speed, dt
        self.resharpen_every = resharpen_every
        self.overlap = overlap
        self.force = float(scenario.planner.nominal_force)
        self.depth = float(scenario.tool.d0)
        self.planned: list[PlannedPath] = []
        self.fills: list[filled.FillPlan] = []
        self.units: list = []  # (k, region, angle) per fill ordered
        self.hatched: dict[int, list] = {}  # fill k -> its lines' ends
        self.previous_end = None
        self.skipped: dict[str, int] = {}

    def order_units(self, placed, regions, angle):
        """The paths and, after them, one unit per fill (its lines as
        hatched at the sharpened tip)."""
        units = list(placed)
        for k, region in enumerate(regions):
            chosen = filled.lines_angle(
                region, self.scenario, self.overlap, angle
            )
            guess = self._hatch(region, chosen, float(self.scenario.tool.d0))
            if not guess.lines:
                self._skip("fills too small to hatch (no line one step long)")
                continue
            self.units.append((k, region, chosen))
            units.append(filled.order_unit(region, guess.lines))
        return units

    def _skip(self, why: str) -> None:
        self.skipped[why] = self.skipped.get(why, 0) + 1

    def _hatch(self, region, angle, depth, **kwargs):
        floor = float(self.scenario.tool.d0) if self.resharpen_every else None
        return filled.hatch_at(
            region,
            self.scenario,
            angle=angle,
            depth=depth,
            overlap=self.overlap,
            min_length=self.speed * self.dt,
            floor_depth=floor,
            **kwargs,
        )

    def _sharpen(self) -> None:
        k = len(self.planned)
        if self.resharpen_every and k and k % self.resharpen_every == 0:
            self.depth = float(self.scenario.tool.d0)

    def path(self, path, *, reversed_=False, hatch=None) -> None:
        """Check and plan ``path`` (oriented; ``reversed_`` from its SVG
        end) from the current depth; ``hatch``: the fill it hatches."""
        self._sharpen()
        reference = sample(path, self.speed, self.dt)
        depth = self.depth
        after = _check_path(
            path.label, reference, depth, self.force, self.scenario
        )
        start = reference.positions()[0]
        gap = (
            0.0
            if self.previous_end is None
            else np.hypot(*(start - self.previous_end))
        )
        self.previous_end = reference.positions()[-1]
        fast = 0.0
        if self.scenario.tool.gamma > 0:
            limit = self.scenario.planner.max_psi_rate
            fast, peak = fast_turn(reference, limit)
            if fast >= FAST_TURN_TIME:
                _log.warning(
                    "%s: its tangent turns at up to %.2f rad/s, faster than "
                    "planner.max_psi_rate = %.2f rad/s, for %.2f s: the "
                    "pencil's lean lags the curve and its widths there will "
                    "be off; draw it slower (--speed) or larger.",
                    path.label,
                    peak,
                    limit,
                    fast,
                )
        self.planned.append(
            PlannedPath(
                id=path.id,
                label=path.label,
                element=path.element,
                closed=path.closed,
                fill=path.fill,
                reversed=bool(reversed_),
                reference=reference,
                drawable=drawable_widths(depth, self.scenario),
                depth=(depth, after),
                pen_up_before=float(gap),
                hatch=hatch,
                fast_turn=fast,
            )
        )
        self.depth = after

    def fill(self, k, region, angle) -> None:
        """Hatch fill ``k``, ``region``, with lines at ``angle`` (rad) from
        the current depth, its lines planned as paths."""
        self._sharpen()  # When due before its first line.
        before = self.depth
        drawn = self._hatch(region, angle, before, entry=self.previous_end)
        round_tip = self._hatch(
            region,
            angle,
            before,
            entry=self.previous_end,
            width=filled.round_width,
        )
        first = len(self.planned) + 1
        count = len(drawn.lines)
        if not count:
            self._skip("fills too small to hatch (no line one step long)")
            return
        for number, line in enumerate(drawn.lines, start=1):
            self._sharpen()
            path = filled.line_path(
                region, number, count, line, self.depth, self.scenario
            )
            self.path(path, hatch=region.id)
        self.hatched[k] = drawn.lines
        self.fills.append(
            filled.fill_plan(
                region,
                drawn,
                round_tip,
                overlap=self.overlap,
                depth=(before, self.depth),
                orders=(first, len(self.planned)),
                tool_config=self.scenario.tool,
            )
        )

    def svg_order_pen_up(self, placed, regions) -> float:
        """Pen-up travel (m) in the SVG's order: each path as written, each
        fill's lines as hatched, a fill before its own outline."""
        ends = []
        for k in range(len(placed) + 1):
            for j, region in enumerate(regions):
                if region.after_paths == k and j in self.hatched:
                    ends.extend(self.hatched[j])
            if k < len(placed):
                ends.append((placed[k].points[0], placed[k].points[-1]))
        return float(
            sum(
                np.hypot(*(after[0] - before[1]))
                for before, after in zip(ends, ends[1:], strict=False)
            )
        )


def fast_turn(reference, limit: float) -> tuple[float, float]:
    """(the longest time (s) ``reference``'s tangent turns faster than
    ``limit`` (rad/s) without a break, the fastest turn (rad/s))."""
    x, y = reference.x, reference.y
    heading = np.unwrap(np.arctan2(np.diff(y), np.diff(x)))
    if len(heading) < 2:
        return 0.0, 0.0
    rate = np.abs(np.diff(heading)) / np.diff(reference.t)[1:]
    longest = run = 0
    for over in rate > limit:
        run = run + 1 if over else 0
        longest = max(longest, run)
    return longest * float(reference.t[1] - reference.t[0]), float(rate.max())


def drawable_widths(d: float, scenario) -> tuple[float, float]:
    """[narrowest, widest] width (m) the tip draws at depth ``d`` (m):
    the planner's range at one depth (``ocp_problem.width_range``, with no
    wear)."""
    from drawing_drake.planning.ocp_problem import (
        validate_planner,
        width_range,
    )

    validate_planner(scenario.planner)
    narrowest, widest = width_range(
        d, d, scenario.tool, scenario.planner.width_model
    )
    return float(narrowest), float(widest)


def _check_on_sheet(path, sheet, paper_size) -> None:
    width, height = sheet
    x, y = path.points[:, 0], path.points[:, 1]
    off = np.flatnonzero((x < 0) | (x > width) | (y < 0) | (y > height))
    if not off.size:
        return
    k = int(off[0])
    limit = ""
    if tuple(sheet) != tuple(float(v) for v in paper_size):
        limit = (
            f" (paper.size {list(paper_size)} m, no more than the "
            f"{DEFAULT_SHEET[0]:g} x {DEFAULT_SHEET[1]:g} m sheet reference "
            "strokes allow)"
        )
    raise InputError(
        f"{path.label}: leaves the sheet at ({x[k] * 1e3:.2f}, "
        f"{y[k] * 1e3:.2f}) mm in P; the sheet is [0, {width * 1e3:g}] x "
        f"[0, {height * 1e3:g}] mm{limit}. Move the drawing (--offset X Y) "
        "or scale it onto the sheet (--fit MARGIN)."
    )


def _check_path(label, reference, depth, force, scenario) -> float:
    """Refuse a path the tip or the arm cannot draw; the depth after it."""
    from drawing_drake.planning.nominal import predict_tip_depth
    from drawing_drake.planning.ocp_problem import (
        MAX_SAMPLES,
        make_problem,
        reachability_problems,
    )

    if len(reference) > MAX_SAMPLES:
        raise InputError(
            f"{label}: {reference.length() * 1e3:.1f} mm long, "
            f"{len(reference)} samples, more than one plan takes "
            f"({MAX_SAMPLES}); split the path."
        )
    model = scenario.planning_model
    tool_then = dc.replace(scenario.tool, d0=depth)
    problem = make_problem(
        reference, tool_then, model, scenario.surface_map, scenario.planner
    )
    problems = reachability_problems(problem)
    if problems:
        raise InputError(
            _unreachable(label, reference, depth, problem, scenario, problems)
        )
    forces = np.full(len(reference), force)
    d = predict_tip_depth(reference.x, reference.y, forces, depth, model.K_d)
    _check_arm(label, reference, tool_then, scenario, force)
    return float(d[-1])


def width_shortfall(reference, depth: float, scenario) -> tuple[float, float]:
    """(too narrow, too wide) (m, each >= 0): how far ``reference``'s
    widths lie outside what the tip draws from ``depth`` (m) on, over the
    planner's force bounds (``ocp_problem.width_shortfall``)."""
    from drawing_drake.planning import ocp_problem

    problem = ocp_problem.make_problem(
        reference,
        dc.replace(scenario.tool, d0=depth),
        scenario.planning_model,
        scenario.surface_map,
        scenario.planner,
    )
    return ocp_problem.width_shortfall(problem)


def shortfall_words(shortfall: tuple[float, float]) -> str:
    """``(too narrow, too wide)`` (m) in words: "too narrow by 12.3 um";
    a shortfall within ``ocp_problem.REACH_SLACK`` is none."""
    from drawing_drake.planning.ocp_problem import REACH_SLACK

    words = [
        f"too {name} by {value * 1e6:.1f} um"
        for name, value in zip(("narrow", "wide"), shortfall, strict=True)
        if value > REACH_SLACK
    ]
    return " and ".join(words) or "within reach"


def _unreachable(label, reference, depth, problem, scenario, problems) -> str:
    """The refusal of a path whose widths the tip as worn by then cannot
    draw: which way, by how much, the numbers, and what would draw it."""
    from drawing_drake.planning.ocp_problem import width_shortfall as short

    narrow, wide = drawable_widths(depth, scenario)
    too_narrow, too_wide = short(problem)
    sharp = drawable_widths(float(scenario.tool.d0), scenario)[0]
    hints = []
    if too_narrow and reference.width.min() >= sharp:
        hints.append(
            "re-sharpen before it (--resharpen-every K) or ask it wider"
        )
    elif too_narrow:
        hints.append(
            f"not even the sharpened tip draws it (its narrowest is "
            f"{sharp * 1e3:.3f} mm): ask it wider"
        )
    if too_wide:
        hints.append(
            f"ask at most {wide * 1e3:.3f} mm, or draw it where the tip "
            "has worn more"
        )
    hint = "; ".join(hints)
    return (
        f"{label}: widths {reference.width.min() * 1e3:.3f}-"
        f"{reference.width.max() * 1e3:.3f} mm cannot be drawn with the tip "
        f"as worn by then, {shortfall_words((too_narrow, too_wide))} (d = "
        f"{depth * 1e3:.3f} mm: {narrow * 1e3:.3f}-{wide * 1e3:.3f} mm at "
        f"gamma = {math.degrees(scenario.tool.gamma):.1f} deg): "
        + "; ".join(problems)
        + f". {hint[:1].upper()}{hint[1:]}."
    )


def _check_arm(label, reference, tool_then, scenario, force) -> None:
    """Refuse a path whose lean the wrist cannot follow, or out of reach."""
    from drawing_drake.planning import motion
    from drawing_drake.planning import ur5e_kinematics as kinematics
    from drawing_drake.planning.nominal import nominal_plan

    plan = nominal_plan(
        reference, tool_then, scenario.planning_model, force=force
    )
    layout = motion.arm_layout(scenario)
    headings = motion.run_headings(plan, layout)
    keep = np.unique(
        np.append(np.arange(0, len(plan), IK_EVERY), len(plan) - 1)
    )
    points = np.column_stack(
        [reference.x[keep], reference.y[keep], np.zeros(len(keep))]
    )
    labels = [
        f"{label}: sample {k} ({reference.x[k] * 1e3:.1f}, "
        f"{reference.y[k] * 1e3:.1f}) mm in P"
        for k in keep
    ]
    q = motion.joints_along(layout, points, headings[keep], labels)
    rows, joints = np.nonzero(np.abs(q) > kinematics.POSITION_LIMIT)
    if not rows.size:
        return
    k, j = int(rows[0]), int(joints[0])
    turn = np.unwrap(headings)
    span = math.degrees(float(np.max(turn) - np.min(turn)))
    raise InputError(
        f"{label}: its pencil's lean turns through {span:.0f} deg at gamma "
        f"= {math.degrees(scenario.tool.gamma):.1f} deg, and "
        f"{kinematics.JOINT_NAMES[j]} would reach {q[k, j]:.3f} rad at "
        f"sample {int(keep[k])}, beyond the UR5e's +-"
        f"{kinematics.POSITION_LIMIT:.4f} rad even started whole turns "
        "away; split the path (a closed loop is fine, a spiral of several "
        "turns is not)."
    )
