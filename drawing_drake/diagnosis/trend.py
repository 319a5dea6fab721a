"""A trend along the strokes: a gap no catalogued force effect can make.

The force stage's effects act by place (a tilt, a bump) or by depth (a
force law); none acts by how far the stroke has gone. A force that falls
or rises along every stroke the same way (a tip whose face recedes as it
wears, a sensor that warms) is hidden under a noisy sensor like any small
gap, and no catalogued effect's prediction finds it. The trend is one
slope (N/m) of the nominal held-out residual against the distance drawn
from each run's middle (a run's zero takes its mean), tested against 0
over blocks of samples. It is not tested held out, as an effect is: a
slope fitted on the other folds shares their noise with every fold's,
and that pairing's z scattered with an SD of 1.3-1.5 on effect-free
runs. What it removes is measured held out (``gap.pair``), as an
effect's is. The sensor's drift, a random walk of its own in each run,
has no common slope: effect-free sets stay under ``gap.DETECT_Z``.
"""

import dataclasses as dc
import math

import numpy as np

from drawing_drake.diagnosis import fitting, gap

#: ``gap.<signal>.detected_by`` when the trend detected the gap.
NAME = "stroke_trend"
#: The slope's z over effect-free runs scatters with this SD (200 sets of
#: six synthetic runs under a UR5e's white noise and drift: 1.15); its
#: standard error is inflated by it.
Z_INFLATION = 1.15


@dc.dataclass
class Trend:
    """A trend along the strokes of a force stage's nominal residuals.

    Attributes:
      slope: fitted on all the runs' held-out residuals (N per m drawn).
      z: the slope over its standard error, from how the products of
        residual and distance scatter over blocks of ``2 gap.WINDOW``
        samples (the blocks hold the noise's correlation and the drift's
        wander within them), times ``Z_INFLATION``.
      pairs: ``gap.PairedStats`` per run: the nominal residual against it
        less the slope fitted on the other folds, held out.
      figures: ``gap.paired_pooled`` of them (``removed``, ``left``).
    """

    slope: float
    z: float
    pairs: list
    figures: dict


def distance_drawn(run, residual) -> np.ndarray:
    """Distance (m) the tip has moved in the paper's plane over the
    samples with a residual, less its mean over them; NaN elsewhere."""
    xy = np.asarray(run.measured, float)[:, :2]
    step = np.r_[0.0, np.linalg.norm(np.diff(xy, axis=0), axis=1)]
    valid = np.isfinite(residual) & np.isfinite(step)
    if not valid.any():
        return np.full(len(residual), np.nan)
    travelled = np.cumsum(np.where(valid, step, 0.0))
    return np.where(valid, travelled - np.mean(travelled[valid]), np.nan)


def _slope(distances, residuals) -> tuple[float, float]:
    """The least-squares slope of ``residuals`` on ``distances`` (lists
    per run) and its z (``Trend.z``)."""
    block = 2 * gap.WINDOW
    products, information = [], 0.0
    for s, r in zip(distances, residuals, strict=True):
        valid = np.isfinite(s) & np.isfinite(r)
        s, r = s[valid], r[valid]
        information += float(np.sum(s * s))
        products += [
            float(np.sum(s[i : i + block] * r[i : i + block]))
            for i in range(0, len(s), block)
        ]
    if not information > 0:
        return 0.0, 0.0
    total = float(np.sum(products))
    spread = math.sqrt(float(np.sum(np.square(products))))
    z = total / (Z_INFLATION * spread) if spread > 0 else 0.0
    return total / information, z


def fit_trend(runs, nominal, folds) -> Trend:
    """The trend of ``nominal``'s held-out residuals (a CrossValidation of
    the force stage) over ``runs``, and its pairing held out by
    ``folds``: each fold's slope is fitted to its training runs'
    residuals under that fold's own nominal fit."""
    residuals = nominal.residuals
    distances = [
        distance_drawn(run, r) for run, r in zip(runs, residuals, strict=True)
    ]
    pairs = [None] * len(runs)
    for fold, fit in zip(folds, nominal.fits, strict=True):
        train = [k for k in range(len(runs)) if k not in fold]
        slope, _ = _slope(
            [distances[k] for k in train],
            [fitting.residual(fit, runs[k]) for k in train],
        )
        for k in fold:
            predicted = np.nan_to_num(slope * distances[k])
            pairs[k] = gap.pair(
                residuals[k],
                residuals[k] - predicted,
                nominal.stats[k].noise_variance,
            )
    slope, z = _slope(distances, residuals)
    return Trend(slope, z, pairs, gap.paired_pooled(pairs))


def detects(trend: Trend, tolerance: float) -> bool:
    """Whether the slope is over ``gap.DETECT_Z`` standard errors either
    way and what it removes held out is material."""
    removed = trend.figures["removed"]
    return bool(
        abs(trend.z) > gap.DETECT_Z
        and removed > 0
        and math.sqrt(removed) > tolerance
    )
