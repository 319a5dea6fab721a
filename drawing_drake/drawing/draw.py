"""Drawing a DrawingPlan on the station: plan, draw, correct, path by path.

One pencil draws the whole drawing. Before each path the planner
(``plan_stroke``) is given the tool with ``d0`` = the estimated current
tip depth (m); the path is drawn by ``run.draw_stroke`` on whichever
station the scenario names (simulated, or the robot for a
``!Ur5eRtdeDriver`` driver: the same diagram and loop); in simulation the
world's pencil carries its wear to the next path (``run.carry_wear``).

The estimate of the depth d after a path is the planner's prediction
(``plan.d[-1]``: ``d += K_d F |dxy|`` at the planned force), corrected by
the camera after every ``correct_every``-th path: the median offset of
the depth the camera saw from the planned one over the samples where the
width law holds (``correct.depth_from_widths``; ``correct.py`` says which
samples, and the ``CorrectionRules``: a limited step, a re-fitted K_d).
The offset holds what the wear model got wrong so far, and also what the
width law gets wrong at this tip: the next path is planned to the widths
the camera would read.

Re-sharpening: before path k + 1 when k is a multiple of
``resharpen_every``, or when path k's width error over the samples the
correction trusts (``correct.trusted_width_error``, m) exceeds
``resharpen_error``. The estimate returns to the stated ``tool.d0`` and
the simulated world's pencil to its sharpened depth (``tool.d0`` plus any
``tip_offset``); on a robot, the operator sharpens the pencil.

With a ``meshcat``, each path's deposited stroke is drawn at its own
Meshcat path (``meshcat_path``: ``/drawing/paths/NNN_<id>``, as its run
directory), so the finished paths stay on the sheet while the next is
drawn, with the arm, as ``simulate --meshcat`` shows one stroke.
"""

import copy
import dataclasses as dc
import logging
import math
import sys
import time

import numpy as np

from drawing_drake.drawing.correct import (
    Correction,
    CorrectionRules,
    WearFit,
    depth_from_widths,
    limited,
    trusted_width_error,
)
from drawing_drake.drawing.plan import (
    DrawingPlan,
    PlannedPath,
    shortfall_words,
    width_shortfall,
)
from drawing_drake.errors import InputError
from drawing_drake.measurement.raster import error_metric
from drawing_drake.planning.ocp import plan_scenario
from drawing_drake.run import (
    RunStopped,
    calibrate_camera,
    carry_wear,
    draw_stroke,
    sharpen_world,
    world_sharpened_depth,
)
from drawing_drake.runlog import write_run
from drawing_drake.scenario import Scenario, Ur5eRtdeDriver

_log = logging.getLogger(__name__)

#: The Meshcat path under which a drawing's paths are drawn.
MESHCAT_DRAWING = "/drawing"
#: The largest ``resharpen_error`` (m): the widest width a reference may
#: ask (20 mm); more is a width in the wrong unit.
MAX_RESHARPEN_ERROR = 0.02
#: Why a path was re-sharpened before: ``resharpen_every`` came round, or
#: the path before it exceeded ``resharpen_error``.
EVERY, WIDTH_ERROR = "every", "width_error"


@dc.dataclass
class DrawnPath:
    """One path as drawn.

    Attributes:
      order: 1, 2, ... in drawing order.
      path: the planned path.
      run_dir: its run log, relative to the drawing's directory.
      resharpened: the pencil was re-sharpened just before it.
      resharpened_because: why (``EVERY``, ``WIDTH_ERROR`` or both; empty
        when not re-sharpened).
      predicted: [before, after] tip depth (m): the estimate the planner
        started from, and the plan's prediction at the path's end.
      estimated: [before, after] (m): after = the prediction, corrected by
        the camera when it was.
      world: [before, after] the simulated world's tip depth (m; the
        world's tip at the first and last plan sample), None on hardware.
      correction: the camera's, or None (not due, or too few samples).
      wear_rate: the K_d (1/N) the path was planned with (the planning
        model's, or the re-fitted one).
      metric: the width error (``raster.error_metric``) against the
        reference.
      trusted_error: the mean absolute width error (m) over the samples
        the correction trusts (``correct.trusted_width_error``), which
        ``resharpen_error`` is compared with; None when too few widths.
      widths: the measured widths (m) per reference sample, NaN where
        not found.
      planning_time, wall_time, simulated_time, draw_wall_time: s: the
        planner's, the run's, its diagram time, and pen-down wall time.
      unreachable: why the planner could not reach the reference (empty
        when it could).
      shortfall: (too narrow, too wide) (m, each >= 0): how far the
        widths asked lie outside what the tip as estimated draws
        (``plan.width_shortfall``); (0, 0) within reach.
      stopped: why the robot stopped the run ("" when it did not).
    """

    order: int
    path: PlannedPath
    run_dir: str
    resharpened: bool
    predicted: tuple[float, float]
    estimated: tuple[float, float]
    world: tuple[float, float] | None
    correction: Correction | None
    wear_rate: float
    metric: dict
    widths: np.ndarray
    planning_time: float
    wall_time: float
    simulated_time: float
    draw_wall_time: float
    unreachable: list[str]
    stopped: str = ""
    resharpened_because: tuple[str, ...] = ()
    trusted_error: float | None = None
    shortfall: tuple[float, float] = (0.0, 0.0)


