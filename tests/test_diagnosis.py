"""The diagnosis: fits recover what made the data, the noise floor, the
verdicts on station runs with withheld effects, and malformed input."""

import json
import math
import shutil

import numpy as np
import pytest

from drawing_drake import world
from drawing_drake.cli import main
from drawing_drake.config import ToolConfig
from drawing_drake.diagnosis import catalog, fitting, gap, sections
from drawing_drake.diagnosis.diagnose import (
    _diagnose_stage,
    check_effect_names,
    diagnose,
    explains,
    fold_indices,
)
from drawing_drake.diagnosis.runs import DiagnosisRun, load_runs
from drawing_drake.errors import InputError
from drawing_drake.experiments.withheld import make_run_set
from drawing_drake.planning.motion import plan_headings
from drawing_drake.planning.plan import plan_from_states
from tests.helpers import DT, IDEAL_SENSOR, PINHOLE_CAMERA

# --- Synthetic runs: each effect's fit against the values that made it ----


def _synthetic_run(k, *, gamma, force=2.0, speed=0.025):
    """A line across the sheet pressing at about ``force`` (N)."""
    count = 400
    t = np.arange(count) * DT
    heading = 0.4 + 1.3 * k
    x = 0.05 + 0.02 * k % 0.08 + speed * t * math.cos(heading)
    y = 0.03 + 0.015 * k + speed * t * math.sin(heading)
    depth = force / 2000.0 * (1 + 0.3 * np.sin(2 * math.pi * t / 1.7 + k))
    z = -depth
    zero = np.zeros(count)
    plan = plan_from_states(t, x, y, z, zero + 0.3 * k, zero, zero, zero)
    lean = plan_headings(plan, gamma)
    xy = np.column_stack([x, y])
    return DiagnosisRun(
        name=f"run_{k}",
        path=None,
        source="external",
        tool=ToolConfig(gamma=gamma),
        plan=plan,
        t=t,
        commanded=np.column_stack([x, y, z]),
        measured=np.column_stack([x, y, z]),
        psi=zero + 0.3 * k,
        heading=lean,
        force=zero,
        width=zero,
        sections=sections.build(t, xy, lean, t, xy, reach=3e-3),
        pixel_size=7.9e-5,
    )


def _runs_with(
    force_law=None, surface=None, width_kwargs=None, seed=0, force_noise=0.03
):
    """Six synthetic runs (``_synthetic_run``) pressed with ``force_law`` on
    ``surface``, their force under ``force_noise`` (N) of white noise."""
    rng = np.random.default_rng(seed)
    runs = []
    for k in range(6):
        run = _synthetic_run(k, gamma=math.radians(50 if k % 3 else 0))
        x, y, z = run.measured.T
        penetration = world.surface_height(x, y, surface) - z
        run.force = world.normal_force(
            penetration, -2000.0, 0.0, force_law
        ) + force_noise * rng.standard_normal(len(z))
        run.width = catalog.predict_width(
            run, 1.0e-3, **(width_kwargs or {})
        ) + 2e-6 * rng.standard_normal(len(z))
        runs.append(run)
    return runs


def test_surface_height_fit_recovers_the_tilt_and_warp():
    surface = catalog.surface_of(0.003, -0.002, 0.05)
    runs = _runs_with(surface=surface)
    fit = fitting.fit_stage("force", ["surface_height"], runs)
    params = fit.effect_params(catalog.BY_NAME["surface_height"])
    assert params["slope"] == pytest.approx([0.003, -0.002], abs=1e-4)
    assert params["curvature"] == pytest.approx(0.05, abs=0.02)
    assert fit.values["theta"] == pytest.approx(-2000.0, rel=0.02)
    assert params["bumps"] == []


def test_surface_height_fit_finds_a_bump():
    surface = catalog.surface_of(
        bump_height=0.25e-3, bump_x=0.08, bump_y=0.06, bump_radius=0.012
    )
    runs = _runs_with(surface=surface)
    fit = fitting.fit_stage("force", ["surface_height"], runs)
    params = fit.effect_params(catalog.BY_NAME["surface_height"])
    (bump,) = params["bumps"]
    assert bump["center"] == pytest.approx([0.08, 0.06], abs=2e-3)
    assert bump["radius"] == pytest.approx(0.012, abs=2e-3)
    assert bump["height"] == pytest.approx(0.25e-3, abs=0.03e-3)


@pytest.mark.parametrize(
    "law, key, value, tolerance",
    [
        (world.Stiffening(exponent=1.4), "exponent", 1.4, 0.05),
        (world.Saturating(max_force=2.5), "max_force", 2.5, 0.1),
    ],
)
def test_force_nonlinearity_fit_recovers_its_law(law, key, value, tolerance):
    runs = _runs_with(force_law=law)
    fit = fitting.fit_stage("force", ["force_nonlinearity"], runs)
    params = fit.effect_params(catalog.BY_NAME["force_nonlinearity"])
    assert params["law"] == type(law).__name__.lower()
    assert params[key] == pytest.approx(value, abs=tolerance)


