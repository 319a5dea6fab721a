"""The stroke planner: the condensed OCP (``ocp_problem``) planned by one of
three solvers, all from the same initial guess (``initial_guess`` or a warm
start, after ``heading.choose_heading_branches``):

- ``ipm`` (default, ``banded_ipm.py``): a primal-dual interior-point
  method on the problem's own arrays, whose Newton step is one banded
  LAPACK solve, O(N); it keeps every bound strictly.
- ``snopt`` and ``ipopt`` (``nlp.py``): the NLP as a MathematicalProgram
  (``program.py``) with the width terms as symbolic costs, solved by SNOPT
  (full-memory quasi-Newton Hessian) or IPOPT (200 limited-memory updates,
  exact bounds). The plan is theirs: their own status and iterations go
  into the stats, and a failure raises PlanningError with that status; no
  other solver is run for them. They are far slower than the IPM, whose
  Newton model sees the cost's curvature (five decades) at once while
  their quasi-Newton Hessians must learn it (docs/planning.md,
  scripts/bench_nlp.py).

``planner.time_limit`` bounds every solver's wall time; reaching it raises
PlanningError naming the limit. scripts/bench_ocp.py compares the IPM with
CasADi + FATROP and + IPOPT (exact Hessians) on the same problem.
"""

import dataclasses as dc
import logging
import time

import numpy as np

from drawing_drake import tool
from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.errors import InputError
from drawing_drake.planning.banded_ipm import solve_banded_ipm
from drawing_drake.planning.heading import choose_heading_branches
from drawing_drake.planning.nlp import solve_nlp
from drawing_drake.planning.nominal import predict_tip_depth
from drawing_drake.planning.ocp_problem import (
    PlannerConfig,
    PlanningError,
    StrokeProblem,
    initial_guess,
    make_problem,
    reachability_problems,
)
from drawing_drake.planning.plan import Plan, plan_from_states
from drawing_drake.planning.plan_check import check_on_sheet
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.stroke import ReferenceStroke

_log = logging.getLogger(__name__)


@dc.dataclass
class PlanResult:
    """A plan and how it was made (``stats.json``)."""

    plan: Plan
    stats: dict


def _resample(plan: Plan, t: np.ndarray):
    return np.interp(t, plan.t, plan.z), np.interp(t, plan.t, plan.psi)


def plan_scenario(
    reference: ReferenceStroke,
    scenario,
    *,
    config: PlannerConfig | None = None,
    warm_start: Plan | None = None,
    log_unreachable: bool = True,
) -> PlanResult:
    """``plan_stroke`` with ``scenario``'s tool, planning model, surface
    map and sheet (``paper.size``), and its ``planner`` unless ``config``
    is given."""
    return plan_stroke(
        reference,
        scenario.tool,
        scenario.planning_model,
        surface=scenario.surface_map,
        config=scenario.planner if config is None else config,
        warm_start=warm_start,
        sheet=scenario.paper.size,
        log_unreachable=log_unreachable,
    )


