"""Calibrations that run on a station: the force map (and, later, more).

``calibrate_force`` is the paper's offline force calibration: sinusoidal
penetration sweeps at several places on the sheet, the force read at the
wrist sensor (``ur5e.tcp_force_measured``), and ordinary least squares for
theta and theta0 with 95 % intervals. It writes the fitted parameters as
YAML a scenario can include, the data, the sweeps' run logs and the
force-against-penetration plot.
"""

import math

import numpy as np
from pydrake.common.yaml import yaml_dump

from drawing_drake.errors import InputError
from drawing_drake.experiments.station_run import run_on_station
from drawing_drake.files import AtomicDirectory, atomic_write_text
from drawing_drake.learning.fits import (
    CONTACT_FORCE,
    fit_force,
    run_penetration,
)
from drawing_drake.planning.plan import plan_from_states
from drawing_drake.runlog import write_run
from drawing_drake.scenario import Scenario
from drawing_drake.stroke import ReferenceStroke

#: Where the sweeps press, in P (m): three spots across the sheet.
PLACES = ((0.06, 0.05), (0.14, 0.05), (0.10, 0.10))


def sweep_plan(place, depths=(0.2e-3, 1.2e-3), seconds=3.0, dt=0.008):
    """A plan holding ``place`` and sweeping the penetration sinusoidally
    between ``depths`` (m below the nominal surface), and its reference."""
    t = np.arange(int(round(seconds / dt)) + 1) * dt
    low, high = depths
    depth = low + (high - low) * 0.5 * (1 - np.cos(2 * math.pi * t / seconds))
    count = len(t)
    x, y = np.full(count, place[0]), np.full(count, place[1])
    zero = np.zeros(count)
    plan = plan_from_states(t, x, y, -depth, zero, zero, zero + 1e-3, zero)
    return plan, ReferenceStroke(t, x, y, zero)


def calibrate_force(scenario: Scenario, out_dir, places=PLACES) -> dict:
    """Run the sweeps, fit theta and theta0, write ``out_dir``; returns
    the fit as a dict (values, intervals, residual std, samples).

    Raises:
      InputError: when the sensor reads no contact, or the data cannot
        determine the fit; nothing is written then.
    """
    depth_all, force_all, runs = [], [], []
    for place in places:
        plan, reference = sweep_plan(place)
        run = run_on_station(scenario, plan, reference, notes="force sweep")
        measured = run.log.measured
        depth_all.append(run_penetration(measured, scenario.surface_map))
        force_all.append(np.asarray(measured["force"], float))
        runs.append(run)
    depth = np.concatenate(depth_all)
    force = np.concatenate(force_all)
    if not np.any(force > CONTACT_FORCE):
        raise InputError(
            f"force calibration: the wrist sensor read at most "
            f"{np.max(force):.3f} N over {len(force)} samples, never over "
            f"{CONTACT_FORCE} N: is it streaming, and does the tip reach the "
            "paper (surface map, TCP)?"
        )
    fit = fit_force(depth, force)
    theta, theta0 = (float(v) for v in fit.values)
    result = {
        "theta": theta,
        "theta0": theta0,
        "theta_ci95": float(fit.intervals[0]),
        "theta0_ci95": float(fit.intervals[1]),
        "residual_std": fit.residual_std,
        "samples": fit.samples,
    }
    with AtomicDirectory(out_dir) as staging:
        atomic_write_text(
            staging / "force.yaml",
            "# The force map fitted by the sweeps; include in a scenario.\n"
            + yaml_dump({"planning_model": {"theta": theta, "theta0": theta0}}),
        )
        atomic_write_text(staging / "fit.yaml", yaml_dump(result))
        rows = ["penetration,force"] + [
            f"{d!r},{f!r}" for d, f in zip(depth, force, strict=True)
        ]
        atomic_write_text(staging / "force.csv", "\n".join(rows) + "\n")
        for k, run in enumerate(runs):
            write_run(run.log, staging / f"runs/place_{k}")
        _plot(staging / "force.png", depth, force, theta, theta0)
    return result


def _plot(path, depth, force, theta, theta0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6, 4), dpi=120)
    contact = force > CONTACT_FORCE
    axes.plot(
        depth[contact] * 1e3,
        force[contact],
        ".",
        ms=2,
        alpha=0.4,
        label="measured",
    )
    line = np.linspace(depth[contact].min(), depth[contact].max(), 50)
    axes.plot(
        line * 1e3,
        theta0 - theta * line,
        "r-",
        label=f"fit: theta = {theta:.0f} N/m",
    )
    axes.set_xlabel("penetration z_ref - z (mm)")
    axes.set_ylabel("normal force (N)")
    axes.set_title("Force calibration")
    axes.legend()
    axes.grid(True, alpha=0.3)
    figure.tight_layout()
    temporary = path.with_suffix(".tmp.png")
    figure.savefig(temporary)
    plt.close(figure)
    temporary.replace(path)