@pytest.mark.parametrize(
    "name, kwargs, tolerance",
    [
        ("tip_offset", {"offset": 0.1e-3}, {"offset": 3e-6}),
        (
            "camera_bias",
            {"width_bias": 30e-6},
            {"width_bias": 2e-6, "width_scale": 2e-3},
        ),
        # Blur and a threshold change narrow lines more than wide ones.
        (
            "camera_bias",
            {"width_bias": -40e-6, "width_scale": 0.05},
            {"width_bias": 3e-6, "width_scale": 3e-3},
        ),
        ("graphite_spread", {"per_newton": 30e-6}, {"per_newton": 3e-6}),
        ("wear_law", {"force_exponent": 1.5}, {"force_exponent": 0.1}),
    ],
)
def test_width_effect_fits_recover_their_parameters(name, kwargs, tolerance):
    runs = _runs_with(width_kwargs=kwargs)
    fit = fitting.fit_stage("width", [name], runs)
    params = fit.effect_params(catalog.BY_NAME[name])
    for key, allowed in tolerance.items():
        assert params[key] == pytest.approx(kwargs.get(key, 0.0), abs=allowed)
    assert fit.values["K_d"] == pytest.approx(1.0e-3, rel=0.1)


def _runs_at_speeds(width_kwargs, noise=2e-6, seed=0):
    """Six lines at 10-40 mm/s, each pressing 2 N; widths by
    ``predict_width`` with ``width_kwargs``."""
    rng = np.random.default_rng(seed)
    runs = []
    for k, speed in enumerate((0.010, 0.016, 0.022, 0.028, 0.034, 0.040)):
        run = _synthetic_run(k, gamma=math.radians(50), speed=speed)
        run.force = catalog.predict_force(run, -2000.0, 0.0)
        run.width = catalog.predict_width(
            run, 1.0e-3, **width_kwargs
        ) + noise * rng.standard_normal(len(run.t))
        runs.append(run)
    return runs


def test_the_wear_law_is_a_power_of_the_speed_or_of_the_force():
    runs = _runs_at_speeds({"speed_exponent": 1.0})
    fit = fitting.fit_stage("width", ["wear_law"], runs)
    params = fit.effect_params(catalog.BY_NAME["wear_law"])
    assert params["law"] == "speed_power"
    assert params["speed_exponent"] == pytest.approx(1.0, abs=0.05)
    assert params["force_exponent"] == 1.0
    fit = fitting.fit_stage(
        "width", ["wear_law"], _runs_with(width_kwargs={"force_exponent": 1.5})
    )
    params = fit.effect_params(catalog.BY_NAME["wear_law"])
    assert params["law"] == "force_power"
    assert params["force_exponent"] == pytest.approx(1.5, abs=0.1)
    assert params["speed_exponent"] == 0.0


@pytest.mark.slow
def test_a_gap_that_varies_from_run_to_run_is_detected_by_its_effect():
    # Wear in the fourth power of the speed: the fastest line's tip wears
    # hundreds of times the slowest's, so the gap's blocks scatter too
    # widely for the block test, while the wear law explains it held out.
    runs = _runs_at_speeds({"speed_exponent": 4.0})
    data = (runs, [None] * len(runs), fold_indices(len(runs), 1))
    stage = _diagnose_stage("width", "width", "m", ["wear_law"], data, 7e-6)
    assert stage["before"]["gap"] > 7e-6
    assert not stage["judged"]["detectable"]
    assert stage["detected_by"] == "wear_law"
    assert stage["status"] == "explained"
    assert stage["chosen"] == ["wear_law"]
    # Noise alone is never detected so.
    quiet = _runs_at_speeds({}, noise=9e-6)
    data = (quiet, [None] * len(quiet), fold_indices(len(quiet), 1))
    stage = _diagnose_stage("width", "width", "m", ["wear_law"], data, 1e-6)
    assert stage["detected_by"] is None
    assert stage["status"] == "within_noise"


@pytest.mark.parametrize(
    "latency, lag, compliance, scale",
    [
        (0.010, 0.004, 3e-5, 1.0),  # a slower, softer arm than the nominal
        (-0.002, -0.003, -8e-6, 1.0),  # a faster, stiffer one
        (0.002, 0.004, 1e-6, 0.0),  # a Cartesian arm: none of its deviation
    ],
)
def test_tracking_lag_fit_recovers_the_arm_both_ways(
    latency, lag, compliance, scale
):
    runs = _runs_with()
    replays = []
    for run in runs:
        # The nominal arm: 2 ms late and 40 um/N soft along z.
        replay = catalog.predict_pose(run, run.commanded, latency=0.002)
        replay[:, 2] += 40e-6 * run.force
        replays.append(replay)
        run.measured = catalog.predict_pose(
            run,
            replay,
            latency=latency,
            lag=lag,
            compliance=compliance,
            deviation_scale=scale,
        )
    fit = fitting.fit_stage("tracking", ["tracking_lag"], runs, replays)
    params = fit.effect_params(catalog.BY_NAME["tracking_lag"])
    # Latency and lag both delay a smooth path; their sum is what it sees.
    assert params["latency"] + params["lag"] == pytest.approx(
        latency + lag, abs=5e-4
    )
    assert params["compliance"] == pytest.approx(compliance, rel=0.1)
    assert params["deviation_scale"] == pytest.approx(scale, abs=0.05)


