"""Learning: the fits against known values, and the paper's experiment."""

import dataclasses

import numpy as np
import pytest

from drawing_drake.errors import InputError
from drawing_drake.learning.fits import (
    fit_force,
    fit_wear,
    least_squares,
    run_penetration,
)
from drawing_drake.learning.iterate import learn_iteratively
from drawing_drake.planning.nominal import nominal_plan
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.run import draw_all, draw_stroke
from drawing_drake.runlog import read_run
from drawing_drake.scenario import LoadScenario
from drawing_drake.stroke import line_stroke, paper_stroke
from tests.helpers import FAST, GAMMA0, GAMMA50, IDEAL_SENSOR, press_sweep


def test_force_fit_recovers_a_known_line():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.2e-3, 1.2e-3, 400)
    force = 2000.0 * depth + 0.1 + 0.03 * rng.standard_normal(400)
    fit = fit_force(depth, force)
    theta, theta0 = fit.values
    assert theta == pytest.approx(-2000.0, rel=0.01)
    assert abs(theta - -2000.0) < fit.intervals[0]
    assert abs(theta0 - 0.1) < fit.intervals[1]
    assert fit.residual_std == pytest.approx(0.03, rel=0.15)


def test_a_systematic_error_bound_is_the_worst_pattern_of_it():
    # y = k x + c on two clusters, x = 1 and x = 3: the slope is the
    # clusters' mean difference over 2, so an error of at most s moves it
    # by at most 2 s / 2 = s, reached by -s on one cluster and +s on the
    # other; the intercept (3 y1 - y2) / 2 moves by at most (3 + 1) s / 2.
    x = np.repeat([1.0, 3.0], 50)
    y = 0.5 * x + 2.0
    s = 0.01
    fit = least_squares(
        np.column_stack([x, np.ones_like(x)]), y, ["k", "c"], "test", s
    )
    assert fit.bounds == pytest.approx([s, 2 * s])
    worst = least_squares(
        np.column_stack([x, np.ones_like(x)]),
        y + np.where(x > 2, s, -s),
        ["k", "c"],
        "test",
    )
    assert worst.values[0] - 0.5 == pytest.approx(fit.bounds[0])
    assert worst.bounds == pytest.approx([0.0, 0.0])


def test_force_fit_refuses_undetermined_data():
    with pytest.raises(InputError, match="2 samples cannot determine"):
        fit_force([1e-3, 2e-3], [2.0, 4.0])
    with pytest.raises(InputError, match="cannot tell"):
        fit_force(np.full(50, 1e-3), np.full(50, 2.0))


@pytest.mark.slow
@pytest.mark.parametrize("sensor", ["ideal", "ur5e"])
def test_force_fit_on_the_station(sensor):
    # The quiet sensor: within 5 %. The UR5e's own: the samples pressing by
    # pose, the truth within the fit's 95 % interval.
    world = (
        f"\nworld: {{force_sensor: {IDEAL_SENSOR}}}"
        if sensor == "ideal"
        else ""
    )
    scenario = LoadScenario(scenario_text=FAST + world)
    run = press_sweep(scenario)
    measured = run.log.measured
    depth = run_penetration(measured, SurfaceMap())
    fit = fit_force(depth, measured["force"], contact=depth > 0)
    theta = scenario.world.theta
    if sensor == "ideal":
        assert fit.values[0] == pytest.approx(theta, rel=0.05)
    else:
        assert abs(fit.values[0] - theta) < fit.intervals[0] < 0.5 * -theta


def _strokes(scenario_text):
    scenario = LoadScenario(scenario_text=FAST + "\n" + scenario_text)
    plans = []
    for force, y in ((1.5, 0.05), (2.5, 0.07), (3.5, 0.09)):
        reference = line_stroke(length=0.08, start=(0.06, y), width=1.0e-3)
        plan = nominal_plan(
            reference, scenario.tool, scenario.planning_model, force=force
        )
        plans.append((plan, reference))
    runs = []
    for run in draw_all(scenario, plans, jobs=2, progress=False):
        widths = np.array(run.log.widths["width"])
        widths[:15], widths[-15:] = np.nan, np.nan  # The end caps.
        runs.append((run.log.measured, widths))
    return scenario, runs


@pytest.mark.slow
@pytest.mark.parametrize("K_d", [1.0e-3, 2.0e-3])
def test_wear_fit_recovers_the_true_K_d_from_three_strokes(K_d):
    # The world's truth changes what is learned: a faster wearing pencil
    # is learned as such.
    scenario, runs = _strokes(f"world: {{K_d: {K_d}}}")
    fit = fit_wear(runs, scenario.tool, "swept")
    assert fit.values[0] == pytest.approx(K_d, rel=0.10)


