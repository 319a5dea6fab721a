"""Calibrations that run on a station: the force map, the surface, the wear.

``calibrate_force`` is the paper's offline force calibration: sinusoidal
penetration sweeps at several places on the sheet, the force read at the
wrist sensor (``ur5e.tcp_force_measured``), and ordinary least squares for
theta and theta0 with 95 % intervals. ``calibrate_surface`` touches off on a
grid and fits the surface map; ``calibrate_wear`` draws strokes at three
forces and fits K_d (and d0 when asked) from the measured force, path and
widths. Each writes its parameters as YAML a scenario can include, its data,
its run logs and its plot. The runs are independent and go through the one
runner (``jobs``, ``scheduler``).
"""

import contextlib
import math

import numpy as np
from pydrake.common.yaml import yaml_dump

from drawing_drake.errors import InputError
from drawing_drake.files import AtomicDirectory, atomic_write_text
from drawing_drake.learning.fits import (
    CONTACT_FORCE,
    fit_force,
    fit_wear,
    mean_press,
    run_penetration,
    touch_off_height,
    wear_design,
    width_systematic,
)
from drawing_drake.measurement.raster import excluded_near_features
from drawing_drake.planning.plan import plan_from_states
from drawing_drake.plots import new_figure, save_figure
from drawing_drake.run import draw_all
from drawing_drake.runlog import write_run
from drawing_drake.scenario import Scenario
from drawing_drake.stroke import ReferenceStroke

#: Where the sweeps press, in P (m): three spots across the sheet.
PLACES = ((0.06, 0.05), (0.14, 0.05), (0.10, 0.10))


#: The subsets of the sweep data whose theta interval ``calibrate force``
#: reports: every 8th, 4th, 2nd and every sample.
STUDY_FRACTIONS = (1 / 8, 1 / 4, 1 / 2, 1)
#: theta's 95 % half-width, relative, that the study asks sweep time for.
TARGET_INTERVAL = 0.02


@contextlib.contextmanager
def _result_with_runs(out_dir, kind: str, runs, name: str):
    """A calibration's result directory with its run logs (runs/<name>_k)
    written first: a fit that fails keeps them in <out_dir>.incomplete."""
    with AtomicDirectory(out_dir, kind, keep_incomplete=True) as staging:
        for k, run in enumerate(runs):
            write_run(run.log, staging / f"runs/{name}_{k}")
        yield staging


def sweep_plan(place, depths=(0.2e-3, 1.2e-3), seconds=3.0, dt=0.008, cycles=1):
    """A plan holding ``place`` and sweeping the penetration sinusoidally
    between ``depths`` (m below the nominal surface), ``cycles`` times,
    each ``seconds`` long, and its reference."""
    t = np.arange(int(round(cycles * seconds / dt)) + 1) * dt
    low, high = depths
    depth = low + (high - low) * 0.5 * (1 - np.cos(2 * math.pi * t / seconds))
    count = len(t)
    x, y = np.full(count, place[0]), np.full(count, place[1])
    zero = np.zeros(count)
    plan = plan_from_states(t, x, y, -depth, zero, zero, zero + 1e-3, zero)
    return plan, ReferenceStroke(t, x, y, zero)


