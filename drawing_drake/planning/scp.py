"""Gauss-Newton sequential convex programming over Clarabel.

The cost is a sum of squares and the constraints are linear, so each
iteration linearises the width and solves a convex QP with Clarabel, inside
one MathematicalProgram whose width terms are updated in place; a
backtracking line search on the true cost keeps every step a descent.
"""

import math
import time

import numpy as np
from pydrake.solvers import ClarabelSolver, SolverOptions

from drawing_drake.planning.banded_ipm import _clip_2x2, _width_derivatives
from drawing_drake.planning.ocp_problem import (
    StrokeProblem,
    time_limit_error,
)
from drawing_drake.planning.program import MM, build_linear_part, check_result


def _clarabel_options(tolerance: float = 1e-10) -> SolverOptions:
    """Clarabel's gap and feasibility tolerances set to ``tolerance``.

    The last SCP iterations compare costs to 1e-9 relative, so their QPs are
    solved to 1e-10; early ones, far from the optimum, to 1e-7, which saves
    a third of Clarabel's iterations.
    """
    options = SolverOptions()
    sid = ClarabelSolver().solver_id()
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
        options.SetOption(sid, name, tolerance)
    return options


def _width_model_terms(problem, d_mm, psi, scale):
    """Convex quadratic models of each sample's width cost (r^2, r = scale
    (W - W_ref)) in (d_mm, psi) around the current point.

    The Hessian 2 (a a^T + r grad^2 r) is Newton's; where r grad^2 r makes a
    2x2 block indefinite its negative eigenvalue is clipped, so the QP stays
    convex (Gauss-Newton's a a^T alone converges only linearly here: the
    widths near the corner keep residuals at the optimum). The swept law
    uses Gauss-Newton. The width law's derivatives and the clipping are the
    interior-point method's.

    Returns (H (n, 2, 2), b (n, 2), c (n,)) for 0.5 v'Hv + b'v + c.
    """
    width, g_d, g_psi, cross, curve = _width_derivatives(problem, d_mm, psi)
    residual = width - problem.reference.width
    r = scale * residual
    w = 2 * scale * scale
    # The swept law uses Gauss-Newton.
    newton = residual * (problem.config.width_model == "paper")
    p, q, s = _clip_2x2(
        w * g_d * g_d,
        w * (g_d * g_psi + newton * cross),
        w * (g_psi * g_psi + newton * curve),
    )
    H = np.stack([np.stack([p, q], 1), np.stack([q, s], 1)], 1)
    v = np.stack([d_mm, psi], axis=1)
    g = 2 * r[:, None] * scale * np.stack([g_d, g_psi], axis=1)
    Hv = np.einsum("nij,nj->ni", H, v)
    b = g - Hv
    c0 = (
        r * r - np.einsum("ni,ni->n", g, v) + 0.5 * np.einsum("ni,ni->n", v, Hv)
    )
    return H, b, c0


def _solve_working_set(solver, program, guess, options, points, problem):
    """Solve the QP with only the inequality rows near activity.

    Rows far from their bounds at the current point (and at the last QP's
    solution) are left out (bounds set to infinity, which the conic parse
    drops); any row the solution then violates is put back and the QP
    solved again, so the answer is the full QP's.
    """
    near = []
    for inequality in program.inequalities:
        mask = np.zeros(inequality.lower.shape, dtype=bool)
        for z_mm, psi in points:
            values = inequality.values(z_mm, psi)
            mask |= values < inequality.lower + inequality.margin
            mask |= values > inequality.upper - inequality.margin
        near.append(mask)
    for _ in range(8):
        for inequality, mask in zip(program.inequalities, near, strict=True):
            evaluator = inequality.binding.evaluator()
            evaluator.UpdateLowerBound(
                np.where(mask, inequality.lower, -np.inf)
            )
            evaluator.UpdateUpperBound(np.where(mask, inequality.upper, np.inf))
        result = solver.Solve(program.prog, guess, options)
        check_result(result, "Clarabel", problem, program.prog)
        x = result.get_x_val()
        z_mm = x[program.z_index]
        psi = x[program.psi_index]
        added = False
        for inequality, mask in zip(program.inequalities, near, strict=True):
            values = inequality.values(z_mm, psi)
            broken = (values < inequality.lower - 1e-9) | (
                values > inequality.upper + 1e-9
            )
            if np.any(broken & ~mask):
                mask |= broken
                added = True
        if not added:
            return result
    return result


def solve_scp(problem: StrokeProblem, z0, psi0):
    """Gauss-Newton SCP; returns (z m, psi, iterations, status).

    ``problem.config.time_limit`` (s), when set, is checked between
    iterations: an iteration that ends past it without converging raises
    PlanningError (one QP is never interrupted).
    """
    start = time.perf_counter()
    program = build_linear_part(problem)
    prog = program.prog
    c = problem.config
    dt, n = problem.dt, problem.size
    z, psi = z0.copy(), psi0.copy()
    cost = problem.cost(z, psi)
    if program.psi is None:
        result = ClarabelSolver().Solve(prog, None, _clarabel_options())
        check_result(result, "Clarabel", problem, prog)
        return result.GetSolution(program.z) / MM, psi, 1, "solved (QP)"
    scale = math.sqrt(dt) / c.width_tolerance
    costs = [
        prog.AddQuadraticCost(
            np.eye(2),
            np.zeros(2),
            0.0,
            [program.d[t], program.psi[t]],
            is_convex=True,
        )
        for t in range(n)
    ]
    solver = ClarabelSolver()
    loose, tight = _clarabel_options(1e-7), _clarabel_options(1e-10)
    options = loose
    points = []
    status = "iteration limit"
    iteration = 0
    for iteration in range(1, c.max_iterations + 1):  # noqa: B007
        d_mm = MM * problem.depth(z)
        H, b, c0 = _width_model_terms(problem, d_mm, psi, scale)
        for t, binding in enumerate(costs):
            # PSD by construction (projected per sample).
            binding.evaluator().UpdateCoefficients(
                H[t], b[t], c0[t], is_convex=True
            )
        guess = np.zeros(prog.num_vars())
        guess[program.z_index] = MM * z
        guess[program.psi_index] = psi
        guess[program.d_index] = d_mm
        points.append((MM * z, psi))
        result = _solve_working_set(
            solver, program, guess, options, points, problem
        )
        x = result.get_x_val()
        z_new = x[program.z_index] / MM
        psi_new = x[program.psi_index]
        points = [(MM * z_new, psi_new)]
        step = 1.0
        while True:
            z_try = z + step * (z_new - z)
            psi_try = psi + step * (psi_new - psi)
            new_cost = problem.cost(z_try, psi_try)
            if new_cost <= cost or step < 1e-3:
                break
            step *= 0.5
        decrease = cost - new_cost
        if decrease < 0:
            status = "converged (no descent left)"
            break
        z, psi = z_try, psi_try
        cost = new_cost
        relative = decrease / max(cost, 1e-12)
        if relative <= c.tolerance and options is tight:
            status = "converged"
            break
        if relative < 1e-5:
            options = tight
        elapsed = time.perf_counter() - start
        if c.time_limit is not None and elapsed > c.time_limit:
            raise time_limit_error(c.time_limit, "scp", iteration, elapsed)
    return z, psi, iteration, status
