"""How big a gap is, against what noise, whether it matters, and where.

A residual (measured - predicted) is noise plus a systematic part. The
*gap* of a signal is the systematic RMS at the scale where the diagnosis
says where a gap lies: the RMS of the residual's moving average over
``WINDOW`` samples (0.2 s at the paper's 8 ms), less the noise that average
keeps, ``sqrt(max(mean(m^2 - noise^2 / n), 0))``.

The noise is estimated from the data at two thirds of the window's
scale, from the second differences of the means of blocks of
``NOISE_BLOCK`` samples, which a smooth systematic part barely touches
(``window_noise_variance``). At that scale noise correlated from sample to
sample (a camera whose neighbouring cross-sections share pixels, a
filtered sensor) is read whole; read from successive samples, as if
white, its remainder reads as a gap. ``noise`` is reported as the white
noise that would leave the same variance in a block's mean.

That estimate scatters by about 55 % on a run of 450 samples: under a
UR5e's wrist sensor that is as much as a 0.12 N gap. When the noise of a
stage's runs is white at the scale the data can tell (the part of their
residuals finer than the window has a white noise's autocorrelation at
lags 1 to ``WHITE_LAGS``, ``noise_is_white``), the noise is estimated from
successive samples instead, which scatters by about 12 % a run
(``with_white_noise``); a camera's cross-sections, which share pixels,
fail that test by far and keep the block estimate.

A gap is judged two ways (``judge``):

- **detectable**, from the data's own scatter: the systematic mean square
  exceeds ``DETECT_Z`` standard errors, the standard error from how the
  blocks of ``2 WINDOW`` samples of every run scatter about it, times
  ``NOISE_ESTIMATE_INFLATION`` for the noise estimate's own error;
- **material**: above a tolerance that means something for the drawing
  (``default_tolerances``): width 1 % of the reference width, force 2 % of
  the nominal force, pose 0.1 mm. ``--tolerance`` overrides them.

A gap is *significant* when it is both. No floor is a constant tuned to
one set of instruments: a noisy sensor's floor rises with its noise, a
quiet one's falls.

A *ripple* is systematic structure finer than the window, which the window
averages away and the noise estimate reads as noise: a laid paper's ribs
every few millimetres. The noise estimated over blocks of ``FINE_BLOCK``
samples is then far below the one over ``NOISE_BLOCK`` (white noise, or
noise correlated over less than a fine block, gives the same estimate at
both). A ripple counts (``ripple``) when that ratio exceeds
``RIPPLE_RATIO`` and the residual's part finer than the window, less the
noise over blocks of ``FINEST_BLOCK`` samples (which a ripple of a few
millimetres barely enters), is material.
"""

import dataclasses as dc
import math

import numpy as np

#: Tolerances: pose (m) absolute; force a fraction of the nominal force,
#: width of the reference width.
POSE_TOLERANCE = 1e-4
FORCE_TOLERANCE_FRACTION = 0.02
WIDTH_TOLERANCE_FRACTION = 0.01
#: A gap is detectable when its mean square exceeds this many standard
#: errors; the block scatter under-reads the standard error by about a
#: quarter, the noise estimate's own error (``tests/test_diagnosis.py``).
DETECT_Z = 3.0
NOISE_ESTIMATE_INFLATION = 1.3


def default_tolerances(runs) -> dict:
    """The material tolerance per signal (SI) for these runs: pose
    ``POSE_TOLERANCE``; force ``FORCE_TOLERANCE_FRACTION`` of the median
    force measured in contact; width ``WIDTH_TOLERANCE_FRACTION`` of the
    mean reference width."""
    force = np.concatenate([run.force[run.measured[:, 2] < 0] for run in runs])
    widths = np.concatenate([run.reference_width for run in runs])
    widths = widths[np.isfinite(widths) & (widths > 0)]
    return {
        "pose": POSE_TOLERANCE,
        "force": FORCE_TOLERANCE_FRACTION * float(np.median(force))
        if len(force)
        else math.nan,
        "width": WIDTH_TOLERANCE_FRACTION * float(np.mean(widths)),
    }


