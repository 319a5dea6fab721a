#!/usr/bin/env python3
"""The stroke planner against CasADi + FATROP and + IPOPT, same problem.

For the paper's stroke (right 5 cm at 1.0 mm, down 5 cm at 0.7 mm, 4 s) at
N = 125, 250, 500, 1000 (dt = 4 s / N), with the default tool (gamma = 50
deg) and planning model, this solves the condensed OCP of
``drawing_drake.planning.ocp_problem`` with

- the project's planner (``plan_stroke``, its whole wall time);
  ``--solvers ipm snopt ipopt`` adds SNOPT and IPOPT (one run each, a
  120 s time limit: they take seconds to minutes beyond N = 100);
- the peers: the same cost, bounds, wear and initial guess written
  stage-wise in CasADi SX (state d, z, psi; control the z step and the
  heading step), solved by FATROP (its manual stage structure) and by
  IPOPT, both with exact Hessians; IPOPT with ``bound_relax_factor = 0``
  (FATROP 1.1 has no such option and ends up to ~1e-8 past active
  bounds, which the ``violation`` column shows).

Each of --repeat rounds runs every method once, in turn; the table has
the median time, the median over rounds of the time over FATROP's in the
same round (paired), iterations, cost, the cost relative to the best that
keeps every bound, and the largest bound violation. --json PATH writes it.
Goal (issue 21): the default planner at most 1.0x FATROP at N = 500 and
1000, its cost within 1e-8 relative of the best bound-respecting one.

    .venv/bin/python scripts/bench_ocp.py [--repeat 5] [--sizes 500 1000] \
        [--json table.json]

With --scale, it instead plans the paper's path at dt = 8 ms, slowed to N
samples, each size in a fresh process, and prints the planner's wall time
and the process's peak memory (no peer):

    .venv/bin/python scripts/bench_ocp.py --scale --sizes 1000 10000 100000
"""

import argparse
import dataclasses as dc
import json
import os
import platform
import resource
import subprocess
import sys
import time

import numpy as np

from drawing_drake.config import PlanningModelConfig, ToolConfig
from drawing_drake.planning.heading import choose_heading_branches
from drawing_drake.planning.ocp import plan_stroke
from drawing_drake.planning.ocp_problem import (
    PlannerConfig,
    initial_guess,
    make_problem,
)
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.stroke import paper_stroke

MM = 1000.0


