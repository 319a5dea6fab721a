"""Fitting a stage's model, nominal or with effects, on a set of runs.

A stage model is its nominal parameters (force: theta, theta0; width: K_d;
tracking: none) plus the parameters of the effects added to it. Fits are
least squares over every sample of the given runs; an effect with variants
(``force_nonlinearity``: stiffening or saturating) is fitted as each, and
the better kept.
"""

import dataclasses as dc
import itertools

import numpy as np
from scipy.optimize import least_squares

from drawing_drake.diagnosis import catalog
from drawing_drake.learning.fits import CONTACT_FORCE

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
            gain_scale=get("tracking_lag", "gain_scale", 1.0),
        )
        return run.measured - predicted
    if fit.stage == "force":
        surface = None
        if "surface_height" in fit.effects:
            surface = catalog.surface_of(
                get("surface_height", "slope_x", 0.0),
                get("surface_height", "slope_y", 0.0),
                get("surface_height", "curvature", 0.0),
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
        return run.force - predicted
    predicted = catalog.predict_width(
        run,
        v["K_d"],
        offset=get("tip_offset", "offset", 0.0),
        force_exponent=get("wear_law", "force_exponent", 1.0),
        speed_coefficient=get("wear_law", "speed_coefficient", 0.0),
        width_bias=get("camera_bias", "width_bias", 0.0),
        per_newton=get("graphite_spread", "per_newton", 0.0),
    )
    return run.width - predicted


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
        for i, name in enumerate(names):
            if name == "force_nonlinearity.shape":
                saturating = variants[name.split(".")[0]] == "saturating"
                x0[i] = 2.0 if saturating else 1.0
        fit = _solve(
            stage,
            tuple(effect_names),
            names,
            x0,
            lower,
            upper,
            scale,
            variants,
            depth,
            runs,
            replays,
        )
        if best is None or fit[1] < best[1]:
            best = fit
    return best[0]


def _solve(
    stage,
    effects,
    names,
    x0,
    lower,
    upper,
    scale,
    variants,
    depth,
    runs,
    replays,
):
    def make(x):
        return StageFit(
            stage,
            effects,
            dict(zip(names, map(float, x), strict=True)),
            variants,
            depth,
        )

    def stacked(x):
        fit = make(x)
        parts = [
            residual(fit, run, None if replays is None else replays[k])
            for k, run in enumerate(runs)
        ]
        flat = np.concatenate([np.ravel(p) for p in parts])
        return flat[np.isfinite(flat)]

    if not names:
        fit = make([])
        return fit, float(np.sum(stacked([]) ** 2))
    x0 = np.clip(x0, lower, upper)
    if stage == "tracking":
        x0 = _latency_grid(stacked, x0, names)
    solution = least_squares(
        stacked,
        x0,
        bounds=(lower, upper),
        x_scale=np.asarray(scale),
        method="trf",
    )
    return make(solution.x), float(2.0 * solution.cost)


def _latency_grid(stacked, x0, names):
    """A coarse start for the latency, whose cost is bumpy between steps."""
    i = names.index("tracking_lag.latency")
    best, best_cost = x0, np.inf
    for latency in np.arange(0.0, 0.1, 0.002):
        x = np.array(x0, float)
        x[i] = latency
        cost = float(np.sum(stacked(x) ** 2))
        if cost < best_cost:
            best, best_cost = x, cost
    return best


def _nominal_start(stage, runs) -> dict:
    if stage == "force":
        depth = np.concatenate([-run.measured[:, 2] for run in runs])
        force = np.concatenate([run.force for run in runs])
        contact = force > CONTACT_FORCE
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
        [-run.measured[run.force > CONTACT_FORCE, 2] for run in runs]
    )
    depth = depth[depth > 0]
    return float(np.median(depth)) if len(depth) else 1e-3
