#!/usr/bin/env python3
"""A run's joint trajectory from its plan (``plan_to_joint_trajectory``):
the path's IK as shipped against IK sample by sample.

Every run, replay and calibration sweep starts here. The shipped path IK
(``motion._solve_path``) solves every ``IK_STRIDE``-th sample in turn and
the samples between at once (``ur5e_kinematics.solve_ik_many``); the peer,
in the same run, is what it replaced: ``solve_ik`` for each sample from
the one before. Two plans on the default scenario: the paper's stroke at
gamma = 50 deg (its nominal plan, 501 samples) and a 30 mm circle of 2,000
samples. Printed: the median wall time of ``--repeat`` rounds each
(interleaved), their ratio, and the largest joint difference (rad).

    .venv/bin/python scripts/bench_motion.py [--repeat 5]
"""

import argparse
import math
import os
import platform
import statistics
import time

import numpy as np

from drawing_drake.planning import motion
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.planning.nominal import nominal_plan
from drawing_drake.planning.plan import plan_from_states
from drawing_drake.scenario import Scenario
from drawing_drake.stroke import paper_stroke


def sample_by_sample(targets, q_seed, labels):
    """The peer: IK for each sample from the one before."""
    q = np.empty((len(targets), 6))
    seed = np.asarray(q_seed, dtype=float)
    for k, target in enumerate(targets):
        seed, error = kinematics.solve_ik(target, seed)
        if error > motion.IK_TOLERANCE:
            raise RuntimeError(f"{labels[k]}: IK error {error:.3g}")
        q[k] = seed
    return q


def circle_plan(count: int = 2000):
    t = np.arange(count) * 0.008
    angle = 2 * math.pi * t / t[-1]
    zero = np.zeros(count)
    return plan_from_states(
        t,
        0.10 + 0.03 * np.cos(angle),
        0.075 + 0.03 * np.sin(angle),
        zero - 5e-4,
        zero + 0.3,
        *[zero] * 3,
    )


def timed(plan, layout, solve_path):
    shipped = motion._solve_path
    motion._solve_path = solve_path
    try:
        start = time.perf_counter()
        trajectory = motion.plan_to_joint_trajectory(plan, layout)
        return time.perf_counter() - start, trajectory.q
    finally:
        motion._solve_path = shipped


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(
        f"# {platform.machine()} {platform.processor()}, Python "
        f"{platform.python_version()}, load {os.getloadavg()[0]:.1f}"
    )
    scenario = Scenario()
    layout = motion.arm_layout(scenario)
    plans = {
        "paper stroke, gamma = 50 deg": nominal_plan(
            paper_stroke(), scenario.tool, scenario.planning_model
        ),
        "30 mm circle": circle_plan(),
    }
    print(
        "| plan | samples | path IK (s) | sample by sample (s) | ratio | "
        "max joint difference (rad) |"
    )
    print("|---|---|---|---|---|---|")
    for name, plan in plans.items():
        ours, peer, difference = [], [], 0.0
        for _ in range(args.repeat):
            seconds, q = timed(plan, layout, motion._solve_path)
            ours.append(seconds)
            seconds, q_peer = timed(plan, layout, sample_by_sample)
            peer.append(seconds)
            difference = max(difference, float(np.max(np.abs(q - q_peer))))
        a, b = statistics.median(ours), statistics.median(peer)
        print(
            f"| {name} | {len(plan)} | {a:.3f} | {b:.3f} | {b / a:.1f}x | "
            f"{difference:.1e} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