#: Samples in the moving average that finds where a gap lies (0.2 s at
#: the paper's 8 ms).
WINDOW = 25


@dc.dataclass
class ResidualStats:
    """One run's residual, summarised for pooling and resampling.

    Attributes:
      sum_squares: sum over samples of |r|^2.
      count: samples with a residual.
      noise_variance: per-sample white-equivalent noise variance (summed
        over components): ``WINDOW`` times the variance the noise leaves
        in a window's average.
      smoothed_sum_squares: sum over samples of |m|^2, m the residual's
        moving average over ``WINDOW`` samples.
      smoothed_noise_share: sum over those samples of 1/n, n the samples
        each average took: the noise variance the averages keep, per unit
        of ``noise_variance``.
      smoothed_count: samples with a moving average.
      block_sums, block_counts: per block of ``2 WINDOW`` of those
        samples, the sum of |m|^2 - noise_variance / n and how many
        samples: the scatter that sets the gap's standard error.
      fine_noise_variance, finest_noise_variance: ``noise_variance``
        estimated over blocks of ``FINE_BLOCK`` and ``FINEST_BLOCK``
        samples.
      detail_sum_squares, detail_count: sum of |r - m|^2 (the residual's
        part finer than the window) and over how many samples.
      detail_lag_sums: for lags 1 to ``WHITE_LAGS``, the sum of
        (r - m)_t . (r - m)_{t+lag} over the samples where both are.
      white_noise_variance: the noise variance estimated from successive
        samples, as if white (``window_noise_variance`` over blocks of 1).
      block_shares: per block, the sum over its samples of 1/n (the noise
        variance, per unit, its ``block_sums`` took away).
    """

    sum_squares: float
    count: int
    noise_variance: float
    smoothed_sum_squares: float = 0.0
    smoothed_noise_share: float = 0.0
    smoothed_count: int = 0
    block_sums: tuple = ()
    block_counts: tuple = ()
    fine_noise_variance: float = 0.0
    finest_noise_variance: float = 0.0
    detail_sum_squares: float = 0.0
    detail_count: int = 0
    detail_lag_sums: tuple = ()
    white_noise_variance: float = 0.0
    block_shares: tuple = ()


def window_noise_variance(r, block: int | None = None) -> float:
    """White-equivalent per-sample noise variance of residual ``r`` ((N,)
    or (N, k), NaN skipped), summed over components.

    Each component is cut into blocks of ``NOISE_BLOCK`` samples; the
    second differences of the block means, which a systematic part's
    trend from block to block barely touches, give the
    block means' noise variance (a sixth of theirs, robustly, by the median
    absolute deviation), and ``NOISE_BLOCK`` times it is the white noise
    that would leave as much in a block's mean. Noise correlated over up
    to about a block (a filtered sensor, a camera whose neighbouring
    cross-sections share pixels) is read as noise; correlated over longer,
    it is systematic.
    """
    r = np.asarray(r, float)
    if r.ndim == 1:
        r = r[:, None]
    block = NOISE_BLOCK if block is None else block
    return float(sum(_column_noise(column, block) for column in r.T))


#: Samples per block in the noise estimate: two thirds of a ``WINDOW``.
NOISE_BLOCK = 16
#: Samples per block in the fine noise estimate that tells a ripple, and
#: in the finest, which a ripple's size is measured above.
FINE_BLOCK = 4
FINEST_BLOCK = 2
#: A ripple counts when the noise over ``NOISE_BLOCK`` samples exceeds the
#: one over ``FINE_BLOCK`` by this factor (variance). Effect-free runs give
#: 1.2-2.2 on our station's camera and the lab world's; noise averaged over
#: 7 neighbouring samples up to 9 (``tests/test_diagnosis.py``); a +-30 um,
#: 6 mm paper grain about 90. Noise correlated over more than about 8
#: samples (1.6 mm at the paper's sampling) is structure at the ripple's
#: scale, and reads as one where it is material.
RIPPLE_RATIO = 12.0


