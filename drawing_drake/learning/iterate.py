"""Iterative learning: plan, draw, photograph, measure, refit, again.

Iteration j plans the reference with the current estimates (warm-started
from the last plan), draws it on the station, measures its widths in the
photograph, and refits the force map (theta, theta0) from every force
sample so far and the wear K_d from every stroke so far. Closed loop the
force map is the loop's: each stroke starts from the plane the last one
estimated, and theta and theta0 are not refitted. Only measured
ports and images are read; the world's truth never is.

The force samples fitted are those pressing by the measured pose
(penetration > 0), not by the measured force: with a sensor whose noise is
comparable to the force (the UR5e's own, 1.75 N), choosing by the force
drops a light press's low readings and flattens theta.

The sharpened depth d0 is learned too (``correct_d0``, with re-sharpening):
the wear fit's two parameters are K_d and d0, so a d0 stated wrongly (it
is hard to measure on a real pencil) is corrected from the widths, and the
next stroke is planned from the corrected tip. The world's pencil is
sharpened as before, whatever the estimate says.

Re-sharpening: the paper learns "after every iterative attempt of the
stroke", each stroke "independent, and not drawn over the previous", and
sharpens the pencil to its initial state after its offline fit. We read that
as each iteration starting from the sharpened tip (``resharpen=True``, the
default). With ``resharpen=False`` the wear carries over: the world's tip
starts where the last stroke left it, and the planner starts from its own
prediction of that.
"""

import copy
import dataclasses as dc
import logging
import math
import re

import numpy as np

from drawing_drake.errors import InputError
from drawing_drake.learning.fits import (
    fit_force,
    fit_wear,
    run_penetration,
    width_systematic,
)
from drawing_drake.measurement.raster import (
    describe_V,
    error_metric,
    excluded_near_features,
)
from drawing_drake.planning.ocp import plan_stroke
from drawing_drake.run import (
    Run,
    RunStopped,
    carry_wear,
    draw_stroke,
    sharpen_world,
    world_sharpened_depth,
)
from drawing_drake.runlog import write_run
from drawing_drake.scenario import Scenario
from drawing_drake.stroke import ReferenceStroke

_log = logging.getLogger(__name__)


@dc.dataclass
class IterationRecord:
    """One iteration: its error and the estimates learned after it."""

    iteration: int
    V: float  # The paper's error metric (m); NaN when not measured.
    mae: float  # Mean absolute width error (m); NaN when not measured.
    theta: float
    theta0: float
    K_d: float
    theta_interval: float
    K_d_interval: float
    # The most a systematic camera error of ``widths.SYSTEMATIC_PX`` moves
    # K_d (1/N): ``fits.Fit.bounds``.
    K_d_bound: float = math.nan
    photo: np.ndarray | None = None
    # Samples with a measured width, of all; V is NaN when fewer than half.
    widths_found: int | None = None
    samples: int | None = None
    # The sharpened depth the next stroke is planned from (m).
    d0: float = math.nan
    # A closed-loop stroke's re-plan wall times (s); empty open loop.
    replan_times: tuple = ()
    # RMS of the world's force less the force planned before the stroke
    # (N); NaN where the world is not simulated.
    force_error: float = math.nan

    @property
    def V_text(self) -> str:
        """``1.23`` (mm) or ``not measured (k of N widths found)``."""
        if math.isnan(self.V):
            return (
                f"not measured ({self.widths_found} of {self.samples} "
                "widths found)"
            )
        return f"{self.V * 1e3:.2f}"


