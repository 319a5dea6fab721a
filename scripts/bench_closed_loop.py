#!/usr/bin/env python3
"""The stroke closed loop (``systems.stroke_replanner``) against open loop.

Four parts, each optional:

- ``timing``: the re-plan alone, with no simulation beside it: the paper's
  stroke at gamma = 50 deg, its open-loop plan, and a re-plan every 5
  samples along it, warm-started, as the replanner makes it (psi held, z
  from the height before, pulled to the plan's force at the default
  force_tolerance; from the plan's tip depth); the median and worst wall
  time per (H, ``planner.max_iterations``: the IPM stops after 50 times
  it), against the 8 ms sample period, without and with
  ``ClosedLoopConfig.budget`` (the IPM's iterate sent at it: how many
  stopped there, and how far their force departs from the converged
  window's). H = 0 is the rest of the stroke.
- ``diagnosis``: iteration 1, open loop and closed loop (each
  ``--variant``, a ``ClosedLoopConfig`` as Python keywords), for each
  ``--seed``: V by the camera, and the same sum read off the world's
  coverage raster (the drawn line's own error, samples near the ends and
  the corner left out), the RMS of the world's force less the planned,
  the least world force (0: the tip left the paper), and the drawn
  width's ripple (its RMS less its 15-sample running mean).
- ``iterations``: the paper's iterations open and closed loop, with
  theta 20 % off (the scenarios' -1600 N/m against -2000) and K_d 40 %
  low (0.6e-3 against 1e-3 1/N), on a table tilted 0.3 % the planner does
  not know (``experiments.closed_loop.TILT``): V per iteration, the
  world's force error (RMS, N), and the closed loop's re-plan median and
  worst wall time in the simulation.
- ``attribution``: iteration 1 again with one estimate made right (K_d,
  or theta), open and closed loop: which error V at iteration 1 comes
  from.

``--scenario-text`` goes over the experiment's scenario (``"planning_model:
{K_d: 1.0e-3}"``: the issue's own estimates).

    .venv/bin/python scripts/bench_closed_loop.py [--parts timing ...] \\
        [--iterations 3] [--gamma 50] [--seeds 0 1 2 3] \\
        [--variant "z_rate=2e-3" ...] [--scenario-text YAML]
"""

import argparse
import ast
import copy
import logging
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import drawing_drake.run.loop as run_loop  # noqa: E402
from drawing_drake import ports  # noqa: E402
from drawing_drake.experiments.closed_loop import _scenario  # noqa: E402
from drawing_drake.learning.iterate import learn_iteratively  # noqa: E402
from drawing_drake.measurement.raster import (  # noqa: E402
    error_metric,
    raster_widths,
)
from drawing_drake.planning.ocp import plan_stroke  # noqa: E402
from drawing_drake.planning.plan import plan_from_states  # noqa: E402
from drawing_drake.run import draw_stroke  # noqa: E402
from drawing_drake.scenario import LoadScenario  # noqa: E402
from drawing_drake.stroke import ReferenceStroke, paper_stroke  # noqa: E402
from drawing_drake.systems.closed_loop_config import (  # noqa: E402
    ClosedLoopConfig,
)

FILES = {"0": "paper_gamma0.yaml", "50": "paper_gamma50.yaml"}
PERIOD = 0.008


