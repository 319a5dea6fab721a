"""``experiment paper --closed-loop``: the paper's iterations drawn open
loop and closed loop (``systems.stroke_replanner``), side by side.

Both start from the same wrong estimates: the configurations' planning
model (theta -1600 N/m against the world's -2000, 20 % off; K_d 0.6e-3
against 1e-3 1/N) and a world whose table is tilted by ``TILT`` (0.3 %
along P's x), which the planner's flat surface map does not know. Each
mode learns across iterations as ``learning.iterate`` does. Writes, as one
directory: ``closed_loop.csv`` (``mode,gamma_deg,iteration,V,mae_mm,
force_error,replans,replan_median_s,replan_worst_s``; force_error is the
RMS of the world's force less the planned, N), ``closed_loop.png`` (V
against iteration, both modes), ``summary.md`` and the run logs under
``runs/<mode>/gamma<g>/``.
"""

import math
from pathlib import Path

import numpy as np

from drawing_drake.errors import InputError
from drawing_drake.experiments.paper import (
    CONFIGURATIONS,
    configuration_scenario,
)
from drawing_drake.experiments.runner import run_all
from drawing_drake.files import AtomicDirectory, atomic_write_text
from drawing_drake.learning.iterate import learn_iteratively
from drawing_drake.plots import new_figure, save_figure
from drawing_drake.run import calibrate_camera
from drawing_drake.scenario import LoadScenario, Ur5eRtdeDriver
from drawing_drake.stroke import paper_stroke
from drawing_drake.systems.closed_loop_config import ClosedLoopConfig

#: The unmodelled table tilt, dz/dx in P (0.3 %).
TILT = "world: {effects: {surface_height: {slope: [0.003, 0.0]}}}"
HEADER = (
    "mode,gamma_deg,iteration,V,mae_mm,force_error,replans,replan_median_s,"
    "replan_worst_s"
)
MODES = ("open", "closed")


def _scenario(filename, scenario_file, scenario_text):
    scenario = configuration_scenario(filename, scenario_file, scenario_text)
    if isinstance(scenario.driver, Ur5eRtdeDriver):
        # A real table has its own tilt.
        return scenario
    return LoadScenario(scenario_text=TILT, defaults=scenario)


def _run(job):
    mode, gamma, filename, iterations, scenario, run_dir, config = job
    records = learn_iteratively(
        _scenario(filename, *scenario),
        paper_stroke(),
        iterations,
        out_dir=run_dir,
        closed_loop=config if mode == "closed" else None,
    )
    return (mode, gamma), records


def run_closed_loop_experiment(
    out_dir,
    *,
    iterations: int = 3,
    jobs: int = 1,
    scheduler: str | None = None,
    scenario_text=None,
    scenario_file=None,
    gammas=("0", "50"),
    config: ClosedLoopConfig | None = None,
) -> dict:
    """Run both modes for each configuration and write the results;
    returns the ``IterationRecord`` lists by (mode, gamma in deg as text).
    """
    configurations = [(g, f) for g, f in CONFIGURATIONS if g in gammas]
    if not configurations:
        raise InputError(
            f"gammas {list(gammas)}: the experiment has gamma = 0 and 50 deg."
        )
    config = config or ClosedLoopConfig()
    first = _scenario(configurations[0][1], scenario_file, scenario_text)
    hardware = isinstance(first.driver, Ur5eRtdeDriver)
    if hardware and (len(configurations) > 1 or jobs != 1 or scheduler):
        raise InputError(
            "--closed-loop on a robot: give one --gamma and --jobs 1, no "
            "--scheduler (one robot, one holder)."
        )
    if jobs != 1 and scheduler is None and not hardware:
        calibrate_camera(first)
    with AtomicDirectory(
        out_dir, "paper experiment", keep_incomplete=True
    ) as staging:
        work = [
            (
                mode,
                g,
                f,
                iterations,
                (scenario_file, scenario_text),
                str(staging / "runs" / mode / f"gamma{g}"),
                config,
            )
            for g, f in configurations
            for mode in MODES
        ]
        results = dict(
            run_all(_run, work, jobs=jobs, scheduler=scheduler, progress=False)
        )
        write_closed_loop_results(staging, results, scenario_text)
    return results