def _column_noise(column, block: int) -> float:
    count = len(column) // block
    blocks = column[: count * block].reshape(count, block)
    filled = np.isfinite(blocks)
    enough = filled.sum(axis=1) >= block / 2
    means = np.full(count, np.nan)
    means[enough] = np.sum(
        np.where(filled, blocks, 0.0)[enough], axis=1
    ) / filled[enough].sum(axis=1)
    second = means[2:] - 2.0 * means[1:-1] + means[:-2]
    second = second[np.isfinite(second)]
    if len(second) >= 5:
        return block * _robust_variance(second) / 6.0
    steps = np.diff(column)
    steps = steps[np.isfinite(steps)]
    return _robust_variance(steps) / 2.0 if len(steps) > 2 else 0.0


def _robust_variance(values) -> float:
    mad = np.median(np.abs(values - np.median(values)))
    return float((1.4826 * mad) ** 2)


def summarise(residual) -> ResidualStats:
    """ResidualStats of one run's residual, (N,) or (N, k), NaN skipped."""
    r = np.asarray(residual, float)
    if r.ndim == 1:
        r = r[:, None]
    valid = np.all(np.isfinite(r), axis=1)
    masked = np.where(valid[:, None], r, np.nan)
    noise = window_noise_variance(masked)
    smoothed, averaged = _moving_average(masked, WINDOW, counts=True)
    kept = np.all(np.isfinite(smoothed), axis=1)
    if kept.any():
        share = 1.0 / averaged[kept, 0]
        excess = np.sum(smoothed[kept] ** 2, axis=1) - noise * share
    else:
        share = np.zeros(0)
        excess = np.sum(r[valid] ** 2, axis=1) - noise
    detail = masked[kept] - smoothed[kept]
    block = 2 * WINDOW
    edges = range(0, len(excess), block)
    finer = masked - smoothed
    shares = share if kept.any() else np.ones(len(excess))
    return ResidualStats(
        float(np.sum(r[valid] ** 2)),
        int(valid.sum()),
        float(noise),
        float(np.sum(smoothed[kept] ** 2)),
        float(np.sum(share)),
        int(kept.sum()),
        tuple(float(np.sum(excess[i : i + block])) for i in edges),
        tuple(len(excess[i : i + block]) for i in edges),
        window_noise_variance(masked, FINE_BLOCK),
        window_noise_variance(masked, FINEST_BLOCK),
        float(np.nansum(detail**2)),
        int(np.sum(np.all(np.isfinite(detail), axis=1))),
        tuple(
            float(np.nansum(finer[lag:] * finer[:-lag]))
            for lag in range(1, WHITE_LAGS + 1)
        ),
        window_noise_variance(masked, 1),
        tuple(float(np.sum(shares[i : i + block])) for i in edges),
    )


#: Lags at which ``noise_is_white`` compares the residuals' part finer
#: than the window with white noise's, and the chi-square (its 0.1 %
#: point with that many degrees) over which the noise is not white.
WHITE_LAGS = 4
WHITE_CHI2 = 18.47