def stagewise_nlp(problem):
    """The condensed OCP stage-wise in CasADi SX, for FATROP and IPOPT.

    Stage k has the state (d, z, psi) (mm, mm, rad) and, but for the last,
    the control (dz, h): z's step (mm) and the pencil's heading step (rad),
    with the planner's chosen branches (``problem.sign``, ``turn``). The
    same cost, bounds and wear as ``StrokeProblem``; every bound is a
    constraint row, ordered per stage as FATROP's manual structure wants
    (the stage's dynamics, then its path rows).

    Returns (nlp, lbg, ubg, equality, structure, guess, unpack).
    """
    import casadi as ca

    c = problem.config
    n, dt = problem.size, problem.dt
    theta, theta0, K_d = (
        problem.model.theta,
        problem.model.theta0,
        problem.model.K_d,
    )
    c_alpha, c_beta = problem.width_per_depth
    low_z, high_z = problem.z_bounds
    z_rate = MM * c.max_z_speed * dt
    psi_rate = c.max_psi_rate * dt
    psi_max = problem.psi_max
    sign = np.ones(n) if problem.sign is None else problem.sign
    turn = np.zeros(n - 1) if problem.turn is None else problem.turn
    x = [ca.SX.sym(f"x{k}", 3) for k in range(n)]
    u = [ca.SX.sym(f"u{k}", 2) for k in range(n - 1)]
    rows, lower, upper = [], [], []
    cost = 0
    for k in range(n):
        d, z, psi = x[k][0], x[k][1], x[k][2]
        force = theta * (z / MM - problem.z_ref[k]) + theta0
        if c.width_model == "swept":
            width = (d / MM) * ca.sqrt(
                (c_alpha * ca.cos(psi)) ** 2 + (c_beta * ca.sin(psi)) ** 2
            )
        else:
            width = c_alpha * d / MM * ca.cos(psi)
        cost += ((width - problem.reference.width[k]) / c.width_tolerance) ** 2
        cost += ((force - c.nominal_force) / c.force_tolerance) ** 2
        if k < n - 1:
            step, heading = u[k][0], u[k][1]
            cost += (step / MM / dt / c.z_speed_tolerance) ** 2
            cost += (heading / dt / c.psi_rate_tolerance) ** 2
            after = ca.vertcat(
                d + MM * K_d * problem.step[k] * force,
                z + step,
                sign[k + 1] * (sign[k] * psi + heading - turn[k]),
            )
            rows.append(x[k + 1] - after)
            lower += [0.0] * 3
            upper += [0.0] * 3
        if k == 0:
            rows.append(d)
            lower.append(MM * problem.tool.d0)
            upper.append(MM * problem.tool.d0)
        rows.append(ca.vertcat(z, psi))
        lower += [MM * low_z[k], 0.0]
        upper += [MM * high_z[k], psi_max]
        if k < n - 1:
            rows.append(u[k])
            lower += [-z_rate, -psi_rate]
            upper += [z_rate, psi_rate]
    variables = []
    for k in range(n):
        variables.append(x[k])
        if k < n - 1:
            variables.append(u[k])
    nlp = {"x": ca.vertcat(*variables), "f": dt * cost, "g": ca.vertcat(*rows)}
    lower, upper = np.array(lower), np.array(upper)
    structure = {
        "structure_detection": "manual",
        "N": n - 1,
        "nx": [3] * n,
        "nu": [2] * (n - 1) + [0],
        "ng": [5] + [4] * (n - 2) + [2],
        "equality": [bool(v) for v in lower == upper],
    }
    z0, psi0 = initial_guess(dc.replace(problem, sign=None, turn=None))
    _, psi0 = choose_heading_branches(
        dc.replace(problem, sign=None, turn=None), psi0
    )
    guess = np.zeros((n, 5))
    guess[:, 0] = MM * problem.depth(z0)
    guess[:, 1] = MM * z0
    guess[:, 2] = psi0
    guess[:-1, 3] = np.diff(MM * z0)
    guess[:-1, 4] = problem.heading_steps(psi0)
    guess = guess.ravel()[: 5 * n - 2]

    def unpack(v):
        v = np.concatenate([np.asarray(v).ravel(), [0.0, 0.0]]).reshape(n, 5)
        return v[:, 1] / MM, v[:, 2]

    return nlp, lower, upper, structure, guess, unpack


def casadi_solver(problem, name):
    """A peer: (solve, build time s); solve() returns its row.

    FATROP with its manual stage structure and exact Hessian; IPOPT with
    exact Hessian and exact bounds (``bound_relax_factor = 0``). FATROP
    1.1 (CasADi 3.7) has no option to hold bounds exactly: its rows end
    up to ~1e-8 past them, reported in the ``violation`` column.
    """
    import casadi as ca

    start = time.perf_counter()
    nlp, lower, upper, structure, guess, unpack = stagewise_nlp(problem)
    if name == "fatrop":
        options = {
            **structure,
            "fatrop": {"print_level": 0, "tol": 1e-8},
            "print_time": False,
        }
    else:
        options = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.tol": 1e-8,
            "ipopt.bound_relax_factor": 0.0,
            "ipopt.honor_original_bounds": "yes",
        }
    solver = ca.nlpsol(name, name, nlp, options)
    built = time.perf_counter() - start

    def solve():
        begin = time.perf_counter()
        result = solver(x0=guess, lbg=lower, ubg=upper)
        elapsed = time.perf_counter() - begin
        stats = solver.stats()
        g = np.asarray(result["g"]).ravel()
        z, psi = unpack(result["x"])
        return {
            "time": elapsed,
            "iterations": int(stats.get("iter_count", -1)),
            "cost": problem.cost(z, psi),
            "violation": float(max(np.max(lower - g), np.max(g - upper))),
            "status": str(stats.get("return_status", "?")),
        }

    return solve, built


def violation(problem, z, psi) -> float:
    """The largest bound or rate excess of (z m, psi rad), in the program's
    units (mm, rad); <= 0 when every bound holds."""
    c = problem.config
    low, high = problem.z_bounds
    excess = [
        MM * (low - z),
        MM * (z - high),
        -psi,
        psi - problem.psi_max,
        MM * (np.abs(np.diff(z)) - c.max_z_speed * problem.dt),
        np.abs(problem.heading_steps(psi)) - c.max_psi_rate * problem.dt,
    ]
    return float(max(np.max(e) for e in excess))