@dc.dataclass
class Drawing:
    """A drawing as drawn so far: its plan, its paths, the sheet.

    Attributes:
      sheet: the darkest-pixel composite of the runs' photographs (uint8
        rows x cols x 3, as ``canvas.png``), None before the first run.
      correct_every, resharpen_every, resharpen_error, rules: as
        ``draw_drawing``'s.
      source: ``sim`` or ``hardware``.
    """

    plan: DrawingPlan
    paths: list[DrawnPath]
    sheet: np.ndarray | None
    correct_every: int
    resharpen_every: int
    source: str
    rules: CorrectionRules = CorrectionRules()
    resharpen_error: float | None = None


def check_every(value, option: str, what: str) -> int:
    """``value`` as a count of paths >= 0, or InputError naming ``option``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(
            f"{option} {value!r}: must be a whole number of paths >= 0 "
            f"({what}; 0 never)."
        )
    return value


def check_resharpen_error(value, option: str = "--resharpen-error"):
    """``value`` (m) as a width-error threshold, None as none, or
    InputError naming ``option``: a number in (0, ``MAX_RESHARPEN_ERROR``]."""
    if value is None:
        return None
    valid = (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and 0 < value <= MAX_RESHARPEN_ERROR
    )
    if not valid:
        raise InputError(
            f"{option} {value!r}: must be a width error in metres in (0, "
            f"{MAX_RESHARPEN_ERROR:g}] (a path's mean absolute width error "
            "over the samples the camera's correction trusts; e.g. 5e-05 "
            "for 50 um); leave it out never to re-sharpen on the error."
        )
    return float(value)


def meshcat_path(run_dir: str) -> str:
    """The Meshcat path a path's deposited stroke is drawn at: its run
    directory (``paths/NNN_<id>``) under ``MESHCAT_DRAWING``."""
    return f"{MESHCAT_DRAWING}/{run_dir.strip('/')}"


def resharpen_reasons(
    order: int,
    resharpen_every: int,
    resharpen_error: float | None,
    previous: DrawnPath | None,
) -> tuple[str, ...]:
    """Why the pencil is re-sharpened before path ``order`` (1, 2, ...),
    ``previous`` the path drawn before it: ``EVERY`` when ``order - 1`` is
    a multiple of ``resharpen_every``, ``WIDTH_ERROR`` when the previous
    path's ``trusted_error`` exceeds ``resharpen_error`` (m)."""
    if order <= 1 or previous is None:
        return ()
    reasons = []
    if resharpen_every and (order - 1) % resharpen_every == 0:
        reasons.append(EVERY)
    error = previous.trusted_error
    if resharpen_error is not None and error is not None:
        if error > resharpen_error:
            reasons.append(WIDTH_ERROR)
    return tuple(reasons)


def chain_run(
    this: Scenario,
    scenario: Scenario,
    start,
    order: int,
    count: int,
    resharpen_every: int,
    resharpen_error: float | None,
) -> None:
    """Make path ``order`` (1..``count``)'s scenario ``this`` start where
    the last path's run ended (``start``, joints in rad; None: the
    drawing's ``robot.initial_position``), home at the drawing's start.
    On a robot only the last path, and a path a re-sharpening may follow,
    return home (``motion.return_to_start``): the operator re-sharpens
    with the arm there."""
    home = scenario.robot.home_position or scenario.robot.initial_position
    this.robot.home_position = [float(v) for v in home]
    if start is not None:
        this.robot.initial_position = [float(v) for v in start]
    if isinstance(scenario.driver, Ur5eRtdeDriver):
        this.motion.return_to_start = bool(
            order == count
            or resharpen_error is not None
            or (resharpen_every and order % resharpen_every == 0)
        )


