"""How big a gap is, against what noise, and where along the stroke.

A residual (measured - predicted) is noise plus a systematic part. The
noise variance is estimated from the data: half the variance of successive
differences (robustly, by their median absolute deviation), which a smooth
systematic gap barely touches. The *gap* of a signal is the systematic RMS
at the scale where the diagnosis says where a gap lies: the RMS of the
residual's moving average over ``WINDOW`` samples (0.2 s at the paper's
8 ms), less the noise that average keeps (its variance over the samples
averaged), ``sqrt(max(mean(m^2 - noise^2 / n), 0))``. Averaging first keeps
the noise's own scatter out of the gap: on the raw residual, a 30 mN
sensor's sampling scatter alone reads as a "gap" of up to 9 mN on eight runs;
on the averaged one, 1-2 mN. A gap is significant when it exceeds the
signal's floor: the smallest systematic error a lab can resolve and act on
(``FLOOR``), which is an instrument property, not a tuning knob:

- pose: 30 um, a UR5e's rated pose repeatability (ISO 9283, +-0.03 mm);
- force: 0.02 N, the resolution of a wrist force/torque sensor under
  averaging;
- width: a twentieth of the camera's pixel on the paper (from the runs'
  ``camera.yaml`` and image size; 3.9 um for the simulated 4K camera):
  three to five times the sub-pixel method's own error on clean
  photographs (0.010-0.017 px, ``scripts/bench_measure.py``), so a camera
  in good order stays under it. Strokes a few pixels wide are measured
  less well (the blur's widening must be undone): 0.14 px on the 2.5 px
  fine line of ``bench_measure``. So the floor rises to
  ``FINE_LINE_FLOOR_PIXELS`` for strokes that narrow, linearly from
  ``WIDE_STROKE_PIXELS``.
"""

import dataclasses as dc
import math

import numpy as np

#: The smallest systematic gap worth reporting, per signal (SI); the
#: width's is ``WIDTH_FLOOR_PIXELS`` of the camera's pixel.
FLOOR = {"pose": 30e-6, "force": 0.02}
WIDTH_FLOOR_PIXELS = 0.05
#: Strokes at least this wide (px) take ``WIDTH_FLOOR_PIXELS``; strokes
#: ``FINE_LINE_PIXELS`` wide or narrower take ``FINE_LINE_FLOOR_PIXELS``.
WIDE_STROKE_PIXELS = 4.0
FINE_LINE_PIXELS = 2.5
FINE_LINE_FLOOR_PIXELS = 0.15


def width_floor_pixels(width_pixels):
    """The width floor (px) for strokes ``width_pixels`` wide."""
    return np.interp(
        width_pixels,
        [FINE_LINE_PIXELS, WIDE_STROKE_PIXELS],
        [FINE_LINE_FLOOR_PIXELS, WIDTH_FLOOR_PIXELS],
    )


def floors(runs) -> dict:
    """FLOOR with the width's for these runs' cameras and strokes: the
    median over runs of the floor at the run's median width."""
    per_run = []
    for run in runs:
        widths = run.width[np.isfinite(run.width)]
        pixels = np.median(widths) / run.pixel_size if len(widths) else 0.0
        per_run.append(float(width_floor_pixels(pixels)) * run.pixel_size)
    return {**FLOOR, "width": float(np.median(per_run))}


#: Samples in the moving average that finds where a gap lies (0.2 s at
#: the paper's 8 ms).
WINDOW = 25


@dc.dataclass
class ResidualStats:
    """One run's residual, summarised for pooling and resampling.

    Attributes:
      sum_squares: sum over samples of |r|^2.
      count: samples with a residual.
      noise_variance: per-sample noise variance (summed over components).
      smoothed_sum_squares: sum over samples of |m|^2, m the residual's
        moving average over ``WINDOW`` samples.
      smoothed_noise_share: sum over those samples of 1/n, n the samples
        each average took: the noise variance the averages keep, per unit
        of ``noise_variance``.
      smoothed_count: samples with a moving average.
    """

    sum_squares: float
    count: int
    noise_variance: float
    smoothed_sum_squares: float = 0.0
    smoothed_noise_share: float = 0.0
    smoothed_count: int = 0


def summarise(residual) -> ResidualStats:
    """ResidualStats of one run's residual, (N,) or (N, k), NaN skipped."""
    r = np.asarray(residual, float)
    if r.ndim == 1:
        r = r[:, None]
    valid = np.all(np.isfinite(r), axis=1)
    noise = 0.0
    for column in r[valid].T:
        if len(column) > 3:
            steps = np.diff(column)
            mad = np.median(np.abs(steps - np.median(steps)))
            noise += (1.4826 * mad) ** 2 / 2.0
    masked = np.where(valid[:, None], r, np.nan)
    smoothed, averaged = _moving_average(masked, WINDOW, counts=True)
    kept = np.all(np.isfinite(smoothed), axis=1)
    return ResidualStats(
        float(np.sum(r[valid] ** 2)),
        int(valid.sum()),
        float(noise),
        float(np.sum(smoothed[kept] ** 2)),
        float(np.sum(1.0 / averaged[kept, 0])),
        int(kept.sum()),
    )


def pooled(stats: list[ResidualStats]) -> dict:
    """RMS, noise and gap (systematic RMS) over several runs' residuals.

    The gap is from the moving averages; runs too short to average (under
    half a ``WINDOW`` of samples) count by their raw residual instead.
    """
    count = sum(s.count for s in stats)
    if count == 0:
        return {"rms": math.nan, "noise": math.nan, "gap": math.nan}
    mean_square = sum(s.sum_squares for s in stats) / count
    noise = sum(s.noise_variance * s.count for s in stats) / count
    systematic = count_systematic = 0.0
    for s in stats:
        if s.smoothed_count > 0:
            systematic += (
                s.smoothed_sum_squares
                - s.noise_variance * s.smoothed_noise_share
            )
            count_systematic += s.smoothed_count
        else:
            systematic += s.sum_squares - s.noise_variance * s.count
            count_systematic += s.count
    return {
        "rms": math.sqrt(mean_square),
        "noise": math.sqrt(noise),
        "gap": math.sqrt(max(systematic / count_systematic, 0.0)),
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
