"""Fitting a stage's model, nominal or with effects, on a set of runs.

A stage model is its nominal parameters (force: theta, theta0; width: K_d;
tracking: none) plus the parameters of the effects added to it, and its
nuisances: the force sensor's zero, per run (``_zero_of``). Fits are
least squares over every sample of the given runs; an effect with variants
(``force_nonlinearity``: stiffening or saturating) is fitted as each, and
the better kept.
"""

import dataclasses as dc
import itertools

import numpy as np
from scipy.optimize import least_squares

from drawing_drake.diagnosis import catalog, gap, sections

NOMINAL_PARAMS = {
    "tracking": (),
    "force": ("theta", "theta0"),
    "width": ("K_d",),
}
_NOMINAL_BOUNDS = {
    "theta": (-1e6, -1.0, 100.0),
    "theta0": (-10.0, 10.0, 0.01),
    "K_d": (0.0, 1.0, 1e-4),
}


@dc.dataclass
class StageFit:
    """A fitted stage model.

    Attributes:
      stage: tracking, force or width.
      effects: the effects added, in order.
      values: every parameter by name (nominal and effects').
      variants: the law chosen per effect with variants.
      reference_depth: the penetration (m) a ``force_nonlinearity`` is
        referred to (the training runs' median).
    """

    stage: str
    effects: tuple
    values: dict
    variants: dict
    reference_depth: float

    def nominal(self) -> dict:
        return {name: self.values[name] for name in NOMINAL_PARAMS[self.stage]}

    def effect_params(self, effect: catalog.Effect) -> dict:
        values = [self.values[f"{effect.name}.{p}"] for p in effect.params]
        nominal = dict(self.nominal(), reference_depth=self.reference_depth)
        return catalog.effect_world_params(
            effect, values, self.variants.get(effect.name), nominal
        )


def predicted_force(fit: "StageFit", run) -> np.ndarray:
    """The force (N) a force-stage fit predicts at ``run``'s measured tip,
    before the run's sensor zero."""
    v = fit.values

    def get(effect, name, default):
        return v.get(f"{effect}.{name}", default)

    surface = None
    if "surface_height" in fit.effects:
        effect = catalog.BY_NAME["surface_height"]
        surface = catalog.surface_of(
            **{name: v[f"surface_height.{name}"] for name in effect.params}
        )
    nonlinearity = None
    if "force_nonlinearity" in fit.effects:
        nonlinearity = catalog.nonlinearity_of(
            fit.variants["force_nonlinearity"],
            get("force_nonlinearity", "shape", 1.0),
            v["theta"],
            fit.reference_depth,
        )
    predicted = catalog.predict_force(
        run,
        v["theta"],
        v["theta0"],
        surface=surface,
        nonlinearity=nonlinearity,
    )
    return predicted


def residual(fit: StageFit, run, replay=None) -> np.ndarray:
    """Measured minus predicted for one run: (N, 3) for tracking, (N,)
    otherwise, NaN where nothing was measured."""
    v = fit.values

    def get(effect, name, default):
        return v.get(f"{effect}.{name}", default)

    if fit.stage == "tracking":
        predicted = catalog.predict_pose(
            run,
            replay,
            latency=get("tracking_lag", "latency", 0.0),
            lag=get("tracking_lag", "lag", 0.0),
            compliance=get("tracking_lag", "compliance", 0.0),
            deviation_scale=get("tracking_lag", "deviation_scale", 1.0),
        )
        return run.measured - predicted
    if fit.stage == "force":
        return _less_sensor_zero(run.force - predicted_force(fit, run), run)
    predicted = catalog.predict_width(
        run,
        v["K_d"],
        offset=get("tip_offset", "offset", 0.0),
        force_exponent=get("wear_law", "force_exponent", 1.0),
        speed_exponent=get("wear_law", "speed_exponent", 0.0),
        width_bias=get("camera_bias", "width_bias", 0.0),
        width_scale=get("camera_bias", "width_scale", 0.0),
        per_newton=get("graphite_spread", "per_newton", 0.0),
    )
    return run.width - predicted


#: A gap counts a run's force offset beyond this many times the error a
#: tare over ``gap.WINDOW`` samples of its noise leaves (``tare_error``).
SENSOR_ZERO_SIGMAS = 3.0


def _less_sensor_zero(residual, run) -> np.ndarray:
    """A force residual as the gap judges it: less its mean, within
    ``SENSOR_ZERO_SIGMAS`` times what a tare leaves (``tare_error``). An
    offset larger than a tare can leave stays in the residual, as a quiet
    sensor's runs keep a force law's offsets from run to run."""
    valid = np.isfinite(residual)
    if not valid.any():
        return residual
    bound = SENSOR_ZERO_SIGMAS * tare_error(run)
    return residual - float(np.clip(np.mean(residual[valid]), -bound, bound))