def test_the_report_names_the_arms_figures_and_the_labs():
    from drawing_drake import servo
    from drawing_drake.diagnosis.advice import effect_sentence
    from drawing_drake.diagnosis.arm import arm_figures
    from drawing_drake.diagnosis.replay import nominal_scenario
    from drawing_drake.diagnosis.report import _arm_rows
    from drawing_drake.diagnosis.verdict import lab_tracking_lag

    runs = _runs_with()
    scenarios = [nominal_scenario(run, -2000.0, 0.0, 1e-3) for run in runs]
    fitted = {
        "latency": 0.010,
        "lag": 0.02,
        "compliance": 2e-5,
        "deviation_scale": 1.0,
    }
    arm = arm_figures(scenarios, fitted)
    # The modelled arm is the default driver, servoJ's figures (the tip
    # stiffness is the runs' median: the same at every pencil angle here).
    stiffness = [
        servo.tip_stiffness(servo.servo_gains(s)[0], s) for s in scenarios
    ]
    assert arm["modelled"] == {
        "latency": 0.004,
        "bandwidth": 1.5915494,
        "tip_stiffness": pytest.approx(np.median(stiffness)),
    }
    assert arm["modelled"]["tip_stiffness"] == pytest.approx(5.0e4)
    # servoJ's, from the preset: 4 ms, the 0.1 s lookahead's 1.59 Hz,
    # 50 kN/m.
    assert arm["servoj"]["latency"] == pytest.approx(0.004)
    assert 1 / (2 * math.pi * arm["servoj"]["bandwidth"]) == pytest.approx(
        0.1, rel=1e-6
    )
    assert arm["servoj"]["tip_stiffness"] == pytest.approx(5.0e4)
    # The lab's: tracking_lag is fitted against the modelled arm: 10 ms
    # later, its low-pass 20 ms slower (0.12 s: 1.33 Hz), 20 um/N softer
    # (1 / (1/50 kN/m + 20 um/N) = 25 kN/m).
    assert arm["lab"]["latency"] == pytest.approx(0.014)
    assert arm["lab"]["bandwidth"] == pytest.approx(1 / (2 * math.pi * 0.12))
    assert arm["lab"]["tip_stiffness"] == pytest.approx(2.5e4)
    sentence = effect_sentence({"name": "tracking_lag", "params": fitted}, arm)
    assert "10.0 ms later in latency" in sentence
    assert "20.0 um/N more" in sentence
    assert "The lab's arm: 14 ms latency, 1.3 Hz, 25 kN/m" in sentence
    assert "servoJ at lookahead 0.1 s, gain 300: 4 ms latency" in sentence
    assert "50 kN/m" in sentence
    # Within noise, the lab's arm is the modelled one; an unexplained
    # tracking gap leaves it unknown.
    assert lab_tracking_lag(
        {
            "significant": False,
            "status": "within_noise",
            "chosen": [],
            "judged": {"detectable": False},
        }
    ) == {
        "latency": 0.0,
        "lag": 0.0,
        "compliance": 0.0,
        "deviation_scale": 1.0,
    }
    assert (
        lab_tracking_lag(
            {"significant": True, "status": "unexplained", "chosen": []}
        )
        is None
    )
    assert lab_tracking_lag({"status": "not_judged"}) is None
    # A faster, stiffer arm: 2 ms sooner, a low-pass 0.15 s faster (none
    # left), stiffer by 10 um/N of compliance (1 / (20 - 10 um/N)).
    faster = arm_figures(
        scenarios, {"latency": -0.002, "lag": -0.15, "compliance": -1e-5}
    )["lab"]
    assert faster["latency"] == pytest.approx(0.002)
    assert faster["bandwidth"] is None
    assert faster["tip_stiffness"] == pytest.approx(1e5)
    # A Cartesian arm (none of the modelled deviation): its own 6 ms and
    # 150 kN/m.
    cartesian = arm_figures(
        scenarios,
        {
            "latency": 0.002,
            "lag": 0.004,
            "compliance": 1 / 1.5e5,
            "deviation_scale": 0.0,
        },
    )["lab"]
    assert cartesian["latency"] == pytest.approx(0.002)
    assert cartesian["bandwidth"] == pytest.approx(1 / (2 * math.pi * 0.004))
    assert cartesian["tip_stiffness"] == pytest.approx(1.5e5)
    unknown = arm_figures(scenarios, None)
    assert unknown["lab"] is None
    assert "unknown" in _arm_rows(unknown)
    assert "1.59" in _arm_rows(unknown)


def test_noise_and_gap_of_white_noise_and_of_an_offset():
    rng = np.random.default_rng(1)
    noise = 0.03 * rng.standard_normal(5000)
    white = gap.pooled([gap.summarise(noise)])
    assert white["noise"] == pytest.approx(0.03, rel=0.15)
    assert white["gap"] < 0.005
    assert not gap.judge(white, tolerance=1e-9)["detectable"]
    shifted = gap.pooled([gap.summarise(noise + 0.05)])
    assert shifted["gap"] == pytest.approx(0.05, rel=0.05)
    assert shifted["noise"] == pytest.approx(0.03, rel=0.15)
    assert gap.judge(shifted, tolerance=0.01) == {
        "detectable": True,
        "material": True,
        "significant": True,
        "reason": None,
    }
    assert gap.judge(shifted, tolerance=0.06)["reason"] == "not material"