def learn_iteratively(
    scenario: Scenario,
    reference: ReferenceStroke,
    iterations: int,
    *,
    out_dir=None,
    resharpen: bool = True,
    correct_d0: bool = True,
    keep_photos=(),
    progress: str | None = None,
    progress_position: int = 0,
    closed_loop=None,
) -> list[IterationRecord]:
    """Run ``iterations`` plan-draw-measure-learn cycles; see the module.

    Args:
      out_dir: where to write each iteration's run log (iteration_NN), or
        None.
      closed_loop: a ``ClosedLoopConfig``: each stroke is re-planned while
        it is drawn (``systems.stroke_replanner``), starting from the last
        stroke's estimate of the surface plane, and the force map is left
        to it (theta, theta0 stay; the wear is learned); None draws open
        loop.
      correct_d0: fit the sharpened depth d0 with K_d and plan from it
        (with ``resharpen`` only: a carried tip starts elsewhere).
      keep_photos: iteration numbers whose photograph the records keep.
      progress: a label for a progress bar over the iterations (shown on
        an interactive terminal), or None for none; ``progress_position``
        is its line, for several at once.
    """
    if not (isinstance(iterations, int) and iterations >= 1):
        raise InputError(
            f"iterations = {iterations!r}: must be an integer >= 1."
        )
    model = copy.deepcopy(scenario.planning_model)
    tool_estimate = copy.deepcopy(scenario.tool)
    world = copy.deepcopy(scenario.world)
    sharpened_depth = world_sharpened_depth(scenario)
    penetration, force = [], []
    strokes, systematics = [], []
    plan = None
    carried = None
    estimate = None
    warned = set()
    records = []
    span = 1.5 * 2 * float(np.max(reference.width))
    edges = excluded_near_features(reference, span)
    bar = _bar(progress, iterations, progress_position)
    for j in range(1, iterations + 1):
        config = copy.deepcopy(scenario.planner)
        config.on_unreachable = "warn"
        result = plan_stroke(
            reference,
            tool_estimate,
            model,
            surface=scenario.surface_map,
            config=config,
            warm_start=plan,
            sheet=scenario.paper.size,
            log_unreachable=False,
        )
        plan = result.plan
        # The same stroke is re-planned every iteration: say why it is
        # unreachable once, unless the reason changes (not just its
        # figures, which move as the model is learned).
        unreachable = "; ".join(result.stats["unreachable"])
        reason = re.sub(r"\d[\d.]*", "#", unreachable)
        if unreachable and reason not in warned:
            warned.add(reason)
            _log.warning(
                "iteration %d: the reference is unreachable: %s. Planning "
                "the closest stroke.",
                j,
                unreachable,
            )
        this = copy.deepcopy(scenario)
        this.planning_model = copy.deepcopy(model)
        this.tool = copy.deepcopy(tool_estimate)
        this.world = copy.deepcopy(world)
        if carried is not None:
            this = carry_wear(this, carried)
        else:
            sharpen_world(this, sharpened_depth)
        stroke_loop = closed_loop
        if closed_loop is not None and estimate is not None:
            stroke_loop = dc.replace(closed_loop, prior=estimate)
        try:
            run = draw_stroke(
                this, plan, reference, iteration=j, closed_loop=stroke_loop
            )
        except RunStopped as stop:
            # What the robot drew before it stopped is the user's data.
            if out_dir is not None and stop.run.log is not None:
                write_run(stop.run.log, f"{out_dir}/iteration_{j:02d}")
            raise
        if out_dir is not None:
            write_run(run.log, f"{out_dir}/iteration_{j:02d}")
        metric = error_metric(run.log.widths["width"], reference.width)
        _learn(run, scenario, penetration, force, strokes, systematics, edges)
        depth = np.concatenate(penetration)
        force_fit = fit_force(depth, np.concatenate(force), contact=depth > 0)
        theta, theta0 = (float(v) for v in force_fit.values)
        spread = float(force_fit.intervals[0])
        if closed_loop is not None:
            # The loop reads the force map during the stroke and the next
            # stroke starts from its plane: refitting theta too would take
            # up the same error twice, and the loop's heights follow the
            # surface the map lacks, which biases the fit.
            estimate = run.surface_estimate
        elif theta >= 0:
            _log.warning(
                "iteration %d: the force fit gave theta = %.4g N/m >= 0 "
                "(nonphysical); keeping theta = %.4g.",
                j,
                theta,
                model.theta,
            )
        elif spread > FORCE_TRUST * abs(theta):
            _log.warning(
                "iteration %d: the force fit's theta = %.4g +- %.3g N/m (95 "
                "%%) is too uncertain to plan with (over %d %%; a noisy "
                "sensor and little pressing); keeping theta = %.4g, theta0 "
                "= %.3g.",
                j,
                theta,
                spread,
                round(100 * FORCE_TRUST),
                model.theta,
                model.theta0,
            )
        else:
            model.theta, model.theta0 = theta, theta0
        fit_d0 = correct_d0 and resharpen
        wear_fit = fit_wear(
            strokes,
            scenario.tool,
            config.width_model,
            fit_d0=fit_d0,
            width_systematic=systematics,
        )
        model.K_d = max(float(wear_fit.values[0]), 0.0)
        if fit_d0:
            tool_estimate.d0 = _corrected_d0(
                j, float(wear_fit.values[1]), tool_estimate.d0, scenario.tool
            )
        if not metric["measured"]:
            _log.warning(
                "iteration %d: %s; the stroke was not found along most of "
                "the reference.",
                j,
                describe_V(metric),
            )
        elif records and metric["V_m"] > 2.0 * records[-1].V:
            _log.warning(
                "iteration %d diverges: V = %.4g mm after %.4g mm; learned "
                "theta = %.4g N/m, K_d = %.4g 1/N.",
                j,
                metric["V_m"] * 1e3,
                records[-1].V * 1e3,
                model.theta,
                model.K_d,
            )
        records.append(
            IterationRecord(
                iteration=j,
                V=metric["V_m"],
                mae=metric["mae_m"],
                theta=model.theta,
                theta0=model.theta0,
                K_d=model.K_d,
                theta_interval=float(force_fit.intervals[0]),
                K_d_interval=float(wear_fit.intervals[0]),
                K_d_bound=float(wear_fit.bounds[0]),
                d0=tool_estimate.d0,
                photo=run.log.canvas if j in keep_photos else None,
                widths_found=metric["samples_measured"],
                samples=metric["samples"],
                replan_times=tuple(r.wall_time for r in run.replans),
                force_error=float(
                    np.sqrt(np.mean((run.true_force - plan.force) ** 2))
                ),
            )
        )
        _log.info(
            "gamma %.0f deg, iteration %d: %s, MAE %.4f mm; learned "
            "theta %.1f N/m, theta0 %.3f N, K_d %.3g 1/N",
            math.degrees(scenario.tool.gamma),
            j,
            describe_V(metric),
            metric["mae_m"] * 1e3,
            model.theta,
            model.theta0,
            model.K_d,
        )
        if not resharpen:
            # The pencil carries its wear (the run path keeps the world's);
            # the planner starts from its own prediction of it.
            carried = run
            tool_estimate.d0 = float(plan.d[-1])
        if bar is not None:
            bar.set_postfix_str(describe_V(metric, digits=2))
            bar.update()
    if bar is not None:
        bar.close()
    return records