def project_solve(reference, solver, problem):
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
            "violation": float("nan"),
            "status": f"failed: {str(error)[:60]}",
        }
    elapsed = time.perf_counter() - start
    stats = result.stats
    z, psi = result.plan.z, np.abs(result.plan.psi)
    return {
        "time": elapsed,
        "iterations": stats["iterations"],
        "cost": stats["cost"],
        "violation": violation(problem, z, psi),
        "status": stats["status"],
    }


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


def compare(size: int, solvers, repeat: int) -> list[dict]:
    """One row per method at ``size`` steps: times of ``repeat``
    interleaved runs (each round runs every method once, in turn), and
    the ratio to FATROP's time per round (paired)."""
    reference = paper_stroke(dt=4.0 / size)
    problem = make_problem(
        reference,
        ToolConfig(),
        PlanningModelConfig(),
        SurfaceMap(),
        PlannerConfig(),
    )
    problem, _ = choose_heading_branches(problem, initial_guess(problem)[1])
    methods, built = {}, {}
    for name in ("fatrop", "ipopt"):
        methods[f"casadi+{name}"], built[f"casadi+{name}"] = casadi_solver(
            problem, name
        )
    for solver in solvers:
        methods[f"drake {solver}"] = lambda s=solver: project_solve(
            reference, s, problem
        )
    runs = {name: [] for name in methods}
    for _ in range(repeat):
        for name, solve in methods.items():
            slow = name in ("drake snopt", "drake ipopt")
            if slow and runs[name]:
                continue  # SNOPT and IPOPT take minutes: one run each.
            runs[name].append(solve())
    fatrop = [r["time"] for r in runs["casadi+fatrop"]]
    rows = []
    for name, found in runs.items():
        times = [r["time"] for r in found]
        ratios = [t / f for t, f in zip(times, fatrop, strict=False)]
        last = found[-1]
        rows.append(
            {
                "N": size,
                "method": name,
                "times_s": times,
                "median_s": float(np.median(times)),
                "build_s": built.get(name, 0.0),
                "ratio_to_fatrop": float(np.median(ratios)),
                "cost": last["cost"],
                "violation": last["violation"],
                "iterations": last["iterations"],
                "status": last["status"],
            }
        )
    # The best optimum that keeps every bound (a violation of at most
    # 1e-12, round-off): what each cost is compared with.
    feasible = [r["cost"] for r in rows if r["violation"] <= 1e-12]
    best = min(feasible) if feasible else float("nan")
    for row in rows:
        row["cost_vs_best"] = (row["cost"] - best) / best
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument(
        "--scale", action="store_true", help="time and memory against N"
    )
    parser.add_argument("--scale-one", type=int, help=argparse.SUPPRESS)
    parser.add_argument(
        "--sizes", type=int, nargs="+", default=[125, 250, 500, 1000]
    )
    parser.add_argument(
        "--solvers",
        nargs="+",
        choices=("ipm", "snopt", "ipopt"),
        default=["ipm"],
    )
    parser.add_argument("--json", help="write the table to this file")
    args = parser.parse_args()
    if args.scale_one:
        print(json.dumps(scale_one(args.scale_one)))
        return 0
    if args.scale:
        return scale(args.sizes)
    machine = (
        f"{platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}"
    )
    print(f"machine: {machine}")
    header = (
        f"{'N':>5} {'method':<14} {'median s':>9} {'x fatrop':>8} "
        f"{'iters':>5} {'cost':>13} {'vs best':>9} {'violation':>9}  status"
    )
    print(header)
    print("-" * len(header))
    table = []
    for size in args.sizes:
        for row in compare(size, args.solvers, args.repeat):
            table.append(row)
            print(
                f"{size:>5} {row['method']:<14} {row['median_s']:9.4f} "
                f"{row['ratio_to_fatrop']:8.2f} {row['iterations']:>5} "
                f"{row['cost']:13.9f} {row['cost_vs_best']:+9.1e} "
                f"{row['violation']:9.1e}  {row['status']}"
            )
    print(
        f"{args.repeat} interleaved rounds; 'median s' the median wall time "
        "(a peer's solve call, the project's whole plan_stroke); 'x fatrop' "
        "the median over rounds of time / FATROP's time in the same round; "
        "'vs best' the cost relative to the lowest cost that keeps every "
        "bound (violation <= 1e-12; mm or rad)."
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": machine, "rows": table}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