def _ar1(rng, count, rho, sd):
    """Noise correlated from sample to sample: an AR(1) process."""
    e = rng.standard_normal(count + 200)
    x = np.empty_like(e)
    x[0] = e[0]
    for i in range(1, len(e)):
        x[i] = rho * x[i - 1] + math.sqrt(1 - rho**2) * e[i]
    return sd * x[200:]


def _averaged_profiles(rng, count, length, sd):
    """Noise averaged over ``length`` neighbouring samples, as a camera
    that averages several profiles per width leaves it."""
    e = rng.standard_normal(count + length)
    kernel = np.ones(length) / math.sqrt(length)
    return sd * np.convolve(e, kernel, mode="valid")[:count]


@pytest.mark.parametrize(
    "kind, parameter", [("ar1", 0.0), ("ar1", 0.5), ("profiles", 7)]
)
def test_noise_alone_is_not_detectable_however_correlated(kind, parameter):
    # Sets of eight runs of noise correlated over a few samples (a filtered
    # sensor; a camera averaging seven profiles per width): successive
    # differences under-read such noise and read its remainder as a gap;
    # at two thirds of the window's scale it is noise. Over 60 sets, at most two
    # (the test's 3 %) are "detected".
    rng = np.random.default_rng(int(10 * parameter))
    detected = 0
    for _ in range(60):
        if kind == "ar1":
            runs = [_ar1(rng, 400, parameter, 0.3) for _ in range(8)]
        else:
            runs = [
                _averaged_profiles(rng, 400, parameter, 0.3) for _ in range(8)
            ]
        stats = [gap.summarise(r) for r in runs]
        detected += gap.judge(gap.pooled(stats), 1e-9)["detectable"]
    assert detected <= 2


def test_a_slow_gap_under_correlated_noise_is_measured_and_detected():
    # A 0.2 N RMS slow part under 0.3 N of AR(1) noise, across a NaN gap.
    rng = np.random.default_rng(3)
    t = np.arange(400) * 0.008
    slow = 0.2 * math.sqrt(2.0) * np.sin(2 * math.pi * t / 1.5)
    gaps = []
    for _ in range(10):
        stats = []
        for _ in range(8):
            r = _ar1(rng, len(t), 0.5, 0.3) + slow
            r[180:200] = np.nan
            stats.append(gap.summarise(r))
        pooled = gap.pooled(stats)
        assert gap.judge(pooled, 0.05)["significant"]
        gaps.append(pooled["gap"])
    assert np.mean(gaps) == pytest.approx(0.2, rel=0.05)


def test_the_gap_keeps_the_noise_own_scatter_out():
    # Sets of eight runs of a 30 mN sensor: on the raw residual, sampling
    # scatter alone reads as a gap of 3.4 mN RMS over these sets (up to
    # 8 mN). A slow 20 mN RMS systematic part is kept, across a NaN gap.
    rng = np.random.default_rng(3)
    t = np.arange(400) * 0.008
    slow = 20e-3 * math.sqrt(2.0) * np.sin(2 * math.pi * t / 1.5)
    noise_gaps, slow_gaps = [], []
    for _ in range(12):
        noise_only, with_slow = [], []
        for _ in range(8):
            noise = 0.03 * rng.standard_normal(len(t))
            noise_only.append(gap.summarise(noise))
            split = noise + slow
            split[180:200] = np.nan
            with_slow.append(gap.summarise(split))
        noise_gaps.append(gap.pooled(noise_only)["gap"])
        slow_gaps.append(gap.pooled(with_slow)["gap"])
        assert gap.pooled(with_slow)["noise"] == pytest.approx(0.03, rel=0.2)
    assert math.sqrt(np.mean(np.square(noise_gaps))) < 0.003
    assert max(noise_gaps) < 0.006
    assert np.mean(slow_gaps) == pytest.approx(0.020, rel=0.05)


@pytest.mark.parametrize(
    "kind, parameter", [("ar1", 0.0), ("ar1", 0.5), ("profiles", 7)]
)
def test_noise_white_or_correlated_is_no_ripple(kind, parameter):
    # Noise correlated over up to about 7 samples (1.4 mm at the paper's
    # sampling) stays under the ratio; its part finer than the window is
    # under its own SD.
    rng = np.random.default_rng(7)
    for _ in range(10):
        if kind == "ar1":
            runs = [_ar1(rng, 400, parameter, 5e-6) for _ in range(6)]
        else:
            runs = [
                _averaged_profiles(rng, 400, parameter, 5e-6) for _ in range(6)
            ]
        ripple = gap.ripple([gap.summarise(r) for r in runs], 5e-6)
        assert ripple["ratio"] < gap.RIPPLE_RATIO
        assert ripple["rms"] < 0.8 * 5e-6
        assert not ripple["counts"]