#: A force fit whose theta's 95 % half-width is over this fraction of
#: |theta| is not planned with: the estimate so far is kept.
FORCE_TRUST = 0.5

#: A fitted d0 outside this many times the stated one is not believed.
D0_TRUST = 4.0


def _corrected_d0(iteration, fitted, current, stated) -> float:
    """The fitted d0 (m), unless it is far from the stated one."""
    if stated.d0 / D0_TRUST <= fitted <= stated.d0 * D0_TRUST:
        return fitted
    _log.warning(
        "iteration %d: the wear fit gave d0 = %.4g mm, beyond %gx the "
        "stated %.4g mm; keeping d0 = %.4g mm.",
        iteration,
        fitted * 1e3,
        D0_TRUST,
        stated.d0 * 1e3,
        current * 1e3,
    )
    return current


def _bar(label, total, position):
    import sys

    if label is None or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="iteration", position=position)


def _learn(run: Run, scenario, penetration, force, strokes, systematics, edges):
    measured = run.log.measured
    penetration.append(run_penetration(measured, scenario.surface_map))
    force.append(np.asarray(measured["force"], float))
    widths = np.array(run.log.widths["width"], dtype=float)
    widths[edges] = np.nan
    strokes.append((measured, widths))
    systematics.append(width_systematic(run.log))