def calibrate_force(
    scenario: Scenario, out_dir, places=PLACES, *, cycles=1, **parallel
) -> dict:
    """Run the sweeps, fit theta and theta0, write ``out_dir``; returns
    the fit as a dict (values, intervals, residual std, samples, and the
    ``interval_study``: theta's interval against the amount of sweep data,
    and the sweep time that reaches +-2 %).

    The fit takes every sample the sweeps press at (penetration > 0), not
    those whose measured force passes a threshold: under a noisy sensor
    (the UR5e's, 1.75 N) that choice would bias theta. ``cycles``: the
    sweeps' periods at each place (3 s each).

    ``parallel``: ``jobs``, ``scheduler`` and ``progress`` for the runner.

    Raises:
      InputError: when the sensor reads no contact, or the data cannot
        determine the fit; the sweeps' run logs are kept in
        ``<out_dir>.incomplete`` then.
    """
    depth_all, force_all = [], []
    plans = [sweep_plan(place, cycles=cycles) for place in places]
    runs = draw_all(scenario, plans, notes="force sweep", **parallel)
    with _result_with_runs(
        out_dir, "force calibration", runs, "place"
    ) as staging:
        for run in runs:
            measured = run.log.measured
            depth_all.append(run_penetration(measured, scenario.surface_map))
            force_all.append(np.asarray(measured["force"], float))
        depth = np.concatenate(depth_all)
        force = np.concatenate(force_all)
        mean, least = mean_press(force)
        if mean < least:
            raise InputError(
                f"force calibration: the wrist sensor read {mean:.3f} N on "
                f"average over {len(force)} samples, not over {least:.3f} N "
                f"(at most {np.max(force):.3f} N): is it streaming, and does "
                "the tip reach the paper (surface map, TCP)?"
            )
        fit = fit_force(depth, force, contact=depth > 0)
        theta, theta0 = (float(v) for v in fit.values)
        study = interval_study(depth_all, force_all, plans[0][0].dt)
        result = {
            "theta": theta,
            "theta0": theta0,
            "theta_ci95": float(fit.intervals[0]),
            "theta0_ci95": float(fit.intervals[1]),
            "residual_std": fit.residual_std,
            "samples": fit.samples,
            "interval_study": study,
        }
        atomic_write_text(
            staging / "force.yaml",
            "# The force map fitted by the sweeps; include in a scenario.\n"
            + yaml_dump({"planning_model": {"theta": theta, "theta0": theta0}}),
        )
        atomic_write_text(staging / "fit.yaml", yaml_dump(result))
        rows = ["penetration,force"] + [
            f"{float(d)!r},{float(f)!r}"
            for d, f in zip(depth, force, strict=True)
        ]
        atomic_write_text(staging / "force.csv", "\n".join(rows) + "\n")
        _plot(staging / "force.png", depth, force, theta, theta0)
        plot_interval_study(staging / "force_interval.png", study)
    return result


def interval_study(
    depths, forces, dt, fractions=STUDY_FRACTIONS, target=TARGET_INTERVAL
) -> dict:
    """theta's 95 % interval against the amount of sweep data.

    ``depths``, ``forces``: each sweep's penetration (m) and measured force
    (N), one array per sweep; ``dt`` (s) their sample step. A fraction 1/k
    keeps every k-th sample of every sweep: the same sweep design with 1/k
    of the data, which under white noise holds what 1/k of the sweep time
    would, so its ``sweep_time`` is its samples times ``dt``. The sweep
    time reaching ``target`` (theta's half-width over |theta|) is the
    whole data's, scaled as 1/sqrt(n); ``extrapolated`` says whether that
    is more than was swept.
    """
    rows = {k: [] for k in ("fraction", "samples", "sweep_time")}
    rows.update({k: [] for k in ("theta", "theta_ci95", "relative_ci95")})
    for fraction in fractions:
        step = int(round(1 / fraction))
        if not math.isclose(step * fraction, 1.0):
            raise InputError(
                f"interval study: fraction {fraction!r} is not 1/k for a "
                "whole k (1/8, 1/4, 1/2, 1)."
            )
        depth = np.concatenate([np.asarray(d, float)[::step] for d in depths])
        force = np.concatenate([np.asarray(f, float)[::step] for f in forces])
        fit = fit_force(depth, force, contact=depth > 0)
        theta, interval = float(fit.values[0]), float(fit.intervals[0])
        rows["fraction"].append(float(fraction))
        rows["samples"].append(int(fit.samples))
        rows["sweep_time"].append(float(fit.samples * dt))
        rows["theta"].append(theta)
        rows["theta_ci95"].append(interval)
        rows["relative_ci95"].append(interval / abs(theta))
    whole = int(np.argmax(rows["samples"]))
    relative = rows["relative_ci95"][whole]
    samples = rows["samples"][whole] * (relative / target) ** 2
    return {
        **rows,
        "target_relative_ci95": float(target),
        "samples_for_target": int(math.ceil(samples)),
        "sweep_time_for_target": float(samples * dt),
        "extrapolated": bool(samples > rows["samples"][whole]),
    }


def interval_study_text(study: dict) -> str:
    """The study's headline, as ``calibrate force`` prints it."""
    whole = int(np.argmax(study["samples"]))
    needed = study["sweep_time_for_target"]
    how = (
        "extrapolated as 1/sqrt(n), more than was swept"
        if study["extrapolated"]
        else "reached; scaled as 1/sqrt(n)"
    )
    return (
        f"theta's 95 % interval: +-{study['relative_ci95'][whole] * 100:.1f}"
        f" % with {study['sweep_time'][whole]:.1f} s of sweeps; "
        f"+-{study['target_relative_ci95'] * 100:.0f} % needs about "
        f"{needed:.3g} s "
        f"({study['samples_for_target']} samples; {how})"
    )


