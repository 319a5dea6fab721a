#!/usr/bin/env python3
"""The stroke closed loop (``systems.stroke_replanner``) against open loop.

Three parts, each optional:

- ``timing``: the re-plan alone, with no simulation beside it: the paper's
  stroke at gamma = 50 deg, its open-loop plan, and a window re-planned
  every 5 samples along it, warm-started, as the replanner does
  (``plan_stroke`` on H samples from the plan's tip depth, its nominal
  force the held plan's); the median and worst wall time per (H,
  ``planner.max_iterations``: the IPM stops after 50 times it), against
  the 8 ms sample period. H = 0 is the whole remaining stroke.
- ``iterations``: the paper's iterations open and closed loop, with
  theta 20 % off (the scenarios' -1600 N/m against -2000) and K_d 40 %
  low (0.6e-3 against 1e-3 1/N), on a table tilted 0.3 % the planner does
  not know (``experiments.closed_loop.TILT``): V per iteration, the
  world's force error (RMS, N), and the closed loop's re-plan median and
  worst wall time in the simulation.
- ``attribution``: iteration 1 again with one estimate made right (K_d,
  or theta), open and closed loop: which error V at iteration 1 comes
  from.

    .venv/bin/python scripts/bench_closed_loop.py [--parts timing ...] \\
        [--iterations 3] [--gamma 50]
"""

import argparse
import copy
import logging
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from drawing_drake.experiments.closed_loop import _scenario  # noqa: E402
from drawing_drake.learning.iterate import learn_iteratively  # noqa: E402
from drawing_drake.planning.ocp import plan_stroke  # noqa: E402
from drawing_drake.stroke import ReferenceStroke, paper_stroke  # noqa: E402
from drawing_drake.systems.stroke_replanner import (  # noqa: E402
    ClosedLoopConfig,
)

FILES = {"0": "paper_gamma0.yaml", "50": "paper_gamma50.yaml"}
PERIOD = 0.008


def timing() -> None:
    scenario = _scenario(FILES["50"], None, None)
    reference = paper_stroke()
    config = copy.deepcopy(scenario.planner)
    config.on_unreachable = "warn"
    full = plan_stroke(
        reference,
        scenario.tool,
        scenario.planning_model,
        config=config,
        log_unreachable=False,
    ).plan
    print("re-plan wall time alone (ms), a window every 5 samples:")
    print("| H | max_iterations | re-plans | median | worst | worst / 8 ms |")
    print("|---|---|---|---|---|---|")
    for horizon, iterations in ((10, 1), (15, 1), (20, 1), (10, 3), (0, 1)):
        window_config = copy.deepcopy(config)
        window_config.max_iterations = iterations
        times = []
        step = 5 if horizon else 50
        for i in range(5, len(reference) - 2, step):
            end = len(reference) if horizon == 0 else i + horizon
            end = min(end, len(reference))
            window = ReferenceStroke(
                reference.t[i:end],
                reference.x[i:end],
                reference.y[i:end],
                reference.width[i:end],
            )
            window_config.nominal_force = float(np.mean(full.force[i:end]))
            tool = copy.deepcopy(scenario.tool)
            tool.d0 = float(full.d[i])
            start = time.perf_counter()
            plan_stroke(
                window,
                tool,
                scenario.planning_model,
                config=window_config,
                warm_start=full,
                log_unreachable=False,
            )
            times.append(time.perf_counter() - start)
        times = np.array(times)
        print(
            f"| {horizon or 'rest'} | {iterations} | {len(times)} | "
            f"{np.median(times) * 1e3:.1f} | {times.max() * 1e3:.1f} | "
            f"{times.max() / PERIOD:.2f} |"
        )


def iterations(gammas, count: int) -> None:
    config = ClosedLoopConfig()
    print(f"\nclosed loop: {config}")
    for gamma in gammas:
        for mode in ("open", "closed"):
            start = time.perf_counter()
            records = learn_iteratively(
                _scenario(FILES[gamma], None, None),
                paper_stroke(),
                count,
                closed_loop=config if mode == "closed" else None,
            )
            wall = time.perf_counter() - start
            V = ", ".join(f"{r.V * 1e3:.2f}" for r in records)
            force = ", ".join(f"{r.force_error:.3f}" for r in records)
            times = np.concatenate(
                [np.asarray(r.replan_times, float) for r in records]
            )
            replan = (
                f"; re-plans {times.size}, median {np.median(times) * 1e3:.1f}"
                f" ms, 95 % {np.percentile(times, 95) * 1e3:.1f} ms, worst "
                f"{times.max() * 1e3:.1f} ms, {int(np.sum(times > PERIOD))} "
                "over 8 ms"
                if times.size
                else ""
            )
            print(
                f"gamma {gamma:>2} {mode:>6}: V (mm) {V}; force error (N) "
                f"{force}{replan}; {wall:.0f} s"
            )


def attribution() -> None:
    print("\niteration 1 with one estimate made right, gamma = 50 deg:")
    for label, text in (
        ("as stated", None),
        ("K_d right (1e-3)", "planning_model: {K_d: 1.0e-3}"),
        ("theta right (-2000)", "planning_model: {theta: -2000.0}"),
    ):
        line = []
        for mode in ("open", "closed"):
            (record,) = learn_iteratively(
                _scenario(FILES["50"], None, text),
                paper_stroke(),
                1,
                closed_loop=ClosedLoopConfig() if mode == "closed" else None,
            )
            line.append(
                f"{mode} V {record.V * 1e3:.2f} mm, force error "
                f"{record.force_error:.3f} N"
            )
        print(f"{label:>20}: " + "; ".join(line))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parts",
        nargs="+",
        choices=("timing", "iterations", "attribution"),
        default=["timing", "iterations", "attribution"],
    )
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--gamma", choices=("0", "50", "both"), default="50")
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    if "timing" in args.parts:
        timing()
    if "iterations" in args.parts:
        gammas = ("0", "50") if args.gamma == "both" else (args.gamma,)
        iterations(gammas, args.iterations)
    if "attribution" in args.parts:
        attribution()


if __name__ == "__main__":
    main()