def test_a_ripple_finer_than_the_window_is_told_from_noise():
    # A paper's grain: +-15 um every 30 samples (6 mm at 0.2 mm a sample),
    # which the 25-sample window all but cancels, under 5 um of correlated
    # noise.
    rng = np.random.default_rng(8)
    k = np.arange(400)
    grain = 15e-6 * np.sin(2 * math.pi * k / 30)
    runs = [_ar1(rng, len(k), 0.5, 5e-6) + grain for _ in range(6)]
    stats = [gap.summarise(r) for r in runs]
    assert not gap.judge(gap.pooled(stats), 7e-6)["significant"]
    ripple = gap.ripple(stats, 7e-6)
    assert ripple["ratio"] > 2 * gap.RIPPLE_RATIO
    assert ripple["rms"] == pytest.approx(15e-6 / math.sqrt(2), rel=0.25)
    assert ripple["counts"]
    assert not gap.ripple(stats, 12e-6)["counts"]


def test_tolerances_default_to_the_drawing_and_can_be_overridden():
    from drawing_drake.diagnosis.diagnose import resolve_tolerances

    runs = [_synthetic_run(k, gamma=0.0) for k in range(3)]
    for run, force in zip(runs, (2.0, 3.0, 4.0), strict=True):
        run.force = np.full(len(run.t), force)
        run.reference_width = np.full(len(run.t), 0.8e-3)
    # 2 % of the median pressing force, 1 % of the reference width, 0.1 mm.
    assert gap.default_tolerances(runs) == {
        "pose": pytest.approx(1e-4),
        "force": pytest.approx(0.06),
        "width": pytest.approx(8e-6),
    }
    tolerance = resolve_tolerances(runs, {"width": "2%", "pose": "5e-5"})
    assert tolerance["width"] == pytest.approx(16e-6)
    assert tolerance["pose"] == pytest.approx(5e-5)
    assert tolerance["force"] == pytest.approx(0.06)
    with pytest.raises(InputError, match="pose=1%: a pose tolerance is a"):
        resolve_tolerances(runs, {"pose": "1%"})
    with pytest.raises(InputError, match="force=-3: must be a positive"):
        resolve_tolerances(runs, {"force": "-3"})


def test_tolerance_options_are_checked_before_any_run_is_read(capsys, tmp_path):
    for option, message in (
        ("width", "give SIGNAL=VALUE"),
        ("colour=1%", "'colour' is not a signal"),
    ):
        code = main(
            ["diagnose", str(tmp_path / "a"), str(tmp_path / "b")]
            + ["--tolerance", option, "--out", str(tmp_path / "r")]
        )
        assert code == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    "before, after, explained",
    [
        (10.0, 2.9, True),  # 71 % of the gap removed
        (10.0, 3.5, False),  # 65 %, and 3.5 left is over the tolerance of 3
        (5.0, 2.4, True),  # 52 %, and what is left is under the tolerance
        (5.0, 2.8, False),  # under the tolerance, but 44 %: not the cause
        (3.5, 3.4, False),  # a gap just over the tolerance, barely touched
    ],
)
def test_an_effect_explains_a_gap_it_shrinks_or_resolves(
    before, after, explained
):
    # What is left is plainly detectable: only the tolerance decides.
    left = {"gap": after, "mean_square": after**2, "standard_error": 1e-9}
    assert explains(before, left, tolerance=3.0) is explained


def test_an_effect_explains_a_gap_it_leaves_undetectable():
    # 55 % removed, and what is left (4 over a tolerance of 3) is within
    # what the runs resolve: explained; at 40 %, not.
    left = {"gap": 4.0, "mean_square": 16.0, "standard_error": 10.0}
    assert explains(9.0, left, tolerance=3.0)
    assert not explains(6.6, left, tolerance=3.0)


def _run_stats(block_means, count=50):
    """ResidualStats of one run whose blocks of ``count`` samples have
    these systematic mean squares."""
    sums = tuple(m * count for m in block_means)
    return gap.ResidualStats(
        sum_squares=2.0 * count * len(sums),
        count=count * len(sums),
        noise_variance=1.0,
        block_sums=sums,
        block_counts=(count,) * len(sums),
    )


@pytest.mark.parametrize(
    "run_means, explained",
    [
        # Runs that scatter about what is left: resampled, it reads 0 as
        # often as not, and the shrink's interval reaches 100 %.
        ([-0.2, 0.25] * 10, True),
        # Every run leaves the same: the shrink is measured, 21 %.
        ([0.025] * 20, False),
    ],
)
def test_an_effect_that_leaves_nothing_detectable_explains_a_gap_when_its_shrink_cannot_be_told(  # noqa: E501
    run_means, explained
):
    # Each run's two blocks scatter by +-0.3 about its mean square, so what
    # is left (0.025, a gap of 0.16 against a tolerance of 0.01) is not
    # detectable; the gap before it was 0.2 in every run.
    nominal = [_run_stats([0.04, 0.04]) for _ in run_means]
    effect = [_run_stats([m + 0.3, m - 0.3]) for m in run_means]
    after = gap.pooled(effect)
    assert not gap.judge(after, 0.01)["detectable"]
    assert after["gap"] == pytest.approx(math.sqrt(0.025))
    assert not explains(0.2, after, tolerance=0.01)
    assert explains(0.2, after, 0.01, (nominal, effect)) is explained