class ResharpenStop(InputError):
    """A robot's drawing stopped where the pencil needed re-sharpening and
    no operator could confirm it; the paths drawn so far are kept."""

    exit_code = 3


def operator_resharpens(order: int, label: str, why: str) -> None:
    """Wait for the operator at the terminal to re-sharpen the pencil
    before path ``order``; without a terminal, stop (``ResharpenStop``)."""
    message = f"re-sharpen the pencil before path {order} ({label}): {why}"
    if not sys.stdin.isatty():
        raise ResharpenStop(
            f"{message}; no terminal to confirm it on, so the drawing "
            "stopped there (the paths drawn are kept)."
        )
    try:
        input(f"{message}. Sharpen it, then press Enter (Ctrl-C stops): ")
    except EOFError:
        raise ResharpenStop(
            f"{message}; the terminal closed, so the drawing stopped there."
        ) from None


def draw_drawing(
    plan: DrawingPlan,
    scenario: Scenario,
    directory,
    run_dirs: list[str],
    *,
    correct_every: int = 1,
    resharpen_every: int = 0,
    resharpen_error: float | None = None,
    progress=None,
    planner=None,
    rules: CorrectionRules | None = None,
    meshcat=None,
    resharpen=None,
) -> Drawing:
    """Draw ``plan``'s paths in order; see the module's docstring.

    Args:
      directory: where each path's run log is written as it is drawn, at
        ``directory / run_dirs[k]``, so a drawing that stops keeps every
        finished path's run (and the stopped run's own log).
      correct_every: correct the estimate after every this-many paths (0:
        open loop).
      resharpen_every: re-sharpen after every this-many paths (0: never).
      resharpen_error: re-sharpen after a path whose mean absolute width
        error over the samples the correction trusts exceeds this (m);
        None: never.
      progress: called with the ``Drawing`` after each path, or None.
      rules: how the corrections act (``correct.CorrectionRules``; None:
        its defaults).
      planner: ``planner(reference, scenario) -> (Plan, unreachable)``
        plans a path for ``scenario`` (its ``tool.d0`` the estimated
        depth); None is the OCP (``plan_stroke``; a reference it cannot
        reach is planned as the closest stroke, with a warning).
      meshcat: a Meshcat to show the drawing forming in (simulation), or
        None.
      resharpen: on a robot, ``resharpen(order, label, why)`` returns once
        the operator has re-sharpened the pencil (None:
        ``operator_resharpens``); unused in simulation, where the world's
        pencil is sharpened.

    Raises:
      InputError: a bad ``correct_every``, ``resharpen_every`` or
        ``resharpen_error``.
      RunStopped: the robot stopped a run (its log is written first).
    """
    check_every(correct_every, "--correct-every", "correct the tip's depth")
    check_every(resharpen_every, "--resharpen-every", "re-sharpen")
    resharpen_error = check_resharpen_error(resharpen_error)
    hardware = isinstance(scenario.driver, Ur5eRtdeDriver)
    H, lens = calibrate_camera(scenario)
    sharpened = world_sharpened_depth(scenario)
    drawing = Drawing(
        plan=plan,
        paths=[],
        sheet=None,
        correct_every=correct_every,
        resharpen_every=resharpen_every,
        source="hardware" if hardware else "sim",
        rules=rules or CorrectionRules(),
        resharpen_error=resharpen_error,
    )
    rules = drawing.rules
    fit = WearFit(K_d=float(scenario.planning_model.K_d))
    estimate = float(scenario.tool.d0)
    carried = start = None
    for k, (path, name) in enumerate(zip(plan.paths, run_dirs, strict=True), 1):
        previous = drawing.paths[-1] if drawing.paths else None
        reasons = resharpen_reasons(
            k, resharpen_every, resharpen_error, previous
        )
        if reasons:
            _log.warning(
                "re-sharpen the pencil before path %d (%s): %s",
                k,
                path.label,
                _why(reasons, previous, resharpen_every, resharpen_error),
            )
            if hardware:
                (resharpen or operator_resharpens)(
                    k,
                    path.label,
                    _why(reasons, previous, resharpen_every, resharpen_error),
                )
            estimate, carried = float(scenario.tool.d0), None
            fit.sharpened()
        this = copy.deepcopy(scenario)
        this.tool.d0 = estimate
        chain_run(
            this, scenario, start, k, len(plan.paths), resharpen_every,
            resharpen_error,
        )  # fmt: skip
        # The view is the user's once the first path has aimed it.
        this.visualization.aim_camera &= k == 1
        if rules.refit_wear:
            this.planning_model.K_d = fit.K_d
        wear_rate = float(this.planning_model.K_d)
        if carried is not None:
            this = carry_wear(this, carried)
        else:
            sharpen_world(this, sharpened)
        start = time.perf_counter()
        planned, unreachable = (planner or plan_path)(path.reference, this)
        planning_time = time.perf_counter() - start
        shortfall = width_shortfall(path.reference, estimate, this)
        if unreachable:
            _log.warning(
                "%s: %s for the tip as estimated (d = %.4f mm): %s; "
                "drawing the closest stroke.",
                path.label,
                shortfall_words(shortfall),
                estimate * 1e3,
                "; ".join(unreachable),
            )
        notes = f"drawing {plan.source}, path {k} of {len(plan.paths)}"
        try:
            run = draw_stroke(
                this,
                planned,
                path.reference,
                H_paper_from_image=H,
                lens=lens,
                meshcat=meshcat,
                stroke_path=meshcat_path(name),
                iteration=k,
                notes=f"{notes}: {path.label}",
            )
        except RunStopped as stop:
            if stop.run.log is not None:
                write_run(stop.run.log, directory / name)
            raise
        write_run(run.log, directory / name)
        correction = None
        if correct_every and k % correct_every == 0:
            correction = depth_from_widths(
                run.log.widths["width"], planned, path.reference, this
            )
        after = float(planned.d[-1])
        if correction is not None:
            correction = limited(correction, rules.max_step)
            after = max(after + correction.applied, 0.0)
        fit.path(
            _planned_work(planned, estimate, wear_rate),
            None if correction is None else after,
        )
        world = None
        if run.world_tip_depth is not None:
            world = (float(run.true_tip_state[0, 0]), run.world_tip_depth)
        widths = np.asarray(run.log.widths["width"], dtype=float)
        drawing.paths.append(
            DrawnPath(
                order=k,
                path=path,
                run_dir=name,
                resharpened=bool(reasons),
                resharpened_because=reasons,
                predicted=(estimate, float(planned.d[-1])),
                estimated=(estimate, after),
                world=world,
                correction=correction,
                wear_rate=wear_rate,
                metric=error_metric(widths, path.reference.width),
                widths=widths,
                planning_time=planning_time,
                wall_time=run.wall_time,
                simulated_time=run.simulated_time,
                draw_wall_time=run.draw_wall_time,
                unreachable=unreachable,
                shortfall=shortfall,
                trusted_error=trusted_width_error(widths, path.reference),
            )
        )
        canvas = np.asarray(run.log.canvas)
        drawing.sheet = (
            canvas.copy()
            if drawing.sheet is None
            else np.minimum(drawing.sheet, canvas)
        )
        estimate, carried, start = after, run, run.end_position
        if progress is not None:
            progress(drawing)
    return drawing


def _why(reasons, previous, every: int, error: float | None) -> str:
    """The re-sharpening's reasons in words."""
    words = []
    if EVERY in reasons:
        words.append(f"every {every} paths")
    if WIDTH_ERROR in reasons:
        words.append(
            f"path {previous.order}'s width error "
            f"{previous.trusted_error * 1e6:.1f} um > {error * 1e6:.1f} um"
        )
    return "; ".join(words)


def plan_path(reference, scenario):
    """(the OCP's plan of ``reference`` for ``scenario``, why it is
    unreachable): the closest stroke when it cannot be reached."""
    config = copy.deepcopy(scenario.planner)
    config.on_unreachable = "warn"
    result = plan_scenario(
        reference, scenario, config=config, log_unreachable=False
    )
    return result.plan, list(result.stats["unreachable"])


def _planned_work(planned, start: float, wear_rate: float) -> float:
    """The plan's work sum F |dxy| (N m): its predicted wear from
    ``start`` (m) over the K_d it was planned with."""
    if wear_rate <= 0:
        return 0.0
    return max(float(planned.d[-1]) - start, 0.0) / wear_rate