def _zero_of(residual, run) -> float:
    """A run's sensor zero (N) under a raw force residual, as the fit
    estimates it: each stroke's tare leaves its own error, a nuisance
    whose SD is ``tare_error`` (tau). With tau as its prior, the zero is
    the residual's sum over (its samples + sigma^2 / tau^2), where
    sigma^2 / tau^2 = ``gap.WINDOW`` (a tare averages WINDOW samples of
    the run's own noise), and the fit pays ``_zero_penalty`` for it. A
    zero free within 3 tau (what the gap allows) let a force map of any
    slope fit a UR5e's runs: theta -280 N/m for a true -2000 on our
    station's effect-free set, each run's offset read as its zero."""
    valid = np.isfinite(residual)
    if not valid.any():
        return 0.0
    return float(np.sum(residual[valid]) / (valid.sum() + gap.WINDOW))


def _zero_penalty(zero):
    """The residual the fit adds for a run's ``zero`` (or an array of
    them): its square is the zero's squared error over the tare's, in the
    units of the run's own squared residuals (sigma^2 zero^2 / tau^2)."""
    return np.sqrt(gap.WINDOW) * zero


def sensor_zero(fit: "StageFit", run) -> float:
    """``run``'s sensor zero (N) under the force fit ``fit``."""
    return _zero_of(run.force - predicted_force(fit, run), run)


def choose_wear_force(runs, force_stage=None) -> str:
    """Set each run's ``wear_force``, the force (N) the width stage wears
    and spreads the tip by, and say which it is.

    ``modelled``: the force the force stage's fit predicts at the measured
    tip, when that stage holds (within noise or explained): a sensor's
    noise, tare error and drift then wear nothing. Else the measured
    force averaged over 0.2 s, or that less each run's sensor zero
    (``zeroed``), whichever predicts the widths better: the per-run zeros
    a map that does not hold reads cannot tell a tare's error from what
    the map misses from run to run.
    """
    if force_stage is not None and force_stage["status"] != "unexplained":
        fit = force_stage["final"].full
        for run in runs:
            run.force_zero = sensor_zero(fit, run)
            run.wear_force = catalog.in_contact(
                run, np.maximum(predicted_force(fit, run), 0.0)
            )
        return "modelled"
    force_fit = (
        fit_stage("force", [], runs)
        if force_stage is None
        else force_stage["final"].full
    )
    zeros = np.array([sensor_zero(force_fit, run) for run in runs])
    zeros -= float(np.mean(zeros))
    costs = []
    for candidate in (np.zeros(len(runs)), zeros):
        for run, zero in zip(runs, candidate, strict=True):
            run.force_zero = float(zero)
            run.wear_force = None
        fit = fit_stage("width", [], runs)
        costs.append(
            sum(float(np.nansum(residual(fit, run) ** 2)) for run in runs)
        )
    corrected = costs[1] < costs[0]
    for run, zero in zip(runs, zeros, strict=True):
        run.force_zero = float(zero) if corrected else 0.0
    return "zeroed" if corrected else "measured"


def tare_error(run) -> float:
    """The error (N) a tare over ``gap.WINDOW`` samples of ``run``'s
    measured force noise leaves: the noise's SD (from successive
    differences, which the force's own smooth changes barely touch) over
    sqrt(WINDOW)."""
    cached = getattr(run, "_tare_error", None)
    if cached is None:
        steps = np.diff(run.force[np.isfinite(run.force)])
        mad = np.median(np.abs(steps - np.median(steps)))
        noise = (1.4826 * mad) ** 2 / 2.0
        cached = float(np.sqrt(noise / gap.WINDOW))
        run._tare_error = cached
    return cached