# --- Station runs with withheld effects ------------------------------------


@pytest.fixture(scope="module")
def run_sets(tmp_path_factory):
    # The quiet sensor and the pinhole camera, the instruments the floors
    # were set for: these test the method's verdicts where the data can
    # tell (the default world's instruments: docs/diagnosis.md's benchmark).
    root = tmp_path_factory.mktemp("withheld")
    effects = {
        "none": "{}",
        "uncatalogued": "{tip_recession: {fraction: 1.0}}",
        "two": "{surface_height: {slope: [-0.002, 0.003]}, camera_bias: {}}",
    }
    return {
        name: make_run_set(
            root / name,
            f"{{force_sensor: {IDEAL_SENSOR}, effects: {text}}}",
            scenario_text=f"camera: {PINHOLE_CAMERA}",
            count=6,
            jobs=2,
        )
        for name, text in effects.items()
    }


@pytest.mark.slow
def test_effect_free_runs_are_within_noise(run_sets):
    report = diagnose(run_sets["none"], jobs=2, progress=False).report
    assert report["verdict"]["status"] == "within_noise"
    assert report["verdict"]["effect"] is None
    for signal in ("pose", "force", "width"):
        assert not report["gap"][signal]["significant"]
        assert report["gap"][signal]["gap"] < report["gap"][signal]["floor"]
    # The sensor's 0.03 N white noise is found in the data, with what the
    # contact's own fast dynamics add at the noise's 0.13 s scale.
    assert report["gap"]["force"]["noise"] == pytest.approx(0.035, rel=0.2)


@pytest.mark.slow
def test_an_uncatalogued_effect_is_unexplained(run_sets):
    report = diagnose(run_sets["uncatalogued"], jobs=2, progress=False).report
    assert report["gap"]["force"]["significant"]
    assert report["verdict"]["status"] == "unexplained"
    assert report["verdict"]["effect"] is None
    assert not any(e["chosen"] for e in report["effects"])


@pytest.mark.slow
def test_two_effects_come_out_as_two_through_the_command(run_sets, tmp_path):
    # A tilted table and a biased camera: each named on its own signal,
    # the tilt measured.
    out = tmp_path / "report"
    code = main(
        ["-q", "diagnose", *map(str, run_sets["two"]), "--out", str(out)]
        + ["--heldout", "2", "--jobs", "2"]
    )
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    assert report["format"] == "drawing-drake-diagnosis/1"
    assert set(report) >= {"gap", "where", "effects", "verdict"}
    for entry in report["effects"]:
        assert set(entry) >= {
            "name",
            "params",
            "heldout_gap_before",
            "heldout_gap_after",
            "shrink",
        }
    verdict = report["verdict"]
    assert verdict["status"] == "explained"
    assert sorted(verdict["effect"]) == ["camera_bias", "surface_height"]
    assert set(verdict["per_signal"]) == {"pose", "force", "width"}
    assert verdict["per_signal"]["pose"]["status"] == "within_noise"
    assert verdict["per_signal"]["force"]["effects"] == ["surface_height"]
    assert verdict["per_signal"]["width"]["effects"] == ["camera_bias"]
    assert report["where"]["first"] == "force"
    chosen = {e["name"]: e for e in report["effects"] if e["chosen"]}
    assert chosen["surface_height"]["params"]["slope"] == pytest.approx(
        [-0.002, 0.003], abs=2e-4
    )
    # A tilt about the centre is as high at one edge as it is low at the
    # other: the advice names whichever the fit's curvature tips it to.
    advice = verdict["advice"]
    assert ("lower" in advice or "higher" in advice) and "surface" in advice
    assert report["heldout"] == 2 and report["folds"] == 3
    page = (out / "report.html").read_text()
    assert "surface_height" in page and "data:image/png;base64," in page


# --- Bad input ---------------------------------------------------------------


@pytest.mark.slow
def test_too_few_runs_says_how_many(run_sets):
    with pytest.raises(InputError, match="needs at least 4"):
        load_runs(run_sets["none"][:3], heldout=2)


