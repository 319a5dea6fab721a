#!/usr/bin/env python3
"""The stroke planner against CasADi + IPOPT (exact Hessian), same problem.

For the paper's stroke (right 5 cm at 1.0 mm, down 5 cm at 0.7 mm, 4 s) at
N = 125, 250, 500, 1000 (dt = 4 s / N), with the default tool (gamma = 50
deg) and planning model, this solves the condensed OCP of
``drawing_drake.planning.ocp_problem`` with

- the project's planner: ``scp`` (Gauss-Newton over Clarabel, in
  MathematicalProgram); ``--solvers scp snopt ipopt`` adds SNOPT and
  IPOPT, each solving from the same guess with a 120 s time limit (they
  take seconds to minutes beyond N = 100: scripts/bench_nlp.py);
- the peer: the same variables, constraints, cost and initial guess in
  CasADi, solved by IPOPT with exact Hessians (CasADi is the ``bench``
  extra: pip install -e '.[bench]');

and prints wall times (best of --repeat), iterations, costs and the ratios.
Goal: the project within 2x of the peer at N = 500, never a worse optimum
(a cost above the peer's by more than 1e-6 relative).

    .venv/bin/python scripts/bench_ocp.py [--repeat 3] [--sizes 125 250 500]

With --scale, it instead plans the paper's path at dt = 8 ms, slowed to N
samples, each size in a fresh process, and prints the planner's wall time
and the process's peak memory (no peer):

    .venv/bin/python scripts/bench_ocp.py --scale --sizes 1000 10000 100000
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

import numpy as np

from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.planning.ocp import plan_stroke
from drawing_drake.planning.ocp_problem import (
    PlannerConfig,
    choose_heading_branches,
    initial_guess,
    make_problem,
)
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.stroke import paper_stroke

MM = 1000.0


def casadi_solve(problem):
    """The condensed OCP in CasADi, IPOPT with exact Hessians."""
    import casadi as ca

    c = problem.config
    n, dt = problem.size, problem.dt
    theta, theta0, K_d = (
        problem.model.theta,
        problem.model.theta0,
        problem.model.K_d,
    )
    c_alpha, _ = problem.width_per_depth
    start = time.perf_counter()
    z = ca.MX.sym("z_mm", n)
    psi = ca.MX.sym("psi", n)
    d = ca.MX.sym("d_mm", n)
    x = ca.vertcat(z, psi, d)
    force = theta * (z / MM - problem.z_ref) + theta0
    # The pencil's heading steps, with the planner's chosen branches.
    heading = (
        problem.sign[1:] * psi[1:] - problem.sign[:-1] * psi[:-1] + problem.turn
    )
    width = c_alpha * d / MM * ca.cos(psi)
    cost = dt * (
        ca.sumsqr((width - problem.reference.width) / c.width_tolerance)
        + ca.sumsqr((force - c.nominal_force) / c.force_tolerance)
        + ca.sumsqr(ca.diff(z) / MM / dt / c.z_speed_tolerance)
        + ca.sumsqr(heading / dt / c.psi_rate_tolerance)
    )
    wear = d[1:] - d[:-1] - MM * K_d * problem.step * force[:-1]
    constraints = ca.vertcat(wear, ca.diff(z), heading)
    zero = np.zeros(n - 1)
    z_rate = MM * c.max_z_speed * dt * np.ones(n - 1)
    psi_rate = c.max_psi_rate * dt * np.ones(n - 1)
    lower_g = np.concatenate([zero, -z_rate, -psi_rate])
    upper_g = np.concatenate([zero, z_rate, psi_rate])
    d0 = MM * problem.tool.d0
    low_z, high_z = problem.z_bounds
    lower_x = np.concatenate(
        [MM * low_z, np.zeros(n), [d0], -np.inf * np.ones(n - 1)]
    )
    upper_x = np.concatenate(
        [
            MM * high_z,
            problem.psi_max * np.ones(n),
            [d0],
            np.inf * np.ones(n - 1),
        ]
    )
    solver = ca.nlpsol(
        "ocp",
        "ipopt",
        {"x": x, "f": cost, "g": constraints},
        {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.tol": 1e-8,
            "ipopt.bound_relax_factor": 0.0,
        },
    )
    z0, psi0 = initial_guess(problem)
    _, psi0 = choose_heading_branches(problem, psi0)
    guess = np.concatenate([MM * z0, psi0, MM * problem.depth(z0)])
    built = time.perf_counter()
    result = solver(
        x0=guess, lbx=lower_x, ubx=upper_x, lbg=lower_g, ubg=upper_g
    )
    solved = time.perf_counter()
    stats = solver.stats()
    v = np.asarray(result["x"]).ravel()
    z_opt, psi_opt = v[:n] / MM, v[n : 2 * n]
    return {
        "time": solved - start,
        "solve": solved - built,
        "iterations": stats.get("iter_count", -1),
        "cost": problem.cost(z_opt, psi_opt),
        "status": stats.get("return_status", "?"),
    }


def project_solve(reference, solver):
    start = time.perf_counter()
    try:
        result = plan_stroke(
            reference,
            ToolConfig(),
            PlanningModelConfig(),
            config=PlannerConfig(solver=solver, time_limit=120.0),
        )
    except Exception as error:  # Reported, not hidden: the bench goes on.
        return {
            "time": time.perf_counter() - start,
            "iterations": -1,
            "cost": float("nan"),
            "status": f"failed: {str(error)[:60]}",
        }
    stats = result.stats
    return {
        "time": time.perf_counter() - start,
        "iterations": stats["iterations"],
        "cost": stats["cost"],
        "status": stats["status"],
    }


def best_of(function, repeat):
    runs = [function() for _ in range(repeat)]
    return min(runs, key=lambda r: r["time"])


def scale_one(size: int) -> dict:
    """Plan the paper's path with ``size`` steps at dt = 8 ms (this process)."""
    dt = 0.008
    reference = paper_stroke(dt=dt, speed=0.1 / (size * dt))
    start = time.perf_counter()
    result = plan_stroke(reference, ToolConfig(), PlanningModelConfig())
    return {
        "N": len(reference) - 1,
        "time": time.perf_counter() - start,
        "peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "cost": result.stats["cost"],
        "iterations": result.stats["iterations"],
        "status": result.stats["status"],
    }