def _white_detail_correlation() -> np.ndarray:
    """The autocorrelation at lags 1..``WHITE_LAGS`` of white noise less
    its centred moving average over ``WINDOW`` samples."""
    taps = np.full(WINDOW, -1.0 / WINDOW)
    taps[WINDOW // 2] += 1.0
    covariance = np.correlate(taps, taps, "full")[WINDOW - 1 :]
    return covariance[1 : WHITE_LAGS + 1] / covariance[0]


def noise_is_white(stats: list[ResidualStats]) -> bool:
    """Whether the runs' noise is white at the scale these runs can tell:
    their residuals' part finer than the window is autocorrelated at lags
    1 to ``WHITE_LAGS`` as white noise's would be, pooled over the runs,
    within ``WHITE_CHI2``. A smooth systematic part barely enters it; a
    correlated noise (a camera's, a filtered sensor's) or structure finer
    than the window (a ripple, a step) fails it."""
    usable = [s for s in stats if s.detail_count and s.detail_lag_sums]
    count = sum(s.detail_count for s in usable)
    squares = sum(s.detail_sum_squares for s in usable)
    if count < 10 * WINDOW or not squares > 0:
        return False
    lags = np.sum([s.detail_lag_sums for s in usable], axis=0)
    deviation = lags / squares - _white_detail_correlation()
    return bool(count * np.sum(deviation**2) < WHITE_CHI2)


def with_white_noise(stats: list[ResidualStats]) -> list[ResidualStats]:
    """``stats`` with the noise estimated from successive samples (their
    ``white_noise_variance``), for runs whose noise ``noise_is_white``."""
    return [
        dc.replace(
            s,
            noise_variance=s.white_noise_variance,
            block_sums=tuple(
                total + (s.noise_variance - s.white_noise_variance) * share
                for total, share in zip(
                    s.block_sums, s.block_shares, strict=True
                )
            ),
        )
        for s in stats
    ]


def pooled(stats: list[ResidualStats]) -> dict:
    """RMS, noise and gap over several runs' residuals, with the gap's
    detectability.

    Returns ``rms``, ``noise`` (white-equivalent per-sample SD), ``gap``
    (systematic RMS), ``mean_square`` (the systematic mean square, which
    noise alone scatters about 0), ``standard_error`` (of that mean
    square, inflated for the noise estimate's error) and ``resolvable``
    (the smallest gap these runs detect: ``DETECT_Z`` standard errors).
    The gap is from the moving averages; runs too short to average (under
    half a ``WINDOW`` of samples) count by their raw residual instead.
    """
    count = sum(s.count for s in stats)
    if count == 0:
        return {
            "rms": math.nan,
            "noise": math.nan,
            "gap": math.nan,
            "mean_square": math.nan,
            "standard_error": math.nan,
            "resolvable": math.nan,
        }
    mean_square = sum(s.sum_squares for s in stats) / count
    noise = sum(s.noise_variance * s.count for s in stats) / count
    sums = np.concatenate([s.block_sums for s in stats])
    counts = np.concatenate([s.block_counts for s in stats])
    total = float(np.sum(counts))
    systematic = float(np.sum(sums)) / total if total else 0.0
    error = math.inf
    if len(sums) > 1:
        scatter = np.sum((sums - systematic * counts) ** 2)
        error = (
            NOISE_ESTIMATE_INFLATION
            * math.sqrt(scatter * len(sums) / (len(sums) - 1))
            / total
        )
    return {
        "rms": math.sqrt(mean_square),
        "noise": math.sqrt(noise),
        "gap": math.sqrt(max(systematic, 0.0)),
        "mean_square": systematic,
        "standard_error": error,
        "resolvable": math.sqrt(DETECT_Z * error),
    }


@dc.dataclass
class PairedStats:
    """One run's held-out residual without and with an effect, on the same
    samples: per block of ``2 WINDOW`` of their moving averages m and m',
    the sums of ``|m|^2 - |m'|^2`` (the mean square the effect removes), of
    ``m . (m - m')`` (the nominal residual along the effect's own
    prediction) and of ``|m'|^2`` less its noise (what the effect leaves,
    as ``ResidualStats.block_sums``), and how many samples."""

    removed_sums: tuple
    projection_sums: tuple
    left_sums: tuple
    counts: tuple


def pair(nominal_residual, effect_residual, effect_noise) -> PairedStats:
    """PairedStats of one run's two residuals ((N,) or (N, k), NaN
    skipped); ``effect_noise``: the effect residual's
    ``ResidualStats.noise_variance``."""
    averages = [
        _moving_average(
            np.reshape(np.asarray(r, float), (len(r), -1)), WINDOW, True
        )
        for r in (nominal_residual, effect_residual)
    ]
    (m0, _), (m1, n1) = averages
    kept = np.all(np.isfinite(m0) & np.isfinite(m1), axis=1)
    m0, m1 = m0[kept], m1[kept]
    rows = {
        "removed": np.sum(m0**2 - m1**2, axis=1),
        "projection": np.sum(m0 * (m0 - m1), axis=1),
        "left": np.sum(m1**2, axis=1) - effect_noise / n1[kept, 0],
    }
    block = 2 * WINDOW
    edges = range(0, int(kept.sum()), block)
    sums = {
        key: tuple(float(np.sum(row[i : i + block])) for i in edges)
        for key, row in rows.items()
    }
    return PairedStats(
        sums["removed"],
        sums["projection"],
        sums["left"],
        tuple(len(rows["left"][i : i + block]) for i in edges),
    )


def paired_pooled(pairs: list[PairedStats]) -> dict:
    """Over several runs: ``removed``, the mean square an effect removes
    from the held-out residuals (their noise, the same in both, cancels);
    ``left``, the systematic mean square it leaves; and ``z``, how many
    standard errors the nominal residual's mean projection on the effect's
    prediction lies above 0. Held out, an effect fitted to noise predicts
    nothing of the other runs' noise: its projection scatters about 0 (0
    too without two blocks)."""
    counts = np.concatenate([p.counts for p in pairs]).astype(float)
    total = float(np.sum(counts))
    if total == 0 or len(counts) < 2:
        return {"removed": 0.0, "left": 0.0, "z": 0.0}

    def mean(key):
        return float(np.sum(np.concatenate([getattr(p, key) for p in pairs])))

    sums = np.concatenate([p.projection_sums for p in pairs])
    projection = float(np.sum(sums)) / total
    scatter = np.sum((sums - projection * counts) ** 2)
    error = math.sqrt(scatter * len(sums) / (len(sums) - 1)) / total
    return {
        "removed": mean("removed_sums") / total,
        "left": mean("left_sums") / total,
        "z": projection / error if error > 0 else 0.0,
    }


def paired_before(nominal, pairs) -> list[ResidualStats]:
    """The nominal runs' ResidualStats with the systematic mean square an
    effect's pairing measured: what it removed plus what it left, the
    latter raised to 0 where its pooled mean is under it (noise can read
    what an effect leaves below 0)."""
    shift = max(-paired_pooled(pairs)["left"], 0.0)
    return [
        dc.replace(
            before,
            block_sums=tuple(
                removed + kept + shift * count
                for removed, kept, count in zip(
                    p.removed_sums, p.left_sums, p.counts, strict=True
                )
            ),
            block_counts=p.counts,
        )
        for before, p in zip(nominal, pairs, strict=True)
    ]


def paired_after(before, effect, pairs) -> list[ResidualStats] | None:
    """An effect's held-out ResidualStats (``effect``) against the
    ``paired_before`` ones: their blocks less what the effect removes from
    each (its ``pairs``); None where its samples are not the same."""
    after = []
    for stats, own, p in zip(before, effect, pairs, strict=True):
        if p.counts != stats.block_counts:
            return None
        sums = np.subtract(stats.block_sums, p.removed_sums)
        after.append(
            dc.replace(
                own, block_sums=tuple(sums.tolist()), block_counts=p.counts
            )
        )
    return after


def ripple(stats: list[ResidualStats], tolerance: float) -> dict:
    """Systematic structure finer than the window (module docstring):
    ``ratio``, the median over runs of the noise over ``NOISE_BLOCK``
    samples against the one over ``FINE_BLOCK``; ``rms``, what the
    residual's part finer than the window holds beyond the noise over
    ``FINEST_BLOCK`` samples;
    ``counts``, the ratio over ``RIPPLE_RATIO`` and the rms over
    ``tolerance``."""
    ratios = [
        s.noise_variance / s.fine_noise_variance
        for s in stats
        if s.fine_noise_variance > 0 and s.detail_count
    ]
    count = sum(s.detail_count for s in stats)
    if not ratios or count == 0:
        return {"ratio": math.nan, "rms": math.nan, "counts": False}
    detail = sum(s.detail_sum_squares for s in stats) / count
    finest = sum(s.finest_noise_variance * s.detail_count for s in stats)
    rms = math.sqrt(max(detail - finest / count * (1 - 1 / WINDOW), 0.0))
    ratio = float(np.median(ratios))
    return {
        "ratio": ratio,
        "rms": rms,
        "counts": bool(ratio > RIPPLE_RATIO and rms > tolerance),
    }


def judge(pooled_gap: dict, tolerance: float) -> dict:
    """Whether a pooled gap is ``detectable`` (its mean square over
    ``DETECT_Z`` standard errors), ``material`` (over ``tolerance``) and
    so ``significant``; ``reason`` names what a gap that is not
    significant lacks (None when it is)."""
    detectable = bool(
        pooled_gap["mean_square"] > DETECT_Z * pooled_gap["standard_error"]
    )
    material = bool(pooled_gap["gap"] > tolerance)
    reason = None
    if not detectable and not material:
        reason = "not detectable, not material"
    elif not detectable:
        reason = "not detectable"
    elif not material:
        reason = "not material"
    return {
        "detectable": detectable,
        "material": material,
        "significant": detectable and material,
        "reason": reason,
    }


def shrink(before: float, after: float) -> float:
    """Fraction of the gap an effect removes (1: all; < 0: it grew)."""
    if not before > 0:
        return 0.0
    return 1.0 - after / before


def bootstrap_shrink(before, after, *, samples=400, seed=0):
    """95 % interval of the shrink by resampling runs (lists of
    ResidualStats for the same runs before and after)."""
    rng = np.random.default_rng(seed)
    n = len(before)
    values = []
    for _ in range(samples):
        pick = rng.integers(0, n, n)
        b = pooled([before[i] for i in pick])["gap"]
        a = pooled([after[i] for i in pick])["gap"]
        values.append(shrink(b, a))
    low, high = np.percentile(values, [2.5, 97.5])
    return [float(low), float(high)]


def bootstrap_gap(stats, *, samples=400, seed=0):
    """95 % interval of the pooled gap by resampling runs."""
    rng = np.random.default_rng(seed)
    n = len(stats)
    values = [
        pooled([stats[i] for i in rng.integers(0, n, n)])["gap"]
        for _ in range(samples)
    ]
    low, high = np.percentile(values, [2.5, 97.5])
    return [float(low), float(high)]


def spans(run, residual, signal, noise, floor, limit=3) -> list[dict]:
    """Where along ``run`` the smoothed residual exceeds the floor by more
    than its own noise: time span, paper position, peak and mean."""
    r = np.asarray(residual, float)
    vector = r.ndim == 2
    smoothed = _moving_average(r, WINDOW)
    size = np.linalg.norm(smoothed, axis=1) if vector else np.abs(smoothed)
    threshold = floor + 3.0 * noise / math.sqrt(WINDOW)
    above = np.nan_to_num(size, nan=0.0) > threshold
    found = []
    start = None
    for k, flag in enumerate(np.append(above, False)):
        if flag and start is None:
            start = k
        elif not flag and start is not None:
            if k - start >= WINDOW // 2:
                found.append((start, k - 1))
            start = None
    result = []
    for first, last in found:
        part = slice(first, last + 1)
        peak = int(first + np.nanargmax(size[part]))
        value = float(size[peak]) if vector else float(smoothed[peak])
        result.append(
            {
                "run": run.name,
                "signal": signal,
                "t_start": float(run.t[first]),
                "t_end": float(run.t[last]),
                "from_xy": [float(v) for v in run.measured[first, :2]],
                "to_xy": [float(v) for v in run.measured[last, :2]],
                "peak": value,
                "peak_xy": [float(v) for v in run.measured[peak, :2]],
                "peak_over_floor": abs(value) / floor,
                "mean": float(np.nanmean(size[part]))
                if vector
                else float(np.nanmean(smoothed[part])),
            }
        )
    result.sort(
        key=lambda s: -s["peak_over_floor"] * (s["t_end"] - s["t_start"])
    )
    return result[:limit]


def _moving_average(r, window, counts=False):
    """Centred moving average over ``window`` samples, NaN-aware: NaN where
    fewer than half the window's samples are valid. With ``counts``, also
    the valid samples each average took."""
    values = np.where(np.isfinite(r), r, 0.0)
    weights = np.isfinite(r).astype(float)
    kernel = np.ones(window)

    def smooth(column):
        return np.convolve(column, kernel, mode="same")

    if r.ndim == 1:
        total, n = smooth(values), smooth(weights)
    else:
        total = np.column_stack([smooth(c) for c in values.T])
        n = np.column_stack([smooth(c) for c in weights.T])
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n >= window / 2, total / np.maximum(n, 1), np.nan)
    return (mean, n) if counts else mean
