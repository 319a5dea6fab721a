"""SNOPT or IPOPT on the stroke NLP, solved from the planner's guess.

The program is ``program.build_linear_part``'s (z, d in mm, psi in rad,
the linear wear, the bounds and the fixed quadratic costs) plus the width
terms dt ((W - W_ref) / sigma_W)^2. Each solver reports its own status and
iteration count (read from its print file), stops at
``planner.time_limit`` (SNOPT's "Time limit" under "Timing level" 3,
IPOPT's ``max_wall_time``), and a point it returns is checked against the
program's bounds before it becomes a plan: any failure raises
PlanningError with the solver's own status.
"""

import dataclasses as dc
import logging
import re
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.solvers import (
    CommonSolverOption,
    IpoptSolver,
    SnoptSolver,
    SolverOptions,
)

from drawing_drake.planning.ocp_problem import (
    PlanningError,
    StrokeProblem,
    time_limit_error,
)
from drawing_drake.planning.program import MM, OcpProgram, build_linear_part

_log = logging.getLogger(__name__)

#: SNOPT's info codes (its manual, section 8.6) and what they mean.
SNOPT_INFO = {
    1: "optimality conditions satisfied",
    2: "feasible point found",
    3: "requested accuracy could not be achieved",
    11: "infeasible linear constraints",
    12: "infeasible linear equalities",
    13: "nonlinear infeasibilities minimized",
    14: "infeasibilities minimized",
    21: "unbounded objective",
    22: "constraint violation limit reached",
    31: "iteration limit reached",
    32: "major iteration limit reached",
    33: "the superbasics limit is too small",
    34: "time limit reached",
    41: "current point cannot be improved",
    42: "singular basis",
    43: "cannot satisfy the general constraints",
    44: "ill-conditioned null-space basis",
    51: "incorrect objective derivatives",
    52: "incorrect constraint derivatives",
    56: "irregular or badly scaled problem functions",
    61: "undefined function at the first feasible point",
    62: "undefined function at the initial point",
    63: "unable to proceed into undefined region",
    71: "terminated during function evaluation",
    74: "terminated from monitor routine",
    84: "not enough real storage",
}
SNOPT_TIME_LIMIT = 34
#: SNOPT's Hessian and IPOPT's limited-memory history (see ``_options``).
SNOPT_HESSIAN = "Hessian full memory"
IPOPT_HISTORY = 200
IPOPT_WALL_TIME_EXCEEDED = "Wall time exceeded"
#: Slack on the general linear constraints (wear, rates), in the program's
#: units (mm, rad): an interior-point solver satisfies them to its own
#: tolerance, never to the last bit. Bounds on variables get none.
LINEAR_SLACK = 1e-9


@dc.dataclass
class NlpSolution:
    """What SNOPT or IPOPT returned, checked."""

    z: np.ndarray  # (N + 1,) heights (m)
    psi: np.ndarray  # (N + 1,) |psi| (rad) on the chosen branches
    iterations: int  # major iterations (SNOPT) or iterations (IPOPT)
    status: str  # the solver's own


def add_symbolic_width_costs(program: OcpProgram, problem) -> None:
    """The width terms as one symbolic Expression cost per sample, by the
    problem's own width law."""
    weight = problem.dt / problem.config.width_tolerance**2
    # numpy flags "invalid" after its loops over Expressions: meaningless
    # for symbolic values (see tool.py).
    with np.errstate(invalid="ignore"):
        for t in range(problem.size):
            width = problem.width(program.d[t] / MM, program.psi[t])
            error = width - problem.reference.width[t]
            program.prog.AddCost(weight * error * error)


def _options(solver_name: str, time_limit, print_file: Path, size: int):
    """The solver's options; ``size``: the number of variables."""
    options = SolverOptions()
    options.SetOption(CommonSolverOption.kPrintFileName, str(print_file))
    if solver_name == "snopt":
        sid = SnoptSolver().solver_id()
        options.SetOption(sid, "Superbasics limit", size + 1)
        # A dense quasi-Newton Hessian: SNOPT's default for over 75
        # nonlinear variables is limited memory, which cannot learn this
        # cost's curvature (five decades): 10,000 major iterations (the
        # limit) at N = 50 against 102 (scripts/bench_nlp.py).
        options.SetOption(sid, SNOPT_HESSIAN, "")
        options.SetOption(sid, "Major iterations limit", 10000)
        options.SetOption(sid, "Iterations limit", 1000000)
        options.SetOption(sid, "Major optimality tolerance", 1e-6)
        options.SetOption(sid, "Major feasibility tolerance", 1e-10)
        options.SetOption(sid, "Minor feasibility tolerance", 1e-10)
        if time_limit is not None:
            # SNOPT ignores its Time limit unless it times itself.
            options.SetOption(sid, "Timing level", 3)
            options.SetOption(sid, "Time limit", float(time_limit))
    else:
        sid = IpoptSolver().solver_id()
        options.SetOption(sid, "tol", 1e-7)
        options.SetOption(sid, "max_iter", 5000)
        options.SetOption(sid, "print_level", 0)
        options.SetOption(sid, "file_print_level", 3)
        # Drake's IPOPT has no exact Hessian: with its default 6
        # limited-memory updates it stops in ERROR_IN_STEP_COMPUTATION at
        # N = 50; with 200 it converges there (scripts/bench_nlp.py).
        options.SetOption(sid, "limited_memory_max_history", IPOPT_HISTORY)
        # Exact bounds: IPOPT's default relaxes them by 1e-8 relative.
        options.SetOption(sid, "bound_relax_factor", 0.0)
        options.SetOption(sid, "honor_original_bounds", "yes")
        if time_limit is not None:
            options.SetOption(sid, "max_wall_time", float(time_limit))
    return options


