#!/usr/bin/env python3
"""What each choice buys SNOPT and IPOPT, solving the stroke OCP from the
planner's initial guess (``planning/nlp.py``), against the IPM.

The paper's stroke shortened to N = 50, 100, ... samples (``--legs``, m per
leg at 25 mm/s and dt = 8 ms), the default tool (gamma = 50 deg) and
planning model. Each variant changes one thing from the shipped options:

- ``shipped``: what ``plan_stroke`` uses (SNOPT with a full-memory
  Hessian; IPOPT with 200 limited-memory updates, exact bounds);
- ``snopt limited memory``: SNOPT's own default Hessian for this size;
- ``snopt vector cost``: the width terms as one Python cost over (d, psi)
  with an analytic gradient, instead of one symbolic cost per sample;
- ``ipopt 6 updates``: IPOPT's default limited-memory history.

Each run has a time limit (``--time-limit``, s), and prints time, cost
relative to the IPM's (the default planner), iterations and the solver's
own status (a failure is a row too):

    PYTHONPATH=. .venv/bin/python scripts/bench_nlp.py \
        [--legs 0.005 0.01] [--time-limit 120]
"""

import argparse
import dataclasses as dc
import platform
import time

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue

from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.planning import nlp
from drawing_drake.planning.banded_ipm import (
    solve_banded_ipm,
    width_derivatives,
)
from drawing_drake.planning.heading import choose_heading_branches
from drawing_drake.planning.ocp_problem import (
    PlannerConfig,
    PlanningError,
    initial_guess,
    make_problem,
)
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.stroke import paper_stroke


def add_vector_width_cost(program, problem) -> None:
    """The width terms as one Python cost over (d mm, psi), its gradient
    analytic (the IPM's width law derivatives)."""
    n = problem.size
    scale = np.sqrt(problem.dt) / problem.config.width_tolerance

    def residuals(d_mm, psi):
        """r = sqrt(dt) (W - W_ref) / sigma_W, and dr/dd, dr/dpsi."""
        width, w_d, w_psi, _, _ = width_derivatives(problem, d_mm, psi)
        r = scale * (width - problem.reference.width)
        return r, scale * w_d, scale * w_psi

    def cost(x):
        if x.dtype != object:
            r, _, _ = residuals(x[:n], x[n:])
            return r @ r
        value = ExtractValue(x).ravel()
        r, dr_dd, dr_dpsi = residuals(value[:n], value[n:])
        gradient = 2 * np.concatenate([r * dr_dd, r * dr_dpsi])
        return AutoDiffXd(r @ r, gradient @ ExtractGradient(x))

    program.prog.AddCost(cost, vars=np.concatenate([program.d, program.psi]))


VARIANTS = {
    # name: (solver, width costs, module constant changed from shipped)
    "snopt shipped": ("snopt", None, {}),
    "snopt limited memory": (
        "snopt",
        None,
        {"SNOPT_HESSIAN": "Hessian limited memory"},
    ),
    "snopt vector cost": ("snopt", add_vector_width_cost, {}),
    "ipopt shipped": ("ipopt", None, {}),
    "ipopt 6 updates": ("ipopt", None, {"IPOPT_HISTORY": 6}),
}


def run(problem, z0, psi0, variant, cost_ipm):
    solver, add_width, changed = VARIANTS[variant]
    shipped = {name: getattr(nlp, name) for name in changed}
    for name, value in changed.items():
        setattr(nlp, name, value)
    start = time.perf_counter()
    try:
        s = nlp.solve_nlp(problem, z0, psi0, solver, add_width=add_width)
        cost = problem.cost(s.z, s.psi)
        row = (f"{(cost - cost_ipm) / cost_ipm:+.1e}", s.iterations, s.status)
    except PlanningError as error:
        message = str(error)
        if message.startswith("planner.time_limit"):
            row = ("-", "-", message.split(":")[0])
        else:
            row = ("-", "-", message.split(": ", 1)[1].split(";")[0])
    finally:
        for name, value in shipped.items():
            setattr(nlp, name, value)
    return time.perf_counter() - start, row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--legs", type=float, nargs="+", default=[0.005, 0.01])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--time-limit", type=float, default=120.0)
    args = parser.parse_args()
    print(
        f"# {platform.machine()} {platform.processor()}, Python "
        f"{platform.python_version()}"
    )
    print("| variant | N | time (s) | cost vs ipm | iterations | status |")
    print("|---|---|---|---|---|---|")
    for leg in args.legs:
        config = PlannerConfig(time_limit=args.time_limit)
        problem = make_problem(
            paper_stroke(leg=leg),
            ToolConfig(),
            PlanningModelConfig(),
            SurfaceMap(),
            config,
        )
        z0, psi0 = initial_guess(problem)
        problem, psi0 = choose_heading_branches(problem, psi0)
        n = problem.size - 1
        start = time.perf_counter()
        z, psi, iterations, status = solve_banded_ipm(problem, z0, psi0)
        cost_ipm = problem.cost(z, psi)
        print(
            f"| ipm | {n} | {time.perf_counter() - start:.3f} | "
            f"{cost_ipm:.10g} | {iterations} | {status} |",
            flush=True,
        )
        for variant in args.variants:
            seconds, (cost, its, status) = run(
                dc.replace(problem), z0, psi0, variant, cost_ipm
            )
            print(
                f"| {variant} | {n} | {seconds:.3f} | {cost} | {its} | "
                f"{status} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
