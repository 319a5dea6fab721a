"""The noise a gap is measured against: from successive samples when the
runs' noise is white (``gap.noise_is_white``), which scatters far less
than the block estimate, and over blocks when it is correlated."""

import math

import numpy as np

from drawing_drake.diagnosis import gap
from tests.test_diagnosis import _ar1
from tests.test_gap_pairing import NOISE, SAMPLES, _slow


def _runs(rng, noise, systematic=0.0, count=6):
    return [
        gap.summarise(_slow(rng, systematic) + noise(rng)) for _ in range(count)
    ]


def _white(rng):
    return NOISE * rng.standard_normal(SAMPLES)


def _camera(rng):
    # Neighbouring cross-sections that share pixels: 7 samples averaged.
    raw = NOISE * math.sqrt(7) * rng.standard_normal(SAMPLES + 6)
    return np.convolve(raw, np.ones(7) / 7, mode="valid")


def _filtered(rng):
    return _ar1(rng, SAMPLES, 0.3, NOISE)


def test_white_noise_under_a_slow_gap_is_told_from_correlated_noise():
    rng = np.random.default_rng(1)
    white = [gap.noise_is_white(_runs(rng, _white, 0.1)) for _ in range(40)]
    assert sum(white) >= 38
    for noise in (_camera, _filtered):
        assert not any(gap.noise_is_white(_runs(rng, noise)) for _ in range(20))


def test_a_ripple_finer_than_the_window_is_not_white_noise():
    rng = np.random.default_rng(2)
    t = np.arange(SAMPLES)

    def rippled(rng):
        return _white(rng) + 0.4 * np.sin(2 * math.pi * t / 8)

    assert not gap.noise_is_white(_runs(rng, rippled))


def test_the_white_estimate_scatters_a_fraction_of_the_block_one():
    # Per run of 500 samples, over blocks of 16 the estimate scatters by
    # about 55 %; from successive samples by about 12 %. Both are unbiased.
    rng = np.random.default_rng(3)
    stats = [s for _ in range(40) for s in _runs(rng, _white, 0.1)]
    block = np.array([s.noise_variance for s in stats]) / NOISE**2
    white = np.array([s.white_noise_variance for s in stats]) / NOISE**2
    assert 0.3 < np.std(block) and np.std(white) < 0.15
    assert abs(np.mean(white) - 1) < 0.03
    assert abs(np.median(block) - 1) < 0.1


def test_a_gap_under_white_noise_is_measured_closer_to_its_size():
    # 0.08 N RMS under 0.9 N: the pooled gap's mean square with the white
    # estimate scatters by 0.0045 N^2 against the block one's 0.0075 (what
    # is left is the noise's own, in the window's averages), about the
    # true 0.0064 N^2 (the block estimate, which the gap's own slope
    # enters, reads it low); noise alone still passes 3 standard errors at most
    # twice in 100 sets.
    rng = np.random.default_rng(4)
    block, white = [], []
    for _ in range(60):
        stats = _runs(rng, _white, 0.08)
        block.append(gap.pooled(stats)["mean_square"])
        white.append(gap.pooled(gap.with_white_noise(stats))["mean_square"])
    assert np.std(white) < 0.7 * np.std(block)
    error = abs(np.mean(white) - 0.08**2)
    assert error < 0.002 and error < abs(np.mean(block) - 0.08**2)
    alarms = 0
    for _ in range(100):
        pooled = gap.pooled(gap.with_white_noise(_runs(rng, _white)))
        alarms += gap.judge(pooled, 1e-9)["detectable"]
    assert alarms <= 2
