"""Calibrations on the station: force, surface and wear against the truth."""

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load

from drawing_drake.cli import main
from drawing_drake.errors import InputError
from drawing_drake.files import result_kind
from drawing_drake.learning.calibration import calibrate_force, calibrate_wear
from drawing_drake.runlog import read_run
from drawing_drake.scenario import LoadScenario
from tests.helpers import FAST, GAMMA50, IDEAL_SENSOR

# Every calibration simulates several strokes.
pytestmark = pytest.mark.slow


def test_force_calibration_command(tmp_path, capsys):
    out = tmp_path / "force"
    code = main(
        [
            "calibrate",
            "force",
            "--scenario-text",
            FAST + f"\nworld: {{theta: -2500.0, force_sensor: {IDEAL_SENSOR}}}",
            "--jobs",
            "2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    fitted = yaml_load(filename=str(out / "force.yaml"))["planning_model"]
    assert fitted["theta"] == pytest.approx(-2500.0, rel=0.05)
    assert abs(fitted["theta0"]) < 0.05
    assert {p.name for p in out.iterdir()} >= {
        "force.yaml",
        "fit.yaml",
        "force.csv",
        "force.png",
        "force_interval.png",
        "runs",
    }
    # theta's interval against the sweep data: the quiet sensor reaches
    # +-2 % within the sweeps.
    study = yaml_load(filename=str(out / "fit.yaml"))["interval_study"]
    assert study["samples"][0] < study["samples"][-1] / 7
    assert study["relative_ci95"][-1] < 0.02 and not study["extrapolated"]
    assert "+-2 % needs about" in capsys.readouterr().out
    # The samples are plain numbers (no np.float64(...)).
    rows = (out / "force.csv").read_text().splitlines()[1:]
    assert rows and all(float(v) == float(v) for v in rows[0].split(","))
    # A scenario includes the result as it is.
    scenario = LoadScenario(scenario_text=(out / "force.yaml").read_text())
    assert scenario.planning_model.theta == fitted["theta"]


def test_force_calibration_under_the_ur5e_sensor(tmp_path, capsys):
    # The default world's sensor: 1.75 N of noise, a bias the tare takes
    # out. The fit's 95 % intervals hold the truth, and +-2 % needs more
    # sweeping than the 9 s done.
    scenario = LoadScenario(scenario_text=FAST)
    fit = calibrate_force(scenario, tmp_path / "force")
    assert abs(fit["theta"] - scenario.world.theta) < fit["theta_ci95"]
    assert abs(fit["theta0"] - scenario.world.theta0) < fit["theta0_ci95"]
    assert 0.02 < fit["theta_ci95"] / abs(fit["theta"]) < 0.5
    study = fit["interval_study"]
    assert study["extrapolated"] and study["sweep_time_for_target"] > 60.0


def test_a_sensor_that_reads_nothing_is_named(tmp_path):
    # The paper 4.9 mm below where the planner thinks: the tip never
    # touches, and the UR5e's own sensor reads its noise alone.
    scenario = LoadScenario(
        scenario_text=FAST + "\nworld: {"
        " effects: {surface_height: {bumps: [{center: [0.1, 0.075],"
        " radius: 1.0, height: -0.0049}]}}}"
    )
    out = tmp_path / "force"
    with pytest.raises(InputError, match=r"on average over \d+ samples, not"):
        calibrate_force(scenario, out, places=[(0.1, 0.075)])
    assert not out.exists()
    # The sweep's log is kept, to see why.
    kept = tmp_path / "force.incomplete"
    assert result_kind(kept) == "force calibration, incomplete"
    assert read_run(kept / "runs" / "place_0").info.notes == "force sweep"


def test_surface_calibration_recovers_a_tilt(tmp_path):
    from drawing_drake.learning.calibration import calibrate_surface
    from drawing_drake.world import surface_height

    # The quiet sensor: under the UR5e's own a 2 s descent finds the paper
    # to about 0.3 mm only (docs/learning.md).
    scenario = LoadScenario(
        scenario_text=FAST
        + f"\nworld: {{force_sensor: {IDEAL_SENSOR}, effects: {{"
        "surface_height: {slope: [0.004, -0.003], origin: [0.1, 0.075]}}}"
    )
    out = tmp_path / "surface"
    surface = calibrate_surface(scenario, out, jobs=2)
    x, y = [0.05, 0.1, 0.15], [0.04, 0.075, 0.11]
    for xi in x:
        for yi in y:
            truth = float(
                surface_height(xi, yi, scenario.world.effects.surface_height)
            )
            assert float(surface.height(xi, yi)) == pytest.approx(
                truth, abs=0.05e-3
            )
    loaded = LoadScenario(scenario_text=(out / "surface.yaml").read_text())
    assert float(loaded.surface_map.height(0.16, 0.12)) == pytest.approx(
        float(surface.height(0.16, 0.12))
    )


def test_wear_calibration_recovers_K_d_and_a_tip_offset(tmp_path, capsys):
    out = tmp_path / "wear"
    code = main(
        [
            "calibrate",
            "wear",
            "--fit-d0",
            "--scenario",
            GAMMA50,
            "--scenario-text",
            FAST
            + "\nworld: {K_d: 1.5e-3, effects: {tip_offset: {offset: 0.1e-3}}}",
            "--out",
            str(out),
        ]
    )
    assert code == 0, capsys.readouterr().err
    included = yaml_load(filename=str(out / "wear.yaml"))
    assert included["planning_model"]["K_d"] == pytest.approx(1.5e-3, rel=0.1)
    # The sharpened tip is 0.1 mm deeper than the scenario's 1.8 mm.
    assert included["tool"]["d0"] == pytest.approx(1.9e-3, abs=0.02e-3)
    assert {p.name for p in out.iterdir()} >= {
        "wear.yaml",
        "fit.yaml",
        "widths.csv",
        "wear.png",
        "runs",
    }
    scenario = LoadScenario(
        filename=GAMMA50,
        scenario_text=(out / "wear.yaml").read_text(),
    )
    assert scenario.tool.d0 == included["tool"]["d0"]
    assert scenario.tool.m == pytest.approx(5.45)


def test_wear_calibration_refuses_strokes_that_never_press(tmp_path):
    # The paper 4.9 mm below where the planner thinks; the UR5e's sensor.
    scenario = LoadScenario(
        scenario_text=FAST + "\nworld: {"
        " effects: {surface_height: {bumps: [{center: [0.1, 0.075],"
        " radius: 1.0, height: -0.0049}]}}}"
    )
    out = tmp_path / "wear"
    with pytest.raises(
        InputError, match="on average .* along a stroke planned"
    ):
        calibrate_wear(scenario, out, strokes=[(1.5, (0.06, 0.05))])
    assert not out.exists()
    kept = tmp_path / "wear.incomplete"
    assert result_kind(kept) == "wear calibration, incomplete"
    assert len(read_run(kept / "runs" / "stroke_0").measured["force"]) > 100


def test_force_calibration_under_the_ur5e_sensor_needs_more_sweeps(tmp_path):
    from pathlib import Path

    preset = Path(__file__).parents[1] / "models/scenarios/sensors"
    scenario = LoadScenario(
        filename=preset / "ur5e_builtin.yaml", scenario_text=FAST
    )
    fit = calibrate_force(scenario, tmp_path / "force")
    study = fit["interval_study"]
    relative = np.array(study["relative_ci95"])
    n = np.array(study["samples"])
    # 1.75 N of noise over 9 s of sweeps: about +-14 %; the interval
    # (N/m) shrinks as 1/sqrt(n) over the subsets; +-2 % lies far beyond
    # the data.
    assert 0.08 < relative[-1] < 0.25
    interval = np.array(study["theta_ci95"])
    np.testing.assert_allclose(
        interval, interval[-1] * np.sqrt(n[-1] / n), rtol=0.2
    )
    assert study["extrapolated"] and study["sweep_time_for_target"] > 100
    assert abs(fit["theta"] + 2000.0) < 1.5 * fit["theta_ci95"]
    # The tare took the 3 N bias out: theta0 is about 0, not about 3 N.
    assert abs(fit["theta0"]) < 3 * fit["theta0_ci95"] + 0.2