def fit_stage(stage, effect_names, runs, replays=None) -> StageFit:
    """Fit ``stage`` with ``effect_names`` added on ``runs`` (replays:
    each run's nominal arm replay, for tracking)."""
    effects = [catalog.BY_NAME[name] for name in effect_names]
    depth = _reference_depth(runs)
    names, start, lower, upper, scale = [], [], [], [], []
    for name, value in _nominal_start(stage, runs).items():
        lo, hi, sc = _NOMINAL_BOUNDS[name]
        names.append(name)
        start.append(value)
        lower.append(lo)
        upper.append(hi)
        scale.append(sc)
    for effect in effects:
        for p, x0, lo, hi, sc in zip(
            effect.params,
            effect.start,
            effect.lower,
            effect.upper,
            effect.scale,
            strict=True,
        ):
            names.append(f"{effect.name}.{p}")
            start.append(x0)
            lower.append(lo)
            upper.append(hi)
            scale.append(sc)
    choices = [
        [(e.name, variant) for variant in e.variants]
        for e in effects
        if e.variants
    ]
    best = None
    for combination in itertools.product(*choices):
        variants = dict(combination)
        x0 = list(start)
        free = np.ones(len(names), bool)
        for effect in effects:
            for p in effect.fixed(variants.get(effect.name)):
                free[names.index(f"{effect.name}.{p}")] = False
        if "force_nonlinearity" in variants:
            saturating = variants["force_nonlinearity"] == "saturating"
            x0[names.index("force_nonlinearity.shape")] = (
                2.0 if saturating else 1.0
            )
        problem = (stage, tuple(effect_names), names, lower, upper, scale)
        starts = [x0]
        if variants.get("surface_height") == "bump":
            starts = _bump_starts(problem, x0, free, variants, depth, runs)
        for x_start in starts:
            fit, cost, count = _solve(
                problem, x_start, free, variants, depth, runs, replays
            )
            # Variants differ in size: compare by the Bayesian information
            # criterion, not by the cost alone.
            bic = count * np.log(max(cost, 1e-300) / count) + int(
                free.sum()
            ) * np.log(count)
            if best is None or bic < best[1]:
                best = (fit, bic)
    return best[0]


def _bump_starts(problem, x0, free, variants, depth, runs, count=3):
    """Starting points for a bump: where a smooth surface's fit leaves the
    largest force residuals, at most ``count``, 2 cm apart."""
    stage, effects, names, lower, upper, scale = problem
    smooth = dict(variants, surface_height="smooth")
    smooth_free = free.copy()
    for p in catalog.BY_NAME["surface_height"].fixed("smooth"):
        smooth_free[names.index(f"surface_height.{p}")] = False
    fit, *_ = _solve(problem, x0, smooth_free, smooth, depth, runs, None)
    theta = fit.values["theta"]
    points = []
    for run in runs:
        r = residual(fit, run)
        kernel = np.ones(15) / 15
        smoothed = np.convolve(np.nan_to_num(r), kernel, mode="same")
        for k in np.argsort(-np.abs(smoothed))[:40:4]:
            points.append((abs(smoothed[k]), run.measured[k, :2], smoothed[k]))
    points.sort(key=lambda p: -p[0])
    starts, centres = [], []
    for _, xy, value in points:
        if any(np.hypot(*(xy - c)) < 0.02 for c in centres):
            continue
        centres.append(xy)
        x = np.array([fit.values[n] for n in names])
        x[names.index("surface_height.bump_x")] = xy[0]
        x[names.index("surface_height.bump_y")] = xy[1]
        # More force than predicted: the surface stands higher there.
        x[names.index("surface_height.bump_height")] = value / -theta
        x[names.index("surface_height.bump_radius")] = 0.01
        starts.append(list(x))
        if len(starts) == count:
            break
    return starts or [x0]


def _solve(problem, x0, free, variants, depth, runs, replays):
    """Least squares over the ``free`` parameters from ``x0``; returns the
    fit, its cost (sum of squared residuals) and how many residuals."""
    stage, effects, names, lower, upper, scale = problem
    x0 = np.clip(np.asarray(x0, float), lower, upper)

    def make(x):
        full = x0.copy()
        full[free] = x
        return StageFit(
            stage,
            effects,
            dict(zip(names, map(float, full), strict=True)),
            variants,
            depth,
        )

    pooled = _PooledRuns(runs) if stage == "force" else None

    def everything(x):
        fit = make(x)
        if stage == "force":
            return _force_fit_residual(fit, pooled)
        parts = [
            residual(fit, run, None if replays is None else replays[k])
            for k, run in enumerate(runs)
        ]
        return np.concatenate([np.ravel(p) for p in parts])

    # The samples fitted are those measured and predicted at the start; a
    # parameter that makes the model predict nothing at one (a width of
    # no section) meets a penalty there, the largest residual at the start
    # ten times over, so the fit neither grows nor shrinks its data.
    start = everything(x0[free])
    used = np.isfinite(start)
    penalty = 10.0 * float(np.max(np.abs(start[used]), initial=1.0))

    def stacked(x):
        r = everything(x)[used]
        return np.where(np.isfinite(r), r, penalty)

    if not free.any():
        r = stacked(x0[free])
        return make(x0[free]), float(np.sum(r**2)), len(r)
    x = x0[free]
    if stage == "tracking":
        x = _latency_grid(
            stacked, x, [n for n, f in zip(names, free, strict=True) if f]
        )
        x = np.clip(x, np.asarray(lower)[free], np.asarray(upper)[free])
    solution = least_squares(
        stacked,
        x,
        bounds=(np.asarray(lower)[free], np.asarray(upper)[free]),
        x_scale=np.asarray(scale)[free],
        method="trf",
    )
    return make(solution.x), float(2.0 * solution.cost), len(solution.fun)