@pytest.mark.slow
def test_learning_improves_and_reads_no_truth():
    # The quiet sensor, for a 2 % theta (the UR5e's own: docs/learning.md).
    scenario = LoadScenario(
        filename=GAMMA50,
        scenario_text=FAST + f"\nworld: {{force_sensor: {IDEAL_SENSOR}}}",
    )
    records = learn_iteratively(scenario, paper_stroke(), 2)
    assert records[1].V < records[0].V
    # Learned from measurements only: close to, not equal to, the truth.
    assert records[-1].theta == pytest.approx(scenario.world.theta, rel=0.02)
    assert records[-1].theta != scenario.world.theta
    # One paper stroke wears the tip 80 um deeper and its widths 15 um
    # wider: a camera error of 2.5 um between its legs reads K_d 13 % low
    # (docs/learning.md), which the noise's interval cannot hold; the
    # bound of a 0.05 px camera error does.
    error = abs(records[-1].K_d - scenario.world.K_d)
    assert error < records[-1].K_d_interval + records[-1].K_d_bound
    assert records[-1].K_d == pytest.approx(scenario.world.K_d, rel=0.15)


@pytest.mark.slow
def test_paper_experiment_writes_its_results(tmp_path):
    from drawing_drake.experiments.paper import run_paper_experiment

    out = tmp_path / "paper"
    errors = run_paper_experiment(
        out, iterations=2, scenario_text=FAST, jobs=2, progress=False
    )
    tilted, perpendicular = errors["improved", "50"], errors["improved", "0"]
    assert all(t < p for t, p in zip(tilted, perpendicular, strict=True))
    names = {p.name for p in out.iterdir()}
    assert names >= {
        "errors.csv",
        "parameters.csv",
        "comparison.png",
        "strokes_gamma0.png",
        "strokes_gamma50.png",
        "summary.md",
        "runs",
    }
    lines = (out / "errors.csv").read_text().splitlines()
    assert lines[0] == "protocol,gamma_deg,iteration,V,mae_mm"
    assert len(lines) == 5 and lines[1].startswith("improved,")
    assert "better at every iteration" in (out / "summary.md").read_text()


@pytest.mark.slow
def test_a_stopped_experiment_keeps_what_the_robot_drew(
    tmp_path, monkeypatch, capsys
):
    # The robot stops iteration 2 (as a force limit would on a real arm):
    # iteration 1 and the stopped stroke's own log are kept, and the error
    # names where.
    from drawing_drake.cli import main
    from drawing_drake.learning import iterate
    from drawing_drake.run import RunStopped

    def stopping(scenario, plan, reference, iteration, **options):
        run = draw_stroke(
            scenario, plan, reference, iteration=iteration, **options
        )
        if iteration == 2:
            raise RunStopped("the robot stopped the run: force limit.", run)
        return run

    monkeypatch.setattr(iterate, "draw_stroke", stopping)
    out = tmp_path / "paper"
    command = ["experiment", "paper", "--gamma", "50", "--iterations", "3"]
    code = main(command + ["--scenario-text", FAST, "--out", str(out)])
    error = capsys.readouterr().err
    kept = tmp_path / "paper.incomplete"
    assert code == 3
    assert "force limit" in error and f"kept in {kept}" in error
    assert not out.exists()
    runs = kept / "runs" / "gamma50"
    assert sorted(p.name for p in runs.iterdir()) == [
        "iteration_01",
        "iteration_02",
    ]
    assert read_run(runs / "iteration_02").info.iteration == 2


@pytest.mark.slow
def test_a_diverging_iteration_is_warned_with_its_numbers(monkeypatch, caplog):
    from drawing_drake.learning import iterate

    errors = iter([1.0e-3, 3.0e-3])

    def rising(widths, reference_widths):
        found = len(widths)
        return {
            "V_m": next(errors),
            "mae_m": 0.0,
            "measured": True,
            "measured_fraction": 1.0,
            "samples_measured": found,
            "samples_lost": 0,
            "samples": found,
        }

    monkeypatch.setattr(iterate, "error_metric", rising)
    scenario = LoadScenario(filename=GAMMA50, scenario_text=FAST)
    stroke = line_stroke(length=0.03, start=(0.06, 0.05), width=1.0e-3)
    with caplog.at_level("WARNING"):
        learn_iteratively(scenario, stroke, 2)
    assert "iteration 2 diverges: V = 3 mm after 1 mm" in caplog.text


@pytest.mark.slow
def test_an_unreachable_stroke_is_warned_about_once_per_learning(caplog):
    scenario = LoadScenario(
        filename=GAMMA0,
        scenario_text=FAST,
    )
    # Narrower than the round tip can draw.
    stroke = line_stroke(length=0.02, start=(0.06, 0.05), width=0.3e-3)
    with caplog.at_level("WARNING"):
        learn_iteratively(scenario, stroke, 2)
    said = [r for r in caplog.records if "unreachable" in r.getMessage()]
    assert len(said) == 1
    assert said[0].getMessage().startswith("iteration 1: the reference is")