def write_closed_loop_results(
    staging: Path, results, scenario_text=None
) -> None:
    """``closed_loop.csv``, ``closed_loop.png`` and ``summary.md``; the
    ``--scenario-text`` over the configurations, if any, is said in both
    (it may change the estimates they state)."""
    lines = [HEADER]
    for (mode, gamma), records in results.items():
        for r in records:
            times = np.asarray(r.replan_times, float)
            median = float(np.median(times)) if times.size else math.nan
            worst = float(np.max(times)) if times.size else math.nan
            lines.append(
                f"{mode},{gamma},{r.iteration},{float(r.V)!r},"
                f"{float(r.mae) * 1e3!r},{float(r.force_error)!r},"
                f"{times.size},{median!r},{worst!r}"
            )
    atomic_write_text(staging / "closed_loop.csv", "\n".join(lines) + "\n")
    _plot(staging / "closed_loop.png", results, scenario_text)
    atomic_write_text(staging / "summary.md", summary(results, scenario_text))


def _plot(path, results, scenario_text=None) -> None:
    """V against iteration: one colour per gamma, closed loop solid, open
    loop dashed, and the goal (open loop's iteration 3) dotted."""
    figure = new_figure(figsize=(6, 4), dpi=120)
    axes = figure.add_subplot()
    gammas = sorted({g for _, g in results}, key=float)
    for k, gamma in enumerate(gammas):
        colour = f"C{k}"
        for mode in MODES:
            records = results.get((mode, gamma))
            if not records:
                continue
            axes.plot(
                [r.iteration for r in records],
                [r.V * 1e3 for r in records],
                color=colour,
                marker="o",
                linestyle="-" if mode == "closed" else "--",
                label=f"{mode} loop, gamma = {gamma} deg",
            )
        opened = results.get(("open", gamma))
        if opened and len(opened) >= 3:
            axes.axhline(
                opened[2].V * 1e3,
                color=colour,
                linestyle=":",
                linewidth=1,
                label=f"goal at gamma = {gamma} deg: open loop's iteration 3",
            )
    axes.set_xlabel("iteration")
    axes.set_ylabel("V (mm)")
    axes.set_yscale("log")
    axes.xaxis.get_major_locator().set_params(integer=True)
    title = "theta 20 % off, K_d 40 % low, table tilted 0.3 %"
    if scenario_text:
        title = f"table tilted 0.3 %, over it: {scenario_text}"
    axes.set_title(title, fontsize="small" if scenario_text else None)
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize="small")
    save_figure(figure, path)


def summary(results, scenario_text=None) -> str:
    """The comparison in words: V per iteration, the goal, re-plan times."""
    over = (
        f" Over the configurations: `{scenario_text}`." if scenario_text else ""
    )
    out = [
        "# Closed loop against open loop",
        "",
        "Wrong initial estimates: theta -1600 N/m (world -2000, 20 % off), "
        "K_d 0.6e-3 1/N (world 1e-3); the table tilted 0.3 % along P's x, "
        f"which the planner's flat surface map does not know.{over}",
        "",
        "| gamma (deg) | mode | V per iteration (mm) | force error per "
        "iteration (N, RMS) | re-plan median / worst (ms) |",
        "|---|---|---|---|---|",
    ]
    for (mode, gamma), records in sorted(results.items()):
        times = np.concatenate(
            [np.asarray(r.replan_times, float) for r in records]
        )
        timing = (
            f"{np.median(times) * 1e3:.1f} / {np.max(times) * 1e3:.1f}"
            if times.size
            else "-"
        )
        values = ", ".join(f"{r.V * 1e3:.2f}" for r in records)
        forces = ", ".join(f"{r.force_error:.3f}" for r in records)
        out.append(f"| {gamma} | {mode} | {values} | {forces} | {timing} |")
    out.append("")
    for gamma in sorted({g for _, g in results}, key=float):
        closed = results.get(("closed", gamma))
        opened = results.get(("open", gamma))
        if not closed or not opened:
            continue
        third = opened[min(2, len(opened) - 1)]
        met = closed[0].V <= third.V
        out.append(
            f"gamma = {gamma} deg: closed-loop iteration 1 V = "
            f"{closed[0].V * 1e3:.2f} mm against open-loop iteration "
            f"{third.iteration} V = {third.V * 1e3:.2f} mm: the goal (at "
            f"least as good) is {'met' if met else 'not met'}."
        )
    return "\n".join(out) + "\n"