def plot_interval_study(path, study: dict) -> None:
    """theta's relative 95 % interval against sweep time, log-log, with the
    1/sqrt(n) line through the whole data and the target."""
    figure = new_figure(figsize=(6, 4), dpi=120)
    axes = figure.add_subplot()
    time_ = np.asarray(study["sweep_time"])
    relative = np.asarray(study["relative_ci95"]) * 100
    axes.loglog(time_, relative, "o-", label="fit on a subset of the sweeps")
    whole = int(np.argmax(time_))
    needed = study["sweep_time_for_target"]
    line = np.geomspace(min(time_.min(), needed), max(time_.max(), needed))
    axes.loglog(
        line,
        relative[whole] * np.sqrt(time_[whole] / line),
        "k--",
        lw=1,
        label="1/sqrt(n) from all the data",
    )
    target = study["target_relative_ci95"] * 100
    axes.axhline(target, color="r", lw=1, label=f"+-{target:.0f} %")
    axes.axvline(needed, color="r", ls=":", lw=1)
    axes.set_xlabel("sweep time (s)")
    axes.set_ylabel("theta's 95 % half-width (% of |theta|)")
    axes.set_title(f"Force calibration: +-{target:.0f} % needs {needed:.3g} s")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    for axis in (axes.xaxis, axes.yaxis):
        axis.set_major_formatter(ScalarFormatter())
        axis.set_minor_formatter(NullFormatter())
    low, high = axes.get_ylim()
    axes.set_yticks(
        [
            v
            for v in (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100)
            if low <= v <= high
        ]
    )
    axes.legend()
    axes.grid(True, which="both", alpha=0.3)
    save_figure(figure, path)


def _plot(path, depth, force, theta, theta0) -> None:
    figure = new_figure(figsize=(6, 4), dpi=120)
    axes = figure.add_subplot()
    contact = depth > 0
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
    save_figure(figure, path)


#: The touch-off grid in P (m): x and y values.
GRID_X = (0.04, 0.10, 0.16)
GRID_Y = (0.03, 0.075, 0.12)


def touch_off_plan(place, start=0.5e-3, end=-1.5e-3, speed=1e-3, dt=0.008):
    """A plan descending at ``place`` from ``start`` to ``end`` (m in P, the
    nominal surface at 0) at ``speed`` (m/s), and its reference."""
    count = int(round(abs(start - end) / speed / dt)) + 1
    t = np.arange(count) * dt
    z = np.linspace(start, end, count)
    x, y = np.full(count, place[0]), np.full(count, place[1])
    zero = np.zeros(count)
    plan = plan_from_states(t, x, y, z, zero, zero, zero + 1e-3, zero)
    return plan, ReferenceStroke(t, x, y, zero)


def contact_height(measured) -> float:
    """Where the descent met the paper (m): ``fits.touch_off_height``'s
    hinge of the measured force over the measured tip height."""
    force = np.asarray(measured["force"], float)
    z = np.asarray(measured["z"], float)
    z0, a, deepest = touch_off_height(z, force)
    hinge = np.maximum(0.0, z0 - z)
    spread = float(np.sqrt(np.sum((hinge - hinge.mean()) ** 2)))
    residual = force - a * hinge
    noise = float(np.std(residual - residual.mean()))
    # The press must stand out of the noise: its slope five standard
    # errors from zero, and its force past 3 CONTACT_FORCE.
    significant = spread > 0 and a * spread > 5.0 * noise
    if (
        not (z.min() < z0 < z.max())
        or not significant
        or deepest < (3 * CONTACT_FORCE)
    ):
        raise InputError(
            f"touch-off at ({measured['x'][0] * 1e3:.1f}, "
            f"{measured['y'][0] * 1e3:.1f}) mm: the force, fitted as a "
            f"press starting at z = {z0 * 1e3:.3f} mm, reaches "
            f"{deepest:.3f} N at the descent's lowest z = "
            f"{z.min() * 1e3:.3f} mm, not a press that stands out of the "
            f"sensor's {noise:.3f} N of noise (or under "
            f"{3 * CONTACT_FORCE} N); the paper is not where the descent "
            "reaches."
        )
    return z0