def scale(sizes) -> int:
    print(f"{'N':>7} {'time s':>8} {'peak MB':>8} {'iters':>6} {'cost':>14}")
    for size in sizes:
        out = subprocess.run(
            [sys.executable, __file__, "--scale-one", str(size)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        row = json.loads(out.strip().splitlines()[-1])
        print(
            f"{row['N']:>7} {row['time']:8.2f} {row['peak_MB']:8.0f} "
            f"{row['iterations']:>6} {row['cost']:14.10f}  {row['status']}"
        )
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--scale", action="store_true", help="time and memory against N"
    )
    parser.add_argument("--scale-one", type=int, help=argparse.SUPPRESS)
    parser.add_argument(
        "--sizes", type=int, nargs="+", default=[125, 250, 500, 1000]
    )
    parser.add_argument("--solvers", nargs="+", default=["scp"])
    args = parser.parse_args()
    if args.scale_one:
        print(json.dumps(scale_one(args.scale_one)))
        return 0
    if args.scale:
        return scale(args.sizes)
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}"
    )
    header = (
        f"{'N':>5} {'method':<16} {'time s':>8} {'iters':>6} {'cost':>14} "
        f"{'x peer':>7} {'cost vs peer':>13}  status"
    )
    print(header)
    print("-" * len(header))
    for size in args.sizes:
        reference = paper_stroke(dt=4.0 / size)
        problem = make_problem(
            reference,
            ToolConfig(),
            PlanningModelConfig(),
            SurfaceMap(),
            PlannerConfig(),
        )
        problem, _ = choose_heading_branches(problem, initial_guess(problem)[1])
        peer = best_of(lambda p=problem: casadi_solve(p), args.repeat)
        rows = [("casadi+ipopt", peer)]
        for solver in args.solvers:
            repeat = args.repeat if solver == "scp" else 1
            rows.append(
                (
                    f"drake {solver}",
                    best_of(
                        lambda s=solver, r=reference: project_solve(r, s),
                        repeat,
                    ),
                )
            )
        for name, row in rows:
            ratio = row["time"] / peer["time"]
            relative = (row["cost"] - peer["cost"]) / peer["cost"]
            iterations = row["iterations"]
            print(
                f"{size:>5} {name:<16} {row['time']:8.3f} {iterations:>6} "
                f"{row['cost']:14.8f} {ratio:7.2f} {relative:+13.2e}  "
                f"{row['status']}"
            )
    print(
        f"best of {args.repeat} for casadi and scp, one run for snopt and "
        "ipopt; 'x peer' is time over the peer's, 'cost vs peer' relative."
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