def _iterations(solver_name: str, print_file: Path) -> int:
    """The iteration count from the solver's print file; -1 if absent."""
    pattern = (
        r"No\. of major iterations\s+(\d+)"
        if solver_name == "snopt"
        else r"Number of Iterations\.*:\s*(\d+)"
    )
    found = re.findall(pattern, print_file.read_text(errors="replace"))
    return int(found[-1]) if found else -1


def _own_status(solver_name: str, result) -> tuple[str, bool]:
    """(the solver's status in words, whether it is its time limit)."""
    details = result.get_solver_details()
    if solver_name == "snopt":
        meaning = SNOPT_INFO.get(details.info, "see SNOPT's manual")
        return f"SNOPT info {details.info} ({meaning})", (
            details.info == SNOPT_TIME_LIMIT
        )
    name = details.ConvertStatusToString()
    return f"IPOPT status {details.status} ({name})", (
        name == IPOPT_WALL_TIME_EXCEEDED
    )


def bound_violations(program: OcpProgram, x) -> list[str]:
    """Each bound of ``program`` that ``x`` breaks, in words; empty if none.

    Bounding boxes are held exactly; general linear constraints to
    LINEAR_SLACK (mm or rad).
    """
    prog = program.prog
    found = []
    for kind, bindings, slack in (
        ("bound", prog.bounding_box_constraints(), 0.0),
        ("linear constraint", prog.linear_constraints(), LINEAR_SLACK),
        ("equality", prog.linear_equality_constraints(), LINEAR_SLACK),
    ):
        for binding in bindings:
            value = prog.EvalBinding(binding, x)
            evaluator = binding.evaluator()
            low, high = evaluator.lower_bound(), evaluator.upper_bound()
            excess = np.maximum(low - value, value - high)
            worst = int(np.argmax(excess))
            if excess[worst] > slack:
                name = binding.variables()[0].get_name().split("(")[0]
                found.append(
                    f"{kind} on {name} broken by {excess[worst]:.3g} at row "
                    f"{worst} (value {value[worst]!r}, bounds [{low[worst]!r}"
                    f", {high[worst]!r}])"
                )
    return found


def solve_nlp(
    problem: StrokeProblem, z0, psi0, solver_name: str, *, add_width=None
) -> NlpSolution:
    """SNOPT or IPOPT on the NLP from (z0 m, psi0 rad); see the module.

    ``add_width(program, problem)`` adds the width terms (default
    ``add_symbolic_width_costs``); scripts/bench_nlp.py compares another.

    Raises:
      PlanningError: the solver failed or reached ``time_limit``, or its
        point breaks a bound.
    """
    program = build_linear_part(problem)
    prog = program.prog
    if program.psi is not None:
        (add_width or add_symbolic_width_costs)(program, problem)
    guess = np.zeros(prog.num_vars())
    guess[program.z_index] = MM * z0
    guess[program.d_index] = MM * problem.depth(z0)
    if program.psi is not None:
        guess[program.psi_index] = psi0
    limit = problem.config.time_limit
    solver = SnoptSolver() if solver_name == "snopt" else IpoptSolver()
    with tempfile.TemporaryDirectory(prefix="drawing-drake-nlp-") as folder:
        print_file = Path(folder) / f"{solver_name}.out"
        options = _options(solver_name, limit, print_file, prog.num_vars())
        start = time.perf_counter()
        result = solver.Solve(prog, guess, options)
        elapsed = time.perf_counter() - start
        iterations = _iterations(solver_name, print_file)
    status, timed_out = _own_status(solver_name, result)
    size = f"{prog.num_vars()} variables, {problem.size} samples"
    if timed_out:
        raise time_limit_error(limit, solver_name, iterations, elapsed)
    if not result.is_success():
        raise PlanningError(
            f"{solver_name} failed on the stroke OCP from the initial guess: "
            f"{status}, {result.get_solution_result()}, after {iterations} "
            f"iterations; {size}. Check the reference's reachability and "
            "the planner's bounds (force, z speed, psi rate), or plan with "
            "the default solver (ipm)."
        )
    x = result.get_x_val()
    broken = bound_violations(program, x)
    if broken:
        raise PlanningError(
            f"{solver_name} returned a point that breaks the OCP's bounds "
            f"({status}): " + "; ".join(broken) + f"; {size}. No plan."
        )
    psi = x[program.psi_index] if program.psi is not None else psi0
    return NlpSolution(x[program.z_index] / MM, psi, iterations, status)