def calibrate_surface(
    scenario: Scenario, out_dir, xs=GRID_X, ys=GRID_Y, **parallel
):
    """Touch off on a grid, fit z_ref(x, y) (degree 2), write ``out_dir``.

    Returns the fitted SurfaceMap; writes ``surface.yaml`` (a scenario's
    ``surface_map``), ``points.csv``, the run logs and ``surface.png``.
    """
    from drawing_drake.planning.surface_map import SurfaceMap

    places = [(x, y) for x in xs for y in ys]
    if len(places) < 7:
        raise InputError(
            f"surface calibration: {len(places)} touch-off points cannot fit "
            "the 6 coefficients of a quadratic surface with any check; use "
            "at least 7 (a 3 x 3 grid gives 9)."
        )
    plans = [touch_off_plan(place) for place in places]
    runs = draw_all(scenario, plans, notes="touch-off", **parallel)
    with _result_with_runs(
        out_dir, "surface calibration", runs, "point"
    ) as staging:
        points = np.array(
            [
                (x, y, contact_height(run.log.measured))
                for (x, y), run in zip(places, runs, strict=True)
            ]
        )
        origin = [float(np.mean(xs)), float(np.mean(ys))]
        dx, dy = points[:, 0] - origin[0], points[:, 1] - origin[1]
        A = np.column_stack([np.ones(len(dx)), dy, dy**2, dx, dx * dy, dx**2])
        c, *_ = np.linalg.lstsq(A, points[:, 2], rcond=None)
        c = [float(v) for v in c]
        surface = SurfaceMap(
            coefficients=[[c[0], c[1], c[2]], [c[3], c[4]], [c[5]]],
            origin=origin,
        )
        residual = points[:, 2] - surface.height(points[:, 0], points[:, 1])
        atomic_write_text(
            staging / "surface.yaml",
            "# The surface map fitted to the touch-offs; include in a "
            "scenario.\n"
            + yaml_dump(
                {
                    "surface_map": {
                        "coefficients": [
                            list(map(float, row))
                            for row in surface.coefficients
                        ],
                        "origin": origin,
                    }
                }
            ),
        )
        rows = ["x,y,z_contact,residual"] + [
            ",".join(repr(float(v)) for v in (*p[:3], r))
            for p, r in zip(points, residual, strict=True)
        ]
        atomic_write_text(staging / "points.csv", "\n".join(rows) + "\n")
        _plot_surface(staging / "surface.png", points, surface)
    return surface


def _plot_surface(path, points, surface) -> None:
    figure = new_figure(figsize=(6, 4.5), dpi=120)
    axes = figure.add_subplot(projection="3d")
    gx, gy = np.meshgrid(
        np.linspace(points[:, 0].min(), points[:, 0].max(), 20),
        np.linspace(points[:, 1].min(), points[:, 1].max(), 20),
    )
    axes.plot_surface(
        gx * 1e3, gy * 1e3, surface.height(gx, gy) * 1e3, alpha=0.4
    )
    axes.scatter(
        points[:, 0] * 1e3, points[:, 1] * 1e3, points[:, 2] * 1e3, c="r"
    )
    axes.set_xlabel("x (mm)")
    axes.set_ylabel("y (mm)")
    axes.set_zlabel("contact z (mm)")
    axes.set_title("Surface map: touch-off points and fit")
    save_figure(figure, path)


#: The wear strokes: (force (N), start [x, y] in P (m)), 80 mm lines along x.
WEAR_STROKES = ((1.5, (0.06, 0.05)), (2.5, (0.06, 0.07)), (3.5, (0.06, 0.09)))


def wear_strokes(scenario: Scenario, strokes=WEAR_STROKES):
    """Open-loop line plans pressing at each stroke's force with the
    scenario's estimates, and their references."""
    from drawing_drake.planning.nominal import nominal_plan
    from drawing_drake.stroke import line_stroke

    plans = []
    for force, start in strokes:
        reference = line_stroke(length=0.08, start=start, width=1.0e-3)
        plan = nominal_plan(
            reference, scenario.tool, scenario.planning_model, force=force
        )
        plans.append((plan, reference))
    return plans


