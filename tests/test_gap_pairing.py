"""A gap under a noisy sensor, detected by an effect's held-out prediction
(``gap.pair``): noise alone never is, a slow gap the window cannot see is,
and a diagnosis names the effect that made it."""

import math

import numpy as np
import pytest

from drawing_drake.diagnosis import catalog, gap
from drawing_drake.diagnosis.advice import advice
from drawing_drake.diagnosis.crossval import fold_indices
from drawing_drake.diagnosis.diagnose import _diagnose_stage
from tests.test_diagnosis import _ar1, _runs_with

#: A UR5e wrist sensor's scatter per logged sample (N).
NOISE = 0.9
SAMPLES = 500


def _slow(rng, amplitude):
    """A smooth part of RMS ``amplitude`` over one run, of random phase."""
    t = np.arange(SAMPLES) * 0.008
    phase = rng.uniform(0, 2 * math.pi)
    return amplitude * math.sqrt(2.0) * np.sin(2 * math.pi * t / 2.3 + phase)


def _pooled_pairs(rng, systematic, prediction_error, noise):
    """Six runs: the nominal residual ``systematic`` plus noise, and an
    effect that predicts it but for ``prediction_error`` (RMS, N)."""
    pairs, stats = [], []
    for _ in range(6):
        g = _slow(rng, systematic)
        r = g + noise(rng)
        p = g + _slow(rng, prediction_error)
        after = r - p
        after_stats = gap.summarise(after)
        pairs.append(gap.pair(r, after, after_stats.noise_variance))
        stats.append(gap.summarise(r))
    return gap.paired_pooled(pairs), gap.pooled(stats)


@pytest.mark.parametrize("rho", [0.0, 0.5])
def test_an_effect_fitted_to_noise_predicts_nothing_held_out(rho):
    # The effect's prediction, fitted on other runs, is independent of
    # this run's noise: over 100 sets of white or correlated noise its
    # projection passes 3 standard errors at most twice, and it removes
    # nothing on average.
    rng = np.random.default_rng(int(10 * rho))

    def noise(rng):
        return _ar1(rng, SAMPLES, rho, NOISE)

    found = [_pooled_pairs(rng, 0.0, 0.1, noise)[0] for _ in range(100)]
    assert sum(f["z"] > gap.DETECT_Z for f in found) <= 2
    assert np.mean([f["removed"] for f in found]) < 0


def test_a_slow_gap_the_window_cannot_see_is_found_by_its_prediction():
    # 0.12 N RMS under 0.9 N of white noise: the window's blocks detect it
    # in under a third of 30 sets, the effect that predicts it (to 0.04 N)
    # in nearly all, and what it removes is the gap's mean square less
    # the prediction's own error's.
    rng = np.random.default_rng(4)

    def noise(rng):
        return NOISE * rng.standard_normal(SAMPLES)

    results = [_pooled_pairs(rng, 0.12, 0.04, noise) for _ in range(30)]
    window = sum(gap.judge(w, 1e-9)["detectable"] for _, w in results)
    paired = sum(p["z"] > gap.DETECT_Z for p, _ in results)
    assert window <= 10
    assert paired >= 27
    removed = np.mean([p["removed"] for p, _ in results])
    assert removed == pytest.approx(0.12**2 - 0.04**2, rel=0.2)


def _force_runs(slope, seed):
    """Six synthetic lines under a UR5e-like sensor on a paper tilted by
    ``slope`` (dz/dx; dz/dy is -2/3 of it)."""
    surface = catalog.surface_of(slope, -2 * slope / 3, 0.0) if slope else None
    return _runs_with(surface=surface, seed=seed, force_noise=NOISE)


def _force_stage(runs):
    data = (runs, [None] * len(runs), fold_indices(len(runs), 1))
    candidates = ["surface_height", "force_nonlinearity"]
    return _diagnose_stage("force", "force", "N", candidates, data, 0.04)