def test_an_iteration_without_most_widths_reports_no_V():
    import math

    from drawing_drake.experiments.paper_results import (
        _one_configuration_summary,
    )
    from drawing_drake.experiments.protocols import IMPROVED
    from drawing_drake.learning.iterate import IterationRecord

    record = IterationRecord(
        iteration=1,
        V=math.nan,
        mae=math.nan,
        theta=-3000.0,
        theta0=0.5,
        K_d=1e-4,
        theta_interval=1.0,
        K_d_interval=1e-6,
        widths_found=120,
        samples=501,
        d0=1.8e-3,
    )
    assert record.V_text == "not measured (120 of 501 widths found)"
    summary = _one_configuration_summary(IMPROVED, {"50": [record]})
    assert "| 1 | not measured (120 of 501 widths found) |" in summary
    measured = dataclasses.replace(record, V=1.234e-3)
    assert measured.V_text == "1.23"


@pytest.mark.slow
def test_a_wrongly_stated_d0_is_corrected_from_the_widths():
    """The world's pencil is sharpened 0.3 mm deeper than tool.d0 states;
    the loop learns d0 from the widths and keeps the world's tip as it
    was sharpened, whatever it believes."""
    scenario = LoadScenario(
        filename=GAMMA50,
        scenario_text=FAST
        + "\nworld: {effects: {tip_offset: {offset: 3.0e-4}}}",
    )
    true_d0 = scenario.tool.d0 + 3.0e-4
    records = learn_iteratively(scenario, paper_stroke(), 2)
    assert abs(records[0].d0 - true_d0) < 0.1e-3
    assert abs(records[1].d0 - true_d0) < 0.1e-3
    assert records[1].V < records[0].V
    stated = learn_iteratively(scenario, paper_stroke(), 1, correct_d0=False)
    assert stated[0].d0 == scenario.tool.d0


@pytest.mark.slow
def test_two_protocols_write_side_by_side(tmp_path):
    from drawing_drake.experiments.paper import run_paper_experiment

    out = tmp_path / "both"
    errors = run_paper_experiment(
        out, iterations=1, scenario_text=FAST, protocol="both", jobs=2,
        progress=False,
    )  # fmt: skip
    assert set(errors) == {
        (p, g) for p in ("paper", "improved") for g in ("0", "50")
    }
    assert (out / "runs/paper/gamma0/iteration_01").is_dir()
    assert (out / "strokes_paper_gamma50.png").is_file()
    rows = (out / "errors.csv").read_text().splitlines()[1:]
    assert (
        sorted(r.split(",")[0] for r in rows)
        == ["improved"] * 2 + ["paper"] * 2
    )
    summary = (out / "summary.md").read_text()
    assert "under 2 protocols" in summary
    assert "- `improved` (measurement sub-pixel for contour;" in summary


def test_the_touch_off_hinge_finds_the_surface_under_the_ur5e_noise():
    # A 2 mm descent at 1 mm/s (250 samples) onto paper at z0 = -0.1 mm,
    # 2000 N/m, 1.75 N of white noise: the hinge's z0 within 3 of its
    # standard errors (about 0.1 mm, measured over seeds), its slope right.
    rng = np.random.default_rng(4)
    z = np.linspace(0.5e-3, -1.5e-3, 250)
    true = 2000.0 * np.maximum(0.0, -0.1e-3 - z)
    from drawing_drake.learning.fits import touch_off_height

    z0, a, deepest = touch_off_height(z, true)
    assert z0 == pytest.approx(-0.1e-3, abs=1e-5)
    assert a == pytest.approx(2000.0, rel=1e-3)
    assert deepest == pytest.approx(2000.0 * 1.4e-3, rel=1e-2)
    errors = [
        touch_off_height(z, true + 1.75 * rng.standard_normal(250))[0] + 0.1e-3
        for _ in range(20)
    ]
    assert abs(np.mean(errors)) < 0.1e-3
    assert np.max(np.abs(errors)) < 0.5e-3


def test_mean_press_tells_a_press_from_noise():
    from drawing_drake.learning.fits import mean_press

    rng = np.random.default_rng(5)
    noise = 1.75 * rng.standard_normal(400)
    mean, least = mean_press(noise)
    # Three standard errors of 1.75 N over 400 samples: 0.26 N.
    assert least == pytest.approx(3 * 1.75 / 20, rel=0.1)
    assert mean < least
    mean, least = mean_press(noise + 1.5)
    assert mean > least
    # A quiet sensor: the floor is CONTACT_FORCE.
    assert mean_press(np.zeros(400)) == (0.0, 0.1)