def plan_stroke(
    reference: ReferenceStroke,
    tool_config: ToolConfig,
    model: PlanningModelConfig,
    *,
    surface: SurfaceMap | None = None,
    config: PlannerConfig | None = None,
    warm_start: Plan | None = None,
    sheet: list[float] | None = None,
    log_unreachable: bool = True,
    nominal_force=None,
    hold_psi: bool = False,
    z_before: float | None = None,
    deadline: float | None = None,
) -> PlanResult:
    """Plan ``reference`` with the planning model; see the module docstring.

    ``nominal_force``: F_nom per sample (N) instead of
    ``config.nominal_force``; ``hold_psi``: psi held at ``warm_start``'s
    (z alone is planned); ``z_before``: the height (m) sent just before
    the first sample, tied to it by the z speed term. All three are for
    a window of a stroke being drawn (``systems.stroke_replanner``), as
    is ``deadline``: a ``time.perf_counter()`` instant at which the IPM
    returns its iterate (status "deadline"; ignored by SNOPT and IPOPT).

    ``sheet``: the paper's ``paper.size`` [along x, along y] (m), when
    given; every sample of a planned stroke presses, so a reference that
    leaves the sheet is refused.

    ``log_unreachable``: warn when ``config.on_unreachable`` is "warn" and
    the reference is unreachable (``stats["unreachable"]`` lists why
    either way); a caller that re-plans one stroke says it once itself.

    Raises:
      InputError: a reference off the ``sheet``.
      PlanningError: an unreachable reference (with the numbers), bad
        bounds, or a solver failure (with the solver's own status).
    """
    if sheet is not None:
        check_on_sheet(
            reference.x, reference.y, sheet, t=reference.t, what="reference"
        )
    surface = surface or SurfaceMap()
    config = config or PlannerConfig()
    start = time.perf_counter()
    if hold_psi and warm_start is None:
        raise InputError("hold_psi: psi is held at a warm start's; give one.")
    problem = make_problem(
        reference, tool_config, model, surface, config, nominal_force
    )
    if z_before is not None:
        problem = dc.replace(problem, z_before=float(z_before))
    problems = reachability_problems(problem)
    if problems:
        message = "the reference is unreachable: " + "; ".join(problems) + "."
        if config.on_unreachable == "error":
            raise PlanningError(message)
        if log_unreachable:
            _log.warning("%s Planning the closest stroke.", message)
    heading = None
    if warm_start is not None:
        z0, psi0 = _resample(warm_start, reference.t)
        lower, upper = problem.z_bounds
        z0 = np.clip(z0, lower, upper)
        psi0 = np.abs(psi0)
        heading = np.interp(reference.t, warm_start.t, warm_start.headings())
    else:
        z0, psi0 = initial_guess(problem)
    held_psi = psi0
    problem, psi0 = choose_heading_branches(problem, psi0, heading)
    if hold_psi and problem.psi_max > 0:
        # The width depends on |psi| alone, so the held one is the warm
        # start's, whatever branches the heading search chose.
        psi0 = np.clip(held_psi, 0.0, problem.psi_max)
        problem = dc.replace(problem, fixed_psi=psi0)
    built = time.perf_counter()
    if config.solver == "ipm":
        z, psi, iterations, status = solve_banded_ipm(
            problem, z0, psi0, deadline
        )
    else:
        solution = solve_nlp(problem, z0, psi0, config.solver)
        z, psi = solution.z, solution.psi
        iterations, status = solution.iterations, solution.status
    solved = time.perf_counter()
    plan = assemble_plan(problem, z, psi)
    stats = {
        "solver": config.solver,
        "status": status,
        "success": True,
        "cost": problem.cost(z, psi),
        "iterations": iterations,
        "build_time_s": built - start,
        "solve_time_s": solved - built,
        "N": problem.size - 1,
        "model": {
            "m": tool_config.m,
            "gamma": tool_config.gamma,
            "d0": tool_config.d0,
            "theta": model.theta,
            "theta0": model.theta0,
            "K_d": model.K_d,
            "dt": reference.dt,
            "surface_map": dc.asdict(surface),
        },
        "weights": dc.asdict(config),
        "unreachable": problems,
    }
    return PlanResult(plan=plan, stats=stats)


def assemble_plan(problem: StrokeProblem, z, psi) -> Plan:
    """The plan of (z, psi), its predictions recomputed with ``tool``."""
    reference = problem.reference
    model, tool_config = problem.model, problem.tool
    force = tool.contact_force(z, problem.z_ref, model.theta, model.theta0)
    d = predict_tip_depth(
        reference.x, reference.y, force, tool_config.d0, model.K_d
    )
    alpha, beta = tool.ellipse_axes(d, tool_config.m, tool_config.gamma)
    law = (
        tool.swept_width
        if problem.config.width_model == "swept"
        else tool.deposition_width
    )
    # The plan's psi carries the chosen sign, so its headings are the
    # pencil's; the width laws depend on |psi| on the branch used.
    signed = psi if problem.sign is None else problem.sign * psi
    width = law(alpha, beta, signed)
    return plan_from_states(
        reference.t, reference.x, reference.y, z, signed, force, d, width
    )