def test_a_tilt_under_a_noisy_sensor_is_detected_by_the_surface_map():
    stage = _force_stage(_force_runs(0.003, seed=0))
    assert stage["nominal"].white  # the sensor's noise is white
    assert stage["detected_by"] == "surface_height"
    assert stage["detected_z"] > gap.DETECT_Z
    assert stage["significant"]
    assert stage["ranking"][0]["name"] == "surface_height"
    assert stage["status"] == "explained"
    assert stage["chosen"] == ["surface_height"]
    # The gap is what the effect removed and what it left, on the samples
    # both were measured on.
    before, after = stage["before"], stage["final"].pooled()
    assert before["gap"] > after["gap"]
    assert before["gap"] == pytest.approx(0.11, abs=0.04)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_flat_paper_under_a_noisy_sensor_stays_within_noise(seed):
    stage = _force_stage(_force_runs(0.0, seed))
    assert stage["status"] == "within_noise"
    assert stage["detected_by"] is None


def test_the_advice_says_how_a_gap_under_noise_was_detected():
    tilt = {
        "slope": [0.003, -0.002],
        "origin": [0.1, 0.075],
        "curvature": 0.0,
        "bumps": [],
    }
    report = {
        "verdict": {
            "status": "explained",
            "per_signal": {
                "force": {
                    "stage": "force",
                    "status": "explained",
                    "reason": None,
                    "effects": ["surface_height"],
                    "heldout_gap_before": 0.12,
                    "heldout_gap_after": 0.0,
                    "after_reason": "not detectable, not material",
                    "shrink": 1.0,
                    "shrink_interval": [0.6, 1.0],
                }
            },
        },
        "gap": {
            "force": {
                "tolerance": 0.05,
                "detected_by": "surface_height",
                "detected_z": 4.17,
            }
        },
        "effects": [
            {
                "name": "surface_height",
                "signal": "force",
                "chosen": True,
                "params": tilt,
                "shrink": 1.0,
            }
        ],
        "arm": None,
    }
    text = advice(report)
    assert "sensor's noise hides the gap" in text
    assert "surface_height's prediction by 4.2 standard errors" in text
    report["gap"]["force"]["detected_z"] = None
    assert "varies too much from stroke to stroke" in advice(report)
    # The interval [0.6, 1.0] measures the shrink; the 20-run tilt set's
    # does not.
    assert "cannot tell how much of the gap" not in text
    force = report["verdict"]["per_signal"]["force"]
    force.update(
        heldout_gap_before=0.146,
        heldout_gap_after=0.122,
        after_reason="not detectable",
        shrink=0.17,
        shrink_interval=[-0.03, 1.0],
    )
    text = advice(report)
    assert "shrinks the held-out gap by 17%" in text
    assert "cannot tell how much of the gap it is (95 % interval -3%" in text


def unexplained_force_report(gap_before, force_gap, candidate):
    """A report whose force gap of ``gap_before`` (N) no effect explains:
    ``force_gap`` is its ``gap.force``, ``candidate`` (name, held-out
    shrink, gap after) the best effect tried."""
    name, shrink, after = candidate
    return {
        "verdict": {
            "status": "unexplained",
            "per_signal": {
                "force": {
                    "stage": "force",
                    "status": "unexplained",
                    "reason": None,
                    "effects": [],
                    "heldout_gap_before": gap_before,
                    "heldout_gap_after": gap_before,
                    "shrink": 0.0,
                    "shrink_interval": [0.0, 0.0],
                }
            },
        },
        "gap": {"force": force_gap},
        "effects": [
            {
                "name": name,
                "signal": "force",
                "chosen": False,
                "shrink": shrink,
                "heldout_gap_after": after,
            }
        ],
        "arm": None,
    }


def test_the_advice_on_a_detected_gap_whose_rest_is_noise():
    report = unexplained_force_report(
        0.17,
        {
            "tolerance": 0.05,
            "floor": 0.18,
            "detected_by": "surface_height",
            "detected_z": 4.6,
        },
        ("surface_height", 0.32, 0.115),
    )
    text = advice(report)
    assert "surface_height, shrinks it by only 32%" in text
    assert "cannot tell whether it is all of the gap" in text
    assert "outside the catalogue" not in text
    # What it leaves is over the floor: look outside the catalogue.
    report["effects"][0]["heldout_gap_after"] = 0.2
    text = advice(report)
    assert "outside the catalogue" in text
    assert "cannot tell whether" not in text