class _PooledRuns:
    """Several runs' measured tips and forces as one run, so that a force
    prediction is one vectorised call per evaluation, not one per run."""

    def __init__(self, runs):
        self.measured = np.concatenate([run.measured for run in runs])
        self.force = np.concatenate([run.force for run in runs])
        self.index = np.concatenate(
            [np.full(len(run.force), k) for k, run in enumerate(runs)]
        )
        self.count = len(runs)
        self.valid = np.isfinite(self.force)


def _force_fit_residual(fit, pooled: _PooledRuns) -> np.ndarray:
    """What the force fit minimises over the pooled runs: each run's
    residual less its sensor zero, then what each zero costs
    (``_zero_of``, ``_zero_penalty``)."""
    raw = pooled.force - predicted_force(fit, pooled)
    valid = pooled.valid & np.isfinite(raw)
    sums = np.bincount(
        pooled.index[valid], weights=raw[valid], minlength=pooled.count
    )
    counts = np.bincount(pooled.index[valid], minlength=pooled.count)
    zeros = sums / (counts + gap.WINDOW)
    return np.concatenate([raw - zeros[pooled.index], _zero_penalty(zeros)])


#: The tracking prediction is linear in these, given the latency; the
#: step used to read each one's column.
_LINEAR_TRACKING = {"lag": 1e-3, "compliance": 1e-6, "deviation_scale": 1.0}


def _latency_grid(stacked, x0, names):
    """A start for the tracking fit: for each latency on a grid (its cost
    is bumpy between steps), the parameters the prediction is linear in
    by linear least squares; the best of the grid."""
    i = names.index("tracking_lag.latency")
    linear = [
        (names.index(f"tracking_lag.{p}"), step)
        for p, step in _LINEAR_TRACKING.items()
        if f"tracking_lag.{p}" in names
    ]
    best, best_cost = np.asarray(x0, float), np.inf
    for latency in np.arange(-0.02, 0.05 + 1e-9, 0.002):
        x = np.array(x0, float)
        x[i] = latency
        for j, _ in linear:
            x[j] = 0.0
        base = stacked(x)
        if linear:
            columns = []
            for j, step in linear:
                unit = x.copy()
                unit[j] = step
                columns.append((stacked(unit) - base) / step)
            A = np.column_stack(columns)
            solution = np.linalg.lstsq(A, -base, rcond=None)[0]
            for (j, _), value in zip(linear, solution, strict=True):
                x[j] = value
        cost = float(np.sum(stacked(x) ** 2))
        if cost < best_cost:
            best, best_cost = x, cost
    return best


def _nominal_start(stage, runs) -> dict:
    if stage == "force":
        depth = np.concatenate([-run.measured[:, 2] for run in runs])
        force = np.concatenate([run.force for run in runs])
        contact = sections.contact_mask(-depth)
        A = np.column_stack([-depth[contact], np.ones(contact.sum())])
        theta, theta0 = np.linalg.lstsq(A, force[contact], rcond=None)[0]
        return {"theta": min(float(theta), -1.0), "theta0": float(theta0)}
    if stage == "width":
        # W is linear in d; d0 is given, so K_d has a closed form.
        top = bottom = 0.0
        for run in runs:
            base = catalog.predict_width(run, 0.0)
            per = (catalog.predict_width(run, 1e-3) - base) / 1e-3
            ok = np.isfinite(run.width)
            top += float(np.sum(per[ok] * (run.width[ok] - base[ok])))
            bottom += float(np.sum(per[ok] ** 2))
        return {"K_d": max(top / bottom, 0.0) if bottom > 0 else 0.0}
    return {}


def _reference_depth(runs) -> float:
    depth = np.concatenate(
        [
            -run.measured[sections.contact_mask(run.measured[:, 2]), 2]
            for run in runs
        ]
    )
    depth = depth[depth > 0]
    return float(np.median(depth)) if len(depth) else 1e-3