@pytest.mark.slow
def test_a_run_missing_a_file_is_named(run_sets, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(run_sets["none"][0], broken)
    (broken / "widths.csv").unlink()
    with pytest.raises(InputError, match=r"broken.*missing \['widths.csv'\]"):
        load_runs([broken, *run_sets["none"][1:3]])


@pytest.mark.slow
def test_wrong_columns_are_named(run_sets, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(run_sets["none"][0], broken)
    text = (broken / "measured.csv").read_text()
    (broken / "measured.csv").write_text(text.replace("force", "f", 1))
    with pytest.raises(InputError, match="measured.csv"):
        load_runs([broken, *run_sets["none"][1:3]])


@pytest.mark.slow
def test_mixed_pencils_are_refused(run_sets, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(run_sets["none"][0], other)
    text = (other / "run.yaml").read_text()
    (other / "run.yaml").write_text(text.replace("m: 5.45", "m: 4.0"))
    with pytest.raises(InputError, match="different pencils"):
        load_runs([*run_sets["none"][1:3], other])


@pytest.mark.slow
def test_the_same_run_twice_is_refused(run_sets):
    runs = run_sets["none"]
    with pytest.raises(InputError, match="given twice"):
        load_runs([runs[0], runs[1], runs[0]])


@pytest.mark.slow
def test_unknown_effects_are_named(capsys, run_sets, tmp_path):
    with pytest.raises(InputError, match="'tabel_tilt': not a catalogued"):
        check_effect_names(["tabel_tilt"])
    code = main(
        ["diagnose", *map(str, run_sets["none"][:3])]
        + ["--effects", "surface_height,bogus", "--out", str(tmp_path / "r")]
    )
    assert code == 2
    assert "bogus" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_missing_path_is_named_before_the_count(tmp_path):
    from drawing_drake.diagnosis.diagnose import diagnose

    there = tmp_path / "run_a"
    there.mkdir()
    missing = tmp_path / "run_b"
    with pytest.raises(InputError) as info:
        diagnose([there, missing])
    assert str(info.value) == (
        f"diagnose: no such run directory: {missing} (of 2 given)."
    )
    (tmp_path / "notes.txt").write_text("")
    with pytest.raises(InputError, match="notes.txt: not a directory"):
        diagnose([there, tmp_path / "notes.txt"])


@pytest.mark.parametrize(
    "noise, removed", [(1.75, True), (0.03, False)], ids=["ur5e", "quiet"]
)
def test_a_runs_sensor_zero_is_a_nuisance_within_what_a_tare_leaves(
    noise, removed
):
    # A 0.3 N offset on one run: under the UR5e's 1.75 N a tare over 0.2 s
    # leaves 0.35 N of error, so it is that run's zero; under a 30 mN
    # sensor it cannot be, and stays in the residual, all but 3 x 6 mN.
    rng = np.random.default_rng(5)
    run = _synthetic_run(0, gamma=0.0)
    predicted = catalog.predict_force(run, -2000.0, 0.0)
    run.force = predicted + 0.3 + noise * rng.standard_normal(len(run.t))
    fit = fitting.StageFit(
        "force", (), {"theta": -2000.0, "theta0": 0.0}, {}, 1e-3
    )
    left = np.mean(fitting.residual(fit, run))
    offset = np.mean(run.force - predicted)
    bound = fitting.SENSOR_ZERO_SIGMAS * fitting.tare_error(run)
    assert fitting.tare_error(run) == pytest.approx(noise / 5, rel=0.15)
    if removed:
        assert left == pytest.approx(0.0, abs=1e-12)
    else:
        assert left == pytest.approx(offset - bound, abs=1e-12)
        assert left > 0.25


@pytest.mark.parametrize("tared_badly", [True, False])
def test_the_widths_decide_whether_a_runs_zero_is_a_tare_error(tared_badly):
    # Widths worn by the true force, measured by a UR5e-like 1 N sensor.
    # With tare errors (offsets on the measured force alone) the width
    # stage wears by the force less each run's zero; when the offsets are
    # real force (they wore the tip too), by the measured force.
    rng = np.random.default_rng(2)
    runs = _runs_with()
    offsets = np.array([0.3, -0.2, 0.1, -0.35, 0.25, -0.1])
    for run, offset in zip(runs, offsets, strict=True):
        run.force_zero = 0.0
        if not tared_badly:
            run.force = run.force + offset
        run.width = catalog.predict_width(run, 1.0e-3)
        if tared_badly:
            run.force = run.force + offset
        run.force = run.force + rng.standard_normal(len(run.t))
    chosen = fitting.choose_wear_force(runs)
    assert chosen == ("zeroed" if tared_badly else "measured")
    assert all(run.wear_force is None for run in runs)
    zeros = np.array([run.force_zero for run in runs])
    if tared_badly:
        # The zeros are the tare errors, less their mean (theta0's part).
        assert zeros == pytest.approx(offsets - offsets.mean(), abs=0.15)
    else:
        assert np.all(zeros == 0.0)


def _tared_runs(seed, forces=(1.5, 2.0, 2.5, 3.0, 3.5, 4.0)):
    """Runs pressing at ``forces`` under a UR5e-like sensor: 1.75 N of
    noise, and each run's own tare error of about 0.35 N (the SD a 0.2 s
    tare leaves)."""
    rng = np.random.default_rng(seed)
    runs = []
    for k, force in enumerate(forces):
        run = _synthetic_run(k, gamma=math.radians(50), force=force)
        true = catalog.predict_force(run, -2000.0, 0.0)
        run.force = true + 0.35 * rng.standard_normal()
        run.force = run.force + 1.75 * rng.standard_normal(len(run.t))
        runs.append((run, true))
    return runs


def test_the_force_map_is_not_traded_for_the_runs_zeros():
    # Each run's zero is a tare's error, with the tare's SD as its prior:
    # free within 3 SD, zeros of about 1 N let a map of any slope fit.
    thetas = []
    for seed in range(4):
        runs = [run for run, _ in _tared_runs(seed)]
        fit = fitting.fit_stage("force", [], runs)
        thetas.append(fit.values["theta"])
        zeros = [fitting.sensor_zero(fit, run) for run in runs]
        assert np.std(zeros) < 0.6
    assert np.mean(thetas) == pytest.approx(-2000.0, rel=0.1)
    assert np.std(thetas) < 300.0


def test_the_tip_wears_by_the_modelled_force_when_the_force_map_holds():
    # Widths worn as F^1.5 by the true force; the sensor reads it with
    # noise and a tare error per run. Worn by the force map's prediction
    # at the measured tip, the width stage recovers the exponent; worn by
    # the measured force it is biased by the tare errors.
    pairs = _tared_runs(8)
    runs = []
    for run, true in pairs:
        run.force_zero, run.wear_force = 0.0, catalog.in_contact(run, true)
        run.width = catalog.predict_width(run, 1.0e-3, force_exponent=1.5)
        run.width = run.width + 2e-6 * np.random.default_rng(3).standard_normal(
            len(run.t)
        )
        run.wear_force = None
        runs.append(run)
    measured = fitting.fit_stage("width", ["wear_law"], runs)
    assert abs(measured.values["wear_law.force_exponent"] - 1.5) > 0.4
    force_fit = fitting.fit_stage("force", [], runs)
    stage = {
        "status": "within_noise",
        "final": type("CV", (), {"full": force_fit})(),
    }
    assert fitting.choose_wear_force(runs, stage) == "modelled"
    for run in runs:
        expected = catalog.in_contact(
            run, np.maximum(fitting.predicted_force(force_fit, run), 0.0)
        )
        np.testing.assert_allclose(run.wear_force, expected)
    modelled = fitting.fit_stage("width", ["wear_law"], runs)
    exponent = modelled.values["wear_law.force_exponent"]
    assert exponent == pytest.approx(1.5, abs=0.15)
    # An unexplained force stage: the measured force, not the map's.
    stage["status"] = "unexplained"
    assert fitting.choose_wear_force(runs, stage) in ("measured", "zeroed")
    assert all(run.wear_force is None for run in runs)


def _ranked(name, offsets, rng, before):
    """A ranking entry for ``name`` whose held-out runs keep ``offsets``
    (m) of systematic width error, with 2 um of noise."""
    from types import SimpleNamespace

    stats = [
        gap.summarise(offset + 2e-6 * rng.standard_normal(300))
        for offset in offsets
    ]
    cv = SimpleNamespace(stats=stats, full=SimpleNamespace(variants={}))
    after = gap.pooled(stats)
    return {
        "name": name,
        "cv": cv,
        "after": after,
        "shrink": gap.shrink(before["gap"], after["gap"]),
    }


@pytest.mark.parametrize(
    "tip_left, chosen", [(2.6e-6, "tip_offset"), (9e-6, "camera_bias")]
)
def test_a_simpler_effect_as_good_as_the_leader_is_named(tip_left, chosen):
    # A camera's bias and scale (2 parameters) against a tip offset (1):
    # when the tip offset explains the gap within the leader's interval,
    # the runs cannot prefer the leader, and the simpler one is named.
    from types import SimpleNamespace

    from drawing_drake.diagnosis.diagnose import _simplest_first

    rng = np.random.default_rng(4)
    runs = 8
    nominal_stats = [
        gap.summarise(20e-6 + 2e-6 * rng.standard_normal(300))
        for _ in range(runs)
    ]
    nominal = SimpleNamespace(stats=nominal_stats)
    before = gap.pooled(nominal_stats)
    # What the camera leaves differs from run to run: its interval is wide.
    left = np.array([0.0, 5.0, -4.0, 6.0, 1.0, -5.0, 3.0, 0.0]) * 1e-6
    camera = _ranked("camera_bias", left, rng, before)
    tip = _ranked("tip_offset", [tip_left] * runs, rng, before)
    ranking = _simplest_first([camera, tip], nominal, before, 8e-6)
    assert ranking[0]["name"] == chosen
    assert {entry["name"] for entry in ranking} == {"camera_bias", "tip_offset"}


@pytest.mark.parametrize(
    "by_map, by_sensor, kept",
    [
        ("explained", "explained", "modelled"),
        ("unexplained", "explained", "measured"),
        ("unexplained", "unexplained", "modelled"),
    ],
)
def test_the_width_stage_falls_back_to_the_sensor_when_the_map_fails(
    monkeypatch, by_map, by_sensor, kept
):
    # The width stage wears by the force map; only when that leaves the gap
    # unexplained is the measured force tried, and kept if it explains it.
    from types import SimpleNamespace

    from drawing_drake.diagnosis import diagnose as diagnosis

    runs = [run for run, _ in _tared_runs(1)]
    force_fit = fitting.fit_stage("force", [], runs)
    force_stage = {
        "status": "within_noise",
        "final": SimpleNamespace(full=force_fit),
    }

    def stage(name, signal, unit, candidates, data, tolerance, parallel):
        modelled = data[0][0].wear_force is not None
        return {"status": by_map if modelled else by_sensor}

    monkeypatch.setattr(diagnosis, "_diagnose_stage", stage)
    result, wear_force = diagnosis._diagnose_width(
        [], (runs, None, None), 8e-6, force_stage, {}
    )
    assert wear_force == kept
    assert result["status"] == (by_map if kept == "modelled" else by_sensor)
    # The runs wear by the force the kept result was diagnosed with.
    assert all(
        (run.wear_force is not None) == (kept == "modelled") for run in runs
    )