def timing(text) -> None:
    scenario = _scenario(FILES["50"], None, text)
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
    sigma = ClosedLoopConfig().force_tolerance
    budget = ClosedLoopConfig().budget
    print(
        "re-plan wall time alone (ms), a re-plan every 5 samples; with the "
        f"budget ({budget * 1e3:g} ms): how many the IPM stopped at it and "
        "their largest force departure from the converged window's (N):"
    )
    print(
        "| H | max_iterations | budget | re-plans | median | worst | "
        "worst / 8 ms | stopped | force departure |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for horizon, iterations in ((10, 1), (20, 1), (0, 1), (0, 3)):
        window_config = copy.deepcopy(config)
        window_config.max_iterations = iterations
        window_config.force_tolerance = sigma
        converged = {}
        for limit in (None, budget):
            times, stopped, departure = [], 0, 0.0
            for i in range(10, len(reference) - 2, 5):
                s = i + 1
                end = len(reference) if horizon == 0 else s + horizon
                end = min(end, len(reference))
                window = ReferenceStroke(
                    reference.t[s:end],
                    reference.x[s:end],
                    reference.y[s:end],
                    reference.width[s:end],
                )
                warm = plan_from_states(
                    window.t, window.x, window.y, full.z[s:end],
                    full.psi[s:end], full.force[s:end], full.d[s:end],
                    full.width[s:end],
                )  # fmt: skip
                tool = copy.deepcopy(scenario.tool)
                tool.d0 = float(full.d[s])
                start = time.perf_counter()
                result = plan_stroke(
                    window,
                    tool,
                    scenario.planning_model,
                    config=window_config,
                    warm_start=warm,
                    log_unreachable=False,
                    nominal_force=full.force[s:end],
                    hold_psi=True,
                    z_before=float(full.z[i]),
                    deadline=None if limit is None else start + limit,
                )
                times.append(time.perf_counter() - start)
                if limit is None:
                    converged[i] = result.plan.force
                elif result.stats["status"] == "deadline":
                    stopped += 1
                    departure = max(
                        departure,
                        float(np.max(np.abs(result.plan.force - converged[i]))),
                    )
            times = np.array(times)
            print(
                f"| {horizon or 'rest'} | {iterations} | "
                f"{'-' if limit is None else f'{limit * 1e3:g} ms'} | "
                f"{len(times)} | {np.median(times) * 1e3:.1f} | "
                f"{times.max() * 1e3:.1f} | {times.max() / PERIOD:.2f} | "
                + (
                    "- | - |"
                    if limit is None
                    else f"{stopped} | {departure:.4f} |"
                )
            )


def _coverage_widths(reference):
    """A function returning the widths read off the world's coverage
    raster at the end of the last ``draw_stroke``: Run keeps no raster, so
    the run path's logging step is wrapped to read it."""
    held = {}
    logged = run_loop.logged_samples

    def logging_and_reading(run_diagram, context, *args, **kwargs):
        station = run_diagram.station
        held["canvas"] = copy.deepcopy(
            station.GetOutputPort(ports.WORLD_COVERAGE).Eval(
                station.GetMyContextFromRoot(context)
            )
        )
        return logged(run_diagram, context, *args, **kwargs)

    run_loop.logged_samples = logging_and_reading
    widest = 1.3 * float(np.max(reference.width))
    return lambda: raster_widths(held["canvas"], reference, widest)


def _ripple(widths) -> float:
    """RMS (m) of widths less their 15-sample running mean (NaN left out)."""
    ok = np.isfinite(widths)
    kernel = np.ones(15)
    values = np.where(ok, widths, 0.0)
    mean = np.convolve(values, kernel, "same") / np.maximum(
        np.convolve(ok.astype(float), kernel, "same"), 1.0
    )
    return float(np.sqrt(np.mean((widths - mean)[ok] ** 2)))


def _keywords(text: str) -> dict:
    """``"z_rate=2e-3, horizon=10"`` as keywords; ``""`` as none."""
    pairs = [item.split("=", 1) for item in text.split(",") if item.strip()]
    return {k.strip(): ast.literal_eval(v.strip()) for k, v in pairs}


def diagnosis(text, seeds, variants) -> None:
    reference = paper_stroke()
    true_widths = _coverage_widths(reference)
    modes = [("open", None)] + [
        (v or "closed", ClosedLoopConfig(**_keywords(v))) for v in variants
    ]
    print("\niteration 1 (gamma = 50 deg), per seed:")
    print(
        "| mode | seed | V camera (mm) | V drawn (mm) | force error (N) | "
        "least force (N) | ripple (um) | re-plan median / worst (ms) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        scenario = LoadScenario(
            scenario_text=f"seed: {seed}",
            defaults=_scenario(FILES["50"], None, text),
        )
        config = copy.deepcopy(scenario.planner)
        config.on_unreachable = "warn"
        plan = plan_stroke(
            reference,
            scenario.tool,
            scenario.planning_model,
            surface=scenario.surface_map,
            config=config,
            sheet=scenario.paper.size,
            log_unreachable=False,
        ).plan
        for label, closed in modes:
            run = draw_stroke(scenario, plan, reference, closed_loop=closed)
            camera = error_metric(run.log.widths["width"], reference.width)
            drawn = true_widths()
            error = run.true_force - plan.force
            times = np.array([r.wall_time for r in run.replans]) * 1e3
            timing = (
                f"{np.median(times):.1f} / {times.max():.1f}"
                if times.size
                else "-"
            )
            print(
                f"| {label} | {seed} | {camera['V_m'] * 1e3:.3f} | "
                f"{np.nansum(np.abs(drawn - reference.width)) * 1e3:.3f} | "
                f"{np.sqrt(np.mean(error**2)):.3f} | "
                f"{np.min(run.true_force[10:]):.3f} | "
                f"{_ripple(drawn) * 1e6:.2f} | {timing} |",
                flush=True,
            )


def iterations(gammas, count: int, text) -> None:
    config = ClosedLoopConfig()
    print(f"\nclosed loop: {config}")
    for gamma in gammas:
        for mode in ("open", "closed"):
            start = time.perf_counter()
            records = learn_iteratively(
                _scenario(FILES[gamma], None, text),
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
    parts = ("timing", "diagnosis", "iterations", "attribution")
    parser.add_argument("--parts", nargs="+", choices=parts, default=parts)
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--gamma", choices=("0", "50", "both"), default="50")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument(
        "--variant",
        action="append",
        help="diagnosis: a closed loop's ClosedLoopConfig keywords, e.g. "
        "'z_rate=2e-3' ('' is the default); repeatable",
    )
    parser.add_argument("--scenario-text", default=None)
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    text = args.scenario_text
    if "timing" in args.parts:
        timing(text)
    if "diagnosis" in args.parts:
        diagnosis(text, args.seeds, args.variant or [""])
    if "iterations" in args.parts:
        gammas = ("0", "50") if args.gamma == "both" else (args.gamma,)
        iterations(gammas, args.iterations, text)
    if "attribution" in args.parts:
        attribution()


if __name__ == "__main__":
    main()