def calibrate_wear(
    scenario: Scenario,
    out_dir,
    *,
    fit_d0: bool = False,
    strokes=WEAR_STROKES,
    **parallel,
) -> dict:
    """Draw the wear strokes, fit K_d (and d0 with ``fit_d0``) from the
    measured force, path and widths, write ``out_dir``.

    Writes ``wear.yaml`` (``planning_model.K_d``, and ``tool.d0`` when
    fitted; a scenario includes it), ``fit.yaml``, ``widths.csv`` (measured
    and fitted widths), the run logs and ``wear.png``. Returns the fit as a
    dict.

    Raises:
      InputError: when the strokes left too few measured widths, or none
        pressed; the strokes' run logs are kept in
        ``<out_dir>.incomplete`` then.
    """
    width_model = scenario.planner.width_model
    runs = draw_all(
        scenario, wear_strokes(scenario, strokes), notes="wear", **parallel
    )
    with _result_with_runs(
        out_dir, "wear calibration", runs, "stroke"
    ) as staging:
        pairs, systematics = [], []
        for run in runs:
            measured, reference = run.log.measured, run.log.reference
            force = np.asarray(measured["force"], float)
            mean, least = mean_press(force)
            if mean < least:
                raise InputError(
                    f"wear calibration: the wrist sensor read {mean:.3f} N on "
                    f"average (at most {np.max(force):.3f} N), not over "
                    f"{least:.3f} N, along a stroke planned for "
                    f"{run.log.plan.force[0]:.2f} N; is it streaming, and does "
                    "the tip reach the paper?"
                )
            widths = np.array(run.log.widths["width"], dtype=float)
            span = 1.5 * 2 * float(np.max(reference.width))
            widths[excluded_near_features(reference, span)] = np.nan
            pairs.append((measured, widths))
            systematics.append(width_systematic(run.log))
        fit = fit_wear(
            pairs,
            scenario.tool,
            width_model,
            fit_d0=fit_d0,
            width_systematic=systematics,
        )
        K_d = float(fit.values[0])
        second = "d0" if fit_d0 else "width_offset"
        result = {
            "K_d": K_d,
            "K_d_ci95": float(fit.intervals[0]),
            "K_d_bound": float(fit.bounds[0]),
            second: float(fit.values[1]),
            f"{second}_ci95": float(fit.intervals[1]),
            f"{second}_bound": float(fit.bounds[1]),
            "width_model": width_model,
            "residual_std": fit.residual_std,
            "samples": fit.samples,
        }
        if K_d <= 0:
            raise InputError(
                f"wear calibration: the fit gave K_d = {K_d:.3g} +- "
                f"{fit.intervals[0]:.2g} 1/N (<= 0): the widths did not grow "
                "along the strokes; press harder or draw longer strokes."
            )
        included = {"planning_model": {"K_d": K_d}}
        if fit_d0:
            included["tool"] = {"d0": float(fit.values[1])}
        predicted = []
        for measured, widths in pairs:
            a, b, c = wear_design(measured, widths, scenario.tool, width_model)
            scale = float(fit.values[1]) / scenario.tool.d0 if fit_d0 else 1.0
            offset = 0.0 if fit_d0 else float(fit.values[1])
            predicted.append((c, a * scale + b * K_d + offset))
        atomic_write_text(
            staging / "wear.yaml",
            "# The wear fitted to the strokes; include in a scenario.\n"
            + yaml_dump(included),
        )
        atomic_write_text(staging / "fit.yaml", yaml_dump(result))
        rows = ["stroke,measured_width,fitted_width"] + [
            f"{k},{float(m)!r},{float(p)!r}"
            for k, (c, w) in enumerate(predicted)
            for m, p in zip(c, w, strict=True)
        ]
        atomic_write_text(staging / "widths.csv", "\n".join(rows) + "\n")
        _plot_wear(staging / "wear.png", predicted, strokes, K_d)
    return result


def _plot_wear(path, predicted, strokes, K_d) -> None:
    figure = new_figure(figsize=(6, 4), dpi=120)
    axes = figure.add_subplot()
    for (measured, fitted), (force, _) in zip(predicted, strokes, strict=True):
        samples = np.arange(len(measured))
        (line,) = axes.plot(
            samples, measured * 1e3, ".", ms=2, label=f"{force:.1f} N measured"
        )
        axes.plot(samples, fitted * 1e3, "-", color=line.get_color())
    axes.set_xlabel("measured sample along the stroke")
    axes.set_ylabel("width (mm)")
    axes.set_title(f"Wear calibration: K_d = {K_d:.3g} 1/N (lines: fit)")
    axes.legend()
    axes.grid(True, alpha=0.3)
    save_figure(figure, path)
