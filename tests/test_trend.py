"""A force that falls along every stroke (no catalogued effect's shape) is
detected by its trend and called unexplained; noise and drift alone are
not."""

import numpy as np
import pytest

from drawing_drake.diagnosis import catalog, gap, trend
from drawing_drake.diagnosis.advice import advice
from drawing_drake.diagnosis.crossval import (
    cross_validate,
    cross_validate_all,
    fold_indices,
)
from tests.test_diagnosis import _runs_with
from tests.test_gap_pairing import (
    NOISE,
    _force_stage,
    unexplained_force_report,
)

#: A UR5e's drift (N/sqrt(s)) and the logs' sample period (s).
DRIFT = 0.05
DT = 0.008


def _drawn(run) -> np.ndarray:
    xy = run.measured[:, :2]
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]


def _runs(slope, seed):
    """Six synthetic lines under a UR5e-like sensor (white noise and a
    drift of its own per run) whose force changes by ``slope`` (N/m)
    along the distance drawn, as a tip's receding face makes it."""
    rng = np.random.default_rng(seed)
    runs = _runs_with(seed=seed, force_noise=NOISE)
    for run in runs:
        walk = DRIFT * np.sqrt(DT) * rng.standard_normal(len(run.force))
        run.force = run.force + slope * _drawn(run) + np.cumsum(walk)
    return runs


def test_a_force_falling_along_the_strokes_is_detected_and_unexplained():
    stage = _force_stage(_runs(-6.0, seed=0))
    assert stage["detected_by"] == trend.NAME
    assert stage["detected_z"] > gap.DETECT_Z
    assert stage["trend_slope"] == pytest.approx(-6.0, abs=2.0)
    assert stage["significant"]
    assert stage["status"] == "unexplained"
    assert stage["chosen"] == []


def test_noise_and_drift_alone_show_no_trend():
    # The slope's z over effect-free sets scatters as a unit normal's
    # would: its standard error holds the drift's wander.
    z = []
    for seed in range(40):
        runs = _runs(0.0, seed)
        folds = fold_indices(len(runs), 1)
        nominal = cross_validate(
            "force", [], runs, [None] * len(runs), folds, white=True
        )
        z.append(trend.fit_trend(runs, nominal, folds).z)
    assert 0.6 < np.std(z) < 1.4
    assert sum(abs(v) > gap.DETECT_Z for v in z) <= 1


def test_the_distance_drawn_is_centred_over_the_samples_measured():
    run = _runs_with(seed=0)[0]
    residual = np.ones(len(run.force))
    residual[:10] = np.nan
    s = trend.distance_drawn(run, residual)
    assert np.isnan(s[:10]).all()
    assert np.nanmean(s) == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(s[10:]) >= 0)


def test_the_advice_on_a_trend_names_no_effect_and_says_where_to_look():
    report = unexplained_force_report(
        0.15,
        {
            "tolerance": 0.06,
            "floor": 0.22,
            "detected_by": trend.NAME,
            "detected_z": 4.4,
            "trend_slope": -6.1,
        },
        ("force_nonlinearity", -0.001, 0.15),
    )
    text = advice(report)
    assert "not explained by any catalogued effect" in text
    assert "force_nonlinearity, does not shrink it" in text
    assert "falls along every stroke by 0.61 N per 100 mm drawn" in text
    assert "(4.4 standard errors)" in text


@pytest.mark.slow
def test_the_effects_fits_are_the_same_on_two_processes():
    runs = _runs_with(surface=catalog.surface_of(0.002, 0.001, 0.0), seed=1)
    data = (runs, [None] * len(runs), fold_indices(len(runs), 3))
    effects = [[], ["surface_height"]]
    alone = cross_validate_all("force", effects, data, False, {})
    shared = cross_validate_all("force", effects, data, False, {"jobs": 2})
    for one, other in zip(alone, shared, strict=True):
        assert one.effects == other.effects
        assert one.full.values == other.full.values
        for a, b in zip(one.residuals, other.residuals, strict=True):
            np.testing.assert_array_equal(a, b)
